//! The URDF-form chain → MDH conversion: exact against the chain's own URDF-rule FK (a
//! product of origins and axis rotations, computed without any MDH), on industrial
//! layouts (axes along ±x/±y/±z, parallel and anti-parallel pairs, intersecting wrists)
//! and on fully random chains; idempotent through the export form. pinocchio checks the
//! same on the published URDFs (tests/python/test_urdf.py).

use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use trical_core::frame::{rot_x, rot_y, rot_z};
use trical_core::serial_chain::{ChainJoint, PARALLEL_AXES_DEG, SerialChain};
use trical_core::{Chain, CoreError, Frame, Joints, Workspace};

const TOL_MM: f64 = 1e-9;
const TOL_RAD: f64 = 1e-12;

fn joint(name: &str, origin: Frame, axis: [f64; 3]) -> ChainJoint {
    ChainJoint {
        name: name.into(),
        origin,
        axis,
        limits_deg: [-170.0, 170.0],
        max_speed_deg_s: Some(200.0),
        mass_kg: 2.0,
        com_mm: [10.0, -20.0, 30.0],
    }
}

fn t(x: f64, y: f64, z: f64) -> Frame {
    Frame::translation(x, y, z)
}

/// The KR6 R700 sixx as its ROS-Industrial URDF gives it (metres → mm).
fn kr6_urdf() -> SerialChain {
    SerialChain {
        name: "kr6".into(),
        joints: vec![
            joint("a1", t(0.0, 0.0, 400.0), [0.0, 0.0, -1.0]),
            joint("a2", t(25.0, 0.0, 0.0), [0.0, 1.0, 0.0]),
            joint("a3", t(315.0, 0.0, 0.0), [0.0, 1.0, 0.0]),
            joint("a4", t(0.0, 0.0, 35.0), [-1.0, 0.0, 0.0]),
            joint("a5", t(365.0, 0.0, 0.0), [0.0, 1.0, 0.0]),
            joint("a6", t(80.0, 0.0, 0.0), [-1.0, 0.0, 0.0]),
        ],
        tip: Frame::rotation(rot_y(std::f64::consts::FRAC_PI_2)),
    }
}

/// A UR5e as its URDF gives it: three parallel axes, a non-spherical wrist, rpy origins.
/// The URDF writes π/2 rounded to 1.570796327: kept, it is what β has to carry.
#[allow(clippy::approx_constant)]
fn ur5e_urdf() -> SerialChain {
    let rpy = |r: f64, p: f64, y: f64, xyz: [f64; 3]| {
        Frame::new(rot_z(y) * rot_y(p) * rot_x(r), Vector3::from(xyz))
    };
    let z = [0.0, 0.0, 1.0];
    SerialChain {
        name: "ur5e".into(),
        joints: vec![
            joint(
                "shoulder_pan",
                rpy(0.0, 0.0, std::f64::consts::PI, [0.0, 0.0, 162.5]),
                z,
            ),
            joint("shoulder_lift", rpy(1.570796327, 0.0, 0.0, [0.0; 3]), z),
            joint("elbow", rpy(0.0, 0.0, 0.0, [-425.0, 0.0, 0.0]), z),
            joint("wrist_1", rpy(0.0, 0.0, 0.0, [-392.2, 0.0, 133.3]), z),
            joint(
                "wrist_2",
                rpy(1.570796327, 0.0, 0.0, [0.0, -99.7, -2.04e-8]),
                z,
            ),
            joint(
                "wrist_3",
                rpy(
                    1.570796326589793,
                    std::f64::consts::PI,
                    std::f64::consts::PI,
                    [0.0, 99.6, -2.04e-8],
                ),
                z,
            ),
        ],
        tip: rpy(
            0.0,
            -std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            [0.0; 3],
        ),
    }
}

