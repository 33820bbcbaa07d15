//! `trical.Cell` (the cell file), `trical.plan` (probe-pose planning: pool, DETMAX on O1,
//! travel order, without the GIL) and `trical.Plan` (the `plan.json` content).

use std::path::PathBuf;

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use trical_core::plan::{PlanOptions, plan_with_objective};
use trical_io::plan_file::PlanFile;

use crate::artifact::Artifact;
use crate::errors::io_err;
use crate::observability::observability_dict;
use crate::robot::Robot;

/// A cell file (`cell.toml`, docs/formats.md): the robot model and artifact files a
/// campaign uses, the controller and indicators, and the collision model `plan` checks
/// poses against. Relative paths in the file are resolved against its folder. Immutable.
#[pyclass(module = "trical", name = "Cell", frozen)]
#[derive(Debug, Clone)]
pub struct Cell {
    path: PathBuf,
    inner: trical_io::cell::Cell,
}

/// The content of a cell argument: a `trical.Cell`, or the path of a cell file (read).
pub(crate) fn cell_file_of(cell: &Bound<'_, PyAny>) -> PyResult<trical_io::cell::Cell> {
    if let Ok(c) = cell.cast::<Cell>() {
        Ok(c.get().inner.clone())
    } else if let Ok(path) = cell.extract::<PathBuf>() {
        trical_io::cell::Cell::read(&path).map_err(io_err)
    } else {
        Err(PyTypeError::new_err(format!(
            "cell: expected a trical.Cell or the path of a cell file, got {}",
            cell.get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        )))
    }
}

