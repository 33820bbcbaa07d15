//! Validation and tracker-calibration poses on the thesis cell (thesis §4.1, §5.2, §5.4).

use crate::common;

use nalgebra::Vector3;
use trical_core::collision::CollisionModel;
use trical_core::detmax::DetmaxOptions;
use trical_core::plan::observability_at;
use trical_core::plan_tracker::{ValidationOptions, tracker_plan, validation_poses};
use trical_core::{Chain, CoreError, TrackerSetup};

fn section<T: serde::de::DeserializeOwned>(name: &str) -> T {
    let text = std::fs::read_to_string(common::data("cells/thesis-cell.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    t[name].clone().try_into().unwrap()
}

fn cell() -> CollisionModel {
    section("collision")
}

fn tracker() -> TrackerSetup {
    section("tracker")
}

/// The angle between the SMR's opening and the line to the tracker, degrees, from the TCP
/// frame written out (not through `TrackerSetup`).
fn angle_deg(t: &TrackerSetup, tcp: &trical_core::Frame) -> f64 {
    let d = Vector3::from(t.smr_direction_tool).normalize();
    let open = tcp.r * d;
    let to = (Vector3::from(t.xyz_mm) - tcp.p).normalize();
    open.dot(&to).acos().to_degrees()
}

#[test]
fn validation_poses_face_the_tracker_inside_the_limits_and_above_the_table() {
    let model = common::nominal();
    let (c, t) = (cell(), tracker());
    let o = ValidationOptions {
        count: 500,
        seed: 7,
        ..ValidationOptions::default()
    };
    let p = validation_poses(&model, &c, &t, &o).unwrap();
    assert_eq!(p.poses.len(), 500);
    // The cone of ±30° is 6.7 % of all directions: most draws fail the angle.
    let r = p.rejected;
    assert!(r.smr_angle > 5 * 500, "{r:?}");
    assert_eq!(r.limits, 0);
    let chain = Chain::new(&model);
    let margin = 5f64.to_radians();
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for q in &p.poses {
        for (k, v) in q.iter().enumerate() {
            let l = chain.limits[k];
            assert!(
                *v >= l[0] + margin && *v <= l[1] - margin,
                "q{} = {v}",
                k + 1
            );
        }
        let tcp = chain.tcp(q);
        assert!(angle_deg(&t, &tcp) <= 30.0 + 1e-9);
        // The SMR (19.05 mm) and the clearance above the table.
        assert!(tcp.p.z - 19.05 >= c.table_z_mm + c.clearance_mm);
        lo = lo.inf(&tcp.p);
        hi = hi.sup(&tcp.p);
    }
    // Over the workspace (thesis Fig. 5.3), not one corner of it: the TCPs span more
    // than half a metre in x, y and z.
    let span = hi - lo;
    assert!(span.min() > 500.0, "{lo:?} .. {hi:?}");
    // Deterministic for a seed; another seed, other poses.
    assert_eq!(validation_poses(&model, &c, &t, &o).unwrap(), p);
    let other = validation_poses(&model, &c, &t, &ValidationOptions { seed: 8, ..o }).unwrap();
    assert_ne!(other.poses[0], p.poses[0]);
}

#[test]
fn the_artifact_is_no_obstacle_for_validation() {
    // A cell whose artifact boxes fill the whole workspace: the validation ignores them.
    let model = common::nominal();
    let mut c = cell();
    c.boxes.push(trical_core::collision::BoxSpec {
        name: "everything".into(),
        min_mm: [-5000.0, -5000.0, -58.0],
        max_mm: [5000.0, 5000.0, 5000.0],
        rz_deg: 0.0,
    });
    let o = ValidationOptions {
        count: 50,
        ..ValidationOptions::default()
    };
    let a = validation_poses(&model, &c, &tracker(), &o).unwrap();
    let b = validation_poses(&model, &cell(), &tracker(), &o).unwrap();
    assert_eq!(a, b);
}

#[test]
fn impossible_requests_are_refused_with_reasons() {
    let model = common::nominal();
    let (c, t) = (cell(), tracker());
    for count in [0, 1_000_000_000] {
        let o = ValidationOptions {
            count,
            ..ValidationOptions::default()
        };
        match validation_poses(&model, &c, &t, &o) {
            Err(CoreError::InvalidOption { name, .. }) => assert_eq!(name, "count"),
            other => panic!("{other:?}"),
        }
    }
    // A tracker inside the base column sees nothing: a planning error with the counts.
    let blind = TrackerSetup {
        xyz_mm: [-536.0, -22.0, 0.0],
        acceptance_half_angle_deg: 0.5,
        ..t.clone()
    };
    let o = ValidationOptions {
        count: 10,
        max_tries: 2000,
        ..ValidationOptions::default()
    };
    match validation_poses(&model, &c, &blind, &o) {
        Err(CoreError::Planning { reason }) => {
            assert!(reason.contains("in 2000 random joint sets"), "{reason}");
            assert!(reason.contains("SMR not facing the tracker"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    // Invalid setups and margins are refused before drawing.
    let bad = TrackerSetup {
        acceptance_half_angle_deg: 120.0,
        ..t.clone()
    };
    assert!(matches!(
        validation_poses(&model, &c, &bad, &ValidationOptions::default()),
        Err(CoreError::ModelInvalid { .. })
    ));
    let wide = ValidationOptions {
        limit_margin_deg: 150.0,
        ..ValidationOptions::default()
    };
    match validation_poses(&model, &c, &t, &wide) {
        Err(CoreError::InvalidOption { name, reason }) => {
            assert_eq!(name, "limit_margin_deg");
            assert!(reason.contains("joint 2"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    match tracker_plan(&model, &c, &t, 80, 40, &DetmaxOptions::default()) {
        Err(CoreError::InvalidOption { name, .. }) => assert_eq!(name, "pool"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn tracker_poses_chosen_by_detmax_beat_random_validation_poses_on_o1() {
    let model = common::nominal();
    let (c, t) = (cell(), tracker());
    let d = DetmaxOptions {
        starts: 2,
        seed: 3,
        ..DetmaxOptions::default()
    };
    let plan = tracker_plan(&model, &c, &t, 80, 1000, &d).unwrap();
    assert_eq!(plan.poses.len(), 80);
    assert_eq!(plan.pool_size, 1000);
    assert!(plan.observability.O1 > 0.0);
    let params = model.identified_parameters();
    let chosen = observability_at(&model, &plan.poses, &params).unwrap();
    // 80 random validation poses (another stream), several draws: DETMAX's set is better
    // than every one of them.
    for seed in 0..5 {
        let o = ValidationOptions {
            count: 80,
            seed: 100 + seed,
            ..ValidationOptions::default()
        };
        let random = validation_poses(&model, &c, &t, &o).unwrap();
        let r = observability_at(&model, &random.poses, &params).unwrap();
        assert!(chosen.O1 > r.O1, "DETMAX {} vs random {}", chosen.O1, r.O1);
    }
    // Every chosen pose is a valid validation-like pose.
    let chain = Chain::new(&model);
    for q in &plan.poses {
        assert!(angle_deg(&t, &chain.tcp(q)) <= 30.0 + 1e-9);
    }
    assert_eq!(tracker_plan(&model, &c, &t, 80, 1000, &d).unwrap(), plan);
}
