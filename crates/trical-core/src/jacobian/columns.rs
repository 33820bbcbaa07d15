//! Where each parameter's column comes from: which frame's axis, through which point.
//!
//! A parameter's motion ([`Motion`]) is read off the chain's world frames at a pose, but
//! which frame and which axis it is, and the constant parts (the sines of the base's and
//! tool's angles, β's axis and point), depend on the chain alone. A [`Column`] resolves
//! them once; [`RigidColumns`] holds them for a whole parameter list, so the rigid
//! Jacobian of each pose of a batch ([`crate::simd::frames`]) is a few reads of its frames
//! and a cross product a column — at 80 poses × 25 parameters, resolving on every pose
//! was a quarter of an identification.

use nalgebra::Vector3;

use super::Motion;
use crate::chain::{Chain, Joints, Link};
use crate::frame::Frame;
use crate::params::{ParamId, ParamKind};
use pulp::{Simd, WithSimd};

use crate::simd::{self, FRAME_VALUES, Lanes, MAX_LANES, ScalarPath};

/// The index of the TCP frame among a pose's frames (F0..F6, then the TCP).
const TCP: usize = 7;

/// A pose's world frames F0..F6 and its TCP, however they are stored.
pub(super) trait FrameSource {
    /// Column `k` of frame `f`'s rotation.
    fn axis(&self, f: usize, k: usize) -> Vector3<f64>;
    /// Frame `f`'s origin.
    fn origin(&self, f: usize) -> Vector3<f64>;
    /// Frame `f`'s rotation times `u`.
    fn rotate(&self, f: usize, u: &Vector3<f64>) -> Vector3<f64> {
        self.axis(f, 0) * u[0] + self.axis(f, 1) * u[1] + self.axis(f, 2) * u[2]
    }
}

/// Frames as [`Frame`]s: the scalar chain's workspace.
pub(super) struct Framed<'a> {
    pub(super) frames: &'a [Frame; 7],
    pub(super) tcp: &'a Frame,
}

impl FrameSource for Framed<'_> {
    fn axis(&self, f: usize, k: usize) -> Vector3<f64> {
        self.frame(f).r.column(k).into_owned()
    }

    fn origin(&self, f: usize) -> Vector3<f64> {
        self.frame(f).p
    }

    fn rotate(&self, f: usize, u: &Vector3<f64>) -> Vector3<f64> {
        self.frame(f).r * u
    }
}

impl Framed<'_> {
    fn frame(&self, f: usize) -> &Frame {
        if f == TCP { self.tcp } else { &self.frames[f] }
    }
}

/// Frames as a batch writes them ([`simd::PoseFrames`]).
impl FrameSource for simd::PoseFrames<'_> {
    #[inline(always)]
    fn axis(&self, f: usize, k: usize) -> Vector3<f64> {
        let at = f * FRAME_VALUES + 3 * k;
        Vector3::new(self.value(at), self.value(at + 1), self.value(at + 2))
    }

    #[inline(always)]
    fn origin(&self, f: usize) -> Vector3<f64> {
        self.axis(f, 3)
    }
}

/// A vector of a motion.
#[derive(Debug, Clone, Copy)]
enum Vector {
    /// Column `k` of frame `f`'s rotation.
    Axis { f: usize, k: usize },
    /// Constant in the world.
    World(Vector3<f64>),
    /// Frame `f`'s rotation times a constant.
    Rotated { f: usize, u: Vector3<f64> },
}

/// A point a rotation goes through.
#[derive(Debug, Clone, Copy)]
enum Point {
    /// Frame `f`'s origin.
    Origin(usize),
    /// Frame `f`'s origin plus its rotation times a constant.
    Offset { f: usize, t: Vector3<f64> },
}

/// How a parameter moves the chain.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Rot { w: Vector, o: Point },
    Trans { v: Vector },
}

/// One parameter's column, resolved for one chain.
#[derive(Debug, Clone, Copy)]
pub(super) struct Column {
    kind: Kind,
    /// The first link it moves (1..=6; 1 for the base: every link; 7 for the tool: none).
    pub(super) first: usize,
    /// A transmission-error term scales its joint's column by the term's basis function
    /// of the reading: (joint, term).
    harmonic: Option<(usize, usize)>,
}

impl Vector {
    #[inline(always)]
    fn at<F: FrameSource + ?Sized>(&self, frames: &F) -> Vector3<f64> {
        match *self {
            Vector::Axis { f, k } => frames.axis(f, k),
            Vector::World(v) => v,
            Vector::Rotated { f, u } => frames.rotate(f, &u),
        }
    }
}

