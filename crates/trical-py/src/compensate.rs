//! `trical.compensate`, `trical.compensate_joints` and `trical.compensate_krl`: fake
//! targets for an unmodified (nominal-model) controller, over `trical_core::compensate`
//! and `trical_io::krl_file`.

use numpy::ndarray::{Array2, Array3, Axis};
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use trical_core::compensate::{fake_joints, fake_target};
use trical_core::{Chain, Frame, Joints};
use trical_io::krl_file;

use crate::convert::{joint_rows_from_deg, pose_to_frame, write_frame};
use crate::errors::KinematicsError;
use crate::robot::{ArrayIn, Robot};

/// `(fake poses (N, 4, 4), calibrated joints (N, 6))` of :func:`compensate`.
type FakeTargets<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<f64>>);

/// Desired poses: (N, 4, 4) homogeneous matrices or (N, 6) `[x, y, z, alpha, beta,
/// gamma]` rows (mm, degrees), or a single pose of either form.
fn target_frames(a: &ArrayIn<'_>) -> PyResult<Vec<Frame>> {
    let v = a.as_array();
    match v.shape() {
        [6] | [4, 4] => Ok(vec![pose_to_frame(&v, "targets")?]),
        [_, 6] | [_, 4, 4] => v
            .axis_iter(Axis(0))
            .enumerate()
            .map(|(i, row)| pose_to_frame(&row, &format!("targets[{i}]")))
            .collect(),
        s => Err(PyValueError::new_err(format!(
            "targets: expected (N, 4, 4) homogeneous matrices or (N, 6) rows [x, y, z, alpha, \
             beta, gamma] (mm, degrees), got shape {s:?}"
        ))),
    }
}

/// What to do with a target the calibrated robot cannot reach.
fn nan_on_unreachable(on_unreachable: &str) -> PyResult<bool> {
    match on_unreachable {
        "raise" => Ok(false),
        "nan" => Ok(true),
        other => Err(PyValueError::new_err(format!(
            "on_unreachable: {other:?} is not \"raise\" or \"nan\""
        ))),
    }
}

/// The first failure of a batch as a KinematicsError naming the row, unless NaN rows are
/// wanted.
fn check_rows<T>(results: &[Result<T, trical_core::CoreError>], nan: bool) -> PyResult<()> {
    if nan {
        return Ok(());
    }
    match results
        .iter()
        .enumerate()
        .find_map(|(i, r)| r.as_ref().err().map(|e| (i, e)))
    {
        Some((i, e)) => {
            let failed = results.iter().filter(|r| r.is_err()).count();
            Err(KinematicsError::new_err(format!(
                "target {i} (of {failed} that cannot be compensated): {e}"
            )))
        }
        None => Ok(()),
    }
}

/// Fake targets for a controller that runs `nominal`, so that the real robot
/// (`calibrated`) lands on each desired world TCP pose: `q = IK_calibrated(target)`,
/// fake = `FK_nominal(q)`. Which calibrated solution: the one with the configuration of
/// the nominal IK of the target (or of `reference_deg`, (N, 6) joints in degrees, e.g.
/// the joints the program was taught at), nearest to it.
///
/// `targets`: (N, 4, 4) world → TCP matrices (mm) or (N, 6) rows `[x, y, z, alpha, beta,
/// gamma]` (mm, ZYX degrees), or one pose. Returns `(fake, q_deg)`: the fake poses
/// (N, 4, 4), mm, and the calibrated joints (N, 6), degrees. `on_unreachable="raise"`
/// (default) raises KinematicsError naming the first target the calibrated robot cannot
/// reach inside its joint limits (or whose `reference_deg` row is outside them);
/// `"nan"` fills its rows with NaN instead. Runs without the GIL.
#[pyfunction(name = "compensate")]
#[pyo3(signature = (nominal, calibrated, targets, *, reference_deg=None, on_unreachable="raise"))]
pub fn compensate_py<'py>(
    py: Python<'py>,
    nominal: &Bound<'py, Robot>,
    calibrated: &Bound<'py, Robot>,
    targets: ArrayIn<'py>,
    reference_deg: Option<ArrayIn<'py>>,
    on_unreachable: &str,
) -> PyResult<FakeTargets<'py>> {
    let nan = nan_on_unreachable(on_unreachable)?;
    let frames = target_frames(&targets)?;
    let refs: Option<Vec<Joints>> = match reference_deg {
        Some(r) => {
            let r = joint_rows_from_deg(&r.as_array(), "reference_deg")?;
            if r.len() != frames.len() {
                return Err(PyValueError::new_err(format!(
                    "reference_deg: {} rows, but there are {} targets",
                    r.len(),
                    frames.len()
                )));
            }
            Some(r)
        }
        None => None,
    };
    let (nom, cal) = (
        Chain::new(nominal.get().model()),
        Chain::new(calibrated.get().model()),
    );
    let results: Vec<_> = py.detach(|| {
        frames
            .iter()
            .enumerate()
            .map(|(i, t)| fake_target(&cal, &nom, t, refs.as_ref().map(|r| &r[i])))
            .collect()
    });
    check_rows(&results, nan)?;
    let n = results.len();
    let mut fake = vec![f64::NAN; n * 16];
    let mut q = vec![f64::NAN; n * 6];
    for (i, r) in results.iter().enumerate() {
        if let Ok((f, j)) = r {
            write_frame(f, &mut fake[16 * i..16 * i + 16]);
            for (k, v) in j.iter().enumerate() {
                q[6 * i + k] = v.to_degrees();
            }
        }
    }
    let fake = Array3::from_shape_vec((n, 4, 4), fake)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let q = Array2::from_shape_vec((n, 6), q).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((fake.into_pyarray(py), q.into_pyarray(py)))
}

