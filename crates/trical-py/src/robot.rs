//! `trical.Robot`: a robot model and its compiled chain, with FK, IK, holding torques and
//! the parameter vector. Millimetres and degrees on the outside, radians inside.

use std::path::PathBuf;

use numpy::ndarray::{Array2, Array3};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLikeDyn, PyArrayMethods,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use trical_core::params::NAMES;
use trical_core::simd::Isa;
use trical_core::{Chain, IkSolution, ParamId, RobotModel, Workspace, batch};

use crate::convert::{
    config_strs, frame_to_array, joint_rows_from_deg, joints_arg, joints_from_deg, joints_to_deg,
    pose_to_frame, write_frame,
};
use crate::errors::{core_err, io_err, model_err};

/// A refused `out=` array.
fn out_err(why: &str) -> PyErr {
    PyValueError::new_err(format!("out: {why}"))
}

/// The buffer of a caller's `out=` array: refused unless it has `shape` and is
/// C-contiguous (the results are written row after row).
fn out_slice<'a, D: numpy::ndarray::Dimension>(
    rw: &'a mut numpy::PyReadwriteArray<'_, f64, D>,
    shape: &[usize],
) -> PyResult<&'a mut [f64]> {
    let got = rw.shape().to_vec();
    if got.as_slice() != shape {
        return Err(out_err(&format!(
            "expected shape {shape:?} for these joints, got {got:?}"
        )));
    }
    rw.as_slice_mut()
        .map_err(|_| out_err("must be a C-contiguous float64 array"))
}

/// Array-like input of floats of any shape (lists, tuples, arrays of any numeric dtype).
pub(crate) type ArrayIn<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// A six-axis robot model (MDH+β chain, base and tool frames, masses, payload, joint
/// compliances) with forward and inverse kinematics and static holding torques.
///
/// Units: millimetres and degrees in every argument and result; torques in N·m;
/// compliances in degrees per N·m. A Robot is immutable: `with_parameters` returns a new one.
#[pyclass(module = "trical", name = "Robot", frozen)]
#[derive(Debug, Clone)]
pub struct Robot {
    model: RobotModel,
    chain: Chain,
}

impl Robot {
    /// A Robot of a core model (the chain compiled once).
    pub(crate) fn from_model(model: RobotModel) -> Robot {
        let chain = Chain::new(&model);
        Robot { model, chain }
    }

    /// The core model.
    pub(crate) fn model(&self) -> &RobotModel {
        &self.model
    }

    fn solve(&self, py: Python<'_>, pose: &ArrayIn<'_>) -> PyResult<Vec<IkSolution>> {
        let target = pose_to_frame(&pose.as_array(), "pose")?;
        let chain = self.chain;
        let sols = py.detach(move || chain.ik(&target)).map_err(core_err)?;
        Ok(sols.iter().copied().collect())
    }
}

