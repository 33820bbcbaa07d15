//! Approach correction during a campaign: the probe's targets moved by what the poses
//! measured so far say about the nominal model's error, so that a robot whose nominal
//! model is off by more than the probe's capture (a few mm: the indicators' flat tips
//! are 11.5 mm across) still finds every ball.
//!
//! A recorded pose says where the nominal model puts the TCP when the probe really is on
//! the ball: `predicted = FK_nominal(q) · r` against the ball's centre `c`. Their
//! difference `e = predicted − c` is the model's error there; a later target on a ball
//! is aimed at `c + e` so that the real probe lands on `c`. The error is estimated:
//! - on a ball with recorded poses: the mean `e` of that ball's poses (the same
//!   position, a nearby arm configuration: the base, link-length and offset errors
//!   alike);
//! - on a ball not yet visited: from a rigid fit of every recorded `(predicted, c)` pair
//!   once they span three balls not in a line (a base error is a rigid motion), else the
//!   mean `e` over all poses, else none;
//! - at any pose, once enough poses are recorded ([`ApproachCorrection::record_at`]: three
//!   equations a pose, at least two for each identified parameter): from a linearised fit
//!   of the model's identifiable parameters to every recorded `e`, `e ≈ J(q) x` (columns
//!   at unit RMS, a small ridge), evaluated at the new pose. Why: on a large arm the error
//!   at one ball changes by several mm with the arm's configuration (a KR210 with a probe
//!   on an extension: the error at one ball spanned 7 mm, and the per-ball mean missed by
//!   up to 4 mm, past the indicator tip's capture).
//!
//! Nothing here touches what is recorded: the rows keep the joints the controller
//! reports and the readings the indicators give; only where the arm is sent changes.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use crate::chain::{Chain, Joints, Workspace};
use crate::error::{CoreError, Result};
use crate::frame::Frame;
use crate::identify::Normal;
use crate::jacobian::JacobianWorkspace;
use crate::params::ParamId;

/// Default largest correction, mm: beyond it the nominal model is not the robot's (a
/// wrong model file, a moved base), and the campaign stops rather than chase it.
pub const DEFAULT_MAX_CORRECTION_MM: f64 = 15.0;

/// The error estimates of one campaign.
#[derive(Debug, Clone, Default)]
pub struct ApproachCorrection {
    /// Per ball: sum of `e` and the count.
    per_ball: BTreeMap<u32, (Vector3<f64>, usize)>,
    /// Every pair (predicted, true centre).
    pairs: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The rigid fit true ← predicted, when the pairs allow one.
    fit: Option<Frame>,
    /// Per pose recorded with [`ApproachCorrection::record_at`]: its Jacobian columns and
    /// its `e`.
    rows: Vec<(Vec<[f64; 3]>, Vector3<f64>)>,
    /// The linearised model fit: x per parameter (unscaled), when the rows allow one.
    model_fit: Option<Vec<f64>>,
}

/// Where a pose is (or was) measured, for the linearised model fit: the nominal chain,
/// the parameters the fit moves (the model's identifiable ones), the joints (rad) and the
/// point in the TCP frame (mm).
#[derive(Debug, Clone, Copy)]
pub struct PoseAt<'a> {
    /// The nominal chain.
    pub chain: &'a Chain,
    /// The parameters the fit moves.
    pub params: &'a [ParamId],
    /// Joints, rad.
    pub q: Joints,
    /// The measured point in the TCP frame, mm.
    pub r: Vector3<f64>,
}

impl PoseAt<'_> {
    /// The Jacobian columns of the point at this pose, one per parameter.
    fn jacobian(&self, jw: &mut JacobianWorkspace) -> Vec<[f64; 3]> {
        let mut cols = vec![[0.0; 3]; self.params.len()];
        self.chain
            .point_jacobian(&self.q, &self.r, self.params, jw, &mut cols);
        cols
    }
}

/// Ridge of the linearised model fit, relative to the mean diagonal of its normal
/// equations at unit-RMS columns: keeps directions the poses so far do not determine near
/// zero instead of guessing them.
const MODEL_FIT_RIDGE: f64 = 1e-4;