/// Fake joint targets: what the programmer meant by joints `q` is the pose
/// `FK_nominal(q)`; the fake joints are `IK_calibrated(FK_nominal(q))` nearest `q`.
/// `q_deg`: (N, 6) degrees; returns (N, 6) degrees. A row outside the joint limits
/// (A1 = 500°) is never wrapped into them: it counts as unreachable, and
/// `on_unreachable` applies as in :func:`compensate`. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (nominal, calibrated, q_deg, *, on_unreachable="raise"))]
pub fn compensate_joints<'py>(
    py: Python<'py>,
    nominal: &Bound<'py, Robot>,
    calibrated: &Bound<'py, Robot>,
    q_deg: ArrayIn<'py>,
    on_unreachable: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let nan = nan_on_unreachable(on_unreachable)?;
    let qs = joint_rows_from_deg(&q_deg.as_array(), "q_deg")?;
    let (nom, cal) = (
        Chain::new(nominal.get().model()),
        Chain::new(calibrated.get().model()),
    );
    let results: Vec<_> = py.detach(|| qs.iter().map(|q| fake_joints(&cal, &nom, q)).collect());
    check_rows(&results, nan)?;
    let rows: Vec<[f64; 6]> = results
        .iter()
        .map(|r| match r {
            Ok((q, _)) => q.map(f64::to_degrees),
            Err(_) => [f64::NAN; 6],
        })
        .collect();
    Ok(Array2::from(rows).into_pyarray(py))
}

/// Compensate a KRL program (the text of a `.src`/`.dat`): every E6POS/POS literal (X Y Z
/// A B C relative to the nominal base F0, i.e. `$BASE` = F0 and `$TOOL` = the model's
/// tool) gets its fake target, every E6AXIS/AXIS literal its fake joints; every other
/// character (S, T, E1.., comments, spacing, line endings) is kept. The same rewrite as
/// `trical compensate --krl`.
///
/// Returns `(text, report)`: the rewritten text and one dict per literal `{"line": int,
/// "name": str, "kind": "pose" | "axis", "old": list | None, "new": list | None, "error":
/// str | None}`; a literal that cannot be compensated (outside the joint limits,
/// unreachable, malformed) is left unchanged and has its `error` set — check it, nothing
/// raises.
#[pyfunction]
pub fn compensate_krl<'py>(
    py: Python<'py>,
    nominal: &Bound<'py, Robot>,
    calibrated: &Bound<'py, Robot>,
    text: &str,
) -> PyResult<(String, Bound<'py, PyList>)> {
    let (nom, cal) = (
        Chain::new(nominal.get().model()),
        Chain::new(calibrated.get().model()),
    );
    let text = text.to_owned();
    let (new_text, reports) = py.detach(move || krl_file::compensate_text(&text, &cal, &nom));
    let list = PyList::empty(py);
    for r in reports {
        let d = PyDict::new(py);
        d.set_item("line", r.line)?;
        d.set_item("name", r.name)?;
        d.set_item("kind", r.kind.name())?;
        d.set_item("old", r.old.map(|v| v.to_vec()))?;
        d.set_item("new", r.new.map(|v| v.to_vec()))?;
        d.set_item("error", r.error.map(|e| e.to_string()))?;
        list.append(d)?;
    }
    Ok((new_text, list))
}
