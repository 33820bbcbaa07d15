//! The robust loss (`trical_core::robust`) against a bad centring: one ball pose logged
//! 0.5 mm off. Least squares spreads that error into the parameters; Huber weights give
//! the pose almost no say and the calibrated model validates close to the clean data's —
//! judged on tracker points of the true robot (independent of the fit), not on the fit's
//! own residuals.

use crate::common;

use trical_core::observation::{ball_observations, point_observations};
use trical_core::robust::{DEFAULT_HUBER_K, identify_robust};
use trical_core::sim::{self, ErrorMagnitudes, Noise};
use trical_core::{Chain, IdentifyOptions, identify};

#[test]
fn a_bad_centring_loses_its_weight_and_the_calibration_validates_as_without_it() {
    let nominal = common::nominal();
    let art = common::thesis_artifact();
    let poses = common::thesis_ball_poses(&nominal, 12);
    let params = nominal.identified_parameters();
    let truth = sim::true_robot(&nominal, &params, &ErrorMagnitudes::default(), 7).unwrap();
    let m =
        sim::ball_measurements_at(&truth, &nominal, &art, &poses, &Noise::default(), 7).unwrap();
    let clean = ball_observations(&art, &m, 0.01).unwrap();
    let mut bad = clean.clone();
    let worst = 17;
    bad[worst].target.x += 0.5;
    let pts = sim::tracker_points(&truth, 300, 10.0, &Noise::NONE, 70).unwrap();
    let val = point_observations(&pts, 1.0).unwrap();
    let error = |cal: &trical_core::RobotModel| {
        let c = Chain::new(cal);
        val.iter()
            .map(|o| (c.tcp(&o.q).p - o.target).norm())
            .sum::<f64>()
            / val.len() as f64
    };
    let opts = IdentifyOptions::default();
    let e_clean = error(&identify(&nominal, &clean, &params, &opts).unwrap().model);
    let e_ls = error(&identify(&nominal, &bad, &params, &opts).unwrap().model);
    let fit = identify_robust(&nominal, &bad, &params, &opts, DEFAULT_HUBER_K).unwrap();
    let e_robust = error(&fit.identification.model);
    assert!(
        e_ls > 1.5 * e_clean,
        "the bad pose must hurt least squares: {e_ls} vs {e_clean}"
    );
    assert!(
        e_robust < 0.5 * (e_ls + e_clean) && e_robust < 1.3 * e_clean,
        "robust {e_robust:.4} mm, least squares {e_ls:.4}, clean {e_clean:.4}"
    );
    eprintln!(
        "validation: clean {e_clean:.4} mm, least squares {e_ls:.4}, robust {e_robust:.4} \
         (outlier weight {:.3}, {} rounds)",
        fit.weights[worst], fit.rounds
    );
    assert!(fit.weights[worst] < 0.1, "{}", fit.weights[worst]);
    let kept = fit.weights.iter().filter(|w| **w > 0.5).count();
    assert!(kept >= bad.len() - 3, "{kept} of {} kept", bad.len());
    // On clean data it changes next to nothing.
    let calm = identify_robust(&nominal, &clean, &params, &opts, DEFAULT_HUBER_K).unwrap();
    assert!((error(&calm.identification.model) - e_clean).abs() < 0.1 * e_clean);
    for k in [f64::NAN, 0.0, -1.0, f64::INFINITY] {
        let e = identify_robust(&nominal, &clean, &params, &opts, k)
            .unwrap_err()
            .to_string();
        assert!(e.contains("robust"), "{k}: {e}");
    }
}
