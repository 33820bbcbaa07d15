//! The thesis protocol on the simulated thesis cell (`trical_io::thesis`) against the
//! thesis' published tables (`data/reference/thesis-tables.toml`, re-typed from the
//! thesis): the laser-tracker row the error model was fitted on, for seeds the fit never
//! saw, and the accuracy prediction against what the simulated campaigns then achieve.

use trical_io::thesis::{ThesisCell, ThesisOptions, ThesisTexts, run, tracker_protocol};

fn data(rel: &str) -> String {
    std::fs::read_to_string(format!("{}/../../data/{rel}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn cell() -> ThesisCell {
    let (nominal, truth, artifact, c, errors) = (
        data("robots/kr6-r700-sixx.toml"),
        data("robots/kr6-r700-sixx-thesis.toml"),
        data("artifacts/thesis-4ball.toml"),
        data("cells/thesis-cell.toml"),
        data("sim/thesis-errors.toml"),
    );
    ThesisCell::from_texts(&ThesisTexts {
        nominal: &nominal,
        truth: &truth,
        artifact: &artifact,
        cell: &c,
        errors: &errors,
    })
    .unwrap()
}

/// Table 5.3's row `name` (mean, max, std), mm.
fn thesis_row(name: &str) -> (f64, f64, f64) {
    let t: toml::Table = toml::from_str(&data("reference/thesis-tables.toml")).unwrap();
    let r = &t["results"][name];
    let f = |k: &str| r[k].as_float().unwrap();
    (f("mean"), f("max"), f("std"))
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn the_tracker_protocol_lands_on_table_5_3_for_seeds_the_fit_never_saw() {
    let c = cell();
    let fit = c.errors.fit.clone().unwrap();
    let seeds = [101u64, 102, 103, 104];
    assert!(seeds.iter().all(|s| !fit.seeds.contains(s)));
    let means: Vec<f64> = seeds
        .iter()
        .map(|&seed| {
            let r = tracker_protocol(
                &c,
                &ThesisOptions {
                    seed,
                    ..ThesisOptions::default()
                },
            )
            .unwrap();
            assert_eq!(r.tracker.n, 500);
            // The calibration removes most of the nominal error.
            assert!(r.tracker.mean < 0.2 * r.nominal.mean, "{r:?}");
            r.tracker.mean
        })
        .collect();
    let (target, _, _) = thesis_row("laser_tracker");
    let m = mean(&means);
    assert!(
        (m - target).abs() <= 0.15 * target,
        "tracker mean over held-out seeds {m:.4} mm ({means:?}) vs Table 5.3 {target}"
    );
}

#[test]
fn the_prediction_from_the_plan_agrees_with_the_simulated_trical_campaigns() {
    // The independent check is the whole simulated campaign: centring on the cell with
    // every error of the model, the nonlinear identification, a tracker registered
    // through the nests. The prediction is linearised and made before measuring.
    let c = cell();
    let (mut predicted, mut achieved, mut inside) = (Vec::new(), Vec::new(), 0);
    for seed in [11u64, 12, 13, 14] {
        let out = tempfile::tempdir().unwrap();
        let r = run(
            &c,
            &ThesisOptions {
                seed,
                ..ThesisOptions::default()
            },
            out.path(),
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(r.measurements.len(), 80);
        assert!(out.path().join("calibrated.toml").exists());
        let p = &r.predicted;
        assert!(p.band.mean_lo <= p.mean_mm && p.mean_mm <= p.band.mean_hi);
        if (p.band.mean_lo..=p.band.mean_hi).contains(&r.trical_stats.mean) {
            inside += 1;
        }
        predicted.push(p.mean_mm);
        achieved.push(r.trical_stats.mean);
    }
    let (p, a) = (mean(&predicted), mean(&achieved));
    assert!(
        (p - a).abs() <= 0.25 * a,
        "predicted {p:.4} ({predicted:?}) vs achieved {a:.4} ({achieved:?})"
    );
    assert!(
        inside >= 3,
        "{inside} of 4 achieved means inside the 5–95 % band"
    );
}

#[test]
fn tricals_protocol_matches_the_tracker_in_less_cell_time_than_the_thesis_protocol() {
    // Issue 15, on seeds the protocol's levers were never looked at with (BENCHMARKS.md
    // uses 1..5). Independent references: the thesis' tracker protocol on the same robot
    // and the same validation poses, and the thesis' TriCal protocol on the same seed.
    let c = cell();
    let (mut ratios, mut predicted, mut achieved) = (Vec::new(), Vec::new(), Vec::new());
    for seed in [21u64, 22] {
        let at = |o: ThesisOptions| {
            let out = tempfile::tempdir().unwrap();
            run(&c, &o, out.path(), &mut |_| {}).unwrap()
        };
        let thesis = at(ThesisOptions {
            seed,
            ..ThesisOptions::default()
        });
        let trical = at(ThesisOptions::trical(seed));
        // The thesis' auto-centring "lasts 30 seconds on the average" (§2.5): the
        // simulated cell's time of a centring cycle reproduces it.
        let cycle = trical_core::sim::physics::PhysicsOptions::default();
        let centring_s = thesis.centering_moves as f64 * (cycle.centring_cycle_s + cycle.settle_s)
            / thesis.measurements.len() as f64;
        assert!(
            (centring_s - 30.0).abs() < 3.0,
            "seed {seed}: {centring_s:.1} s of centring a pose"
        );
        assert!(
            trical.measurements.len() > thesis.measurements.len(),
            "seed {seed}: the saved time buys more poses"
        );
        assert!(
            trical.cell_time_s <= thesis.cell_time_s,
            "seed {seed}: {} s vs the thesis protocol's {} s",
            trical.cell_time_s,
            thesis.cell_time_s
        );
        // The same validation poses score both (measured on each run's robot state).
        assert!(
            trical.tracker.validation.poses == thesis.tracker.validation.poses,
            "seed {seed}: the validation poses differ"
        );
        let sel = trical.selection.as_ref().unwrap();
        assert!(!sel.accepted().is_empty(), "seed {seed}: {sel:?}");
        assert!(thesis.selection.is_none());
        assert!(
            trical.trical_stats.mean < 0.75 * thesis.trical_stats.mean,
            "seed {seed}: trical {:.4} vs thesis protocol {:.4}",
            trical.trical_stats.mean,
            thesis.trical_stats.mean
        );
        ratios.push(trical.trical_stats.mean / trical.tracker.tracker.mean);
        predicted.push(trical.predicted.mean_mm);
        achieved.push(trical.trical_stats.mean);
    }
    assert!(
        ratios.iter().all(|r| *r <= 1.1),
        "TriCal/tracker {ratios:?}"
    );
    let (p, a) = (mean(&predicted), mean(&achieved));
    assert!(
        (p - a).abs() <= 0.25 * a,
        "predicted {p:.4} ({predicted:?}) vs achieved {a:.4} ({achieved:?})"
    );
}

#[test]
fn tricals_protocol_is_within_1_1_of_the_tracker_where_one_placement_was_not() {
    // Issue 15's bound, on the held-out seed where a one-placement protocol is worst (40:
    // 1.27×, BENCHMARKS.md) and on seed 4 (1.14×). trical's protocol turns the artifact
    // ±30° about axis 1 and plans as many poses as the thesis protocol's 40 min hold
    // (7 per ball of each of the 3 placements, 84 poses).
    let c = cell();
    for seed in [40u64, 4] {
        let out = tempfile::tempdir().unwrap();
        let o = ThesisOptions::trical(seed);
        let r = run(&c, &o, out.path(), &mut |_| {}).unwrap();
        assert_eq!(r.measurements.len(), 84);
        let budget = o.budget_s.unwrap();
        assert!(r.cell_time_s <= budget, "seed {seed}: {} s", r.cell_time_s);
        let on = |k: usize| {
            r.measurements
                .iter()
                .filter(|m| trical_core::Artifact::placement_of(m.ball).0 == k)
                .count()
        };
        assert_eq!((on(0), on(1), on(2)), (28, 28, 28));
        assert!(r.cell_time_s > 2.0 * trical_io::thesis::PLACEMENT_MOVE_S);
        let ratio = r.trical_stats.mean / r.tracker.tracker.mean;
        assert!(ratio <= 1.1, "seed {seed}: TriCal/tracker {ratio:.3}");
    }
}

#[test]
fn a_cell_without_tracker_or_nests_is_refused_by_name() {
    let mut text = data("cells/thesis-cell.toml");
    let start = text.find("[tracker]").unwrap();
    let end = text[start..].find("[collision]").unwrap() + start;
    text.replace_range(start..end, "");
    let (nominal, truth, artifact, errors) = (
        data("robots/kr6-r700-sixx.toml"),
        data("robots/kr6-r700-sixx-thesis.toml"),
        data("artifacts/thesis-4ball.toml"),
        data("sim/thesis-errors.toml"),
    );
    let t = ThesisTexts {
        nominal: &nominal,
        truth: &truth,
        artifact: &artifact,
        cell: &text,
        errors: &errors,
    };
    let e = ThesisCell::from_texts(&t).unwrap_err().to_string();
    assert!(e.contains("[tracker]"), "{e}");
    let bad_errors = errors.replace("nest_um = 5.0", "nest_um = nan");
    let e = ThesisCell::from_texts(&ThesisTexts {
        errors: &bad_errors,
        cell: &data("cells/thesis-cell.toml"),
        ..t
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("measurement.nest_um"), "{e}");
    let mut no_nests = cell();
    no_nests.tracker.nests_xyz_mm = None;
    no_nests.artifact.nests_xyz_mm = None;
    let e = tracker_protocol(&no_nests, &ThesisOptions::default()).unwrap_err();
    assert!(e.to_string().contains("nests"), "{e}");
}