impl Point {
    #[inline(always)]
    fn at<F: FrameSource + ?Sized>(&self, frames: &F) -> Vector3<f64> {
        match *self {
            Point::Origin(f) => frames.origin(f),
            Point::Offset { f, t } => frames.origin(f) + frames.rotate(f, &t),
        }
    }
}

impl Column {
    /// Parameter `p`'s column in `chain`. A compliance moves the chain as its joint's θ
    /// does (its column is that motion times the torque, which the caller supplies).
    pub(super) fn of(chain: &Chain, p: ParamId) -> Column {
        let axis = |f, k| Vector::Axis { f, k };
        let (kind, first) = match p.kind() {
            ParamKind::Alpha(j) => (
                Kind::Rot {
                    w: axis(j, 0),
                    o: Point::Origin(j),
                },
                j + 1,
            ),
            ParamKind::A(j) => (Kind::Trans { v: axis(j, 0) }, j + 1),
            ParamKind::Beta(j) => {
                let (s, c) = chain.links[j].alpha.sin_cos();
                let t = Vector3::new(chain.links[j].a, 0.0, 0.0);
                (
                    Kind::Rot {
                        w: Vector::Rotated {
                            f: j,
                            u: Vector3::new(0.0, c, s),
                        },
                        o: Point::Offset { f: j, t },
                    },
                    j + 1,
                )
            }
            ParamKind::Theta(j) | ParamKind::C(j) | ParamKind::Harmonic(j, _) => (
                Kind::Rot {
                    w: axis(j + 1, 2),
                    o: Point::Origin(j + 1),
                },
                j + 1,
            ),
            ParamKind::D(j) => (Kind::Trans { v: axis(j + 1, 2) }, j + 1),
            ParamKind::Base(k) => {
                let o = Point::Origin(0);
                let kind = match k {
                    0..=2 => {
                        let mut v = Vector3::zeros();
                        v[k] = 1.0;
                        Kind::Trans {
                            v: Vector::World(v),
                        }
                    }
                    3 => Kind::Rot {
                        w: Vector::World(Vector3::z()),
                        o,
                    },
                    4 => {
                        let (s, c) = chain.base_zyx[0].sin_cos();
                        Kind::Rot {
                            w: Vector::World(Vector3::new(-s, c, 0.0)),
                            o,
                        }
                    }
                    _ => Kind::Rot { w: axis(0, 0), o },
                };
                (kind, 1)
            }
            ParamKind::Tool(k) => {
                let o = Point::Origin(TCP);
                let kind = match k {
                    0..=2 => Kind::Trans { v: axis(6, k) },
                    3 => Kind::Rot { w: axis(6, 2), o },
                    4 => {
                        let (s, c) = chain.tool_zyx[0].sin_cos();
                        Kind::Rot {
                            w: Vector::Rotated {
                                f: 6,
                                u: Vector3::new(-s, c, 0.0),
                            },
                            o,
                        }
                    }
                    _ => Kind::Rot { w: axis(TCP, 0), o },
                };
                (kind, 7)
            }
        };
        let harmonic = match p.kind() {
            ParamKind::Harmonic(j, h) => Some((j, h)),
            _ => None,
        };
        Column {
            kind,
            first,
            harmonic,
        }
    }

    /// Its motion at a pose whose frames are `frames`.
    #[inline(always)]
    pub(super) fn motion<F: FrameSource + ?Sized>(&self, frames: &F) -> Motion {
        match self.kind {
            Kind::Rot { w, o } => Motion::Rot {
                w: w.at(frames),
                o: o.at(frames),
            },
            Kind::Trans { v } => Motion::Trans { v: v.at(frames) },
        }
    }

    /// `col` scaled as a transmission-error term's column is, at the readings `q` (the
    /// batch's [`RigidColumns::jacobian_into`] scales its columns the same way).
    #[inline(always)]
    pub(super) fn scaled(&self, col: Vector3<f64>, q: &Joints) -> [f64; 3] {
        let col = if self.harmonic.is_some() {
            col * self.harmonic_factor(q)
        } else {
            col
        };
        [col[0], col[1], col[2]]
    }

    /// The factor of a transmission-error term's column at the readings `q` (its basis
    /// function of its joint's reading); 1 for any other parameter.
    #[inline(always)]
    fn harmonic_factor(&self, q: &Joints) -> f64 {
        self.harmonic
            .map_or(1.0, |(j, h)| Link::harmonic_basis(q[j], h))
    }
}