impl ApproachCorrection {
    /// No poses yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Poses recorded so far.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Whether no pose is recorded yet.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// A recorded pose: the nominal model's TCP point `predicted` (FK at the recorded
    /// joints, through the readings) on ball `ball` centred at `centre`.
    pub fn record(&mut self, ball: u32, predicted: Vector3<f64>, centre: Vector3<f64>) {
        let e = self.per_ball.entry(ball).or_insert((Vector3::zeros(), 0));
        e.0 += predicted - centre;
        e.1 += 1;
        self.pairs.push((predicted, centre));
        self.fit = self.rigid_fit();
    }

    /// [`ApproachCorrection::record`] of a pose measured `at` (joints and point): also a
    /// row block of the linearised model fit, refitted.
    pub fn record_at(
        &mut self,
        ball: u32,
        predicted: Vector3<f64>,
        centre: Vector3<f64>,
        at: &PoseAt,
        jw: &mut JacobianWorkspace,
    ) {
        self.record(ball, predicted, centre);
        let (j, e) = (at.jacobian(jw), predicted - centre);
        if j.iter().flatten().chain(e.iter()).all(|v| v.is_finite()) {
            self.rows.push((j, e));
        }
        self.model_fit = self.fit_model(at.params.len());
    }

    /// The estimated error at pose `at` on ball `ball` (centre `centre`), mm: the
    /// linearised model fit's where there is one, else [`ApproachCorrection::offset`].
    pub fn offset_at(
        &self,
        ball: u32,
        centre: &Vector3<f64>,
        at: &PoseAt,
        jw: &mut JacobianWorkspace,
    ) -> Vector3<f64> {
        let Some(x) = self
            .model_fit
            .as_ref()
            .filter(|x| x.len() == at.params.len())
        else {
            return self.offset(ball, centre);
        };
        let j = at.jacobian(jw);
        Vector3::from_fn(|i, _| j.iter().zip(x).map(|(c, x)| c[i] * x).sum())
    }

    /// The ridge least-squares fit of `e ≈ J x` over the rows, columns at unit RMS (the
    /// identification's normal equations, [`crate::identify::Normal`], damped by the
    /// ridge); None with fewer than two equations a parameter or where the solve fails.
    fn fit_model(&self, m: usize) -> Option<Vec<f64>> {
        if m == 0 || 3 * self.rows.len() < 2 * m || self.rows.iter().any(|(j, _)| j.len() != m) {
            return None;
        }
        // Column-major 3n × m, as the normal equations take it.
        let rows = 3 * self.rows.len();
        let mut jm = vec![0.0; rows * m];
        let mut e = vec![0.0; rows];
        for (p, (cols, ep)) in self.rows.iter().enumerate() {
            for (k, c) in cols.iter().enumerate() {
                jm[k * rows + 3 * p..k * rows + 3 * p + 3].copy_from_slice(c);
            }
            e[3 * p..3 * p + 3].copy_from_slice(ep.as_slice());
        }
        // A column no pose moves keeps scale 1 (its x stays 0: only the ridge sees it).
        let scale: Vec<f64> = jm
            .chunks_exact(rows)
            .map(|c| {
                let rms = (c.iter().map(|v| v * v).sum::<f64>() / rows as f64).sqrt();
                if rms > 0.0 { rms } else { 1.0 }
            })
            .collect();
        let mut normal = Normal::new(m);
        normal.accumulate(&jm, &e, rows, &scale);
        let trace: f64 = (0..m).map(|a| normal.gram()[a * m + a]).sum();
        let mut x = vec![0.0; m];
        if !normal.solve(MODEL_FIT_RIDGE * trace / m as f64, &mut x) {
            return None;
        }
        x.iter_mut().zip(&scale).for_each(|(x, s)| *x /= s);
        x.iter().all(|v| v.is_finite()).then_some(x)
    }

