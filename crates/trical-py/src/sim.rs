//! The simulation functions of `trical.simulate`: a true robot that differs from the
//! nominal one, and ball measurements and tracker points taken on it (seeded).

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use trical_core::sim::{self, ErrorMagnitudes, Noise, PoseSpread};

use crate::artifact::Artifact;
use crate::errors::core_err;
use crate::identify::parameter_ids;
use crate::measurements::{Measurements, Points};
use crate::robot::Robot;

/// Fill `fields` (name → slot) from a dict of floats; unknown keys are a ValueError (the
/// values are checked by core, with the options they belong to).
fn fill_from_dict(
    what: &str,
    d: &Bound<'_, PyDict>,
    fields: &mut [(&str, &mut f64)],
) -> PyResult<()> {
    for (k, v) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("{what}: keys must be str, got {k}")))?;
        let Some((_, slot)) = fields.iter_mut().find(|(n, _)| *n == key) else {
            let known: Vec<&str> = fields.iter().map(|(n, _)| *n).collect();
            return Err(PyValueError::new_err(format!(
                "{what}: unknown key `{key}` (known: {})",
                known.join(", ")
            )));
        };
        let x: f64 = v.extract().map_err(|_| {
            PyTypeError::new_err(format!("{what}[{key:?}]: expected a float, got {v}"))
        })?;
        **slot = x;
    }
    Ok(())
}

fn noise_of(noise: Option<&Bound<'_, PyDict>>, noise_free: bool) -> PyResult<Noise> {
    match (noise, noise_free) {
        (Some(_), true) => Err(PyTypeError::new_err(
            "noise and noise_free=True contradict each other: give one of them",
        )),
        (None, true) => Ok(Noise::NONE),
        (None, false) => Ok(Noise::default()),
        (Some(d), false) => {
            let mut n = Noise::default();
            fill_from_dict(
                "noise",
                d,
                &mut [
                    ("joint_deg", &mut n.joint_deg),
                    ("indicator_mm", &mut n.indicator_mm),
                    ("tracker_mm", &mut n.tracker_mm),
                ],
            )?;
            Ok(n)
        }
    }
}

/// A simulated "true" robot: `nominal` with uniform errors on `parameters` (default: the
/// nominal's `[identify]` list), seeded. `magnitudes` overrides the half-ranges of the
/// errors by ErrorMagnitudes field: `length_mm` (a, d; 0.5), `angle_deg` (α, θ; 0.05),
/// `beta_deg` (0.02), `base_mm` (2.0), `base_deg` (0.3), `tool_mm` (0.2), `tool_deg`
/// (0.05), `compliance_deg_per_nm` (0.03).
#[pyfunction]
#[pyo3(signature = (nominal, seed, *, parameters=None, magnitudes=None))]
pub fn simulate_true_robot(
    nominal: &Bound<'_, Robot>,
    #[pyo3(from_py_with = crate::convert::whole_u64)] seed: u64,
    parameters: Option<&Bound<'_, PyAny>>,
    magnitudes: Option<&Bound<'_, PyDict>>,
) -> PyResult<Robot> {
    let model = nominal.get().model();
    let ids = parameter_ids(model, parameters)?;
    let mut m = ErrorMagnitudes::default();
    if let Some(d) = magnitudes {
        fill_from_dict(
            "magnitudes",
            d,
            &mut [
                ("length_mm", &mut m.length_mm),
                ("angle_deg", &mut m.angle_deg),
                ("beta_deg", &mut m.beta_deg),
                ("base_mm", &mut m.base_mm),
                ("base_deg", &mut m.base_deg),
                ("tool_mm", &mut m.tool_mm),
                ("tool_deg", &mut m.tool_deg),
                ("compliance_deg_per_nm", &mut m.compliance_deg_per_nm),
            ],
        )?;
    }
    let truth = sim::true_robot(model, &ids, &m, seed).map_err(crate::errors::arg_err)?;
    truth.validate().map_err(core_err)?;
    Ok(Robot::from_model(truth))
}

/// `per_ball` simulated TriCal measurements at every ball of `artifact` on the robot
/// `truth` (seeded): the true TCP put on the ball (or up to `max_offset_mm` off it) by IK,
/// in random orientations whose probe axis is within `cone_deg` of straight down, joints
/// `margin_deg` inside their limits; encoder and indicator noise of `noise` (a dict with
/// `joint_deg` (default 1e-3), `indicator_mm` (0.0018), `tracker_mm` (unused here);
/// missing keys keep their defaults). `noise_free=True`: no noise at all.
#[pyfunction]
#[pyo3(signature = (truth, artifact, per_ball=20, *, seed=0, cone_deg=60.0,
    max_offset_mm=0.0, margin_deg=5.0, noise=None, noise_free=false))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_ball_measurements(
    py: Python<'_>,
    truth: &Bound<'_, Robot>,
    artifact: &Bound<'_, Artifact>,
    #[pyo3(from_py_with = crate::convert::whole_usize)] per_ball: usize,
    #[pyo3(from_py_with = crate::convert::whole_u64)] seed: u64,
    cone_deg: f64,
    max_offset_mm: f64,
    margin_deg: f64,
    noise: Option<&Bound<'_, PyDict>>,
    noise_free: bool,
) -> PyResult<Measurements> {
    let noise = noise_of(noise, noise_free)?;
    let spread = PoseSpread {
        cone_deg,
        max_offset_mm,
        margin_deg,
    };
    let (model, art) = (truth.get().model(), artifact.get().inner());
    py.detach(|| sim::ball_measurements(model, art, per_ball, &spread, &noise, seed))
        .map(Measurements::new)
        .map_err(crate::errors::arg_err)
}

/// `n` simulated laser-tracker points on the robot `truth` (seeded): joint sets uniform
/// within the limits shrunk by `margin_deg`, the TCP measured with tracker noise and the
/// encoders with repeatability noise (`noise`: a dict with `joint_deg` (default 1e-3),
/// `tracker_mm` (0.01), `indicator_mm` (unused here); missing keys keep their defaults).
/// `noise_free=True`: no noise at all.
#[pyfunction]
#[pyo3(signature = (truth, n, *, seed=0, margin_deg=10.0, noise=None, noise_free=false))]
pub fn simulate_tracker_points(
    py: Python<'_>,
    truth: &Bound<'_, Robot>,
    #[pyo3(from_py_with = crate::convert::whole_usize)] n: usize,
    #[pyo3(from_py_with = crate::convert::whole_u64)] seed: u64,
    margin_deg: f64,
    noise: Option<&Bound<'_, PyDict>>,
    noise_free: bool,
) -> PyResult<Points> {
    let noise = noise_of(noise, noise_free)?;
    let model = truth.get().model();
    let pts = py
        .detach(|| sim::tracker_points(model, n, margin_deg, &noise, seed))
        .map_err(crate::errors::arg_err)?;
    Ok(Points::new(pts))
}