/// The columns of a parameter list without a compliance in a chain without compliance,
/// resolved once (each its frame, axis and point): the rigid identification Jacobian of
/// each pose of a batch from that pose's frames alone.
#[derive(Debug, Clone)]
pub struct RigidColumns {
    columns: Vec<Column>,
}

impl RigidColumns {
    /// The columns of `params` in `chain`; None where the chain has compliance or a
    /// compliance is among the parameters (their columns need the torques and the
    /// undeflected chain: [`Chain::point_jacobian`]).
    pub fn new(chain: &Chain, params: &[ParamId]) -> Option<RigidColumns> {
        let compliance = params.iter().any(|p| matches!(p.kind(), ParamKind::C(_)));
        (!chain.has_compliance && !compliance).then(|| RigidColumns {
            columns: params.iter().map(|&p| Column::of(chain, p)).collect(),
        })
    }

    /// The weighted rigid Jacobian of a batch of poses (`poses`: their frames as
    /// [`crate::simd::frames`] writes them, readings, points in the TCP frame and
    /// weights); each pose's
    /// world point `TCP · r` into `points`, and each point's derivative with respect to
    /// each parameter (internal units) times the pose's weight into `out`, column-major
    /// (rows `3k..3k + 3` pose k's, a column a parameter): [`Chain::point_jacobian`]'s
    /// columns, without the forward kinematics. Allocation-free.
    ///
    /// The common columns (a rotation about a frame's axis or a fixed one, through a
    /// frame's origin; a translation along one: all but β and two of the tool's angles)
    /// on the SIMD lanes of instruction set `isa` (the scalar path for one this CPU
    /// lacks), the poses of a group of the frames layout at once; the others, and a
    /// batch's last poses, one pose at a time. The lanes compute the scalar path's
    /// formula in its order (no fused multiply-add); the tests hold them to it.
    pub fn jacobian_into(
        &self,
        poses: &BatchPoses<'_>,
        points: &mut [Vector3<f64>],
        out: &mut [f64],
    ) {
        let BatchPoses {
            frames,
            qs,
            rs,
            weights,
            isa,
        } = *poses;
        let n = points.len();
        for (k, (p, r)) in points.iter_mut().zip(rs).enumerate() {
            let v = simd::PoseFrames::of(frames, k);
            *p = v.origin(TCP) + v.rotate(TCP, r);
        }
        let kernel = Kernel {
            columns: &self.columns,
            frames,
            points,
            weights,
            out: &mut *out,
        };
        simd::dispatch(isa, kernel);
        for (c, col) in self.columns.iter().zip(out.chunks_exact_mut(3 * n)) {
            if c.harmonic.is_some() {
                for (o, q) in col.chunks_exact_mut(3).zip(qs) {
                    let b = c.harmonic_factor(q);
                    o.iter_mut().for_each(|x| *x *= b);
                }
            }
        }
    }
}

/// What [`RigidColumns::jacobian_into`] reads of a batch of poses.
#[derive(Debug, Clone, Copy)]
pub struct BatchPoses<'a> {
    /// Their frames as [`crate::simd::frames`] writes them.
    pub frames: &'a [f64],
    /// Their readings.
    pub qs: &'a [Joints],
    /// Their points in the TCP frame.
    pub rs: &'a [Vector3<f64>],
    /// Their weights.
    pub weights: &'a [f64],
    /// The instruction set to run on.
    pub isa: simd::Isa,
}

/// [`RigidColumns::jacobian_into`]'s columns before the transmission-error scaling.
struct Kernel<'a> {
    columns: &'a [Column],
    frames: &'a [f64],
    points: &'a [Vector3<f64>],
    weights: &'a [f64],
    out: &'a mut [f64],
}

impl Kernel<'_> {
    /// Column `c` at pose `k`, one pose at a time: its motion from the pose's frames,
    /// weighted.
    fn entry(&mut self, c: usize, k: usize) {
        let n = self.points.len();
        let pose = simd::PoseFrames::of(self.frames, k);
        let d = self.columns[c].motion(&pose).moves(&self.points[k]);
        let (at, w) = (c * 3 * n + 3 * k, self.weights[k]);
        for (o, d) in self.out[at..at + 3].iter_mut().zip(d.iter()) {
            *o = d * w;
        }
    }

    /// Every column of poses `k0..` one pose at a time.
    fn scalar_from(&mut self, k0: usize) {
        for k in k0..self.points.len() {
            for c in 0..self.columns.len() {
                self.entry(c, k);
            }
        }
    }
}