fn random_frame(rng: &mut StdRng, len: f64) -> Frame {
    let a: [f64; 3] = std::array::from_fn(|_| rng.random_range(-3.1..3.1));
    Frame::new(
        rot_z(a[0]) * rot_y(a[1]) * rot_x(a[2]),
        Vector3::new(
            rng.random_range(-len..len),
            rng.random_range(-len..len),
            rng.random_range(-len..len),
        ),
    )
}

fn random_chain(rng: &mut StdRng) -> SerialChain {
    SerialChain {
        name: "random".into(),
        joints: (0..6)
            .map(|i| {
                let axis: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
                joint(&format!("j{i}"), random_frame(rng, 300.0), axis)
            })
            .collect(),
        tip: random_frame(rng, 150.0),
    }
}

/// The largest position (mm) and rotation (rad) differences between the model's FK and
/// the chain's URDF-rule FK over random joint values.
fn fk_gap(chain: &SerialChain, rng: &mut StdRng, n: usize) -> (f64, f64) {
    let model = chain.to_model().unwrap();
    let c = Chain::new(&model);
    let mut ws = Workspace::new();
    let (mut dp, mut dr) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let q: Joints = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let (p, r) = c.fk(&q, &mut ws).distance(&chain.fk(&q));
        dp = dp.max(p);
        dr = dr.max(r);
    }
    (dp, dr)
}

#[test]
fn industrial_layouts_convert_exactly() {
    let mut rng = StdRng::seed_from_u64(1);
    for chain in [kr6_urdf(), ur5e_urdf()] {
        let (dp, dr) = fk_gap(&chain, &mut rng, 500);
        assert!(
            dp < TOL_MM && dr < TOL_RAD,
            "{}: {dp:e} mm {dr:e} rad",
            chain.name
        );
    }
}

#[test]
fn the_kr6_urdf_gives_the_thesis_table_3_1_geometry() {
    // Thesis Table 3.1 (and data/robots/kr6-r700-sixx.toml): a = 25, 315, 35 mm, d1 = ∓400,
    // d4 = ∓365, d6 = ∓80, α ±90°/180°, parallel axes 2 and 3 on the β form.
    let m = kr6_urdf().to_model().unwrap();
    let a: Vec<f64> = m.joints.iter().map(|j| j.a_mm.abs()).collect();
    let d: Vec<f64> = m.joints.iter().map(|j| j.d_mm.abs()).collect();
    for (x, want) in a.iter().zip([0.0, 25.0, 315.0, 35.0, 0.0, 0.0]) {
        assert!((x - want).abs() < 1e-9, "a {a:?}");
    }
    for (x, want) in d.iter().zip([400.0, 0.0, 0.0, 365.0, 0.0, 80.0]) {
        assert!((x - want).abs() < 1e-9, "d {d:?}");
    }
    assert!(m.joints.iter().all(|j| j.beta_deg == 0.0));
    assert_eq!(m.joints[2].alpha_deg.abs() % 180.0, 0.0, "axes 2 ∥ 3");
    // The axis of A1 points down in the URDF: frame 0 keeps the root's z (up) and α0 = 180°.
    assert_eq!(m.joints[0].alpha_deg.abs(), 180.0);
    assert_eq!(m.base.xyz_mm, [0.0; 3]);
}

#[test]
fn ur_parallel_axes_use_beta_and_d_zero_on_the_first() {
    let m = ur5e_urdf().to_model().unwrap();
    // Axes 2 ∥ 3 ∥ 4: the rows of joints 3 and 4 are β rows, d2 = d3 = 0; the URDF's
    // rounded π/2 leaves a 2e-10 rad misalignment that β carries.
    for i in [2, 3] {
        assert!(
            m.joints[i].alpha_deg.abs() < 1e-6
                || (m.joints[i].alpha_deg.abs() - 180.0).abs() < 1e-6
        );
    }
    assert_eq!(m.joints[1].d_mm, 0.0);
    assert_eq!(m.joints[2].d_mm, 0.0);
    // The lateral offset d4 (133.3 mm in the URDF) appears on joint 4.
    assert!(
        (m.joints[3].d_mm.abs() - 133.3).abs() < 1e-6,
        "{:?}",
        m.joints[3]
    );
    assert!((m.joints[2].a_mm.abs() - 425.0).abs() < 1e-6);
    assert!((m.joints[3].a_mm.abs() - 392.2).abs() < 1e-6);
}

