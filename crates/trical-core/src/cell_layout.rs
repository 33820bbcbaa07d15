//! A TriCal cell for a robot trical has never seen: the robot placed so that an artifact
//! lies in its reach, the TriCal probe mounted on its flange, and a conservative collision
//! model sized from the robot's own geometry — what `trical cell new` proposes and
//! `trical demo --robot` simulates.
//!
//! The rules, each a documented estimate to be checked on the real cell:
//! - **Input**: a model whose tool frame is the robot's flange (`tool0` of ROS-Industrial
//!   descriptions: z out of the flange), whose base frame is the robot's mounting frame
//!   (z up) → frame 0, as `trical model import` writes them.
//! - **Probe**: the thesis' TriCal bracket (data/cells/thesis-cell.toml): the TCP 120 mm
//!   out from the flange and 30 mm off axis 6 (so θ6 stays observable), indicator axes
//!   along the TCP frame's +x, +y, +z with x along the offset and z back toward the
//!   flange, [`PROBE_PAYLOAD_KG`] on the flange (the probe without the thesis' extra
//!   weights: a small arm's rated payload may be 3 kg).
//! - **Extension**: on a larger arm the probe stands on an extension tube along the
//!   flange's axis, so that the TCP is as far from the wrist centre, in proportion to the
//!   reach, as on the thesis' KR6 ([`TCP_LEVER_PER_REACH`]), in 50 mm steps. Why: TriCal
//!   learns the arm's geometry from how the wrist centre moves while the probe turns about
//!   a ball; with the KR6's 200 mm lever on a KR210 the arm barely moves between the poses
//!   at one ball, and the calibration extrapolates (BENCHMARKS.md, "Any robot": 2.3–2.7×
//!   the floor without, about 1.4–1.5× with). Its mass, [`EXTENSION_KG_PER_M`], joins the
//!   payload; a capsule of [`EXTENSION_RADIUS_MM`] joins the collision model.
//! - **Placement**: the robot stands on the artifact's table (its mounting plane
//!   [`TABLE_BELOW_LOWEST_BALL_MM`] plus the wrist capsule's diameter below the lowest
//!   ball centre: the artifact's stand lifts the balls clear of a large wrist), facing the artifact (its
//!   +x toward it), the artifact's centre at `reach_fraction` of the flange's horizontal
//!   reach from axis 1: far enough for the probe to come at the balls from many
//!   directions, near enough for the wrist to turn there.
//! - **Collision model**: the table; each ball on a 6 mm stem from the table (an artifact
//!   on riser blocks needs its blocks added as boxes); each link a capsule along the chord
//!   from its frame's origin to the next frame's origin (where the next link has no
//!   length, a spherical wrist, cut back until the wrist bends to its joint limits clear
//!   of it), with a radius proportional to the
//!   reach ([`UPPER_ARM_RADIUS_PER_REACH`], [`WRIST_RADIUS_PER_REACH`]: the KR6's drawings
//!   scaled); the base a column from the mounting plane to frame 1; the probe body and
//!   its three indicators as in the thesis cell.

use nalgebra::Vector3;

use crate::artifact::Artifact;
use crate::chain::{Chain, Workspace};
use crate::collision::{CapsuleSpec, CollisionModel, segment_distance_sq};
use crate::error::{CoreError, Result};
use crate::frame::{Frame, rot_x};
use crate::identifiable::{
    IdentifiableOptions, MeasurementKind, identifiable_parameters, random_poses,
};
use crate::model::{FrameSpec, Payload, RobotModel};

