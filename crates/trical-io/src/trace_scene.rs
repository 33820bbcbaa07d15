//! What the 3D panel of a Foxglove view shows of a campaign: the robot's link frames as
//! `foxglove.FrameTransforms` (world → base → link_1 … link_6 → tcp, from the model the
//! campaign plans with) and the artifact's balls, the current target and the arm's
//! skeleton as a `foxglove.SceneUpdate`. Foxglove works in metres; trical in mm, so
//! every length is divided by 1000 here and nowhere else.

use foxglove::messages::{
    Color, FrameTransform, FrameTransforms, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector3 as FgVector3,
};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use trical_core::artifact::Artifact;
use trical_core::chain::{Chain, Workspace};
use trical_core::frame::Frame;
use trical_core::model::RobotModel;

/// The frame every other frame hangs from (Foxglove's fixed frame for the 3D panel).
pub const WORLD: &str = "world";

/// The robot's frames below [`WORLD`], each the child of the one before: the model's
/// base frame, the six MDH link frames (link_6 is the flange F6) and the tool frame.
pub const FRAMES: [&str; 8] = [
    "base", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "tcp",
];

const MM: f64 = 1e-3;

/// What the scene needs of a campaign, owned by the trace's writer thread.
#[derive(Debug, Clone)]
pub struct SceneSource {
    chain: Chain,
    ws: Workspace,
    /// (ball id, world centre in mm) of every placed ball.
    balls: Vec<(u32, Vector3<f64>)>,
    ball_diameter_mm: f64,
}

fn stamp(t_ns: u64) -> Option<Timestamp> {
    Some(Timestamp::new(
        (t_ns / 1_000_000_000) as u32,
        (t_ns % 1_000_000_000) as u32,
    ))
}

fn metres(v: &Vector3<f64>) -> FgVector3 {
    FgVector3 {
        x: v.x * MM,
        y: v.y * MM,
        z: v.z * MM,
    }
}

fn point(v: &Vector3<f64>) -> Point3 {
    Point3 {
        x: v.x * MM,
        y: v.y * MM,
        z: v.z * MM,
    }
}

fn quaternion(f: &Frame) -> Quaternion {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(f.r));
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn color(r: f64, g: f64, b: f64) -> Option<Color> {
    Some(Color { r, g, b, a: 1.0 })
}

fn at(p: &Vector3<f64>) -> Option<Pose> {
    Some(Pose {
        position: Some(metres(p)),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    })
}

impl SceneSource {
    /// The scene of `model` moving among `artifact`'s balls (every placement's).
    pub fn new(model: &RobotModel, artifact: &Artifact) -> SceneSource {
        let balls = artifact
            .placed_balls()
            .iter()
            .map(|b| (b.id, Vector3::from(b.xyz_mm)))
            .collect();
        SceneSource {
            chain: Chain::new(model),
            ws: Workspace::new(),
            balls,
            ball_diameter_mm: artifact.ball_diameter_mm,
        }
    }

    /// The world poses of [`FRAMES`] at joints `q_deg` (the model's FK, compliance
    /// included), in mm.
    pub fn world_frames(&mut self, q_deg: &[f64; 6]) -> [Frame; 8] {
        let q = q_deg.map(f64::to_radians);
        let tcp = self.chain.fk(&q, &mut self.ws);
        let mut out = [Frame::IDENTITY; 8];
        out[..7].copy_from_slice(&self.ws.frames);
        out[7] = tcp;
        out
    }

    /// The link frames `world` ([`SceneSource::world_frames`]), each relative to its
    /// parent.
    pub fn transforms(&self, world: &[Frame; 8], t_ns: u64) -> FrameTransforms {
        let mut parent = Frame::IDENTITY;
        let transforms = world
            .iter()
            .zip(FRAMES)
            .enumerate()
            .map(|(k, (f, name))| {
                let rel = parent.inverse() * *f;
                parent = *f;
                FrameTransform {
                    timestamp: stamp(t_ns),
                    parent_frame_id: if k == 0 { WORLD } else { FRAMES[k - 1] }.to_string(),
                    child_frame_id: name.to_string(),
                    translation: Some(metres(&rel.p)),
                    rotation: Some(quaternion(&rel)),
                }
            })
            .collect();
        FrameTransforms { transforms }
    }