#[pymethods]
impl Cell {
    /// Read and validate a cell TOML file.
    ///
    /// Raises TricalIOError if the file cannot be read and ModelError if its content is
    /// malformed or invalid (a negative clearance, a box with min > max, …); both
    /// messages name the path.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Cell> {
        let inner = trical_io::cell::Cell::read(&path).map_err(io_err)?;
        Ok(Cell { path, inner })
    }

    /// The cell file this was read from, as given.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The robot driver: `"kukavarproxy"` or `"sim"`.
    #[getter]
    fn driver(&self) -> String {
        self.inner.robot.driver.clone()
    }

    /// The controller address (`host:port`), empty if the file gives none.
    #[getter]
    fn address(&self) -> String {
        self.inner.robot.address.clone()
    }

    /// The robot model file (`[robot] model`), resolved against the cell file's folder.
    #[getter]
    fn robot_model_path(&self) -> PathBuf {
        self.inner.robot.model.clone()
    }

    /// `driver = "sim"` only: the true robot model file the simulated cell moves
    /// (`[robot] truth`, resolved against the cell file's folder), or None: the model.
    #[getter]
    fn truth_model_path(&self) -> Option<PathBuf> {
        self.inner.robot.truth.clone()
    }

    /// The artifact file (`[artifact] file`), resolved against the cell file's folder.
    #[getter]
    fn artifact_path(&self) -> PathBuf {
        self.inner.artifact.file.clone()
    }

    /// Height of the table top in the world frame, mm: robot parts must stay above it
    /// (None: the cell file has no `[collision]`).
    #[getter]
    fn table_z_mm(&self) -> Option<f64> {
        self.inner.collision.as_ref().map(|c| c.table_z_mm)
    }

    /// The distance every collision check keeps in addition to the shapes, mm (None: no
    /// `[collision]`).
    #[getter]
    fn clearance_mm(&self) -> Option<f64> {
        self.inner.collision.as_ref().map(|c| c.clearance_mm)
    }

    /// The collision boxes (axis-aligned, world frame): dicts `{"name": str,
    /// "min_mm": [x, y, z], "max_mm": [x, y, z]}`, mm.
    #[getter]
    fn boxes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for b in self.inner.collision.iter().flat_map(|c| &c.boxes) {
            let d = PyDict::new(py);
            d.set_item("name", &b.name)?;
            d.set_item("min_mm", b.min_mm.to_vec())?;
            d.set_item("max_mm", b.max_mm.to_vec())?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The collision capsules: dicts `{"name": str, "frame": int, "from_mm": [x, y, z],
    /// "to_mm": [x, y, z], "radius_mm": float}`, mm, in frame -1 (world: cell parts),
    /// 0 (robot base), 1..6 (link frames) or 7 (the probe, in F6).
    #[getter]
    fn capsules<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for c in self.inner.collision.iter().flat_map(|c| &c.capsules) {
            let d = PyDict::new(py);
            d.set_item("name", &c.name)?;
            d.set_item("frame", c.frame)?;
            d.set_item("from_mm", c.from_mm.to_vec())?;
            d.set_item("to_mm", c.to_mm.to_vec())?;
            d.set_item("radius_mm", c.radius_mm)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The laser tracker of the validation step (`[tracker]`): a dict `{"xyz_mm": [x, y,
    /// z], "smr_direction_tool": [x, y, z], "acceptance_half_angle_deg": float,
    /// "nests_xyz_mm": [[x, y, z]] × 3 or None}`, mm and degrees (None: no `[tracker]`).
    #[getter]
    fn tracker<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(t) = &self.inner.tracker else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("xyz_mm", t.xyz_mm.to_vec())?;
        d.set_item("smr_direction_tool", t.smr_direction_tool.to_vec())?;
        d.set_item("acceptance_half_angle_deg", t.acceptance_half_angle_deg)?;
        d.set_item(
            "nests_xyz_mm",
            t.nests_xyz_mm
                .map(|n| n.iter().map(|p| p.to_vec()).collect::<Vec<_>>()),
        )?;
        Ok(Some(d))
    }

    /// Read the cell's robot model (`robot_model_path`). Raises TricalIOError or
    /// ModelError as `Robot.from_toml`.
    fn load_robot(&self) -> PyResult<Robot> {
        trical_io::read_robot(&self.inner.robot.model)
            .map(Robot::from_model)
            .map_err(io_err)
    }

    /// Read the cell's artifact (`artifact_path`). Raises TricalIOError or ModelError as
    /// `Artifact.from_toml`.
    fn load_artifact(&self) -> PyResult<Artifact> {
        trical_io::read_artifact(&self.inner.artifact.file)
            .map(Artifact::new)
            .map_err(io_err)
    }

    fn __repr__(&self) -> String {
        format!(
            "Cell(path={:?}, driver={:?}, boxes={}, capsules={})",
            self.path.display().to_string(),
            self.inner.robot.driver,
            self.inner.collision.as_ref().map_or(0, |c| c.boxes.len()),
            self.inner
                .collision
                .as_ref()
                .map_or(0, |c| c.capsules.len())
        )
    }
}

/// A probe-pose plan (the content of `plan.json`, docs/formats.md): the poses
/// `trical measure` runs, in execution order, with how the pool was filtered and the
/// observability of the chosen set. Joint values in degrees. Immutable.
#[pyclass(module = "trical", name = "Plan", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    file: PlanFile,
}

impl Plan {
    /// The plan file.
    pub(crate) fn file(&self) -> &PlanFile {
        &self.file
    }

    fn joints<'py>(
        &self,
        py: Python<'py>,
        f: impl Fn(&trical_io::plan_file::PlannedPose) -> [f64; 6],
    ) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 6]> = self.file.poses.iter().map(f).collect();
        Array2::from(rows).into_pyarray(py)
    }
}

#[pymethods]
impl Plan {
    /// Read a plan file (`plan.json`).
    ///
    /// Raises TricalIOError if the file cannot be read and MeasurementError, naming the
    /// file (and the line), if it is not a plan file or holds a non-finite joint value.
    #[staticmethod]
    fn from_json(path: PathBuf) -> PyResult<Plan> {
        PlanFile::read(&path)
            .map(|file| Plan { file })
            .map_err(io_err)
    }

