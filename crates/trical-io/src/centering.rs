//! The auto-centring controller (thesis Figure 2.20), as a pure state machine: give it the
//! three readings (the ball centre in the TCP frame), it answers with the next relative
//! tool move, or that it is done, or why it stops. The cell runner does the I/O.
//!
//! Safety first: every move is clamped to `max_step_mm`; a move is only commanded while
//! at least one indicator touches the ball, and then only along the axes of those that
//! touch, by what they read (at most `contact_moves` such moves per pose); it stops on
//! divergence (the residual grows twice in a row), on a stalled reading (no change over
//! three moves, e.g. a stuck plunger) and at the iteration limit. Prefer stopping to
//! guessing.
//!
//! Why moves with an indicator out of contact are safe and bounded: indicator k is out
//! when the ball's centre lies beyond its flat tip across its axis (hypot of the other
//! two components > the tip radius) or beyond its stroke. An indicator that touches reads
//! the centre's component along its own axis exactly, so moving by the touching
//! components centres those axes without pressing any plunger further; with one or two
//! indicators in contact, the others come into contact within two unclamped moves
//! (`docs/formats.md`, `trical measure`). An indicator pushed past its stroke also says
//! ERR3: no move goes along its axis, so it is never pressed further, and after
//! `contact_moves` moves centring stops. None in contact: nothing is known, and centring
//! stops (ERR3).

/// Settings (the cell file's `[centering]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CenteringSettings {
    /// Done when every |reading| is below this, mm.
    pub tolerance_mm: f64,
    /// Largest commanded move, mm (Euclidean norm).
    pub max_step_mm: f64,
    /// Moves at most.
    pub max_iterations: usize,
    /// Accept-residual mode: done as soon as every |reading| is below this coarse bound,
    /// mm (the measurement equation uses the residual). None: full centring.
    pub accept_below_mm: Option<f64>,
    /// Moves allowed per pose while an indicator is out of contact (ERR3), along the
    /// touching indicators' axes only; 0: stop at the first ERR3 (the thesis' rule).
    pub contact_moves: usize,
}

/// Default [`CenteringSettings::contact_moves`]: two unclamped moves bring every
/// indicator into contact (module docs); at the default 1 mm step, the tip radius
/// (5.75 mm) takes six.
pub const DEFAULT_CONTACT_MOVES: usize = 8;

impl Default for CenteringSettings {
    fn default() -> Self {
        Self {
            tolerance_mm: 0.003,
            max_step_mm: 1.0,
            max_iterations: 20,
            accept_below_mm: None,
            contact_moves: DEFAULT_CONTACT_MOVES,
        }
    }
}

/// A setting outside its physical range: which field (as the cell file names it) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct InvalidSetting {
    /// The field, e.g. `centering.max_step_mm`.
    pub field: &'static str,
    /// What is wrong with its value.
    pub reason: String,
}

/// `Ok` if `v` is finite and above zero; otherwise why not, naming `field`.
pub(crate) fn positive(field: &'static str, v: f64, unit: &str) -> Result<(), InvalidSetting> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(InvalidSetting {
            field,
            reason: format!("{v} {unit} is not a finite value above zero"),
        })
    }
}

impl CenteringSettings {
    /// Check every value is usable before the robot moves: an infinite or NaN step limit
    /// would let one centring move crash the probe into the ball, a zero one never moves.
    /// The cell file's reader calls this for `[centering]`; the campaign calls it again.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        positive("centering.tolerance_um", self.tolerance_mm * 1e3, "µm")?;
        positive("centering.max_step_mm", self.max_step_mm, "mm")?;
        if self.max_iterations == 0 {
            return Err(InvalidSetting {
                field: "centering.max_iterations",
                reason: "0 moves: centring could never move".into(),
            });
        }
        if let Some(b) = self.accept_below_mm {
            positive("accept_below_mm", b, "mm")?;
        }
        Ok(())
    }
}

/// Why centring stopped without success.
#[derive(Debug, Clone, PartialEq)]
pub enum CenteringFailure {
    /// An indicator is not touching (ERR3): indicator index 0..3.
    NoContact(usize),
    /// The residual grew twice in a row.
    Diverging,
    /// The readings stopped changing although moves were commanded.
    Stalled,
    /// The iteration limit was reached; the last readings.
    IterationLimit([f64; 3]),
}

impl std::fmt::Display for CenteringFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoContact(k) => write!(f, "indicator {} is not touching the ball (ERR3)", k + 1),
            Self::Diverging => write!(f, "centring diverges: the residual grew twice in a row"),
            Self::Stalled => write!(
                f,
                "readings stalled although the robot moved (stuck indicator?)"
            ),
            Self::IterationLimit(r) => write!(
                f,
                "not centred after the iteration limit (readings {:.4} {:.4} {:.4} mm)",
                r[0], r[1], r[2]
            ),
        }
    }
}