impl ScalarPath for Kernel<'_> {
    /// Every pose one at a time: where no SIMD set serves.
    fn scalar(mut self) {
        self.scalar_from(0);
    }
}

impl WithSimd for Kernel<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(mut self, s: S) {
        let (lanes, n) = (S::F64_LANES, self.points.len());
        // Whole groups of lanes from a block's start: each lies within one block.
        let grouped = n / lanes * lanes;
        let mut t = [[0.0; MAX_LANES]; 4];
        for k0 in (0..grouped).step_by(lanes) {
            let v = simd::PoseFrames::of(self.frames, k0);
            for i in 0..lanes {
                let p = &self.points[k0 + i];
                t[0][i] = p[0];
                t[1][i] = p[1];
                t[2][i] = p[2];
                t[3][i] = self.weights[k0 + i];
            }
            let p = [
                Lanes::load(s, &t[0]),
                Lanes::load(s, &t[1]),
                Lanes::load(s, &t[2]),
            ];
            let w = Lanes::load(s, &t[3]);
            for (c, col) in self.columns.iter().enumerate() {
                let at = c * 3 * n + 3 * k0;
                let d = match col.lanes(s, &v) {
                    Some((a, Some(o))) => {
                        let r = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
                        [
                            a[1] * r[2] - a[2] * r[1],
                            a[2] * r[0] - a[0] * r[2],
                            a[0] * r[1] - a[1] * r[0],
                        ]
                    }
                    Some((a, None)) => a,
                    _ => {
                        for i in 0..lanes {
                            self.entry(c, k0 + i);
                        }
                        continue;
                    }
                };
                for (a, d) in d.into_iter().enumerate() {
                    (d * w).store(&mut t[a]);
                }
                let o = &mut self.out[at..at + 3 * lanes];
                for i in 0..lanes {
                    for a in 0..3 {
                        o[3 * i + a] = t[a][i];
                    }
                }
            }
        }
        self.scalar_from(grouped);
    }
}

impl Column {
    /// This column's vector and, for a rotation, its point at the poses of a group from
    /// pose `v` on, as lanes; None where either is computed from a rotation (the scalar
    /// path). A function, not a closure: a closure is compiled without the target
    /// features of the kernel it sits in (the note of [`crate::simd`]'s kernels).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn lanes<S: Simd>(
        &self,
        s: S,
        v: &simd::PoseFrames<'_>,
    ) -> Option<([Lanes<S>; 3], Option<[Lanes<S>; 3]>)> {
        match self.kind {
            Kind::Rot { w, o } => Some((w.lanes(s, v)?, Some(o.lanes(s, v)?))),
            Kind::Trans { v: t } => Some((t.lanes(s, v)?, None)),
        }
    }
}

impl Vector {
    /// This vector at the poses of a group from pose `v` on, as lanes; None for one
    /// computed from a rotation (the scalar path).
    #[inline(always)]
    fn lanes<S: Simd>(&self, s: S, v: &simd::PoseFrames<'_>) -> Option<[Lanes<S>; 3]> {
        match *self {
            Vector::Axis { f, k } => Some(axis_lanes(s, v, f, k)),
            Vector::World(u) => Some([
                Lanes::splat(s, u[0]),
                Lanes::splat(s, u[1]),
                Lanes::splat(s, u[2]),
            ]),
            Vector::Rotated { .. } => None,
        }
    }
}

impl Point {
    /// This point at the poses of a group from pose `v` on, as lanes; None for one
    /// computed from a rotation (the scalar path).
    #[inline(always)]
    fn lanes<S: Simd>(&self, s: S, v: &simd::PoseFrames<'_>) -> Option<[Lanes<S>; 3]> {
        match *self {
            Point::Origin(f) => Some(axis_lanes(s, v, f, 3)),
            Point::Offset { .. } => None,
        }
    }
}

/// Column `k` of frame `f` (3: its origin) of the poses of a group, as lanes.
#[inline(always)]
fn axis_lanes<S: Simd>(s: S, v: &simd::PoseFrames<'_>, f: usize, k: usize) -> [Lanes<S>; 3] {
    let at = f * FRAME_VALUES + 3 * k;
    let lanes = S::F64_LANES;
    [
        Lanes::load_slice(s, v.values(at, lanes)),
        Lanes::load_slice(s, v.values(at + 1, lanes)),
        Lanes::load_slice(s, v.values(at + 2, lanes)),
    ]
}