    fn rigid_fit(&self) -> Option<Frame> {
        let mut centres: Vec<Vector3<f64>> = Vec::new();
        for (_, c) in &self.pairs {
            if centres.iter().all(|o| (o - c).norm() > 1.0) {
                centres.push(*c);
            }
        }
        if centres.len() < 3 {
            return None;
        }
        // Balls not in a line: their spread across the best line through them (the
        // second principal axis of their scatter) is at least 10 mm.
        let n = centres.len() as f64;
        let mean = centres.iter().sum::<Vector3<f64>>() / n;
        let scatter = centres.iter().fold(nalgebra::Matrix3::zeros(), |m, c| {
            m + (c - mean) * (c - mean).transpose()
        });
        let mut spread = scatter.symmetric_eigenvalues().as_slice().to_vec();
        spread.sort_by(f64::total_cmp);
        if (spread[1].max(0.0) / n).sqrt() < 10.0 {
            return None;
        }
        let (from, to): (Vec<_>, Vec<_>) = self.pairs.iter().copied().unzip();
        crate::validate::best_fit_rigid(&from, &to)
            .ok()
            .map(|(f, _)| f)
    }

    /// The estimated error of the nominal model at ball `ball` (centre `centre`), mm:
    /// aim the nominal TCP at `centre + offset`.
    pub fn offset(&self, ball: u32, centre: &Vector3<f64>) -> Vector3<f64> {
        if let Some((sum, n)) = self.per_ball.get(&ball) {
            return sum / *n as f64;
        }
        if let Some(f) = &self.fit {
            return f.inverse().transform_point(centre) - centre;
        }
        if self.pairs.is_empty() {
            return Vector3::zeros();
        }
        let n = self.pairs.len() as f64;
        self.pairs
            .iter()
            .fold(Vector3::zeros(), |s, (p, c)| s + (p - c))
            / n
    }
}

