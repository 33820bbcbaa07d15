//! Forward kinematics against independent descriptions of the same robot.

use crate::common;

use nalgebra::{Matrix3, Vector3};
use trical_core::frame::{rot_x, rot_y, rot_z};
use trical_core::{Chain, Frame, Link, Workspace};

/// The ROS-Industrial description of the KR6 R700 sixx (kuka_kr6_support, docs/protocols.md):
/// each joint is a translation from the previous joint's frame then a rotation about an axis.
const URDF: [([f64; 3], [f64; 3]); 6] = [
    ([0.0, 0.0, 400.0], [0.0, 0.0, -1.0]),
    ([25.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ([315.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ([0.0, 0.0, 35.0], [-1.0, 0.0, 0.0]),
    ([365.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ([80.0, 0.0, 0.0], [-1.0, 0.0, 0.0]),
];

/// Rodrigues' rotation about a unit axis.
fn axis_angle(axis: [f64; 3], angle: f64) -> Matrix3<f64> {
    let k = Vector3::from(axis);
    let kx = k.cross_matrix();
    Matrix3::identity() + kx * angle.sin() + kx * kx * (1.0 - angle.cos())
}

/// URDF forward kinematics: the frame of link_6 (the flange).
fn urdf_flange(q: &[f64; 6]) -> Frame {
    let mut t = Frame::IDENTITY;
    for (i, (xyz, axis)) in URDF.iter().enumerate() {
        t = t
            * Frame::translation(xyz[0], xyz[1], xyz[2])
            * Frame::rotation(axis_angle(*axis, q[i]));
    }
    t
}

#[test]
fn flange_matches_ros_industrial_chain_on_1000_random_joint_sets() {
    let mut model = common::nominal();
    model.base = Default::default();
    model.tool = Default::default();
    let chain = Chain::new(&model);
    let mut ws = Workspace::new();
    let mut rng = common::rng(1);
    // The orientations differ by a constant rotation; read it off one pose, then require
    // it to be the Ry(90°) of protocols.md (R_urdf = R_mdh·Ry(+90°)) and the same everywhere.
    let c = urdf_flange(&[0.0; 6]).r.transpose() * chain.fk(&[0.0; 6], &mut ws).r;
    assert!(
        (c.transpose() - rot_y(90f64.to_radians())).norm() < 1e-12,
        "constant rotation {c}"
    );
    let tool = Vector3::new(30.0, 0.0, -120.0);
    for _ in 0..1000 {
        let q = common::random_q(&chain, &mut rng, 0.0);
        let t = chain.fk(&q, &mut ws);
        let u = urdf_flange(&q);
        assert!((t.p - u.p).norm() < 1e-9, "q {q:?}: {} vs {}", t.p, u.p);
        assert!((t.r - u.r * c).norm() < 1e-12, "q {q:?}");
        // A TCP off the flange lands on the same point in both descriptions.
        let tcp = t.transform_point(&tool);
        let tcp_urdf = u.transform_point(&(c * tool));
        assert!((tcp - tcp_urdf).norm() < 1e-9);
    }
}

#[test]
fn published_flange_positions() {
    // docs/protocols.md: (785, 0, 435) at all-zero joints, (470, 0, 750) at (0, −90, 90, 0, 0, 0).
    let mut model = common::nominal();
    model.base = Default::default();
    model.tool = Default::default();
    let chain = Chain::new(&model);
    let p0 = chain.tcp(&[0.0; 6]).p;
    assert!((p0 - Vector3::new(785.0, 0.0, 435.0)).norm() < 1e-12);
    let home = [0.0, -90f64.to_radians(), 90f64.to_radians(), 0.0, 0.0, 0.0];
    let p1 = chain.tcp(&home).p;
    assert!((p1 - Vector3::new(470.0, 0.0, 750.0)).norm() < 1e-12);
}

#[test]
fn beta_rotates_about_y_between_tx_and_rz_as_thesis_eq_3_4() {
    // Thesis eq. 3.4, the closed form of Rx(α) Tx(a) Ry(β) Rz(θ) Tz(d), typed in entry by entry.
    let mut rng = common::rng(2);
    use rand::Rng;
    for _ in 0..200 {
        let (al, a, be, th, d): (f64, f64, f64, f64, f64) = (
            rng.random_range(-3.0..3.0),
            rng.random_range(-500.0..500.0),
            rng.random_range(-0.5..0.5),
            rng.random_range(-3.0..3.0),
            rng.random_range(-500.0..500.0),
        );
        let (sa, ca) = al.sin_cos();
        let (sb, cb) = be.sin_cos();
        let (st, ct) = th.sin_cos();
        let expected = [
            [ct * cb, -st * cb, sb, a + d * sb],
            [
                st * ca + ct * sa * sb,
                ct * ca - st * sa * sb,
                -cb * sa,
                -d * cb * sa,
            ],
            [
                st * sa - ct * ca * sb,
                ct * sa + st * ca * sb,
                cb * ca,
                d * cb * ca,
            ],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let t = Link::new(al, a, be, d).transform(th).to_rows();
        for r in 0..4 {
            for c in 0..4 {
                assert!((t[r][c] - expected[r][c]).abs() < 1e-12, "{r},{c}");
            }
        }
        // And as the product of elementary transforms, in that order.
        let prod = Frame::rotation(rot_x(al))
            * Frame::translation(a, 0.0, 0.0)
            * Frame::rotation(rot_y(be))
            * Frame::rotation(rot_z(th))
            * Frame::translation(0.0, 0.0, d);
        let l = Link::new(al, a, be, d).transform(th);
        assert!((prod.r - l.r).norm() < 1e-12 && (prod.p - l.p).norm() < 1e-9);
    }
}

#[test]
fn base_and_tool_frames_wrap_the_chain_as_thesis_eq_3_9() {
    let model = common::thesis();
    let chain = Chain::new(&model);
    let mut bare = chain;
    bare.base = Frame::IDENTITY;
    bare.tool = Frame::IDENTITY;
    let mut ws = Workspace::new();
    let mut rng = common::rng(3);
    for _ in 0..100 {
        let q = common::random_q(&chain, &mut rng, 0.0);
        let full = chain.fk(&q, &mut ws);
        // The torques depend on the base orientation (gravity in F0), so compare with the
        // same deflected angles: bare chain evaluated at θ of the full one.
        let theta = ws.theta;
        let mut t = Frame::IDENTITY;
        for i in 0..6 {
            t = t * bare.links[i].transform(theta[i]);
        }
        let expect = chain.base * t * chain.tool;
        assert!((expect.p - full.p).norm() < 1e-9);
        assert!((expect.r - full.r).norm() < 1e-12);
    }
}

#[test]
fn compliance_shifts_each_theta_by_c_times_tau_of_the_undeflected_chain() {
    let model = common::thesis();
    let chain = Chain::new(&model);
    let mut rigid_model = model.clone();
    for j in &mut rigid_model.joints {
        j.compliance_deg_per_nm = 0.0;
    }
    let rigid = Chain::new(&rigid_model);
    let mut ws = Workspace::new();
    let mut ws2 = Workspace::new();
    let mut rng = common::rng(4);
    for _ in 0..100 {
        let q = common::random_q(&chain, &mut rng, 0.0);
        let tcp = chain.fk(&q, &mut ws);
        let tau = rigid.holding_torques(&q, &mut ws2);
        let q_shift: [f64; 6] = std::array::from_fn(|i| {
            q[i] + model.joints[i].compliance_deg_per_nm.to_radians() * tau[i]
        });
        let expect = rigid.fk(&q_shift, &mut ws2);
        assert!((expect.p - tcp.p).norm() < 1e-9);
        assert_eq!(ws.tau, tau);
    }
}

/// `Chain::pose` (FK without the torque pass where the model is rigid) against the
/// reference `Chain::fk`, on random and edge joint values (0, ±π, the limits), for a
/// rigid model, a compliant one and one with transmission errors: to 1e-9 mm.
#[test]
fn pose_equals_fk_on_random_and_edge_joint_values() {
    let mut harmonic = common::nominal();
    harmonic.joints[1].harmonics_deg = [0.01, -0.02, 0.005, 0.0];
    for model in [common::nominal(), common::thesis(), harmonic] {
        let chain = Chain::new(&model);
        let limits = model.limits_rad();
        let mut rng = common::rng(17);
        let mut qs: Vec<[f64; 6]> = (0..500)
            .map(|_| common::random_q(&chain, &mut rng, 0.0))
            .collect();
        let pi = std::f64::consts::PI;
        qs.extend([[0.0; 6], [pi; 6], [-pi; 6]]);
        qs.push(std::array::from_fn(|i| limits[i][0]));
        qs.push(std::array::from_fn(|i| limits[i][1]));
        let (mut a, mut b) = (Workspace::new(), Workspace::new());
        for q in &qs {
            let reference = chain.fk(q, &mut a);
            let pose = chain.pose(q, &mut b);
            assert!((reference.p - pose.p).norm() < 1e-9, "{q:?}");
            assert!((reference.r - pose.r).norm() < 1e-12, "{q:?}");
            assert_eq!(a.frames, b.frames);
        }
    }
}
