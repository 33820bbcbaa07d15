//! The computed identifiable parameter set (`trical_core::identifiable`).
//!
//! Independent references: the parameter count of position-only calibration of a 6R arm,
//! 4R + 2P + 6 − 3 = 27 (Everett, Driels & Mooring 1987; Zhuang, Roth & Hamano 1992),
//! plus one compliance per gravity-loaded joint; the thesis' hand-picked list
//! (`THESIS_IDENTIFIED`); dependency coefficients from the geometry in closed form; and
//! the rank of a Jacobian built by finite differences of the forward kinematics, decided
//! by nalgebra's SVD (not the module's Gram–Schmidt).

use std::collections::BTreeSet;

use nalgebra::DMatrix;
use trical_core::identifiable::{
    DropReason, IdentifiableOptions, IdentifiableSet, MeasurementKind, identifiable_parameters,
    preference_order, random_poses, scaled_jacobian,
};
use trical_core::params::{NAMES, THESIS_IDENTIFIED};
use trical_core::{Chain, CoreError, FrameSpec, Gravity, Joint, ParamId, ParamKind, Payload};
use trical_core::{RobotModel, model::Identify};

fn kr6() -> RobotModel {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/robots/kr6-r700-sixx.toml"
    );
    RobotModel::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A UR5e-like arm written by hand in MDH: axes 2, 3, 4 parallel (α = 0 between them),
/// axis 1 vertical and parallel to the base z; rough link masses and a payload off the
/// flange axis, so that gravity loads joints 2..6.
fn ur_like() -> RobotModel {
    let alpha = [0.0, 90.0, 0.0, 0.0, 90.0, -90.0];
    let a = [0.0, 0.0, -425.0, -392.2, 0.0, 0.0];
    let d = [162.5, 0.0, 0.0, 133.3, 99.7, 99.6];
    let mass = [3.7, 8.4, 2.3, 1.2, 1.2, 0.25];
    let com = [
        [0.0, -25.0, 0.0],
        [212.5, 0.0, 113.0],
        [196.0, 0.0, 26.5],
        [0.0, -18.0, 0.0],
        [0.0, 18.0, 0.0],
        [0.0, 0.0, -10.0],
    ];
    let joints = std::array::from_fn(|i| Joint {
        alpha_deg: alpha[i],
        a_mm: a[i],
        beta_deg: 0.0,
        theta_offset_deg: 0.0,
        d_mm: d[i],
        compliance_deg_per_nm: 0.0,
        harmonics_deg: [0.0; 4],
        limits_deg: [-360.0, 360.0],
        mass_kg: mass[i],
        com_mm: com[i],
        max_speed_deg_s: None,
    });
    RobotModel {
        name: "UR-like".into(),
        joints,
        base: FrameSpec {
            xyz_mm: [400.0, -200.0, 50.0],
            zyx_deg: [10.0, 0.0, 0.0],
        },
        tool: FrameSpec {
            xyz_mm: [25.0, 10.0, 150.0],
            zyx_deg: [0.0, 0.0, 0.0],
        },
        payload: Payload {
            mass_kg: 2.0,
            com_mm: [20.0, 0.0, 60.0],
        },
        gravity: Gravity::default(),
        identify: None,
    }
}

fn set_of(names: &[&str]) -> BTreeSet<ParamId> {
    names.iter().map(|n| ParamId::parse(n).unwrap()).collect()
}

fn kept_set(s: &IdentifiableSet) -> BTreeSet<ParamId> {
    s.kept.iter().copied().collect()
}

fn compute(model: &RobotModel, kind: MeasurementKind) -> IdentifiableSet {
    identifiable_parameters(model, kind, &IdentifiableOptions::default()).unwrap()
}

