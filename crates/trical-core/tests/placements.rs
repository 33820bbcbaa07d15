//! Placements of the artifact: ball centres of a moved artifact, its file form and
//! refusals, the collision model moved with it, the turned placements `cell new` and
//! the demo propose, and a plan over several placements. Expected values are closed
//! forms written out here (a turn about z by hand), never the code's own frames.

use crate::common;

use nalgebra::Vector3;
use trical_core::cell_layout::turned_placements;
use trical_core::collision::CollisionModel;
use trical_core::plan::{self, PlanOptions};
use trical_core::{Artifact, Frame, PLACEMENT_ID_STRIDE, Placement};

fn thesis_artifact() -> Artifact {
    Artifact::from_toml_str(
        &std::fs::read_to_string(common::data("artifacts/thesis-4ball.toml")).unwrap(),
    )
    .unwrap()
}

fn thesis_cell() -> CollisionModel {
    let text = std::fs::read_to_string(common::data("cells/thesis-cell.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    t["collision"].clone().try_into().unwrap()
}

/// `p` turned by `deg` about z, then shifted by `t`: written out.
fn turned(p: [f64; 3], deg: f64, t: [f64; 3]) -> [f64; 3] {
    let (s, c) = deg.to_radians().sin_cos();
    [
        c * p[0] - s * p[1] + t[0],
        s * p[0] + c * p[1] + t[1],
        p[2] + t[2],
    ]
}

fn with(placements: &[(&str, [f64; 3], f64)]) -> Artifact {
    let mut a = thesis_artifact();
    a.placements = placements
        .iter()
        .map(|(n, xyz, rz)| Placement {
            name: (*n).into(),
            xyz_mm: *xyz,
            rz_deg: *rz,
        })
        .collect();
    a
}

#[test]
fn placed_balls_are_the_home_balls_turned_and_shifted_with_ids_by_placement() {
    let home = thesis_artifact();
    assert_eq!(
        home.placed_balls(),
        home.balls,
        "no placements: the home balls"
    );
    let a = with(&[
        ("left", [100.0, -50.0, 0.0], 60.0),
        ("right", [0.0, 0.0, 5.0], -90.0),
    ]);
    a.validate().unwrap();
    let placed = a.placed_balls();
    assert_eq!(placed.len(), 12);
    for b in &home.balls {
        for (k, (xyz, rz)) in [
            ([0.0; 3], 0.0),
            ([100.0, -50.0, 0.0], 60.0),
            ([0.0, 0.0, 5.0], -90.0),
        ]
        .into_iter()
        .enumerate()
        {
            let id = k as u32 * PLACEMENT_ID_STRIDE + b.id;
            let want = turned(b.xyz_mm, rz, xyz);
            let got = a.centre(id).unwrap();
            let from_list = placed.iter().find(|p| p.id == id).unwrap().xyz_mm;
            for i in 0..3 {
                assert!(
                    (got[i] - want[i]).abs() < 1e-12,
                    "ball {id}: {got} vs {want:?}"
                );
                assert_eq!(from_list[i], got[i]);
            }
            assert_eq!(Artifact::placement_of(id), (k, b.id));
        }
    }
    assert!(a.centre(3001).is_err(), "placement 3 does not exist");
    assert!(a.centre(1009).is_err(), "ball 9 does not exist");
    assert_eq!(a.placement_name(1), "left");
    assert_eq!(a.placement_index("right").unwrap(), 2);
    assert_eq!(a.placement_index("home").unwrap(), 0);
    assert_eq!(a.placement_index("1").unwrap(), 1);
    let e = a.placement_index("middle").unwrap_err().to_string();
    assert!(
        e.contains("\"middle\"") && e.contains("\"left\"") && e.contains("home"),
        "{e}"
    );
    assert!(a.placement_index("3").is_err());
}

#[test]
fn placements_round_trip_through_toml_and_bad_ones_are_refused_by_field() {
    let a = with(&[("turned +60°", [10.0, 20.0, 0.0], 60.0)]);
    let text = a.to_toml_string();
    assert!(text.contains("[[placements]]"), "{text}");
    assert_eq!(Artifact::from_toml_str(&text).unwrap(), a);
    assert!(!thesis_artifact().to_toml_string().contains("placements"));

    let refused = |a: &Artifact, field: &str, why: &str| {
        let e = a.validate().unwrap_err().to_string();
        assert!(e.contains(field) && e.contains(why), "{field}/{why}: {e}");
    };
    refused(
        &with(&[("x", [0.0; 3], f64::NAN)]),
        "placements[0].rz_deg",
        "",
    );
    refused(&with(&[("x", [0.0; 3], 181.0)]), "placements[0].rz_deg", "");
    refused(
        &with(&[("x", [1e308, 0.0, 0.0], 0.0)]),
        "placements[0].xyz_mm",
        "",
    );
    refused(
        &with(&[(" ", [0.0; 3], 10.0)]),
        "placements[0].name",
        "empty",
    );
    refused(
        &with(&[("x", [0.0; 3], 10.0), ("x", [0.0; 3], 20.0)]),
        "placements[1].name",
        "twice",
    );
    let mut no_nests = with(&[("x", [0.0; 3], 10.0)]);
    no_nests.nests_xyz_mm = None;
    refused(&no_nests, "artifact.placements", "nests");
    let mut big_id = with(&[("x", [0.0; 3], 10.0)]);
    big_id.balls[2].id = 1003;
    refused(&big_id, "balls[2].id", "1000");
    let many: Vec<(String, [f64; 3], f64)> = (0..17)
        .map(|k| (format!("p{k}"), [0.0; 3], k as f64))
        .collect();
    let many: Vec<(&str, [f64; 3], f64)> =
        many.iter().map(|(n, x, r)| (n.as_str(), *x, *r)).collect();
    refused(&with(&many), "artifact.placements", "at most 16");
}

#[test]
fn the_collision_model_moves_and_turns_with_the_artifact() {
    let cell = thesis_cell();
    assert!(!cell.boxes.is_empty() && cell.capsules.iter().any(|c| c.frame == -1));
    let (xyz, rz) = ([120.0, -40.0, 0.0], 35.0_f64);
    let placement = |xyz_mm: [f64; 3], rz_deg: f64| Placement {
        name: "moved".into(),
        xyz_mm,
        rz_deg,
    };
    let moved = cell.with_artifact_moved(&placement(xyz, rz));
    moved.validate().unwrap();
    assert_eq!(moved.table_z_mm, cell.table_z_mm);
    for (c, m) in cell.capsules.iter().zip(&moved.capsules) {
        if c.frame == -1 {
            for (a, b) in [(c.from_mm, m.from_mm), (c.to_mm, m.to_mm)] {
                let want = turned(a, rz, xyz);
                assert!((0..3).all(|i| (b[i] - want[i]).abs() < 1e-9), "{}", c.name);
            }
        } else {
            assert_eq!(c, m, "robot capsules stay");
        }
    }
    // A point just inside a block, and one just outside it (1 mm beyond a face), turned
    // with the artifact: still inside, still outside the moved block.
    for (b, m) in cell.boxes.iter().zip(&moved.boxes) {
        assert_eq!(m.rz_deg, rz);
        let c = [0, 1, 2].map(|i| (b.min_mm[i] + b.max_mm[i]) / 2.0);
        let inside = [b.max_mm[0] - 1.0, b.max_mm[1] - 1.0, c[2]];
        let outside = [b.max_mm[0] + 1.0, c[1], c[2]];
        let hit = |p: [f64; 3]| {
            let w = Vector3::from(turned(p, rz, xyz));
            m.hit_by(&w, &w, 0.0)
        };
        assert!(hit(inside), "{}", b.name);
        assert!(!hit(outside), "{}", b.name);
    }
    // Turns accumulate into (-180, 180].
    let twice = moved.with_artifact_moved(&placement([0.0; 3], 170.0));
    assert!(
        twice
            .boxes
            .iter()
            .all(|b| (b.rz_deg - (-155.0)).abs() < 1e-9)
    );
}

#[test]
fn turned_placements_turn_the_artifact_about_axis_1_alternating_and_widening() {
    let base = Frame::new(
        trical_core::frame::rot_z(0.3),
        Vector3::new(-450.0, 30.0, -300.0),
    );
    let p = turned_placements(&base, 3, 60.0).unwrap();
    let angles: Vec<f64> = p.iter().map(|p| p.rz_deg).collect();
    assert_eq!(angles, vec![30.0, -30.0, 60.0]);
    // Every placement keeps axis 1's vertical where it is: a point on it does not move.
    let axis = [-450.0, 30.0, 77.0];
    for q in &p {
        let moved = turned(axis, q.rz_deg, q.xyz_mm);
        assert!(
            (0..3).all(|i| (moved[i] - axis[i]).abs() < 1e-9),
            "{}",
            q.name
        );
        assert!(q.name.contains("about axis 1"));
    }
    assert_eq!(turned_placements(&base, 1, 45.0).unwrap()[0].rz_deg, 45.0);
    assert!(turned_placements(&base, 0, 45.0).unwrap().is_empty());
    assert!(turned_placements(&base, 9, 45.0).is_err());
    assert!(turned_placements(&base, 2, f64::NAN).is_err());
    assert!(turned_placements(&base, 2, 0.0).is_err());
}

#[test]
fn a_plan_over_placements_visits_each_in_turn_with_its_quota_and_clears_the_moved_artifact() {
    let model = trical_core::RobotModel::from_toml_str(
        &std::fs::read_to_string(common::data("robots/kr6-r700-sixx.toml")).unwrap(),
    )
    .unwrap();
    let base = model.base.frame();
    let mut a = thesis_artifact();
    a.placements = turned_placements(&base, 2, 40.0).unwrap();
    a.validate().unwrap();
    let cell = thesis_cell();
    let o = PlanOptions {
        pool_orientations: 800,
        per_ball: 3,
        ..PlanOptions::default()
    };
    let p = plan::plan(&model, &a, &cell, &o, &mut |_, _, _| {}).unwrap();
    assert_eq!(p.poses.len(), 3 * 12);
    let placements: Vec<usize> = p
        .poses
        .iter()
        .map(|(id, _)| Artifact::placement_of(*id).0)
        .collect();
    assert!(
        placements.windows(2).all(|w| w[0] <= w[1]),
        "{placements:?}"
    );
    for ball in a.placed_balls() {
        assert_eq!(p.poses.iter().filter(|(id, _)| *id == ball.id).count(), 3);
    }
    // Each pose clears the artifact where its placement puts it, and reaches its ball.
    let chain = trical_core::Chain::new(&model);
    let mut ws = trical_core::Workspace::new();
    let mut cws = trical_core::collision::CollisionWorkspace::default();
    for (id, c) in &p.poses {
        let k = Artifact::placement_of(*id).0;
        let here = &cell.per_placement(&a)[k];
        chain.fk(&c.probe, &mut ws);
        assert!(here.check(&ws.frames, &mut cws).is_none(), "ball {id}");
        let tcp = chain.tcp(&c.probe).p;
        assert!((tcp - a.centre(*id).unwrap()).norm() < 1e-6, "ball {id}");
    }
}
