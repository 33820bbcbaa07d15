//! `Lanes<S>`: a register of f64 lanes of instruction set `S` with arithmetic operators, so
//! that the kernels read like the scalar formulas they mirror. Every method is
//! `#[inline(always)]`: the kernels are compiled inside pulp's target-feature functions
//! only if everything they call is inlined into them.

use std::ops::{Add, Mul, Neg, Sub};

use pulp::Simd;

/// The most f64 lanes an instruction set has (AVX-512): the size of the staging buffers.
pub const MAX_LANES: usize = 8;

/// One register of `S::F64_LANES` f64 values.
#[derive(Debug, Clone, Copy)]
pub struct Lanes<S: Simd> {
    /// The values.
    pub v: S::f64s,
    /// The instruction-set token (zero-sized).
    pub s: S,
}

impl<S: Simd> Lanes<S> {
    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(s: S, x: f64) -> Self {
        Lanes {
            v: s.splat_f64s(x),
            s,
        }
    }

    /// The first `S::F64_LANES` values of `x` (which holds at least that many).
    #[inline(always)]
    pub fn load(s: S, x: &[f64; MAX_LANES]) -> Self {
        Lanes {
            v: S::as_simd_f64s(&x[..S::F64_LANES]).0[0],
            s,
        }
    }

    /// `x`, which holds exactly `S::F64_LANES` values.
    #[inline(always)]
    pub fn load_slice(s: S, x: &[f64]) -> Self {
        Lanes {
            v: S::as_simd_f64s(x).0[0],
            s,
        }
    }

    /// The lanes into the first `S::F64_LANES` values of `out`.
    #[inline(always)]
    pub fn store(self, out: &mut [f64; MAX_LANES]) {
        S::as_mut_simd_f64s(&mut out[..S::F64_LANES]).0[0] = self.v;
    }

    /// The lanes into `out`, which holds exactly `S::F64_LANES` values.
    #[inline(always)]
    pub fn store_slice(self, out: &mut [f64]) {
        S::as_mut_simd_f64s(out).0[0] = self.v;
    }

    /// `self · b + c`, fused where the instruction set has FMA. The one 2-lane set
    /// dispatched (SSE4.2) has none, and pulp's `mul_add_e` there calls libm's `fma`
    /// (measured 10× slower than the scalar path): a product and a sum instead.
    #[inline(always)]
    pub fn mul_add(self, b: Self, c: Self) -> Self {
        if S::F64_LANES == 2 {
            self * b + c
        } else {
            self.with(self.s.mul_add_e_f64s(self.v, b.v, c.v))
        }
    }

    /// `self · b + c` with a constant `b`; `c` unchanged when `b` is zero (a branch every
    /// lane takes alike: the link constants of real robots are mostly zeros).
    #[inline(always)]
    pub fn mul_add_c(self, b: f64, c: Self) -> Self {
        if b == 0.0 {
            c
        } else {
            self.mul_add(Lanes::splat(self.s, b), c)
        }
    }

    /// The lanes where `mask` holds from `yes`, the others from `no`.
    #[inline(always)]
    pub fn select(mask: S::m64s, yes: Self, no: Self) -> Self {
        yes.with(yes.s.select_f64s(mask, yes.v, no.v))
    }

    #[inline(always)]
    fn with(self, v: S::f64s) -> Self {
        Lanes { v, s: self.s }
    }
}

impl<S: Simd> Add for Lanes<S> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.with(self.s.add_f64s(self.v, o.v))
    }
}

impl<S: Simd> Sub for Lanes<S> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.with(self.s.sub_f64s(self.v, o.v))
    }
}

impl<S: Simd> Mul for Lanes<S> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.with(self.s.mul_f64s(self.v, o.v))
    }
}

impl<S: Simd> Mul<f64> for Lanes<S> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        self * Lanes::splat(self.s, o)
    }
}

impl<S: Simd> Neg for Lanes<S> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.with(self.s.neg_f64s(self.v))
    }
}
