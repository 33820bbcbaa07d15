//! Property tests of the measurement CSVs: ball and point measurements written with
//! `ball_csv` / `point_csv` parse back with `parse_ball_csv` / `parse_point_csv` equal to
//! the printed precision. The file holds joints in degrees as the shortest decimal that
//! reads back to the same f64, so a joint comes back as exactly `q.to_degrees()
//! .to_radians()` (within a few ulp of q); the ball offsets, points and payloads, written
//! as they are, come back bit for bit.
//!
//! Not a property today: writing what was read gives the same text. The structs hold
//! joints in radians, so a joint read as `104.90535944895285` is written back as
//! `104.90535944895286` (issue 12: joint angles written exactly as read).

use proptest::prelude::*;
use trical_core::{BallMeasurement, PointMeasurement};
use trical_io::measurements::{ball_csv, parse_ball_csv, parse_point_csv, point_csv};

/// A joint angle, rad, inside ±170° (the KR6's A1 range), with the awkward values.
fn joint() -> impl Strategy<Value = f64> {
    let lim = 170f64.to_radians();
    prop_oneof![
        8 => -lim..=lim,
        1 => prop::sample::select(vec![
            0.0,
            -0.0,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            0.1,
            1e-300,
            1.0 / 3.0,
            lim,
            -lim,
        ]),
    ]
}

/// A length, mm, in `[-m, m]` with the awkward values.
fn mm(m: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -m..=m,
        1 => prop::sample::select(vec![0.0, -0.0, 0.1, 0.0012, -0.0008, 1e-300, -5e-324, 1.0 / 3.0, m]),
    ]
}

prop_compose! {
    fn ball()(ball in any::<u32>(),
              q in [joint(), joint(), joint(), joint(), joint(), joint()],
              r in [mm(50.0), mm(50.0), mm(50.0)],
              payload_kg in prop::option::of(prop_oneof![Just(0.0), 0.0..50.0f64]))
              -> BallMeasurement {
        BallMeasurement { ball, q, r, payload_kg }
    }
}

prop_compose! {
    fn point()(q in [joint(), joint(), joint(), joint(), joint(), joint()],
               xyz in [mm(3000.0), mm(3000.0), mm(3000.0)]) -> PointMeasurement {
        PointMeasurement { q, xyz }
    }
}

/// A joint read back: exactly the degrees printed, converted, and a few ulp from q.
fn joint_back(q: f64, back: f64) -> Result<(), TestCaseError> {
    prop_assert_eq!(back.to_bits(), q.to_degrees().to_radians().to_bits());
    prop_assert!(
        (back - q).abs() <= 4.0 * f64::EPSILON * q.abs().max(f64::MIN_POSITIVE),
        "{} read back as {}",
        q,
        back
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn ball_csv_round_trips(meas in prop::collection::vec(ball(), 0..40)) {
        let text = ball_csv(&meas);
        let back = parse_ball_csv(&text)
            .map_err(|e| TestCaseError::fail(format!("{e:?}\n{text}")))?;
        prop_assert_eq!(back.len(), meas.len());
        for (a, b) in meas.iter().zip(&back) {
            prop_assert_eq!(a.ball, b.ball);
            for k in 0..6 {
                joint_back(a.q[k], b.q[k])?;
            }
            for k in 0..3 {
                prop_assert_eq!(a.r[k].to_bits(), b.r[k].to_bits());
            }
            prop_assert_eq!(a.payload_kg.map(f64::to_bits), b.payload_kg.map(f64::to_bits));
        }
    }

    #[test]
    fn point_csv_round_trips(meas in prop::collection::vec(point(), 0..40)) {
        let text = point_csv(&meas);
        let back = parse_point_csv(&text)
            .map_err(|e| TestCaseError::fail(format!("{e:?}\n{text}")))?;
        prop_assert_eq!(back.len(), meas.len());
        for (a, b) in meas.iter().zip(&back) {
            for k in 0..6 {
                joint_back(a.q[k], b.q[k])?;
            }
            for k in 0..3 {
                prop_assert_eq!(a.xyz[k].to_bits(), b.xyz[k].to_bits());
            }
        }
    }
}
