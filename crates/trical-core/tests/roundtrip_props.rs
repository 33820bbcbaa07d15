//! Property tests of the model files: a robot model or an artifact written with
//! `to_toml_string` reads back with `from_toml_str` equal, field for field and bit for bit
//! (the files keep their units, and the writer prints the shortest decimal that reads
//! back to the same f64).

use proptest::prelude::*;
use trical_core::params::NAMES;
use trical_core::{Artifact, Ball, FrameSpec, Gravity, Identify, Joint, Payload, RobotModel};

/// A value in `[-m, m]`, or one of the values decimal printing gets wrong most easily.
fn num(m: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -m..=m,
        1 => prop::sample::select(vec![
            0.0,
            -0.0,
            0.1,
            -0.2,
            0.300_000_000_000_000_04,
            1.0 / 3.0,
            2.0_f64.sqrt(),
            1e-300,
            -5e-324,
            m * 0.987_654_321_098_765_4,
            m,
            -m,
        ]),
    ]
}

fn positive(m: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => 1e-6..=m,
        1 => prop::sample::select(vec![1e-3, 0.1, 1.0 / 7.0, m]),
    ]
}

prop_compose! {
    fn joint()(
        alpha_deg in num(180.0),
        a_mm in num(2000.0),
        beta_deg in num(5.0),
        theta_offset_deg in num(180.0),
        d_mm in num(2000.0),
        compliance_deg_per_nm in prop_oneof![Just(0.0), 0.0..1e-2],
        harmonics_deg in prop_oneof![Just([0.0; 4]), [-1.0..=1.0f64, -1.0..=1.0f64, -1.0..=1.0f64, -1.0..=1.0f64]],
        lo in -350.0..340.0f64,
        span in 1e-3..350.0f64,
        mass_kg in prop_oneof![Just(0.0), 0.0..100.0],
        com_mm in [num(500.0), num(500.0), num(500.0)],
        max_speed_deg_s in prop::option::of(positive(1000.0)),
    ) -> Joint {
        Joint {
            alpha_deg,
            a_mm,
            beta_deg,
            theta_offset_deg,
            d_mm,
            compliance_deg_per_nm,
            harmonics_deg,
            limits_deg: [lo, lo + span],
            mass_kg,
            com_mm,
            max_speed_deg_s,
        }
    }
}

prop_compose! {
    fn frame()(xyz_mm in [num(3000.0), num(3000.0), num(3000.0)],
               zyx_deg in [num(180.0), num(180.0), num(180.0)]) -> FrameSpec {
        FrameSpec { xyz_mm, zyx_deg }
    }
}

prop_compose! {
    /// A unit up vector (the reader normalises one that is not).
    fn gravity()(v in [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64]
                    .prop_filter("not near zero", |v| v.iter().map(|x| x * x).sum::<f64>() > 1e-4))
                 -> Gravity {
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        Gravity { world_up: v.map(|x| x / n) }
    }
}

fn identify() -> impl Strategy<Value = Option<Identify>> {
    prop::option::of(
        prop::sample::subsequence(NAMES.to_vec(), 0..=NAMES.len())
            .prop_shuffle()
            .prop_map(|names| Identify {
                parameters: names.into_iter().map(String::from).collect(),
            }),
    )
}

prop_compose! {
    fn robot()(
        name in "\\PC{0,40}",
        joints in [joint(), joint(), joint(), joint(), joint(), joint()],
        base in frame(),
        tool in frame(),
        payload_mass in prop_oneof![Just(0.0), 0.0..50.0],
        payload_com in [num(500.0), num(500.0), num(500.0)],
        gravity in gravity(),
        identify in identify(),
    ) -> RobotModel {
        RobotModel {
            name,
            joints,
            base,
            tool,
            payload: Payload { mass_kg: payload_mass, com_mm: payload_com },
            gravity,
            identify,
        }
    }
}

/// Bit-for-bit equality of two numbers (so -0.0 and 0.0 differ).
fn same_bits(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

fn model_numbers(m: &RobotModel) -> Vec<f64> {
    let mut v = Vec::new();
    for j in &m.joints {
        v.extend([
            j.alpha_deg,
            j.a_mm,
            j.beta_deg,
            j.theta_offset_deg,
            j.d_mm,
            j.compliance_deg_per_nm,
            j.mass_kg,
        ]);
        v.extend(j.limits_deg);
        v.extend(j.com_mm);
        v.extend(j.max_speed_deg_s);
    }
    for f in [&m.base, &m.tool] {
        v.extend(f.xyz_mm);
        v.extend(f.zyx_deg);
    }
    v.push(m.payload.mass_kg);
    v.extend(m.payload.com_mm);
    v.extend(m.gravity.world_up);
    v
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn robot_model_toml_round_trips(m in robot()) {
        prop_assert!(m.validate().is_ok(), "generator made an invalid model: {:?}", m.validate());
        let text = m.to_toml_string();
        let back = RobotModel::from_toml_str(&text)
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(&back, &m);
        let (a, b) = (model_numbers(&m), model_numbers(&back));
        prop_assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            prop_assert!(same_bits(*x, *y), "{} read back as {}\n{}", x, y, text);
        }
        // Writing is a fixed point: the text of what was read is the text written.
        prop_assert_eq!(back.to_toml_string(), text);
    }

    #[test]
    fn artifact_toml_round_trips(
        name in "\\PC{0,40}",
        ball_diameter_mm in positive(100.0),
        ids in prop::collection::btree_set(any::<u32>(), 1..12),
        seed in any::<u64>(),
        xyz in prop::collection::vec([num(3000.0), num(3000.0), num(3000.0)], 12),
    ) {
        // Ids in a shuffled order (the file keeps its order).
        let mut ids: Vec<u32> = ids.into_iter().collect();
        let n = ids.len();
        ids.rotate_left((seed % n as u64) as usize);
        let a = Artifact {
            name,
            ball_diameter_mm,
            balls: ids
                .into_iter()
                .zip(xyz)
                .map(|(id, xyz_mm)| Ball { id, xyz_mm })
                .collect(),
            nests_xyz_mm: None,
            placements: Vec::new(),
        };
        prop_assert!(a.validate().is_ok(), "{:?}", a.validate());
        let text = a.to_toml_string();
        let back = Artifact::from_toml_str(&text)
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(&back, &a);
        for (p, q) in a.balls.iter().zip(&back.balls) {
            for k in 0..3 {
                prop_assert!(same_bits(p.xyz_mm[k], q.xyz_mm[k]));
            }
        }
        prop_assert_eq!(back.to_toml_string(), text);
    }
}

/// The reader normalises `gravity.world_up`: a written model with a non-unit up vector
/// reads back as the unit vector along it (checked against the closed form v / |v|).
#[test]
fn a_non_unit_up_vector_reads_back_normalised() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/robots/kr6-r700-sixx.toml"),
    )
    .unwrap();
    let mut m = RobotModel::from_toml_str(&text).unwrap();
    m.gravity.world_up = [3.0, 0.0, 4.0];
    let back = RobotModel::from_toml_str(&m.to_toml_string()).unwrap();
    assert_eq!(back.gravity.world_up, [0.6, 0.0, 0.8]);
}