    /// The plan as JSON text (the `plan.json` format).
    fn to_json(&self) -> String {
        self.file.to_json()
    }

    /// Write the plan as `plan.json`, whole or not at all (temporary file, then rename).
    /// Raises TricalIOError, naming the path, if the file cannot be written.
    fn write(&self, path: PathBuf) -> PyResult<()> {
        self.file.write(&path).map_err(io_err)
    }

    /// The name of the robot model the plan was made for.
    #[getter]
    fn robot(&self) -> String {
        self.file.robot.clone()
    }

    /// The ball id of each pose, shape (N,), int64.
    #[getter]
    fn ball<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.file
            .poses
            .iter()
            .map(|p| i64::from(p.ball))
            .collect::<Array1<i64>>()
            .into_pyarray(py)
    }

    /// The probe poses: joints putting the nominal TCP on the ball centre, degrees,
    /// shape (N, 6).
    #[getter]
    fn probe_deg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.joints(py, |p| p.probe_deg)
    }

    /// The approach poses: the probe orientation backed off along the approach axis,
    /// degrees, shape (N, 6).
    #[getter]
    fn approach_deg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.joints(py, |p| p.approach_deg)
    }

    /// The number of candidate poses that passed every check.
    #[getter]
    fn pool_size(&self) -> usize {
        self.file.pool_size
    }

    /// The candidates dropped, by reason: `{"joint_limits", "collision", "singular",
    /// "contact", "unreachable"}` → count.
    #[getter]
    fn rejected<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.file.rejected;
        let d = PyDict::new(py);
        for (k, v) in [
            ("joint_limits", r.joint_limits),
            ("collision", r.collision),
            ("singular", r.singular),
            ("contact", r.contact),
            ("unreachable", r.unreachable),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// O1…O5 of the chosen set, `{"O1": …, …, "O5": …}`, the Jacobian's columns scaled by
    /// their RMS over the whole pool (the scaling DETMAX compared subsets with).
    #[getter]
    fn observability<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.file
            .observability
            .as_ref()
            .map(|o| observability_dict(py, o))
            .transpose()
    }

    /// Estimated travel time through the probe poses in order at full axis speed, s.
    #[getter]
    fn travel_s(&self) -> f64 {
        self.file.travel_s
    }

    /// The estimated time the campaign keeps the cell busy, s (robot motions, settling,
    /// centring, the operator's placement trips; docs/formats.md), or None for a plan
    /// read from a file that has none.
    #[getter]
    fn cell_time_s(&self) -> Option<f64> {
        self.file.cell_time_s
    }

    fn __len__(&self) -> usize {
        self.file.poses.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Plan(robot={:?}, poses={}, pool_size={}, O1={:.4e}, travel_s={:.1})",
            self.file.robot,
            self.file.poses.len(),
            self.file.pool_size,
            self.file.observability.map_or(f64::NAN, |o| o.O1),
            self.file.travel_s
        )
    }
}

/// Plan `per_ball` probe poses at every ball of `artifact` for the nominal `robot` in
/// `cell` (a Cell or the path of a cell file; its collision model is used): a pool of
/// `pool` probe orientations over all balls (each up to 8 IK branches), the candidates
/// that are inside the joint limits, away from singularities, collision-free (probe and
/// approach pose) and clear of the ball's stem; DETMAX on O1 over the model's
/// `[identify]` parameters (`starts` starts, `seed`); an execution order with short travel.
/// Approach poses are backed off `clearance_mm` along the approach axis.
/// `objective="accuracy"` then exchanges the poses to minimise the mean predicted
/// position variance over `validation_q_deg` ((N, 6), degrees; required with it).
/// `budget_min`: as many poses per ball as that much cell time holds (`per_ball` the
/// first guess; `trical plan --budget-min`). `payloads_kg`: the payloads the probe may
/// carry; each pose gets one (`trical plan --payloads`). Runs without the GIL.
#[pyfunction(name = "plan")]
#[pyo3(signature = (robot, artifact, cell, *, per_ball=20, pool=4000, seed=0, starts=4,
    clearance_mm=30.0, harmonics=false, objective="o1", validation_q_deg=None,
    budget_min=None, payloads_kg=None))]