/// Joints near `q` (rad) that put the nominal TCP `offset` (world, mm) from where `q`
/// puts it, same orientation: Newton from `q`. `Unreachable` when the offset is beyond
/// `max_mm` or the solve fails; the caller checks the joint limits.
pub fn shifted_joints(
    chain: &Chain,
    q: &Joints,
    offset: &Vector3<f64>,
    max_mm: f64,
    ws: &mut Workspace,
    jw: &mut JacobianWorkspace,
) -> Result<Joints> {
    let within = offset.norm() <= max_mm;
    if !within {
        return Err(CoreError::Unreachable {
            reason: format!(
                "the measured poses put the nominal model {:.2} mm off here, more than the {max_mm} mm \
                 a campaign corrects (is the robot model the robot's, its base where the cell says?)",
                offset.norm()
            ),
        });
    }
    if offset.norm() == 0.0 {
        return Ok(*q);
    }
    let now = chain.fk(q, ws);
    let target = Frame::new(now.r, now.p + offset);
    chain.ik_numeric(&target, q, jw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::rot_z;
    use crate::model::RobotModel;

    fn kr6() -> RobotModel {
        RobotModel::from_toml_str(
            &std::fs::read_to_string(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../../data/robots/kr6-r700-sixx.toml"),
            )
            .unwrap(),
        )
        .unwrap()
    }

    #[test]
    fn a_ball_already_measured_gets_its_own_mean_error_and_a_new_one_the_rigid_fit() {
        // Truth = nominal turned 0.3° about z and shifted: predicted = F⁻¹(centre).
        let (a, t) = (0.3f64.to_radians(), Vector3::new(2.0, -1.0, 0.5));
        let to_true = |p: Vector3<f64>| rot_z(a) * p + t;
        let from_true = |c: Vector3<f64>| rot_z(-a) * (c - t);
        let balls = [
            Vector3::new(500.0, -300.0, 20.0),
            Vector3::new(500.0, 300.0, 20.0),
            Vector3::new(450.0, 0.0, 280.0),
        ];
        let mut est = ApproachCorrection::new();
        assert_eq!(
            est.offset(1, &balls[0]),
            Vector3::zeros(),
            "nothing known yet"
        );
        est.record(1, from_true(balls[0]), balls[0]);
        est.record(
            1,
            from_true(balls[0]) + Vector3::new(0.2, 0.0, 0.0),
            balls[0],
        );
        let own = est.offset(1, &balls[0]);
        let want = from_true(balls[0]) - balls[0] + Vector3::new(0.1, 0.0, 0.0);
        assert!((own - want).norm() < 1e-12, "{own} vs {want}");
        // One ball only: a new ball gets the mean error.
        assert!((est.offset(2, &balls[1]) - want).norm() < 1e-12);
        est.record(2, from_true(balls[1]), balls[1]);
        est.record(3, from_true(balls[2]), balls[2]);
        // Three balls: a fourth, unseen, gets the rigid motion's error there (the 0.2 mm
        // outlier on ball 1 moves it by less than 0.1 mm).
        let new = Vector3::new(350.0, 150.0, 120.0);
        let want = from_true(new) - new;
        let got = est.offset(4, &new);
        assert!((got - want).norm() < 0.1, "{got} vs {want}");
        assert!((to_true(from_true(new)) - new).norm() < 1e-9);
    }

    /// On a true robot with random errors on every identifiable parameter, the error at a
    /// new pose is predicted by the linearised model fit once enough poses are recorded —
    /// to a small part of what the per-ball mean misses by, and before that the two agree.
    /// The truth is the true robot's forward kinematics (the probe really is on the ball
    /// at the recorded joints).
    #[test]
    fn the_model_fit_predicts_the_error_at_a_new_pose() {
        let nominal = kr6();
        let params = nominal.identified_parameters();
        let truth = crate::sim::true_robot(
            &nominal,
            &params,
            &crate::sim::ErrorMagnitudes::default(),
            3,
        )
        .unwrap();
        let (chain, true_chain) = (Chain::new(&nominal), Chain::new(&truth));
        let (mut ws, mut jw) = (Workspace::new(), JacobianWorkspace::new());
        let poses = crate::identifiable::random_poses(&nominal, 60, 7);
        let mut est = ApproachCorrection::new();
        let at = |q: Joints| PoseAt {
            chain: &chain,
            params: &params,
            q,
            r: Vector3::zeros(),
        };
        let error = |q: &Joints, ws: &mut Workspace| chain.fk(q, ws).p - true_chain.fk(q, ws).p;
        let (new, old) = (poses[59], &poses[..40]);
        let want = error(&new, &mut ws);
        let centre = true_chain.fk(&new, &mut ws).p;
        for (k, q) in old.iter().enumerate() {
            let centre_k = true_chain.fk(q, &mut ws).p;
            let predicted = chain.fk(q, &mut ws).p;
            est.record_at(1, predicted, centre_k, &at(*q), &mut jw);
            let (fit, mean) = (
                est.offset_at(1, &centre, &at(new), &mut jw),
                est.offset(1, &centre),
            );
            if 3 * (k + 1) < 2 * params.len() {
                assert_eq!(fit, mean, "too few poses for the fit: the mean");
            }
        }
        let fit = est.offset_at(1, &centre, &at(new), &mut jw);
        let mean = est.offset(1, &centre);
        assert!(
            (fit - want).norm() < 0.1 * (mean - want).norm() && (fit - want).norm() < 0.05,
            "fit misses by {:.3} mm, the mean by {:.3} mm (error {:.3} mm)",
            (fit - want).norm(),
            (mean - want).norm(),
            want.norm()
        );
    }

    #[test]
    fn shifted_joints_move_the_tcp_by_the_offset_and_refuse_a_large_one() {
        let m = kr6();
        let chain = Chain::new(&m);
        let (mut ws, mut jw) = (Workspace::new(), JacobianWorkspace::new());
        let q: Joints = [0.2, -1.4, 1.6, 0.1, 0.9, -0.3];
        let before = chain.fk(&q, &mut ws);
        let offset = Vector3::new(3.0, -2.0, 1.5);
        let s = shifted_joints(&chain, &q, &offset, 15.0, &mut ws, &mut jw).unwrap();
        let after = chain.fk(&s, &mut ws);
        assert!((after.p - before.p - offset).norm() < 1e-6);
        assert!(crate::frame::rotation_angle(&(after.r * before.r.transpose())) < 1e-9);
        assert_eq!(
            shifted_joints(&chain, &q, &Vector3::zeros(), 15.0, &mut ws, &mut jw).unwrap(),
            q
        );
        let e = shifted_joints(&chain, &q, &(offset * 5.0), 15.0, &mut ws, &mut jw)
            .unwrap_err()
            .to_string();
        assert!(e.contains("mm off") && e.contains("15 mm"), "{e}");
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert!(shifted_joints(&chain, &q, &nan, 15.0, &mut ws, &mut jw).is_err());
    }
}