/// The probe's mass on the flange, kg (TriCal without extra weights).
pub const PROBE_PAYLOAD_KG: f64 = 2.0;
/// The table top under the artifact, this far below the lowest ball centre, mm (the
/// thesis cell: 75.9 mm under ball 1).
pub const TABLE_BELOW_LOWEST_BALL_MM: f64 = 75.0;
/// Capsule radius of the base, shoulder and upper arm per mm of reach (KR6: 55 mm at
/// 700 mm reach, with margin).
pub const UPPER_ARM_RADIUS_PER_REACH: f64 = 0.08;
/// Capsule radius of the forearm and wrist per mm of reach (KR6: 40 mm).
pub const WRIST_RADIUS_PER_REACH: f64 = 0.06;
/// Poses sampled to measure the reach.
const REACH_SAMPLES: usize = 4000;
/// The TCP's distance from the wrist centre per mm of the flange's horizontal reach that
/// the extension restores: the thesis' KR6 R700, 202 mm (80 mm to the flange, the TCP
/// 120 mm out and 30 mm off axis 6) at 786 mm reach.
pub const TCP_LEVER_PER_REACH: f64 = 0.257;
/// Extensions come in steps of this length, mm (and none shorter).
pub const EXTENSION_STEP_MM: f64 = 50.0;
/// The extension tube's mass per metre, kg (an estimate: a 50 mm aluminium tube, 5 mm
/// wall, with its flanges).
pub const EXTENSION_KG_PER_M: f64 = 2.0;
/// The extension tube's capsule radius, mm.
pub const EXTENSION_RADIUS_MM: f64 = 25.0;
/// The longest extension a layout takes, mm.
pub const MAX_EXTENSION_MM: f64 = 2000.0;
/// A tool frame farther than this from frame 6 is not a flange, mm: the layout mounts
/// the probe on the tool frame it is given (URDF `tool0`s are within a millimetre).
pub const MAX_FLANGE_OFFSET_MM: f64 = 50.0;

/// How to lay the cell out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayoutOptions {
    /// The artifact's centre from axis 1, as a fraction of the flange's horizontal reach.
    pub reach_fraction: f64,
    /// Clearance every collision check keeps, mm.
    pub clearance_mm: f64,
    /// Probe mass on the flange, kg (without the extension's).
    pub payload_kg: f64,
    /// The extension between flange and probe, mm; None: the module docs' rule.
    pub extension_mm: Option<f64>,
}

impl Default for LayoutOptions {
    fn default() -> Self {
        Self {
            reach_fraction: 0.55,
            clearance_mm: 5.0,
            payload_kg: PROBE_PAYLOAD_KG,
            extension_mm: None,
        }
    }
}

impl LayoutOptions {
    /// Refuse options no cell can have, naming the option.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, reason: String| CoreError::InvalidOption {
            name: name.into(),
            reason,
        };
        if !(self.reach_fraction > 0.1 && self.reach_fraction < 0.95) {
            return Err(bad(
                "reach fraction",
                format!("{} is not in (0.1, 0.95)", self.reach_fraction),
            ));
        }
        if !(self.clearance_mm.is_finite() && (0.0..=100.0).contains(&self.clearance_mm)) {
            return Err(bad(
                "clearance",
                format!("{} mm is not in [0, 100]", self.clearance_mm),
            ));
        }
        if !(self.payload_kg.is_finite() && (0.0..=1000.0).contains(&self.payload_kg)) {
            return Err(bad(
                "payload",
                format!("{} kg is not in [0, 1000]", self.payload_kg),
            ));
        }
        if let Some(e) = self.extension_mm
            && !(e.is_finite() && (0.0..=MAX_EXTENSION_MM).contains(&e))
        {
            return Err(bad(
                "extension",
                format!("{e} mm is not in [0, {MAX_EXTENSION_MM}]"),
            ));
        }
        Ok(())
    }
}

/// A proposed cell.
#[derive(Debug, Clone, PartialEq)]
pub struct CellLayout {
    /// The robot as placed: base frame in the artifact (world) frame, the probe's TCP as
    /// tool frame, its mass as payload, `[identify]` computed for this tool.
    pub model: RobotModel,
    /// The collision model.
    pub collision: CollisionModel,
    /// The robot's mounting frame in the world.
    pub placement: Frame,
    /// The flange's horizontal reach from axis 1, mm.
    pub reach_mm: f64,
    /// The extension between flange and probe, mm (0: the probe on the flange).
    pub extension_mm: f64,
}

