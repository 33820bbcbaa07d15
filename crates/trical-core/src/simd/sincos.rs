//! sin and cos of every lane at once, branch-free: Cody–Waite reduction by π/2 and
//! fdlibm's minimax polynomials on [−π/4, π/4] (`k_sin.c`, `k_cos.c`, error below
//! 2⁻⁵⁸ there), the quadrant applied by selects. Within an ulp or so of libm (tested
//! below) for |x| ≤ [`MAX_ARG`]; callers keep larger or non-finite arguments on the
//! scalar path, whose `sin_cos` reduces any argument.

// The constants are fdlibm's literals as published (more digits than an f64 holds; the
// compiler rounds them to the same bits as fdlibm's hex values).
#![allow(clippy::excessive_precision)]

use pulp::Simd;

use super::lanes::Lanes;

/// The largest |x| (rad) the reduction serves: `k·π/2` with k < 2²⁰ keeps `k·PIO2_1`
/// exact; 1000 rad is far beyond any joint's travel and leaves the error at an ulp.
pub const MAX_ARG: f64 = 1000.0;

const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// 1.5·2⁵²: adding it rounds to an integer, which then sits in the low mantissa bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;
// π/2 = PIO2_1 + PIO2_2 + PIO2_2T, the first two with 33 significant bits (fdlibm).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)` of every lane, |x| ≤ [`MAX_ARG`].
#[inline(always)]
pub fn sin_cos<S: Simd>(x: Lanes<S>) -> (Lanes<S>, Lanes<S>) {
    let s = x.s;
    // k = round(x·2/π) and its two low bits, the quadrant.
    let t = x.mul_add(Lanes::splat(s, TWO_OVER_PI), Lanes::splat(s, ROUND_MAGIC));
    let k = t - Lanes::splat(s, ROUND_MAGIC);
    let quadrant = s.and_u64s(s.transmute_u64s_f64s(t.v), s.splat_u64s(3));
    // r = x − k·π/2 in three parts (each product exact, so is each difference near 0).
    let r = (-k).mul_add(Lanes::splat(s, PIO2_1), x);
    let r = (-k).mul_add(Lanes::splat(s, PIO2_2), r);
    let r = (-k).mul_add(Lanes::splat(s, PIO2_2T), r);
    let z = r * r;
    let w = z * z;
    // fdlibm __kernel_sin(r, 0): r + r³ (S1 + z·(S2 + …)).
    let p = z
        .mul_add(Lanes::splat(s, S4), Lanes::splat(s, S3))
        .mul_add(z, Lanes::splat(s, S2))
        + (z * w) * z.mul_add(Lanes::splat(s, S6), Lanes::splat(s, S5));
    let sin_r = (z * r).mul_add(z.mul_add(p, Lanes::splat(s, S1)), r);
    // fdlibm __kernel_cos(r, 0): 1 − z/2 + z²(C1 + …), the 1 − z/2 rounding recovered.
    let q = z * z.mul_add(
        z.mul_add(Lanes::splat(s, C3), Lanes::splat(s, C2)),
        Lanes::splat(s, C1),
    ) + (w * w)
        * z.mul_add(
            z.mul_add(Lanes::splat(s, C6), Lanes::splat(s, C5)),
            Lanes::splat(s, C4),
        );
    let hz = z * Lanes::splat(s, 0.5);
    let one_minus = Lanes::splat(s, 1.0) - hz;
    let cos_r = one_minus + (((Lanes::splat(s, 1.0) - one_minus) - hz) + z * q);
    // Quadrant n: sin x = (sin r, cos r, −sin r, −cos r)[n], cos x = (cos r, −sin r,
    // −cos r, sin r)[n].
    let odd = s.equal_u64s(s.and_u64s(quadrant, s.splat_u64s(1)), s.splat_u64s(1));
    let two = s.splat_u64s(2);
    let sin_neg = s.equal_u64s(s.and_u64s(quadrant, two), two);
    let cos_neg = s.equal_u64s(s.and_u64s(s.add_u64s(quadrant, s.splat_u64s(1)), two), two);
    let sin_abs = Lanes::select(odd, cos_r, sin_r);
    let cos_abs = Lanes::select(odd, sin_r, cos_r);
    (
        Lanes::select(sin_neg, -sin_abs, sin_abs),
        Lanes::select(cos_neg, -cos_abs, cos_abs),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::lanes::MAX_LANES;
    use crate::simd::{Isa, with_isa};
    use pulp::WithSimd;

    /// The error in ulps of `got` against the libm value `want` (ulp of `want`, at least
    /// the ulp of the smallest normal results: near zero crossings the absolute error
    /// matters, libm's own there being an ulp of the reduction).
    fn ulps(got: f64, want: f64) -> f64 {
        let ulp = (want.abs().max(1e-300) * f64::EPSILON).max(f64::EPSILON * 1e-16);
        (got - want).abs() / ulp
    }

    struct Worst<'a>(&'a [f64]);
    impl WithSimd for Worst<'_> {
        type Output = (f64, f64);
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) -> (f64, f64) {
            let mut worst = (0.0f64, 0.0f64);
            for chunk in self.0.chunks(S::F64_LANES) {
                let mut buf = [0.0; MAX_LANES];
                buf[..chunk.len()].copy_from_slice(chunk);
                let (sv, cv) = sin_cos(Lanes::load(s, &buf));
                let (mut so, mut co) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
                sv.store(&mut so);
                cv.store(&mut co);
                for (i, &x) in chunk.iter().enumerate() {
                    let (ws, wc) = x.sin_cos();
                    worst.0 = worst.0.max(ulps(so[i], ws));
                    worst.1 = worst.1.max(ulps(co[i], wc));
                }
            }
            worst
        }
    }

    /// Dense over ±4π (every joint's travel), multiples of π/4 and their neighbours,
    /// signed zeros, tiny and large arguments up to MAX_ARG.
    fn arguments() -> Vec<f64> {
        let mut xs: Vec<f64> = (-200_000..=200_000)
            .map(|k| k as f64 * 4.0 * std::f64::consts::PI / 200_000.0)
            .collect();
        for k in -40..=40 {
            let m = k as f64 * std::f64::consts::FRAC_PI_4;
            xs.extend([m, m.next_up(), m.next_down()]);
        }
        xs.extend([0.0, -0.0, 1e-300, -1e-300, 1e-9, 3.0e-5, MAX_ARG, -MAX_ARG]);
        xs.extend(
            (0..5000).map(|k| (k as f64 * 0.618_033_988_75).fract() * 2.0 * MAX_ARG - MAX_ARG),
        );
        xs
    }

    #[test]
    fn every_instruction_set_is_within_two_ulps_of_libm() {
        let xs = arguments();
        // One lane (pulp's scalar type, no FMA), then each SIMD set of this CPU.
        let mut worst = vec![("1 lane", Worst(&xs).with_simd(pulp::Scalar::new()))];
        for isa in &Isa::available()[1..] {
            worst.push((isa.name(), with_isa(*isa, Worst(&xs)).expect("available")));
        }
        for (name, (ws, wc)) in worst {
            eprintln!("{name}: sin {ws:.2} ulp, cos {wc:.2} ulp");
            assert!(ws <= 2.0 && wc <= 2.0, "{name}: sin {ws} ulp, cos {wc} ulp");
        }
    }
}