/// What to do next.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Move the TCP by this offset in the tool frame, mm (already clamped).
    Move([f64; 3]),
    /// Centred (or within the accept bound): record these readings.
    Done([f64; 3]),
    /// Stop.
    Fail(CenteringFailure),
}

/// One centring of one pose.
#[derive(Debug, Clone)]
pub struct Centering {
    settings: CenteringSettings,
    moves: usize,
    last: Option<[f64; 3]>,
    growing: usize,
    still: usize,
    contact_moves: usize,
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl Centering {
    /// A new centring.
    pub fn new(settings: CenteringSettings) -> Centering {
        Centering {
            settings,
            moves: 0,
            last: None,
            growing: 0,
            still: 0,
            contact_moves: 0,
        }
    }

    /// Moves commanded so far.
    pub fn moves(&self) -> usize {
        self.moves
    }

    /// Moves commanded while an indicator was out of contact.
    pub fn contact_moves(&self) -> usize {
        self.contact_moves
    }

    /// The next action for the readings just taken (None = that indicator said ERR3).
    pub fn step(&mut self, readings: [Option<f64>; 3]) -> Action {
        let s = self.settings;
        let mut r = [0.0; 3];
        let mut missing = None;
        for (k, v) in readings.iter().enumerate() {
            match v {
                Some(x) if x.is_finite() => r[k] = *x,
                _ => {
                    missing.get_or_insert(k);
                }
            }
        }
        if let Some(k) = missing {
            let touching = readings.iter().flatten().filter(|x| x.is_finite()).count();
            if touching == 0
                || self.contact_moves >= s.contact_moves
                || self.moves >= s.max_iterations
            {
                return Action::Fail(CenteringFailure::NoContact(k));
            }
            // Along the touching axes by what they read (0 along the others); the
            // divergence and stall checks start again once all three touch.
            self.contact_moves += 1;
            self.moves += 1;
            self.last = None;
            return Action::Move(clamped(&r, s.max_step_mm));
        }
        let worst = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if worst < s.tolerance_mm || s.accept_below_mm.is_some_and(|b| worst < b) {
            return Action::Done(r);
        }
        if let Some(prev) = self.last {
            let (now, before) = (norm(&r), norm(&prev));
            // Grew by more than noise can explain (10 µm or 20 %): the moves make it worse.
            self.growing = if now > before + (0.2 * before).max(0.01) {
                self.growing + 1
            } else {
                0
            };
            if self.growing >= 2 {
                return Action::Fail(CenteringFailure::Diverging);
            }
            let change = norm(&[r[0] - prev[0], r[1] - prev[1], r[2] - prev[2]]);
            self.still = if change < 1e-4 { self.still + 1 } else { 0 };
            if self.still >= 3 {
                return Action::Fail(CenteringFailure::Stalled);
            }
        }
        if self.moves >= s.max_iterations {
            return Action::Fail(CenteringFailure::IterationLimit(r));
        }
        self.last = Some(r);
        self.moves += 1;
        // The ball centre is at r in the TCP frame: move the TCP there, at most max_step.
        Action::Move(clamped(&r, s.max_step_mm))
    }
}

/// `r` shortened to at most `max` (Euclidean).
fn clamped(r: &[f64; 3], max: f64) -> [f64; 3] {
    let n = norm(r);
    let k = if n > max { max / n } else { 1.0 };
    [r[0] * k, r[1] * k, r[2] * k]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use trical_core::sim::{Noise, PoseSpread, ProbeModel};
    use trical_core::{Artifact, Chain, Frame, RobotModel};

    fn data(rel: &str) -> String {
        std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../data")
                .join(rel),
        )
        .unwrap()
    }