#[allow(clippy::too_many_arguments)]
pub fn plan_py(
    py: Python<'_>,
    robot: &Bound<'_, Robot>,
    artifact: &Bound<'_, Artifact>,
    cell: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = crate::convert::whole_usize)] per_ball: usize,
    #[pyo3(from_py_with = crate::convert::whole_usize)] pool: usize,
    #[pyo3(from_py_with = crate::convert::whole_u64)] seed: u64,
    #[pyo3(from_py_with = crate::convert::whole_usize)] starts: usize,
    clearance_mm: f64,
    harmonics: bool,
    objective: &str,
    validation_q_deg: Option<crate::robot::ArrayIn<'_>>,
    budget_min: Option<f64>,
    payloads_kg: Option<Vec<f64>>,
) -> PyResult<Plan> {
    let objective =
        trical_core::plan::Objective::parse(objective).map_err(crate::errors::arg_err)?;
    let validation = validation_q_deg
        .map(|v| crate::convert::joint_rows_from_deg(&v.as_array(), "validation_q_deg"))
        .transpose()?;
    let cell_file = cell_file_of(cell)?;
    let collision = cell_file
        .collision()
        .map_err(crate::simcell::cell_err)?
        .clone();
    let settings = cell_file.campaign_settings(None);
    // Counts, clearance and payloads are checked by `PlanOptions::validate` (core), as
    // for `trical plan`.
    let (model, art) = (robot.get().model(), artifact.get().inner());
    // `harmonics`: plan for `identify(harmonics=True)`, as `trical plan --harmonics`.
    let planned = harmonics.then(|| model.with_harmonics_identified());
    let model = planned.as_ref().unwrap_or(model);
    let file = py
        .detach(|| {
            let mut plan_with = |per_ball: usize| {
                let mut opts = PlanOptions {
                    pool_orientations: pool,
                    per_ball,
                    approach_clearance_mm: clearance_mm,
                    payloads_kg: payloads_kg.clone().unwrap_or_default(),
                    ..PlanOptions::default()
                };
                opts.detmax.seed = seed;
                opts.detmax.starts = starts;
                plan_with_objective(
                    model,
                    art,
                    &collision,
                    &opts,
                    objective,
                    validation.as_deref(),
                    &mut |_, _, _| {},
                )
            };
            trical_io::cell_time::plan_per_ball_or_budget(
                budget_min.map(|m| m * 60.0),
                per_ball,
                model,
                art,
                &settings,
                &mut plan_with,
            )
            .map(|p| PlanFile::new(&model.name, &p).with_cell_time(model, art, &settings))
        })
        .map_err(crate::errors::arg_err)?;
    Ok(Plan { file })
}

/// The robot model, collision model and tracker of a `plan_validation`/`plan_tracker`
/// call: the cell's `[collision]` and `[tracker]` (a ModelError naming the file if
/// either is missing).
fn tracker_cell(
    cell: &Bound<'_, PyAny>,
) -> PyResult<(
    trical_core::collision::CollisionModel,
    trical_core::TrackerSetup,
)> {
    let file = cell_file_of(cell)?;
    let collision = file.collision().map_err(crate::simcell::cell_err)?.clone();
    let tracker = file.tracker().map_err(crate::simcell::cell_err)?.clone();
    Ok((collision, tracker))
}

/// Degrees of joint sets in rad, as an (N, 6) array.
fn degrees_array<'py>(py: Python<'py>, qs: &[[f64; 6]]) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<[f64; 6]> = qs.iter().map(|q| q.map(f64::to_degrees)).collect();
    Array2::from(rows).into_pyarray(py)
}