#[test]
fn random_chains_convert_exactly_and_round_trip() {
    let mut rng = StdRng::seed_from_u64(7);
    for k in 0..200 {
        let mut chain = random_chain(&mut rng);
        if k % 3 == 0 {
            // Make axis 3 parallel (or anti-parallel) to axis 2 in space: the β form.
            let r2 = chain.joints[0].origin.r * chain.joints[1].origin.r;
            let r3 = r2 * chain.joints[2].origin.r;
            let z2 = r2 * Vector3::from(chain.joints[1].axis);
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let a3 = r3.transpose() * z2 * sign;
            chain.joints[2].axis = [a3[0], a3[1], a3[2]];
        }
        let (dp, dr) = fk_gap(&chain, &mut rng, 20);
        assert!(
            dp < TOL_MM && dr < TOL_RAD,
            "chain {k}: {dp:e} mm {dr:e} rad"
        );
        let m = chain.to_model().unwrap();
        if k % 3 == 0 {
            assert!(
                m.joints[2].beta_deg.abs() < PARALLEL_AXES_DEG,
                "β form on axes 2–3"
            );
        }
        // Export form → import: the same model (the conversion's choices are idempotent).
        let back = SerialChain::of_model(&m).to_model().unwrap();
        let (a, b) = (m.parameter_vector(), back.parameter_vector());
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!((x - y).abs() < 1e-9, "chain {k}: parameter {i}: {x} vs {y}");
        }
        for (j, jb) in m.joints.iter().zip(&back.joints) {
            for (x, y) in j.com_mm.iter().zip(&jb.com_mm) {
                assert!((x - y).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn the_centre_of_mass_lands_in_the_mdh_frame() {
    // Body i's centre of mass, placed by the URDF chain, and by the model's link frame.
    let chain = ur5e_urdf();
    let m = chain.to_model().unwrap();
    let c = Chain::new(&m);
    let mut ws = Workspace::new();
    let q: Joints = [0.3, -1.1, 0.7, 0.2, -0.5, 1.3];
    c.fk(&q, &mut ws);
    let mut f = Frame::IDENTITY;
    for (i, j) in chain.joints.iter().enumerate() {
        let axis = Vector3::from(j.axis).normalize();
        f = f
            * j.origin
            * Frame::rotation(
                nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), q[i])
                    .into_inner(),
            );
        let want = f.transform_point(&Vector3::from(j.com_mm));
        let got = ws.frames[i + 1].transform_point(&Vector3::from(m.joints[i].com_mm));
        assert!(
            (want - got).norm() < 1e-9,
            "body {}: {want} vs {got}",
            i + 1
        );
        assert_eq!(m.joints[i].mass_kg, j.mass_kg);
    }
}

#[test]
fn what_cannot_be_converted_is_refused_naming_it() {
    let mut five = kr6_urdf();
    five.joints.pop();
    let e = five.to_model().unwrap_err().to_string();
    assert!(e.contains("5 actuated joint") && e.contains("a5"), "{e}");
    let mut zero = kr6_urdf();
    zero.joints[3].axis = [0.0; 3];
    let e = zero.to_model().unwrap_err().to_string();
    assert!(e.contains("`a4` axis"), "{e}");
    let mut nan = kr6_urdf();
    nan.joints[1].origin.p[0] = f64::NAN;
    assert!(matches!(
        nan.to_model(),
        Err(CoreError::ModelInvalid { .. })
    ));
    let mut lim = kr6_urdf();
    lim.joints[0].limits_deg = [10.0, -10.0];
    assert!(
        lim.to_model()
            .unwrap_err()
            .to_string()
            .contains("`a1` limits")
    );
}