fn dependency_of(s: &IdentifiableSet, name: &str) -> Vec<(String, f64)> {
    let d = s
        .dropped
        .iter()
        .find(|d| d.param.name() == name)
        .unwrap_or_else(|| panic!("{name} is not dropped"));
    match &d.reason {
        DropReason::Dependent { on } => on
            .iter()
            .map(|x| (x.param.name().to_string(), x.coefficient))
            .collect(),
        other => panic!("{name}: expected a dependency, got {other:?}"),
    }
}

fn is_unseen(s: &IdentifiableSet, name: &str) -> bool {
    s.dropped
        .iter()
        .any(|d| d.param.name() == name && d.reason == DropReason::Unseen)
}

/// Ratio of the smallest to the largest singular value (nalgebra's SVD) of `j` with every
/// column normalised to unit length (the ratio is then independent of units and scales).
fn rank_ratio(j: &DMatrix<f64>) -> f64 {
    let mut n = j.clone();
    for mut c in n.column_iter_mut() {
        let norm = c.norm();
        if norm > 0.0 {
            c /= norm;
        }
    }
    let s = n.singular_values();
    s.min() / s.max()
}

fn count_kind(s: &IdentifiableSet, f: impl Fn(ParamKind) -> bool) -> usize {
    s.kept.iter().filter(|p| f(p.kind())).count()
}

fn is_compliance(k: ParamKind) -> bool {
    matches!(k, ParamKind::C(_))
}