    /// Centre on the true robot from poses 2 mm off: the relative tool move is executed by
    /// Newton on the true model (what LIN_REL #TOOL does on the real controller), with the
    /// robot's motion resolution as noise on each move (±1e-4° per joint, about 1 µm at
    /// the TCP: small relative moves are far more precise than the 0.03 mm repeatability).
    #[test]
    fn centring_converges_below_3_um_from_2_mm_with_every_step_within_the_limit() {
        let truth = RobotModel::from_toml_str(&data("robots/kr6-r700-sixx-thesis.toml")).unwrap();
        let art = Artifact::from_toml_str(&data("artifacts/thesis-4ball.toml")).unwrap();
        let chain = Chain::new(&truth);
        let spread = PoseSpread {
            max_offset_mm: 2.0,
            ..PoseSpread::default()
        };
        let start =
            trical_core::sim::ball_measurements(&truth, &art, 5, &spread, &Noise::NONE, 8).unwrap();
        let probe = ProbeModel::default();
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut jw = trical_core::jacobian::JacobianWorkspace::new();
        let settings = CenteringSettings {
            max_step_mm: 0.5,
            ..CenteringSettings::default()
        };
        let mut total_moves = 0;
        for m in &start {
            let centre = art.centre(m.ball).unwrap();
            let mut q = m.q;
            let mut c = Centering::new(settings);
            let r_final = loop {
                let tcp = chain.tcp(&q);
                let r = tcp.inverse().transform_point(&centre);
                match c.step(probe.readings(&r, &mut rng)) {
                    Action::Move(d) => {
                        assert!(norm(&d) <= settings.max_step_mm + 1e-12, "step {d:?}");
                        let target = tcp * Frame::translation(d[0], d[1], d[2]);
                        q = chain.ik_numeric(&target, &q, &mut jw).unwrap();
                        for v in &mut q {
                            *v +=
                                1e-4f64.to_radians() * rand::Rng::random_range(&mut rng, -1.0..1.0);
                        }
                    }
                    Action::Done(r) => break r,
                    Action::Fail(f) => panic!("{f}"),
                }
            };
            total_moves += c.moves();
            assert!(r_final.iter().all(|v| v.abs() < 0.003), "{r_final:?}");
            // The true residual (without indicator noise) is within tolerance + noise.
            let r_true = chain.tcp(&q).inverse().transform_point(&centre);
            assert!(r_true.norm() < 0.003 * 3f64.sqrt() + 0.006, "{r_true}");
        }
        assert!(total_moves >= start.len() * 2);
    }

    #[test]
    fn infinite_nan_and_zero_settings_are_refused_naming_the_field() {
        let ok = CenteringSettings::default();
        assert_eq!(ok.validate(), Ok(()));
        for bad in [f64::INFINITY, f64::NAN, 0.0, -1.0] {
            let e = CenteringSettings {
                max_step_mm: bad,
                ..ok
            }
            .validate()
            .unwrap_err();
            assert_eq!(e.field, "centering.max_step_mm", "{bad}");
            let e = CenteringSettings {
                tolerance_mm: bad,
                ..ok
            }
            .validate()
            .unwrap_err();
            assert_eq!(e.field, "centering.tolerance_um", "{bad}");
        }
        let e = CenteringSettings {
            max_iterations: 0,
            ..ok
        };
        assert_eq!(e.validate().unwrap_err().field, "centering.max_iterations");
        let e = CenteringSettings {
            accept_below_mm: Some(f64::NAN),
            ..ok
        };
        assert_eq!(e.validate().unwrap_err().field, "accept_below_mm");
    }

    #[test]
    fn stops_on_no_contact_divergence_stall_and_the_limit() {
        let s = CenteringSettings::default();
        let strict = CenteringSettings {
            contact_moves: 0,
            ..s
        };
        let mut c = Centering::new(strict);
        assert_eq!(
            c.step([Some(0.1), None, Some(0.0)]),
            Action::Fail(CenteringFailure::NoContact(1))
        );
        // By default: a move along the touching axes only.
        assert_eq!(
            Centering::new(s).step([Some(0.1), None, Some(0.0)]),
            Action::Move([0.1, 0.0, 0.0])
        );
        let mut c = Centering::new(s);
        assert!(matches!(
            c.step([Some(0.1), Some(0.0), Some(0.0)]),
            Action::Move(_)
        ));
        assert!(matches!(
            c.step([Some(0.2), Some(0.0), Some(0.0)]),
            Action::Move(_)
        ));
        assert_eq!(
            c.step([Some(0.3), Some(0.0), Some(0.0)]),
            Action::Fail(CenteringFailure::Diverging)
        );
        // Noise-sized growth near the goal is not divergence.
        let mut c = Centering::new(s);
        assert!(matches!(
            c.step([Some(0.004), Some(0.0), Some(0.0)]),
            Action::Move(_)
        ));
        assert!(matches!(
            c.step([Some(0.006), Some(0.0), Some(0.0)]),
            Action::Move(_)
        ));
        assert!(matches!(
            c.step([Some(0.008), Some(0.0), Some(0.0)]),
            Action::Move(_)
        ));
        let mut c = Centering::new(s);
        for _ in 0..3 {
            assert!(matches!(
                c.step([Some(0.5), Some(0.5), Some(0.0)]),
                Action::Move(_)
            ));
        }
        assert_eq!(
            c.step([Some(0.5), Some(0.5), Some(0.0)]),
            Action::Fail(CenteringFailure::Stalled)
        );
        let mut c = Centering::new(CenteringSettings {
            max_iterations: 2,
            ..s
        });
        assert!(matches!(
            c.step([Some(0.5), Some(0.0), Some(0.0)]),
            Action::Move(_)
        ));
        assert!(matches!(
            c.step([Some(0.4), Some(0.0), Some(0.0)]),
            Action::Move(_)
        ));
        assert!(matches!(
            c.step([Some(0.3), Some(0.0), Some(0.0)]),
            Action::Fail(CenteringFailure::IterationLimit(_))
        ));
        // Clamped: a 3 mm reading gives a 1 mm move.
        let mut c = Centering::new(s);
        let Action::Move(d) = c.step([Some(3.0), Some(0.0), Some(0.0)]) else {
            panic!()
        };
        assert!((d[0] - 1.0).abs() < 1e-12);
        // Accept-residual mode stops at the coarse bound and keeps the residual.
        let mut c = Centering::new(CenteringSettings {
            accept_below_mm: Some(0.2),
            ..s
        });
        assert_eq!(
            c.step([Some(0.15), Some(-0.1), Some(0.05)]),
            Action::Done([0.15, -0.1, 0.05])
        );
        let _ = Vector3::<f64>::zeros();
    }