    /// The arm's skeleton through the frames `world`: a line through their origins.
    pub fn skeleton(&self, world: &[Frame; 8], t_ns: u64) -> SceneUpdate {
        let line = LinePrimitive {
            r#type: foxglove::messages::line_primitive::Type::LineStrip as i32,
            thickness: 6.0,
            scale_invariant: true,
            points: world.iter().map(|f| point(&f.p)).collect(),
            color: color(0.95, 0.55, 0.1),
            ..Default::default()
        };
        SceneUpdate {
            entities: vec![SceneEntity {
                timestamp: stamp(t_ns),
                frame_id: WORLD.into(),
                id: "robot".into(),
                lines: vec![line],
                ..Default::default()
            }],
            ..Default::default()
        }
    }

    /// The artifact's balls, `target` (the ball being measured, if any) highlighted and
    /// labelled with `label`.
    pub fn artifact(&self, target: Option<u32>, label: &str, t_ns: u64) -> SceneUpdate {
        let d = self.ball_diameter_mm * MM;
        let spheres = self
            .balls
            .iter()
            .map(|(id, c)| SpherePrimitive {
                pose: at(c),
                size: Some(FgVector3 { x: d, y: d, z: d }),
                color: if Some(*id) == target {
                    color(0.1, 0.8, 0.2)
                } else {
                    color(0.6, 0.6, 0.65)
                },
            })
            .collect();
        let texts = self
            .balls
            .iter()
            .filter(|(id, _)| Some(*id) == target)
            .map(|(_, c)| TextPrimitive {
                pose: at(&(c + Vector3::new(0.0, 0.0, 2.0 * self.ball_diameter_mm))),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: color(0.1, 0.1, 0.1),
                text: label.to_string(),
            })
            .collect();
        SceneUpdate {
            entities: vec![SceneEntity {
                timestamp: stamp(t_ns),
                frame_id: WORLD.into(),
                id: "artifact".into(),
                spheres,
                texts,
                ..Default::default()
            }],
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> RobotModel {
        RobotModel::from_toml_str(include_str!("../../../data/robots/kr6-r700-sixx.toml")).unwrap()
    }

    fn artifact() -> Artifact {
        Artifact::from_toml_str(include_str!("../../../data/artifacts/thesis-4ball.toml")).unwrap()
    }

    fn source() -> SceneSource {
        SceneSource::new(&model(), &artifact())
    }

    /// Composing the published relative transforms gives the chain's own TCP (the
    /// model's FK, an independent path through `Chain::tcp`), to 1e-9 m.
    #[test]
    fn the_frames_compose_to_the_tcp() {
        let mut s = source();
        let q = [10.0, -80.0, 95.0, 20.0, -30.0, 45.0];
        let world = s.world_frames(&q);
        let msg = s.transforms(&world, 0);
        assert_eq!(msg.transforms.len(), 8);
        let mut world = nalgebra::Isometry3::identity();
        for t in &msg.transforms {
            let v = t.translation.as_ref().unwrap();
            let r = t.rotation.as_ref().unwrap();
            let rel = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::new(v.x, v.y, v.z),
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
            );
            world *= rel;
        }
        let tcp = Chain::new(&model()).tcp(&q.map(f64::to_radians));
        assert!((world.translation.vector - tcp.p * MM).norm() < 1e-12);
        let r = world.rotation.to_rotation_matrix();
        assert!((r.matrix() - tcp.r).norm() < 1e-9);
        assert_eq!(msg.transforms[0].parent_frame_id, WORLD);
        assert_eq!(msg.transforms[7].parent_frame_id, "link_6");
    }

    #[test]
    fn the_artifact_shows_every_ball_and_the_target() {
        let s = source();
        let n = artifact().placed_balls().len();
        let u = s.artifact(Some(2), "pose 5 of 80 · ball 2", 0);
        let e = &u.entities[0];
        assert_eq!(e.spheres.len(), n);
        let green: Vec<_> = e
            .spheres
            .iter()
            .filter(|p| p.color.as_ref().unwrap().g > 0.7)
            .collect();
        assert_eq!(green.len(), 1);
        assert_eq!(e.texts.len(), 1);
        assert!((e.spheres[0].size.as_ref().unwrap().x - 0.0254).abs() < 1e-9);
    }
}