/// The rejection counts of a validation pool as a dict.
fn rejections_dict<'py>(
    py: Python<'py>,
    r: &trical_core::plan_tracker::ValidationRejections,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("limits", r.limits),
        ("smr_angle", r.smr_angle),
        ("line_of_sight", r.line_of_sight),
        ("collision", r.collision),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// `count` validation poses for the laser tracker of `cell` (thesis §4.1, §5.2; what
/// `trical plan validation` writes): random joint sets 5° inside the limits of the nominal
/// `robot` with the SMR facing the tracker within its acceptance half-angle, the beam from
/// the SMR to the tracker clear of the robot's and the probe's capsules, and no collision
/// with the table or the robot itself (the artifact is removed for validation).
/// `cell` is a Cell or the path of a cell file with `[tracker]` and `[collision]`.
/// Deterministic for a seed. Returns the joints in degrees, shape (count, 6). Runs
/// without the GIL.
#[pyfunction(name = "plan_validation")]
#[pyo3(signature = (robot, cell, *, count=500, seed=0))]
pub fn plan_validation_py<'py>(
    py: Python<'py>,
    robot: &Bound<'py, Robot>,
    cell: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::convert::whole_usize)] count: usize,
    #[pyo3(from_py_with = crate::convert::whole_u64)] seed: u64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    use trical_core::plan_tracker::{ValidationOptions, validation_poses};
    let (collision, tracker) = tracker_cell(cell)?;
    let model = robot.get().model();
    let o = ValidationOptions {
        count,
        seed,
        ..ValidationOptions::default()
    };
    let pool = py
        .detach(|| validation_poses(model, &collision, &tracker, &o))
        .map_err(crate::errors::arg_err)?;
    Ok(degrees_array(py, &pool.poses))
}

/// The tracker calibration's `count` poses for `cell` (thesis §5.4; what `trical plan
/// tracker` writes): a pool of `pool` validation-like poses (as `plan_validation`, another
/// random stream), DETMAX on O1 of the TCP point over the model's `[identify]` parameters
/// (`starts` starts, `seed`), ordered for short travel. Returns a dict
/// `{"poses_deg": (count, 6) array, "observability": {"O1": …, …}, "pool_size": int,
/// "rejected": {"limits", "smr_angle", "line_of_sight", "collision"} → count}`. Runs
/// without the GIL.
#[pyfunction(name = "plan_tracker")]
#[pyo3(signature = (robot, cell, *, count=80, pool=4000, seed=0, starts=4))]
pub fn plan_tracker_py<'py>(
    py: Python<'py>,
    robot: &Bound<'py, Robot>,
    cell: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::convert::whole_usize)] count: usize,
    #[pyo3(from_py_with = crate::convert::whole_usize)] pool: usize,
    #[pyo3(from_py_with = crate::convert::whole_u64)] seed: u64,
    #[pyo3(from_py_with = crate::convert::whole_usize)] starts: usize,
) -> PyResult<Bound<'py, PyDict>> {
    use trical_core::detmax::DetmaxOptions;
    if starts == 0 {
        return Err(PyValueError::new_err("starts: must be at least 1"));
    }
    let (collision, tracker) = tracker_cell(cell)?;
    let model = robot.get().model();
    let d = DetmaxOptions {
        starts,
        seed,
        ..DetmaxOptions::default()
    };
    let p = py
        .detach(|| {
            trical_core::plan_tracker::tracker_plan(model, &collision, &tracker, count, pool, &d)
        })
        .map_err(crate::errors::arg_err)?;
    let out = PyDict::new(py);
    out.set_item("poses_deg", degrees_array(py, &p.poses))?;
    out.set_item("observability", observability_dict(py, &p.observability)?)?;
    out.set_item("pool_size", p.pool_size)?;
    out.set_item("rejected", rejections_dict(py, &p.rejected)?)?;
    Ok(out)
}