#[test]
fn kr6_set_is_the_thesis_31_plus_tool_x() {
    let s = compute(&kr6(), MeasurementKind::Balls);
    // 27 geometric (4·6 + 6 − 3) + 5 gravity-loaded compliances (c2..c6).
    assert_eq!(count_kind(&s, |k| !is_compliance(k)), 27);
    assert_eq!(count_kind(&s, is_compliance), 5);
    let mut expected = set_of(&THESIS_IDENTIFIED);
    expected.insert(ParamId::parse("tool_x").unwrap());
    assert_eq!(kept_set(&s), expected);
    // Canonical (NAMES) order.
    let idx: Vec<usize> = s.kept.iter().map(|p| p.index()).collect();
    assert!(idx.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(s.names()[0], NAMES[idx[0]]);
}

#[test]
fn kr6_with_the_tool_known_is_exactly_the_thesis_31() {
    let tool: Vec<ParamId> = ParamId::all()
        .filter(|p| matches!(p.kind(), ParamKind::Tool(_)))
        .collect();
    let opts = IdentifiableOptions {
        exclude: tool.clone(),
        ..IdentifiableOptions::default()
    };
    let s = identifiable_parameters(&kr6(), MeasurementKind::Balls, &opts).unwrap();
    assert_eq!(kept_set(&s), set_of(&THESIS_IDENTIFIED));
    for p in tool {
        assert!(
            s.dropped
                .iter()
                .any(|d| d.param == p && d.reason == DropReason::Excluded)
        );
    }
}

#[test]
fn kr6_drop_reasons_match_the_geometry() {
    let m = kr6();
    let s = compute(&m, MeasurementKind::Balls);
    let close = |deps: Vec<(String, f64)>, name: &str, coef: f64| {
        assert_eq!(deps.len(), 1, "{name}: {deps:?}");
        assert_eq!(deps[0].0, name);
        assert!(
            (deps[0].1 - coef).abs() < 1e-6,
            "{name}: {deps:?} vs {coef}"
        );
    };
    // Axes 2 and 3 are parallel (α2 = 0): d2 and d3 translate along the same direction.
    close(dependency_of(&s, "d2"), "d3", 1.0);
    // α0 = 180°: z1 = −z0 on the same line as the base's z, so d1 = −base_z, θ1 = −base_α.
    close(dependency_of(&s, "d1"), "base_z", -1.0);
    close(dependency_of(&s, "theta1"), "base_alpha", -1.0);
    // The tool's z is d6's direction; its y, at the TCP 30 mm off axis 6 along x6, is the
    // tangential motion of θ6: 1 mm of tool_y = 1/(30 mm · π/180) degrees of θ6.
    close(dependency_of(&s, "tool_z"), "d6", 1.0);
    let r = m.tool.xyz_mm[0];
    close(
        dependency_of(&s, "tool_y"),
        "theta6",
        180.0 / (std::f64::consts::PI * r),
    );
    // Position measurements do not see the tool's orientation; axis 1 carries no torque.
    for n in ["tool_alpha", "tool_beta", "tool_gamma", "c1"] {
        assert!(is_unseen(&s, n), "{n} should be unseen");
    }
    // Every candidate is either kept or dropped, once.
    assert_eq!(s.kept.len() + s.dropped.len(), s.candidates.len());
    // Only β2 and β0 (α0 = 180°, α2 = 0°) are candidates among the β's.
    let betas: BTreeSet<ParamId> = s
        .candidates
        .iter()
        .copied()
        .filter(|p| matches!(p.kind(), ParamKind::Beta(_)))
        .collect();
    assert_eq!(betas, set_of(&["beta0", "beta2"]));
    for d in &s.dropped {
        assert!(!d.explain().is_empty());
    }
}

#[test]
fn balls_and_points_give_the_same_set() {
    let m = kr6();
    let b = compute(&m, MeasurementKind::Balls);
    let p = compute(&m, MeasurementKind::Points);
    assert_eq!(b.kept, p.kept);
    assert_eq!(
        b.dropped.iter().map(|d| d.param).collect::<Vec<_>>(),
        p.dropped.iter().map(|d| d.param).collect::<Vec<_>>()
    );
}

#[test]
fn set_does_not_depend_on_seed_or_pose_count() {
    let m = kr6();
    let base = compute(&m, MeasurementKind::Balls);
    for (poses, seed) in [(60, 7), (400, 12345)] {
        let opts = IdentifiableOptions {
            poses,
            seed,
            ..IdentifiableOptions::default()
        };
        let s = identifiable_parameters(&m, MeasurementKind::Balls, &opts).unwrap();
        assert_eq!(s.kept, base.kept, "poses {poses} seed {seed}");
    }
}

/// The kept scaled Jacobian has full column rank by nalgebra's SVD, and adding back any
/// dropped parameter makes it rank-deficient.
fn check_rank_by_svd(model: &RobotModel) {
    let opts = IdentifiableOptions::default();
    let s = identifiable_parameters(model, MeasurementKind::Balls, &opts).unwrap();
    assert!(s.condition_number < 1e4, "cond {}", s.condition_number);
    let kept = scaled_jacobian(model, MeasurementKind::Balls, &opts, &s.kept).unwrap();
    let full = rank_ratio(&kept);
    assert!(full > 1e-4, "kept set not of full rank: {full:e}");
    for d in &s.dropped {
        let mut cols = s.kept.clone();
        cols.push(d.param);
        let j = scaled_jacobian(model, MeasurementKind::Balls, &opts, &cols).unwrap();
        let r = rank_ratio(&j);
        // A column at rounding level (c1: τ1 ≈ 1e-16 N·m) is a zero column.
        let largest = j.column_iter().map(|c| c.norm()).fold(0.0, f64::max);
        let zero = j.column(cols.len() - 1).norm() <= 1e-12 * largest;
        assert!(
            zero || r < 1e-10,
            "{} added back: σmin/σmax = {r:e}",
            d.param
        );
    }
}

#[test]
fn kr6_kept_is_full_rank_and_every_drop_deficient_by_svd() {
    check_rank_by_svd(&kr6());
}

/// The Jacobian of the TCP position by central finite differences of the forward
/// kinematics (outside units), independent of `jacobian.rs`.
fn finite_difference_jacobian(model: &RobotModel, params: &[ParamId], n: usize) -> DMatrix<f64> {
    let poses = random_poses(model, n, 99);
    let mut j = DMatrix::zeros(3 * n, params.len());
    for (c, &p) in params.iter().enumerate() {
        let h = match p.kind() {
            ParamKind::C(_) => 1e-5,
            _ if p.unit() == trical_core::Unit::Mm => 1e-3,
            _ => 1e-4,
        };
        let v = model.param(p);
        let mut plus = model.clone();
        plus.set_param(p, v + h).unwrap();
        let mut minus = model.clone();
        minus.set_param(p, v - h).unwrap();
        let (cp, cm) = (Chain::new(&plus), Chain::new(&minus));
        for (k, q) in poses.iter().enumerate() {
            let d = (cp.tcp(q).p - cm.tcp(q).p) / (2.0 * h);
            for a in 0..3 {
                j[(3 * k + a, c)] = d[a];
            }
        }
    }
    j
}

#[test]
fn kr6_rank_agrees_with_a_finite_difference_jacobian() {
    let m = kr6();
    let s = compute(&m, MeasurementKind::Points);
    let kept = finite_difference_jacobian(&m, &s.kept, 50);
    assert!(rank_ratio(&kept) > 1e-4, "{:e}", rank_ratio(&kept));
    for d in &s.dropped {
        let mut cols = s.kept.clone();
        cols.push(d.param);
        let j = finite_difference_jacobian(&m, &cols, 50);
        let zero = j.column(cols.len() - 1).norm() < 1e-9;
        let r = rank_ratio(&j);
        assert!(zero || r < 1e-7, "{}: {r:e}", d.param);
    }
}

#[test]
fn ur_like_with_three_parallel_axes_has_27_geometric_plus_5_compliances() {
    let m = ur_like();
    let s = compute(&m, MeasurementKind::Balls);
    assert_eq!(count_kind(&s, |k| !is_compliance(k)), 27, "{:?}", s.names());
    assert_eq!(
        s.kept
            .iter()
            .filter(|p| is_compliance(p.kind()))
            .copied()
            .collect::<BTreeSet<_>>(),
        set_of(&["c2", "c3", "c4", "c5", "c6"])
    );
    // β candidates exactly on the parallel pairs (base–1, 2–3, 3–4), and kept on 2–3, 3–4.
    let betas: BTreeSet<ParamId> = s
        .candidates
        .iter()
        .copied()
        .filter(|p| matches!(p.kind(), ParamKind::Beta(_)))
        .collect();
    assert_eq!(betas, set_of(&["beta0", "beta2", "beta3"]));
    let kept = kept_set(&s);
    assert!(kept.contains(&ParamId::parse("beta2").unwrap()));
    assert!(kept.contains(&ParamId::parse("beta3").unwrap()));
    // Three parallel axes: only the last of d2, d3, d4 survives.
    assert!(kept.contains(&ParamId::parse("d4").unwrap()));
    for n in ["d2", "d3"] {
        let deps = dependency_of(&s, n);
        assert_eq!(deps.len(), 1, "{n}: {deps:?}");
        assert_eq!(deps[0].0, "d4");
        assert!((deps[0].1 - 1.0).abs() < 1e-6);
    }
    assert!(is_unseen(&s, "c1"));
    check_rank_by_svd(&m);
}

#[test]
fn without_link_masses_no_compliance_is_identified() {
    // No link masses: the torques miss the arm's weight, so no compliance is a candidate
    // — with the payload too (its torque alone would let c·τ absorb that weight).
    for payload in [0.0, 6.0] {
        let mut m = kr6();
        for j in &mut m.joints {
            j.mass_kg = 0.0;
        }
        m.payload.mass_kg = payload;
        let s = compute(&m, MeasurementKind::Balls);
        for n in ["c1", "c2", "c3", "c4", "c5", "c6"] {
            let d = s.dropped.iter().find(|d| d.param.name() == n).unwrap();
            assert_eq!(d.reason, DropReason::NoLinkMasses, "{n}");
            assert!(d.explain().contains("no link masses"));
        }
        assert_eq!(s.kept.len(), 27, "payload {payload}");
    }
}

#[test]
fn preference_order_puts_base_first_and_later_d_first() {
    let order = preference_order(&kr6(), &[]);
    let pos = |n: &str| {
        order
            .iter()
            .position(|p| p.name() == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    assert_eq!(pos("base_x"), 0);
    assert!(pos("base_alpha") < pos("theta1"));
    assert!(pos("d3") < pos("d2"));
    assert!(pos("d6") < pos("tool_z") && pos("theta6") < pos("tool_y"));
    assert!(!order.iter().any(|p| p.name() == "beta1"));
}

#[test]
fn bad_input_errors_cleanly() {
    let mut m = kr6();
    m.joints[2].a_mm = f64::NAN;
    let e = identifiable_parameters(&m, MeasurementKind::Balls, &IdentifiableOptions::default())
        .unwrap_err();
    assert!(matches!(e, CoreError::ModelInvalid { .. }), "{e}");
    assert!(e.to_string().contains("joints[3].a_mm"), "{e}");

    let m = kr6();
    let zero = IdentifiableOptions {
        poses: 0,
        ..IdentifiableOptions::default()
    };
    let e = identifiable_parameters(&m, MeasurementKind::Balls, &zero).unwrap_err();
    assert!(matches!(e, CoreError::InvalidOption { .. }), "{e}");

    let few = IdentifiableOptions {
        poses: 5,
        ..IdentifiableOptions::default()
    };
    let e = identifiable_parameters(&m, MeasurementKind::Balls, &few).unwrap_err();
    assert!(matches!(e, CoreError::TooFewMeasurements { .. }), "{e}");

    for tolerance in [0.0, 1.0, f64::NAN, -1e-6] {
        let o = IdentifiableOptions {
            tolerance,
            ..IdentifiableOptions::default()
        };
        let e = identifiable_parameters(&m, MeasurementKind::Points, &o).unwrap_err();
        assert!(matches!(e, CoreError::InvalidOption { .. }), "{e}");
    }
}

#[test]
fn written_set_survives_load_save_load() {
    let m = kr6();
    let s = compute(&m, MeasurementKind::Balls);
    let with = s.apply_to(&m);
    assert_eq!(
        with.identify,
        Some(Identify {
            parameters: s.names()
        })
    );
    let text = with.to_toml_string();
    assert!(text.contains("[identify]"), "{text}");
    let back = RobotModel::from_toml_str(&text).unwrap();
    assert_eq!(back, with);
    assert_eq!(back.identified_parameters(), s.kept);
    let again = RobotModel::from_toml_str(&back.to_toml_string()).unwrap();
    assert_eq!(again, with);
}

#[test]
fn nearly_parallel_axes_keep_beta_and_the_count() {
    // α2 = 0.5°: inside the β threshold (PARALLEL_AXES_DEG = 1°), β2 is kept and d2 still
    // dropped; α2 = 2°: outside it, the MDH common normal is defined, d2 is kept and β2 is
    // not a candidate. Either way the geometric count is 27.
    for (alpha, beta_kept) in [(0.5, true), (2.0, false)] {
        let mut m = kr6();
        m.joints[2].alpha_deg = alpha;
        let s = compute(&m, MeasurementKind::Balls);
        let kept = kept_set(&s);
        let beta2 = ParamId::parse("beta2").unwrap();
        let d2 = ParamId::parse("d2").unwrap();
        assert_eq!(count_kind(&s, |k| !is_compliance(k)), 27, "α2 = {alpha}");
        assert_eq!(kept.contains(&beta2), beta_kept, "α2 = {alpha}");
        assert_eq!(s.candidates.contains(&beta2), beta_kept, "α2 = {alpha}");
        assert_eq!(kept.contains(&d2), !beta_kept, "α2 = {alpha}");
    }
}