#[pymethods]
impl Robot {
    /// Read a robot model TOML file (see docs/formats.md).
    ///
    /// Raises TricalIOError if the file cannot be read and ModelError if its content is
    /// malformed or invalid; both messages name the path.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Robot> {
        trical_io::read_robot(&path)
            .map(Robot::from_model)
            .map_err(io_err)
    }

    /// Parse a robot model from TOML text. Raises ModelError if it is malformed or invalid.
    #[staticmethod]
    fn from_toml_str(text: &str) -> PyResult<Robot> {
        RobotModel::from_toml_str(text)
            .map(Robot::from_model)
            .map_err(core_err)
    }

    /// Import the six-axis chain of a URDF (plain XML) exactly: `tip` (default `tool0`,
    /// else the end of the longest chain), `base` (default the root link), `name`
    /// (default the URDF's robot name). What the import had to decide or could not find
    /// (no inertials, ignored passive joints) is issued as Python warnings.
    ///
    /// Raises TricalIOError if the file cannot be read and ModelError if it is not a
    /// six-axis revolute chain; the messages name the path and the XML line.
    #[staticmethod]
    #[pyo3(signature = (path, tip=None, base=None, name=None))]
    fn from_urdf(
        py: Python<'_>,
        path: PathBuf,
        tip: Option<String>,
        base: Option<String>,
        name: Option<String>,
    ) -> PyResult<Robot> {
        let opts = trical_io::urdf::ImportOptions { base, tip, name };
        let imp = trical_io::urdf::read_urdf(&path, &opts).map_err(io_err)?;
        let warn = py.import("warnings")?.getattr("warn")?;
        for n in &imp.notes {
            warn.call1((format!("{}: {n}", path.display()),))?;
        }
        Ok(Robot::from_model(imp.model))
    }

    /// The model as URDF text for ROS/MoveIt: the (calibrated) geometry as joint origins,
    /// limits, masses; exact for the rigid FK. Compliance has no URDF form (the file's
    /// header comment gives the values).
    fn to_urdf(&self) -> String {
        trical_io::urdf::model_to_urdf(&self.model)
    }

    /// The model as TOML text (the file format; comments are not kept).
    fn to_toml(&self) -> String {
        self.model.to_toml_string()
    }

    /// Write the model as a TOML file, whole or not at all (temporary file, then rename).
    ///
    /// Raises TricalIOError, naming the path, if the file cannot be written.
    fn save_toml(&self, path: PathBuf) -> PyResult<()> {
        trical_io::write_atomic(&path, self.model.to_toml_string().as_bytes()).map_err(io_err)
    }

    /// The model's human-readable name.
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    /// Pickle support: a Robot pickles as its TOML text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.get_type::<Robot>().getattr("from_toml_str")?;
        Ok((rebuild, (self.model.to_toml_string(),)))
    }

    fn __repr__(&self) -> String {
        format!("Robot(name={:?})", self.model.name)
    }

    /// Forward kinematics: the world → TCP transform of joint values `q_deg` (6 values,
    /// degrees) as a (4, 4) homogeneous matrix, translation in mm, joint compliance applied.
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q_deg: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = joints_arg(q_deg, "q_deg")?;
        let mut ws = Workspace::new();
        let tcp = self.chain.pose(&q, &mut ws);
        Ok(frame_to_array(&tcp).into_pyarray(py))
    }

    /// Forward kinematics of many joint vectors: `q_deg` is (N, 6) in degrees, the result
    /// (N, 4, 4) world → TCP transforms in mm, compliance applied. Runs without the GIL.
    /// A rigid model skips the torque pass (`Chain::pose`); batches of many thousand poses
    /// are split over the cores (the same numbers either way). `out`: a C-contiguous,
    /// writeable (N, 4, 4) float64 array to write into and return (no allocation).
    #[pyo3(signature = (q_deg, *, out=None))]
    fn fk_many<'py>(
        &self,
        py: Python<'py>,
        q_deg: ArrayIn<'py>,
        out: Option<Bound<'py, PyArray3<f64>>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let qs = joint_rows_from_deg(&q_deg.as_array(), "q_deg")?;
        let chain = self.chain;
        let isa = Isa::detect();
        let n = qs.len();
        let out = match out {
            Some(a) => a,
            None => PyArray3::zeros(py, [n, 4, 4], false),
        };
        {
            let mut rw = out.try_readwrite().map_err(|e| out_err(&e.to_string()))?;
            let buf = out_slice(&mut rw, &[n, 4, 4])?;
            py.detach(move || {
                batch::poses_row_major(&chain, &qs, buf, batch::available_threads(), isa);
            });
        }
        Ok(out)
    }

    /// The world frames F0 (base) .. F6 (flange) of joint values `q_deg` (6 values,
    /// degrees) as a (7, 4, 4) array of homogeneous matrices in mm, compliance applied.
    fn link_frames<'py>(
        &self,
        py: Python<'py>,
        q_deg: ArrayIn<'py>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = joints_from_deg(&q_deg.as_array(), "q_deg")?;
        let mut ws = Workspace::new();
        self.chain.fk(&q, &mut ws);
        let mut out = vec![0.0; 7 * 16];
        for (f, o) in ws.frames.iter().zip(out.chunks_exact_mut(16)) {
            write_frame(f, o);
        }
        let arr = Array3::from_shape_vec((7, 4, 4), out)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(arr.into_pyarray(py))
    }

    /// Holding torques of joint values `q_deg` (6 values, degrees): the torque (N·m) each
    /// joint must exert to hold the arm and payload still against gravity, evaluated on
    /// the undeflected chain. Shape (6,).
    fn holding_torques<'py>(
        &self,
        py: Python<'py>,
        q_deg: ArrayIn<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = joints_from_deg(&q_deg.as_array(), "q_deg")?;
        let mut ws = Workspace::new();
        let tau = self.chain.holding_torques(&q, &mut ws);
        Ok(PyArray1::from_slice(py, &tau))
    }

    /// Holding torques of many joint vectors: `q_deg` is (N, 6) in degrees, the result
    /// (N, 6) in N·m. Runs without the GIL.
    /// `out`: a C-contiguous, writeable (N, 6) float64 array to write into and return.
    #[pyo3(signature = (q_deg, *, out=None))]
    fn holding_torques_many<'py>(
        &self,
        py: Python<'py>,
        q_deg: ArrayIn<'py>,
        out: Option<Bound<'py, PyArray2<f64>>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let qs = joint_rows_from_deg(&q_deg.as_array(), "q_deg")?;
        let chain = self.chain;
        let isa = Isa::detect();
        let n = qs.len();
        let out = match out {
            Some(a) => a,
            None => PyArray2::zeros(py, [n, 6], false),
        };
        {
            let mut rw = out.try_readwrite().map_err(|e| out_err(&e.to_string()))?;
            let buf = out_slice(&mut rw, &[n, 6])?;
            py.detach(move || {
                batch::holding_torques(&chain, &qs, buf, batch::available_threads(), isa);
            });
        }
        Ok(out)
    }

    /// Inverse kinematics: every joint solution (degrees, shape (6,) each), at most one per
    /// configuration, inside the joint limits, whose TCP is at `pose`.
    ///
    /// `pose` is a (4, 4) homogeneous world → TCP matrix in mm, or
    /// `[x, y, z, alpha, beta, gamma]` in mm and degrees (`Tr(x,y,z) Rz(alpha) Ry(beta)
    /// Rx(gamma)`). Analytic for models of the KR AGILUS family without compliance,
    /// numerical (seeded analytically) otherwise. Raises KinematicsError if there is none.
    fn ik<'py>(
        &self,
        py: Python<'py>,
        pose: ArrayIn<'py>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        Ok(self
            .solve(py, &pose)?
            .iter()
            .map(|s| joints_to_deg(&s.q).into_pyarray(py))
            .collect())
    }

    /// Like `ik`, with the configuration of each solution: a list of dicts
    /// `{"q_deg": ndarray (6,) degrees, "shoulder": "front"|"back", "elbow": "up"|"down",
    /// "wrist": "noflip"|"flip"}`; the flags are None for a chain in no analytic family.
    fn ik_solutions<'py>(
        &self,
        py: Python<'py>,
        pose: ArrayIn<'py>,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.solve(py, &pose)?
            .iter()
            .map(|s| {
                let d = PyDict::new(py);
                d.set_item("q_deg", joints_to_deg(&s.q).into_pyarray(py))?;
                // A chain in no analytic family has no configuration flags: None.
                let (sh, el, wr) = config_strs(&s.config);
                let flag = |v: &'static str| s.has_config.then_some(v);
                d.set_item("shoulder", flag(sh))?;
                d.set_item("elbow", flag(el))?;
                d.set_item("wrist", flag(wr))?;
                Ok(d)
            })
            .collect()
    }

    /// The configuration flags of joint values `q_deg` (6 values, degrees):
    /// `{"shoulder": "front"|"back", "elbow": "up"|"down", "wrist": "noflip"|"flip"}`.
    fn configuration<'py>(
        &self,
        py: Python<'py>,
        q_deg: ArrayIn<'py>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let q = joints_from_deg(&q_deg.as_array(), "q_deg")?;
        let c = self.chain.configuration(&q).map_err(core_err)?;
        let (sh, el, wr) = config_strs(&c);
        let d = PyDict::new(py);
        d.set_item("shoulder", sh)?;
        d.set_item("elbow", el)?;
        d.set_item("wrist", wr)?;
        Ok(d)
    }

    /// Whether IK of this model is solved analytically (a KR AGILUS family member without
    /// compliance); otherwise `ik` runs the numerical solver.
    fn is_analytic(&self) -> bool {
        self.chain.is_analytic()
    }

    /// All 72 parameters by their stable names (`alpha0`, `a0`, `beta0`, `theta1`, `d1`,
    /// `c1`, …, `base_x` … `base_gamma`, `tool_x` … `tool_gamma`, then `theta1_sin1` …
    /// `theta6_cos2`), in vector order, in
    /// their outside units (mm, deg, deg/Nm; see `parameter_units`).
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, v) in NAMES.iter().zip(self.model.parameter_vector()) {
            d.set_item(*name, v)?;
        }
        Ok(d)
    }

    /// The unit of every parameter: `"mm"`, `"deg"` or `"deg/Nm"`.
    #[staticmethod]
    fn parameter_units(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        for p in ParamId::all() {
            d.set_item(p.name(), p.unit().symbol())?;
        }
        Ok(d)
    }

    /// The value of one parameter (mm, deg or deg/Nm). Raises ModelError for an unknown name.
    fn get(&self, name: &str) -> PyResult<f64> {
        self.model.get_by_name(name).map_err(core_err)
    }

    /// A new Robot with some parameters changed: `values` maps names to values in their
    /// outside units (mm, deg, deg/Nm). Raises ModelError for an unknown name or a
    /// non-finite value; this Robot is left unchanged.
    fn with_parameters(&self, values: &Bound<'_, PyAny>) -> PyResult<Robot> {
        let items = values.call_method0("items").map_err(|_| {
            PyTypeError::new_err("values: expected a mapping of parameter names to floats")
        })?;
        let mut model = self.model.clone();
        for item in items.try_iter()? {
            let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item?.extract()?;
            let name: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("values: parameter names must be str, got {k}"))
            })?;
            let value: f64 = v.extract().map_err(|_| {
                PyTypeError::new_err(format!("values[{name:?}]: expected a float, got {v}"))
            })?;
            model.set_by_name(&name, value).map_err(model_err)?;
        }
        model.validate().map_err(model_err)?;
        Ok(Robot::from_model(model))
    }

    /// The names of the parameters to identify: the model file's `[identify]` list, or
    /// the thesis' 31 by default.
    fn identified_parameter_names(&self) -> Vec<&'static str> {
        self.model
            .identified_parameters()
            .iter()
            .map(|p| p.name())
            .collect()
    }

    /// The joint limits, degrees: shape (6, 2), rows [min, max] of joints 1..6.
    fn joint_limits_deg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 2]> = self.model.joints.iter().map(|j| j.limits_deg).collect();
        Array2::from(rows).into_pyarray(py)
    }
}