/// The TCP of the TriCal probe in the thesis' flange frame (F6 of the KR6 model, z back
/// toward the wrist), mm.
const PROBE_TCP_F6: [f64; 3] = [30.0, 0.0, -120.0];
/// The probe's centre of mass there, mm (thesis cell).
const PROBE_COM_F6: [f64; 3] = [20.0, 0.0, -70.0];
/// The thesis cell's flange and probe capsules, in that frame: name, frame, from, to, radius.
/// A capsule of the probe: name, frame, from, to (mm, thesis F6), radius (mm).
type ProbeShape = (&'static str, i32, [f64; 3], [f64; 3], f64);
const PROBE_SHAPES: [ProbeShape; 5] = [
    ("flange", 6, [0.0, 0.0, 0.0], [0.0, 0.0, -15.0], 32.0),
    (
        "TriCal body",
        7,
        [0.0, 0.0, -15.0],
        [20.0, 0.0, -65.0],
        30.0,
    ),
    (
        "indicator +x",
        7,
        [50.0, 0.0, -120.0],
        [110.0, 0.0, -120.0],
        8.0,
    ),
    (
        "indicator +y",
        7,
        [30.0, 20.0, -120.0],
        [30.0, 80.0, -120.0],
        8.0,
    ),
    (
        "indicator +z",
        7,
        [30.0, 0.0, -100.0],
        [30.0, 0.0, -65.0],
        8.0,
    ),
];

/// Propose a cell for `robot` (tool = flange, see the module docs) around `artifact`.
pub fn propose_cell(
    robot: &RobotModel,
    artifact: &Artifact,
    o: &LayoutOptions,
) -> Result<CellLayout> {
    o.validate()?;
    robot.validate()?;
    artifact.validate()?;
    let flange = robot.tool.frame();
    let offset = flange.p.norm();
    if offset > MAX_FLANGE_OFFSET_MM {
        return Err(CoreError::InvalidOption {
            name: "robot model".into(),
            reason: format!(
                "{}: its tool frame is {offset:.0} mm from frame 6, a tool rather than the \
                 flange (more than {MAX_FLANGE_OFFSET_MM} mm); a cell is proposed for the \
                 flange, the probe mounted on it: give the model with the flange as its tool \
                 (`trical model import` of the URDF writes tool0)",
                robot.name
            ),
        });
    }
    let reach_mm = horizontal_reach(robot);
    let extension_mm = o
        .extension_mm
        .unwrap_or_else(|| extension_for(robot, reach_mm));
    // The thesis' F6 (z toward the wrist) is the flange, moved out by the extension,
    // turned half a turn about x.
    let probe_frame = flange
        * Frame::translation(0.0, 0.0, extension_mm)
        * Frame::rotation(rot_x(std::f64::consts::PI));
    let lowest = artifact
        .balls
        .iter()
        .map(|b| b.xyz_mm[2])
        .fold(f64::INFINITY, f64::min);
    // A large wrist cannot come down to balls just above the table: the artifact's stand
    // raises them by the wrist's diameter (so a KR210 reaches them as a KR6 does).
    let table_z = lowest - TABLE_BELOW_LOWEST_BALL_MM - 2.0 * wrist_radius(reach_mm);
    let n = artifact.balls.len() as f64;
    let centre = artifact
        .balls
        .iter()
        .fold(Vector3::zeros(), |s, b| s + Vector3::from(b.xyz_mm))
        / n;
    let placement = Frame::translation(centre[0] - o.reach_fraction * reach_mm, centre[1], table_z);
    let mounting = robot.base.frame();
    let mut model = robot.clone();
    model.base = FrameSpec::of_frame(&(placement * mounting));
    let [tx, ty, tz] = PROBE_TCP_F6;
    model.tool = FrameSpec::of_frame(&(probe_frame * Frame::translation(tx, ty, tz)));
    // The probe and the extension tube (its mass at its middle) as one payload.
    let probe_com = probe_frame.transform_point(&Vector3::from(PROBE_COM_F6));
    let tube_kg = EXTENSION_KG_PER_M * extension_mm / 1000.0;
    let tube_com = flange.transform_point(&Vector3::new(0.0, 0.0, extension_mm / 2.0));
    let mass_kg = o.payload_kg + tube_kg;
    let com = if mass_kg > 0.0 {
        (probe_com * o.payload_kg + tube_com * tube_kg) / mass_kg
    } else {
        probe_com
    };
    model.payload = Payload {
        mass_kg,
        com_mm: [com[0], com[1], com[2]],
    };
    let set = identifiable_parameters(
        &model,
        MeasurementKind::Balls,
        &IdentifiableOptions::default(),
    )?;
    let model = set.apply_to(&model);
    let collision = collision_model(
        &model,
        &mounting,
        (&probe_frame, extension_mm),
        artifact,
        table_z,
        reach_mm,
        o,
    );
    collision.validate()?;
    Ok(CellLayout {
        model,
        collision,
        placement,
        reach_mm,
        extension_mm,
    })
}

/// The extension of the module docs' rule for `robot` of horizontal reach `reach_mm`:
/// what brings the TCP's distance from the wrist centre (along the flange's axis) to
/// [`TCP_LEVER_PER_REACH`] of the reach, in [`EXTENSION_STEP_MM`] steps, rounded down.
pub fn extension_for(robot: &RobotModel, reach_mm: f64) -> f64 {
    let chain = Chain::new(robot);
    // Wrist centre to flange: the last link's offset and the tool frame's.
    let flange = robot.tool.frame().p.norm() + chain.links[5].p.norm();
    let probe = -PROBE_TCP_F6[2];
    let want = TCP_LEVER_PER_REACH * reach_mm - flange - probe;
    ((want / EXTENSION_STEP_MM).floor() * EXTENSION_STEP_MM).clamp(0.0, MAX_EXTENSION_MM)
}

/// Most extra placements [`turned_placements`] proposes.
pub const MAX_TURNED_PLACEMENTS: usize = 8;

/// `count` more placements of an artifact for the robot whose frame 0 stands at `base`
/// (world frame): the artifact turned about the vertical through axis 1 by up to
/// ±`span_deg`, alternating sides and widening (1: +span; 2: ±span; 3: ±span/2, +span;
/// …). Why: from one placement an arm reaches the balls with q1 in a narrow band, where
/// a tilt of the base and the shoulder's offset move the TCP alike (the IRB 2400 of
/// `tests/base_tilt_axis1.rs`); the same balls seen at other q1 tell them apart. The
/// planner then finds which of these poses the arm reaches without collision.
pub fn turned_placements(
    base: &Frame,
    count: usize,
    span_deg: f64,
) -> Result<Vec<crate::artifact::Placement>> {
    if count > MAX_TURNED_PLACEMENTS {
        return Err(CoreError::InvalidOption {
            name: "placements".into(),
            reason: format!("{count} is more than {MAX_TURNED_PLACEMENTS}"),
        });
    }
    if !(span_deg.is_finite() && span_deg > 0.0 && span_deg <= 180.0) {
        return Err(CoreError::InvalidOption {
            name: "placement span".into(),
            reason: format!("{span_deg}° is not in (0, 180]"),
        });
    }
    let b = Vector3::new(base.p.x, base.p.y, 0.0);
    let half = count.div_ceil(2) as f64;
    Ok((1..=count)
        .map(|j| {
            let sign = if j % 2 == 1 { 1.0 } else { -1.0 };
            let phi = sign * span_deg * (j.div_ceil(2) as f64) / half;
            let r = crate::frame::rot_z(phi.to_radians());
            let t = b - r * b;
            crate::artifact::Placement {
                name: format!("turned {phi:+.0}° about axis 1"),
                xyz_mm: [t.x, t.y, t.z],
                rz_deg: phi,
            }
        })
        .collect())
}

/// `artifact` with its placements replaced by [`turned_placements`]`(base, count,
/// span_deg)`, validated (placements need the artifact's nests).
pub fn with_turned_placements(
    artifact: &Artifact,
    base: &Frame,
    count: usize,
    span_deg: f64,
) -> Result<Artifact> {
    let mut a = artifact.clone();
    a.placements = turned_placements(base, count, span_deg)?;
    a.validate()?;
    Ok(a)
}

/// `artifact` scaled by `factor` about its balls' centroid (ball size and nests kept
/// relative): the thesis artifact resized for a robot of another reach, so that it spans
/// the same share of the workspace as it does of the KR6's (a calibration is only as good
/// as the volume it measures; a KR210 calibrated on a KR6's artifact extrapolates).
pub fn scaled_artifact(artifact: &Artifact, factor: f64) -> Result<Artifact> {
    if !(factor.is_finite() && factor > 0.05 && factor < 20.0) {
        return Err(CoreError::InvalidOption {
            name: "artifact scale".into(),
            reason: format!("{factor} is not in (0.05, 20)"),
        });
    }
    let n = artifact.balls.len().max(1) as f64;
    let c = artifact
        .balls
        .iter()
        .fold(Vector3::zeros(), |s, b| s + Vector3::from(b.xyz_mm))
        / n;
    let scale = |p: [f64; 3]| {
        let v = c + (Vector3::from(p) - c) * factor;
        [v[0], v[1], v[2]]
    };
    let mut out = artifact.clone();
    out.name = format!("{} (scaled ×{factor:.3})", artifact.name);
    for b in &mut out.balls {
        b.xyz_mm = scale(b.xyz_mm);
    }
    out.nests_xyz_mm = artifact.nests_xyz_mm.map(|ns| ns.map(scale));
    out.validate()?;
    Ok(out)
}

/// The capsule radius of the forearm and wrist, mm.
fn wrist_radius(reach_mm: f64) -> f64 {
    (WRIST_RADIUS_PER_REACH * reach_mm).max(20.0)
}

/// The largest horizontal distance of the flange from the mounting frame's z axis over
/// random joint values (deterministic), mm: the robot's reach as the layout uses it.
pub fn horizontal_reach(robot: &RobotModel) -> f64 {
    let mut m = robot.clone();
    m.base = Default::default();
    let chain = Chain::new(&m);
    let mut ws = Workspace::new();
    random_poses(&m, REACH_SAMPLES, 1)
        .iter()
        .map(|q| {
            let p = chain.fk(q, &mut ws).p;
            p[0].hypot(p[1])
        })
        .fold(0.0, f64::max)
}

/// Steps per joint of the grid over which [`wrist_clear_fraction`] bends the wrist.
const WRIST_GRID: usize = 72;

/// How much of link `i`'s chord (frame `i`, from its origin to `end`) its capsule may
/// keep where link `i + 1` has no length (a spherical wrist): the largest fraction at
/// which link `i + 2`'s capsule (its chord, frame `i + 2`) stays `lim` mm (both radii and
/// the clearance) clear of it for every value of joints `i + 1` and `i + 2` inside their
/// limits. A maker's joint limits let the wrist bend to them without touching its own
/// forearm; a forearm capsule the wrist would hit inside its limits is an artefact of the
/// capsule model (its length or radius), and rejects poses the real robot takes.
fn wrist_clear_fraction(chain: &Chain, i: usize, end: Vector3<f64>, lim: f64) -> f64 {
    let next_end = if i + 2 < 6 {
        chain.links[i + 2].p
    } else {
        Vector3::zeros()
    };
    let grid = |k: usize| {
        let [lo, hi] = chain.limits[k];
        (0..=WRIST_GRID).map(move |s| lo + (hi - lo) * s as f64 / WRIST_GRID as f64)
    };
    // Link i + 2's chord in frame i at every grid point.
    let mut chords = Vec::new();
    for qa in grid(i) {
        let fa = chain.links[i].transform(chain.links[i].joint_angle(qa));
        for qb in grid(i + 1) {
            let f = fa * chain.links[i + 1].transform(chain.links[i + 1].joint_angle(qb));
            chords.push((
                f.transform_point(&Vector3::zeros()),
                f.transform_point(&next_end),
            ));
        }
    }
    let clear = |s: f64| {
        chords
            .iter()
            .all(|(a, b)| segment_distance_sq(&Vector3::zeros(), &(end * s), a, b) >= lim * lim)
    };
    if clear(1.0) {
        return 1.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if clear(mid) { lo = mid } else { hi = mid }
    }
    lo
}

/// The collision model of the module docs.
fn collision_model(
    model: &RobotModel,
    mounting: &Frame,
    (probe_frame, extension_mm): (&Frame, f64),
    artifact: &Artifact,
    table_z: f64,
    reach_mm: f64,
    o: &LayoutOptions,
) -> CollisionModel {
    let chain = Chain::new(model);
    let arm_r = (UPPER_ARM_RADIUS_PER_REACH * reach_mm).max(25.0);
    let wrist_r = wrist_radius(reach_mm);
    let capsule =
        |name: String, frame: i32, a: Vector3<f64>, b: Vector3<f64>, r: f64| CapsuleSpec {
            name,
            frame,
            from_mm: [a[0], a[1], a[2]],
            to_mm: [b[0], b[1], b[2]],
            radius_mm: r,
        };
    let radius = artifact.ball_diameter_mm / 2.0;
    let mut capsules: Vec<CapsuleSpec> = artifact
        .balls
        .iter()
        .map(|b| {
            let c = Vector3::from(b.xyz_mm);
            capsule(
                format!("stem of ball {}", b.id),
                -1,
                Vector3::new(c[0], c[1], table_z),
                Vector3::new(c[0], c[1], c[2] - radius),
                6.0,
            )
        })
        .collect();
    // The base: a pedestal, the lowest quarter of the way from the mounting point to frame
    // 1's origin (frame 0); the column above it turns with axis 1 and is link 1's: from
    // frame 1's origin down the axis to the mounting point (in frame 1, where it does not
    // move with q1), so that the upper arm, adjacent to it, is not checked against it.
    let mount_in_f0 = mounting.inverse().transform_point(&Vector3::zeros());
    let f1 = chain.links[0].p;
    // The pedestal stops short of where the upper arm (checked against it) starts: by
    // both radii and the clearance below frame 1 (a UR's shoulder is on axis 1).
    let column = f1 - mount_in_f0;
    let pedestal_r = arm_r * 1.5;
    let height = (column.norm() * 0.25).min(column.norm() - pedestal_r - arm_r - o.clearance_mm);
    if height > 0.0 {
        let top = mount_in_f0 + column * (height / column.norm());
        capsules.push(capsule("base".into(), 0, mount_in_f0, top, pedestal_r));
    }
    let f1_at_zero = chain.links[0].transform(0.0);
    let mount_in_f1 = f1_at_zero.inverse().transform_point(&mount_in_f0);
    let column_foot = mount_in_f1 * 0.75;
    capsules.push(capsule(
        "link 1 (column)".into(),
        1,
        Vector3::zeros(),
        column_foot,
        arm_r,
    ));
    let radius_of = |i: usize| if i <= 3 { arm_r } else { wrist_r };
    for i in 1..6 {
        let (r, end) = (radius_of(i), chain.links[i].p);
        // Where the next link has no length (a spherical wrist: frames 4 and 5 share an
        // origin), this capsule would touch link i+2's by construction, and they are
        // checked against each other: stop it short of that link's capsule wherever the
        // wrist can bend inside its limits (`wrist_clear_fraction`); the next link's
        // sphere covers the gap.
        let next_len = if i < 5 {
            chain.links[i + 1].p.norm()
        } else {
            f64::INFINITY
        };
        let trim = r + radius_of((i + 2).min(6)) + o.clearance_mm;
        let end = if next_len < trim && end.norm() > trim {
            end * wrist_clear_fraction(&chain, i, end, trim)
        } else if i == 5 {
            // The last link ends at the flange face: its capsule's cap stops there
            // instead of bulging a radius past it, over the probe (on a large arm it
            // would swallow the probe's TCP and every ball it touches).
            end * (1.0 - r / end.norm().max(r)).max(0.0)
        } else {
            end
        };
        capsules.push(capsule(
            format!("link {i}"),
            i as i32,
            Vector3::zeros(),
            end,
            r,
        ));
    }
    for (name, frame, a, b, r) in PROBE_SHAPES {
        capsules.push(capsule(
            name.into(),
            frame,
            probe_frame.transform_point(&Vector3::from(a)),
            probe_frame.transform_point(&Vector3::from(b)),
            r,
        ));
    }
    if extension_mm > 0.0 {
        // From the flange (the probe frame's z points back toward it) to the probe.
        capsules.push(capsule(
            "extension".into(),
            6,
            probe_frame.transform_point(&Vector3::new(0.0, 0.0, extension_mm)),
            probe_frame.transform_point(&Vector3::zeros()),
            EXTENSION_RADIUS_MM,
        ));
    }
    CollisionModel {
        table_z_mm: table_z,
        clearance_mm: o.clearance_mm,
        boxes: Vec::new(),
        capsules,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The probe's shapes are the thesis cell's (data/cells/thesis-cell.toml, frames 6 and
    /// 7 in the KR6's F6): one probe, written twice, kept the same by this test.
    #[test]
    fn the_probe_shapes_are_the_thesis_cells() {
        let cell: toml::Table =
            toml::from_str(include_str!("../../../data/cells/thesis-cell.toml")).unwrap();
        let collision: CollisionModel = cell["collision"].clone().try_into().unwrap();
        let thesis: Vec<_> = collision.capsules.iter().filter(|c| c.frame >= 6).collect();
        assert_eq!(thesis.len(), PROBE_SHAPES.len());
        for (c, (_, frame, from, to, r)) in thesis.iter().zip(PROBE_SHAPES) {
            assert_eq!(
                (c.frame, c.from_mm, c.to_mm, c.radius_mm),
                (frame, from, to, r),
                "{}",
                c.name
            );
        }
    }

    /// The wrist of a spherical-wrist robot bends to its limits without its wrist capsule
    /// (link 5) touching the forearm capsule (link 3): checked on a finer grid than the
    /// layout's own, from the capsules as written. The KR6 R900's A5 bends ±120° from
    /// straight, past the 90° where the earlier rule (forearm capsule cut back just far
    /// enough to clear a wrist at right angles) made it collide: that is checked too.
    #[test]
    fn wrist_bends_to_its_limits_clear_of_the_forearm() {
        let robot =
            RobotModel::from_toml_str(include_str!("../../../data/robots/kuka-kr6-r900-sixx.toml"))
                .unwrap();
        let artifact =
            Artifact::from_toml_str(include_str!("../../../data/artifacts/thesis-4ball.toml"))
                .unwrap();
        let layout = propose_cell(&robot, &artifact, &LayoutOptions::default()).unwrap();
        let cap = |name: &str| {
            layout
                .collision
                .capsules
                .iter()
                .find(|c| c.name == name)
                .unwrap()
                .clone()
        };
        let (l3, l5) = (cap("link 3"), cap("link 5"));
        let lim = l3.radius_mm + l5.radius_mm + layout.collision.clearance_mm;
        let chain = Chain::new(&layout.model);
        let mut ws = Workspace::new();
        // The forearm capsule the earlier rule kept: its chord less both radii and the
        // clearance.
        let full = chain.links[3].p;
        let old_end = full * (1.0 - lim / full.norm());
        let (mut min_new, mut min_old) = (f64::INFINITY, f64::INFINITY);
        let n = 101;
        for a in 0..=n {
            for b in 0..=n {
                let at = |k: usize, s: usize| {
                    let [lo, hi] = chain.limits[k];
                    lo + (hi - lo) * s as f64 / n as f64
                };
                let q = [0.3, -1.2, 1.0, at(3, a), at(4, b), 0.5];
                chain.fk(&q, &mut ws);
                let f = &ws.frames;
                let p = |k: usize, x: [f64; 3]| f[k].transform_point(&Vector3::from(x));
                let (a5, b5) = (p(5, l5.from_mm), p(5, l5.to_mm));
                let d = |to: Vector3<f64>| segment_distance_sq(&f[3].p, &to, &a5, &b5).sqrt();
                min_new = min_new.min(d(p(3, l3.to_mm)));
                min_old = min_old.min(d(f[3].transform_point(&old_end)));
            }
        }
        assert_eq!(Vector3::from(l3.from_mm), Vector3::zeros());
        assert!(
            min_new >= lim - 0.5,
            "wrist {min_new:.1} mm from the forearm, needs {lim:.1}"
        );
        assert!(
            min_old < lim - 10.0,
            "the earlier rule cleared too ({min_old:.1} mm)"
        );
        // Not cut back more than a bend of 120° needs: a straight forearm of length L
        // clears a wrist bent ψ from straight by L·sin(180° − ψ).
        let kept = full.norm() - Vector3::from(l3.to_mm).norm();
        assert!(
            kept < lim / 60f64.to_radians().sin() + 15.0,
            "cut back {kept:.1} mm"
        );
    }
}

#[cfg(test)]
mod probe_lever_tests {
    use super::*;
    use crate::test_models::shipped;

    /// On every size of arm the probe's TCP ends up as far from the wrist centre as the
    /// rule asks, measured by forward kinematics of the placed model (wrist centre: frame
    /// 5's origin), and clear of the wrist's own capsule with the ball it touches: the
    /// capsule's cap stops at the flange face. The KR6-sized arm needs no extension.
    #[test]
    fn the_probe_lever_grows_with_the_reach_and_the_ball_clears_the_wrist() {
        let artifact =
            Artifact::from_toml_str(include_str!("../../../data/artifacts/thesis-4ball.toml"))
                .unwrap();
        let mut ws = Workspace::new();
        for (file, extended) in [
            ("kuka-kr6-r900-sixx.toml", true),
            ("fanuc-lrmate200id.toml", false),
            ("ur5e.toml", false),
            ("kuka-kr16-2.toml", true),
            ("abb-irb6640.toml", true),
            ("kuka-kr210-l150.toml", true),
        ] {
            let layout =
                propose_cell(&shipped(file), &artifact, &LayoutOptions::default()).unwrap();
            assert_eq!(layout.extension_mm > 0.0, extended, "{file}");
            let chain = Chain::new(&layout.model);
            let q = [0.2, -1.0, 1.1, 0.4, 0.9, -0.3];
            let tcp = chain.fk(&q, &mut ws).p;
            let wrist = ws.frames[5].p;
            let lever = (tcp - wrist).norm();
            let want = TCP_LEVER_PER_REACH * layout.reach_mm;
            if extended {
                // Rounded down to a whole step, measured off axis 6 by the TCP's 30 mm.
                assert!(
                    lever <= want + 30.0 && lever > want - EXTENSION_STEP_MM - 5.0,
                    "{file}: lever {lever:.0} mm, rule {want:.0} mm"
                );
            } else {
                assert!(
                    lever > want - EXTENSION_STEP_MM,
                    "{file}: {lever:.0} vs {want:.0}"
                );
            }
            let l5 = layout
                .collision
                .capsules
                .iter()
                .find(|c| c.name == "link 5")
                .unwrap();
            let f5 = ws.frames[5];
            let (a, b) = (
                f5.transform_point(&Vector3::from(l5.from_mm)),
                f5.transform_point(&Vector3::from(l5.to_mm)),
            );
            let gap = segment_distance_sq(&a, &b, &tcp, &tcp).sqrt()
                - l5.radius_mm
                - artifact.ball_diameter_mm / 2.0;
            assert!(
                gap > layout.collision.clearance_mm,
                "{file}: ball {gap:.1} mm from the wrist"
            );
        }
        let bad = LayoutOptions {
            extension_mm: Some(f64::NAN),
            ..LayoutOptions::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("extension")
        );
    }
}