    /// Centre a ball whose centre is at `r` in the TCP frame with the simulated probe
    /// (no noise): each move takes the TCP by `d` in its own frame, so the centre goes to
    /// `r - d`. Returns the moves (and asserts each only along touching axes).
    fn run_from(mut r: Vector3<f64>, settings: CenteringSettings) -> (Action, Vec<[f64; 3]>) {
        let probe = ProbeModel {
            noise_mm: 0.0,
            ..ProbeModel::default()
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let mut c = Centering::new(settings);
        let mut moves = Vec::new();
        loop {
            let readings = probe.readings(&r, &mut rng);
            match c.step(readings) {
                Action::Move(d) => {
                    assert!(norm(&d) <= settings.max_step_mm + 1e-12, "{d:?}");
                    for k in 0..3 {
                        if readings[k].is_none() {
                            assert_eq!(d[k], 0.0, "moved along indicator {k}, out of contact");
                        }
                    }
                    moves.push(d);
                    r -= Vector3::from(d);
                }
                other => return (other, moves),
            }
        }
    }

    #[test]
    fn an_indicator_out_of_contact_is_brought_in_by_moves_along_the_touching_ones() {
        // 6 mm along x: indicators 2 and 3 are beyond their tips (5.75 mm), 1 touches.
        let r = Vector3::new(6.0, 0.5, -0.3);
        let probe = ProbeModel::default();
        let first = probe.readings(&r, &mut rand::rngs::StdRng::seed_from_u64(0));
        assert!(first[0].is_some() && first[1].is_none() && first[2].is_none());
        let settings = CenteringSettings::default();
        let (end, moves) = run_from(r, settings);
        let Action::Done(res) = end else {
            panic!("{end:?}")
        };
        assert!(
            res.iter().all(|v| v.abs() < settings.tolerance_mm),
            "{res:?}"
        );
        // The 1 mm step needs a move per millimetre beyond the tip, then centring.
        assert!(
            moves.len() > 2 && moves.len() <= settings.max_iterations,
            "{}",
            moves.len()
        );
        // The thesis' rule: no move at the first ERR3.
        let strict = CenteringSettings {
            contact_moves: 0,
            ..settings
        };
        assert_eq!(
            run_from(r, strict),
            (Action::Fail(CenteringFailure::NoContact(1)), vec![])
        );
        // No indicator in contact: nothing is known, no move.
        let (end, moves) = run_from(Vector3::new(9.0, 9.0, 9.0), settings);
        assert_eq!(end, Action::Fail(CenteringFailure::NoContact(0)));
        assert!(moves.is_empty());
    }

    #[test]
    fn contact_moves_are_bounded_when_contact_never_comes() {
        // A lying line: indicator 1 keeps reading 1 mm, the others never touch.
        let settings = CenteringSettings {
            contact_moves: 3,
            ..CenteringSettings::default()
        };
        let mut c = Centering::new(settings);
        for _ in 0..3 {
            assert_eq!(
                c.step([Some(1.0), None, None]),
                Action::Move([1.0, 0.0, 0.0])
            );
        }
        assert_eq!(
            c.step([Some(1.0), None, None]),
            Action::Fail(CenteringFailure::NoContact(1))
        );
        assert_eq!(c.contact_moves(), 3);
    }
}
