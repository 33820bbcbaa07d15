//! `trical.SimCell`: the simulated cell for a script — the true robot with the TriCal
//! probe, running a plan through the same campaign runner as `trical measure` — and
//! `trical.Campaign`, what one run recorded.
//!
//! Two ways to run it:
//! - in process (default): `trical_io::simcell::SimCell`, what `trical demo` and
//!   `trical measure` with `driver = "sim"` use;
//! - `serve=True` (unix): the simulated cell on the real protocols
//!   (`trical_io::simulated_cell::SimulatedCell`, what `trical sim serve` runs): a virtual
//!   KUKA controller speaking KUKAVARPROXY on 127.0.0.1 and three virtual Sylvac
//!   indicators on pseudo-terminals, so outside clients (`trical measure` with a
//!   `kukavarproxy` cell file, py-openshowvar, a serial terminal) can talk to it while the
//!   script runs; `measure` then goes through those sockets and ports too.
//!
//! The cell is a context manager: leaving the `with` block stops the controller and the
//! indicators and closes their ports.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use trical_core::sim::Unmodelled;
use trical_core::{Artifact as CoreArtifact, Joints, RobotModel};
use trical_io::campaign::{self, CampaignError, CampaignSettings, Progress, Summary};
use trical_io::centering::CenteringSettings;

use crate::artifact::Artifact;
use crate::convert::{frame_to_array, joints_from_deg};
use crate::errors::{DeviceError, TricalError, campaign_err, io_err};
use crate::measurements::Measurements;
use crate::plan::{Plan, cell_file_of};
use crate::robot::{ArrayIn, Robot};

use trical_core::sim::physics::HOME_DEG;

/// The cell on the real protocols, with the runtime that drives it.
#[cfg(unix)]
#[derive(Debug)]
struct Served {
    rt: tokio::runtime::Runtime,
    cell: Option<trical_io::simulated_cell::SimulatedCell>,
}

#[derive(Debug)]
enum Running {
    InProcess(trical_io::simcell::SimCell),
    #[cfg(unix)]
    Served(Box<Served>),
}

/// The simulated TriCal cell: a true robot (`truth`) carrying the probe, the balls of
/// `artifact`, the robot's repeatability, optional unmodelled (cyclic) joint errors. Use it as a
/// context manager; `measure` runs a plan like `trical measure` does and returns what was
/// recorded.
///
/// `serve=True` (unix only) runs it on the real protocols: a virtual KUKA controller at
/// `address` (KUKAVARPROXY on 127.0.0.1, `port` 0 = any free one) and three virtual Sylvac
/// indicators on the pseudo-terminals `indicator_ports`, `time_scale` times faster than
/// real time; `measure` then drives them over the socket and the serial lines.
#[pyclass(module = "trical", name = "SimCell")]
#[derive(Debug)]
pub struct SimCell {
    running: Option<Running>,
    truth: RobotModel,
    artifact: CoreArtifact,
    centering: CenteringSettings,
    seed: u64,
}

/// Settings of `SimCell.__init__` that `from_cell` shares.
struct Setup {
    truth: RobotModel,
    artifact: CoreArtifact,
    seed: u64,
    home: Joints,
    unmodelled: Unmodelled,
    encoder_noise_deg: f64,
    centering: CenteringSettings,
}

#[allow(clippy::too_many_arguments)]
fn setup(
    truth: RobotModel,
    artifact: CoreArtifact,
    seed: u64,
    home_deg: Option<ArrayIn<'_>>,
    unmodelled_deg: f64,
    encoder_noise_deg: f64,
    centering: CenteringSettings,
) -> PyResult<Setup> {
    for (what, v) in [
        ("unmodelled_deg", unmodelled_deg),
        ("encoder_noise_deg", encoder_noise_deg),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "{what}: {v} is not a finite angle ≥ 0 in degrees"
            )));
        }
    }
    let home = match home_deg {
        Some(h) => joints_from_deg(&h.as_array(), "home_deg")?,
        None => HOME_DEG.map(f64::to_radians),
    };
    Ok(Setup {
        unmodelled: Unmodelled::draw(unmodelled_deg, seed),
        encoder_noise_deg,
        truth,
        artifact,
        seed,
        home,
        centering,
    })
}

impl SimCell {
    fn start(s: Setup, serve: bool, port: u16, time_scale: f64) -> PyResult<SimCell> {
        let running = if serve {
            Self::serve(&s, port, time_scale)?
        } else {
            let cell = trical_io::simcell::SimCell::new(&s.truth, &s.artifact, s.home, s.seed);
            cell.set_unmodelled(s.unmodelled);
            cell.set_encoder_noise_deg(s.encoder_noise_deg);
            Running::InProcess(cell)
        };
        Ok(SimCell {
            running: Some(running),
            truth: s.truth,
            artifact: s.artifact,
            centering: s.centering,
            seed: s.seed,
        })
    }

    #[cfg(unix)]
    fn serve(s: &Setup, port: u16, time_scale: f64) -> PyResult<Running> {
        use trical_io::simulated_cell::{CellOptions, SimulatedCell};
        if !(time_scale.is_finite() && time_scale > 0.0) {
            return Err(PyValueError::new_err(format!(
                "time_scale: {time_scale} is not a positive number"
            )));
        }
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .map_err(|e| TricalError::new_err(format!("simulated cell: runtime: {e}")))?;
        let opts = CellOptions {
            port,
            time_scale,
            seed: s.seed,
            initial_joints: Some(s.home.map(f64::to_degrees)),
            repeatability_deg: s.encoder_noise_deg,
            unmodelled: s.unmodelled,
            ..CellOptions::default()
        };
        let cell = rt
            .block_on(SimulatedCell::start(s.truth.clone(), &s.artifact, opts))
            .map_err(|e| DeviceError::new_err(format!("simulated cell: {e}")))?;
        Ok(Running::Served(Box::new(Served {
            rt,
            cell: Some(cell),
        })))
    }

    #[cfg(not(unix))]
    fn serve(_: &Setup, _: u16, _: f64) -> PyResult<Running> {
        Err(TricalError::new_err(
            "SimCell(serve=True): the virtual indicators need unix pseudo-terminals; use the \
             in-process cell (serve=False) on this platform",
        ))
    }

    fn running(&self) -> PyResult<&Running> {
        self.running
            .as_ref()
            .ok_or_else(|| TricalError::new_err("SimCell: the cell is closed"))
    }

    #[cfg(unix)]
    fn served_cell(&self) -> Option<&trical_io::simulated_cell::SimulatedCell> {
        match self.running.as_ref()? {
            Running::Served(s) => s.cell.as_ref(),
            Running::InProcess(_) => None,
        }
    }
}

/// The centring settings of `measure`: the cell's, with the keyword overrides.
fn centering_of(
    base: CenteringSettings,
    tolerance_um: Option<f64>,
    max_step_mm: Option<f64>,
    max_iterations: Option<usize>,
    accept_below_mm: Option<f64>,
) -> PyResult<CenteringSettings> {
    let positive = |what: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(PyValueError::new_err(format!(
                "{what}: {v} is not a positive number"
            )))
        }
    };
    let mut c = base;
    if let Some(t) = tolerance_um {
        c.tolerance_mm = positive("tolerance_um", t)? * 1e-3;
    }
    if let Some(s) = max_step_mm {
        c.max_step_mm = positive("max_step_mm", s)?;
    }
    if let Some(n) = max_iterations {
        if n == 0 {
            return Err(PyValueError::new_err("max_iterations: must be at least 1"));
        }
        c.max_iterations = n;
    }
    if let Some(a) = accept_below_mm {
        c.accept_below_mm = Some(positive("accept_below_mm", a)?);
    }
    Ok(c)
}

/// Calls the Python progress callback and watches for Ctrl-C between motions; a Python
/// error (KeyboardInterrupt included) stops the campaign cleanly and is raised afterwards.
struct Watcher {
    callback: Option<Py<PyAny>>,
    stop: Arc<AtomicBool>,
    error: Mutex<Option<PyErr>>,
}

impl Watcher {
    fn on_progress(&self, p: Progress) {
        if self.stop.load(Ordering::SeqCst) {
            return;
        }
        let r = Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            if let Some(cb) = &self.callback {
                cb.call1(py, (p.done, p.total, p.iteration, p.residual_mm))?;
            }
            Ok(())
        });
        if let Err(e) = r {
            if let Ok(mut slot) = self.error.lock() {
                *slot = Some(e);
            }
            self.stop.store(true, Ordering::SeqCst);
        }
    }

    fn take_error(&self) -> Option<PyErr> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }
}

#[pymethods]
impl SimCell {
    /// Start a simulated cell with the true robot `truth` and the balls of `artifact`.
    ///
    /// `seed`: motion and reading noise. `home_deg`: the joints the arm starts at (6
    /// values, degrees; default the KUKA home [0, -90, 90, 0, 45, 0]). `unmodelled_deg`:
    /// cyclic joint errors up to this many degrees that no calibration model can represent
    /// (0 = none). `encoder_noise_deg`: σ of the error between the reported and the actual
    /// joints after each motion, degrees (the robot's repeatability, ≈ 0.03 mm RP at
    /// 1e-3; 0 = exact joints). Both cells, in process and served, share one physics
    /// (`trical_core::sim::physics`). `serve`, `port`, `time_scale`: see the class. The
    /// centring settings default to 3 µm tolerance, 1 mm step, 20 moves.
    #[new]
    #[pyo3(signature = (truth, artifact, *, seed=1, home_deg=None, unmodelled_deg=0.0,
        encoder_noise_deg=1e-3, serve=false, port=0, time_scale=100.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        truth: &Bound<'_, Robot>,
        artifact: &Bound<'_, Artifact>,
        seed: u64,
        home_deg: Option<ArrayIn<'_>>,
        unmodelled_deg: f64,
        encoder_noise_deg: f64,
        serve: bool,
        port: u16,
        time_scale: f64,
    ) -> PyResult<SimCell> {
        let s = setup(
            truth.get().model().clone(),
            artifact.get().inner().clone(),
            seed,
            home_deg,
            unmodelled_deg,
            encoder_noise_deg,
            CenteringSettings::default(),
        )?;
        SimCell::start(s, serve, port, time_scale)
    }

    /// A simulated cell from a cell file (a Cell or its path) with `driver = "sim"`: the
    /// true robot is its `[robot] truth` model (or `model` if it gives none), the balls
    /// its artifact, the centring settings its `[centering]`. Other arguments as the
    /// constructor.
    #[staticmethod]
    #[pyo3(signature = (cell, *, seed=1, home_deg=None, unmodelled_deg=0.0,
        encoder_noise_deg=1e-3, serve=false, port=0, time_scale=100.0))]
    #[allow(clippy::too_many_arguments)]
    fn from_cell(
        cell: &Bound<'_, PyAny>,
        seed: u64,
        home_deg: Option<ArrayIn<'_>>,
        unmodelled_deg: f64,
        encoder_noise_deg: f64,
        serve: bool,
        port: u16,
        time_scale: f64,
    ) -> PyResult<SimCell> {
        let file = cell_file_of(cell)?;
        if file.robot.driver != "sim" {
            return Err(PyValueError::new_err(format!(
                "cell: robot driver is {:?}; a SimCell needs a cell file with driver = \"sim\"",
                file.robot.driver
            )));
        }
        let (truth, artifact) = file.sim_truth().map_err(cell_err)?;
        let centering = file.campaign_settings(None).centering;
        let s = setup(
            truth,
            artifact,
            seed,
            home_deg,
            unmodelled_deg,
            encoder_noise_deg,
            centering,
        )?;
        SimCell::start(s, serve, port, time_scale)
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_exc))]
    fn __exit__(&mut self, _exc: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.close();
        false
    }

    /// Stop the cell: the controller, the indicators and their ports (served cell). Safe
    /// to call twice; `measure` raises TricalError afterwards.
    fn close(&mut self) {
        if let Some(r) = self.running.take() {
            match r {
                Running::InProcess(_) => {}
                #[cfg(unix)]
                Running::Served(mut s) => {
                    // Drop the cell inside its runtime (its tasks are aborted there), then
                    // the runtime itself.
                    let cell = s.cell.take();
                    s.rt.block_on(async move { drop(cell) });
                    s.rt.shutdown_timeout(Duration::from_secs(2));
                }
            }
        }
    }

    /// Inject faults into the in-process cell from now on (for trying out error handling
    /// and resume): after `drop_after_calls` more device calls every call fails as a pulled
    /// cable would; every `flaky_probe_every`-th probe read returns an indicator error.
    /// None clears a fault. Raises TricalError for a served cell (its faults are injected
    /// on the protocol level) or a closed one.
    #[pyo3(signature = (*, drop_after_calls=None, flaky_probe_every=None))]
    fn inject_faults(
        &self,
        drop_after_calls: Option<usize>,
        flaky_probe_every: Option<usize>,
    ) -> PyResult<()> {
        match self.running()? {
            Running::InProcess(c) => {
                if flaky_probe_every == Some(0) {
                    return Err(PyValueError::new_err(
                        "flaky_probe_every: must be at least 1",
                    ));
                }
                c.set_faults(trical_io::simcell::Faults {
                    drop_after_calls,
                    flaky_probe_every,
                });
                Ok(())
            }
            #[cfg(unix)]
            Running::Served(_) => Err(TricalError::new_err(
                "SimCell.inject_faults: only the in-process cell (serve=False) takes faults",
            )),
        }
    }

    /// True until `close` (or the end of the `with` block).
    #[getter]
    fn is_open(&self) -> bool {
        self.running.is_some()
    }

    /// True if the cell runs on the real protocols (`serve=True`).
    #[getter]
    fn served(&self) -> bool {
        #[cfg(unix)]
        {
            self.served_cell().is_some()
        }
        #[cfg(not(unix))]
        {
            false
        }
    }

    /// The served cell's controller address `"127.0.0.1:port"` (KUKAVARPROXY), or None in
    /// process.
    #[getter]
    fn address(&self) -> Option<String> {
        #[cfg(unix)]
        {
            self.served_cell().map(|c| c.addr().to_string())
        }
        #[cfg(not(unix))]
        {
            None
        }
    }

    /// The served cell's indicator ports (pseudo-terminal paths of indicators 1, 2, 3, at
    /// 4800 baud 7E2), or an empty list in process.
    #[getter]
    fn indicator_ports(&self) -> Vec<String> {
        #[cfg(unix)]
        {
            self.served_cell()
                .map(|c| c.pty_paths().to_vec())
                .unwrap_or_default()
        }
        #[cfg(not(unix))]
        {
            Vec::new()
        }
    }

    /// The true robot the cell moves.
    #[getter]
    fn truth(&self) -> Robot {
        Robot::from_model(self.truth.clone())
    }

    /// The seed of the motion and reading noise.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The actual TCP of the true robot now (world → TCP, (4, 4), mm). Raises TricalError
    /// if the cell is closed.
    fn actual_tcp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        use numpy::IntoPyArray;
        let f = match self.running()? {
            Running::InProcess(c) => c
                .actual_tcp()
                .ok_or_else(|| TricalError::new_err("SimCell: state unavailable"))?,
            #[cfg(unix)]
            Running::Served(s) => {
                let c = s
                    .cell
                    .as_ref()
                    .ok_or_else(|| TricalError::new_err("SimCell: the cell is closed"))?;
                c.controller().actual_tcp()
            }
        };
        Ok(frame_to_array(&f).into_pyarray(py))
    }

    /// Run `plan` (a Plan or the path of a plan.json) on the cell, pose after pose —
    /// approach, probe, centre, record, retract — and record every point into
    /// `out/measurements.csv` (synced after each pose) and the trace into
    /// `out/session.mcap`, exactly as `trical measure` does.
    ///
    /// `resume=True` continues a campaign in `out`, skipping the poses already recorded.
    /// Centring: `tolerance_um` (stop when every |reading| is below it, µm),
    /// `max_step_mm` (largest relative move), `max_iterations` (moves before giving up),
    /// `accept_below_mm` (accept-residual mode: stop once every |reading| is below it;
    /// the residual is part of the measurement) — defaults from the cell. `progress`: an
    /// optional callable `(done, total, iteration, residual_mm)` called after each
    /// centring step. Ctrl-C (KeyboardInterrupt) stops cleanly after the current motion.
    /// `live`: serve the campaign to Foxglove on this `"IP:PORT"` while it runs (loopback
    /// only, as `trical measure --live`; port 0 picks a free one), the trace's channels
    /// with the robot's frames, the artifact and the progress (ValueError for an address
    /// that is not loopback).
    ///
    /// Returns a Campaign. Raises DeviceError if a device fails or centring gives up (the
    /// message says how many poses are on disk; run again with resume=True),
    /// TricalIOError if the files cannot be written, TricalError if the cell is closed.
    /// Runs without the GIL.
    #[pyo3(signature = (plan, out, *, resume=false, tolerance_um=None, max_step_mm=None,
        max_iterations=None, accept_below_mm=None, progress=None, live=None))]
    #[allow(clippy::too_many_arguments)]
    fn measure(
        &self,
        py: Python<'_>,
        plan: &Bound<'_, PyAny>,
        out: PathBuf,
        resume: bool,
        tolerance_um: Option<f64>,
        max_step_mm: Option<f64>,
        max_iterations: Option<usize>,
        accept_below_mm: Option<f64>,
        progress: Option<Py<PyAny>>,
        live: Option<String>,
    ) -> PyResult<Campaign> {
        let plan_file = if let Ok(p) = plan.cast::<Plan>() {
            p.get().file().clone()
        } else if let Ok(path) = plan.extract::<PathBuf>() {
            trical_io::plan_file::PlanFile::read(&path).map_err(io_err)?
        } else {
            return Err(PyTypeError::new_err(
                "plan: expected a trical.Plan or the path of a plan.json",
            ));
        };
        if let Some(cb) = &progress
            && !cb.bind(py).is_callable()
        {
            return Err(PyTypeError::new_err(
                "progress: expected a callable or None",
            ));
        }
        let settings = CampaignSettings {
            centering: centering_of(
                self.centering,
                tolerance_um,
                max_step_mm,
                max_iterations,
                accept_below_mm,
            )?,
            live: live
                .as_deref()
                .map(|a| trical_io::live_view::address(Some(a), None))
                .transpose()
                .map_err(|e| PyValueError::new_err(e.to_string()))?,
            ..CampaignSettings::default()
        };
        let running = self.running()?;
        let watcher = Watcher {
            callback: progress,
            stop: Arc::new(AtomicBool::new(false)),
            error: Mutex::new(None),
        };
        let result: Result<(Summary, Option<f64>), CampaignError> = py.detach(|| {
            let mut on_progress = |p: Progress| watcher.on_progress(p);
            run_campaign(
                running,
                &campaign::CampaignInputs {
                    cell: "trical.SimCell",
                    ..campaign::CampaignInputs::new(&plan_file, &self.truth, &self.artifact)
                },
                &out,
                &settings,
                resume,
                watcher.stop.clone(),
                &mut on_progress,
            )
        });
        if let Some(e) = watcher.take_error() {
            return Err(e);
        }
        let (summary, motion_s) = result.map_err(campaign_err)?;
        let rows = trical_io::measurements::read_ball_csv(&summary.csv).map_err(io_err)?;
        Ok(Campaign {
            measurements: Measurements::new(rows),
            summary,
            motion_s,
        })
    }

    fn __repr__(&self) -> String {
        let state = match &self.running {
            None => "closed".to_string(),
            Some(Running::InProcess(_)) => "in process".to_string(),
            #[cfg(unix)]
            Some(Running::Served(s)) => s
                .cell
                .as_ref()
                .map_or("closed".into(), |c| format!("served at {}", c.addr())),
        };
        format!("SimCell(truth={:?}, {state})", self.truth.name)
    }
}

/// Run the campaign on whichever cell is running; the simulated motion time (in process).
fn run_campaign(
    running: &Running,
    inputs: &campaign::CampaignInputs<'_>,
    out: &std::path::Path,
    settings: &CampaignSettings,
    resume: bool,
    stop: Arc<AtomicBool>,
    on_progress: &mut dyn FnMut(Progress),
) -> Result<(Summary, Option<f64>), CampaignError> {
    let plan = inputs.plan;
    match running {
        Running::InProcess(cell) => {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .map_err(|cause| {
                    CampaignError::Io(trical_io::IoError::Write {
                        path: out.to_path_buf(),
                        cause,
                    })
                })?;
            let (mut r, mut p) = (cell.clone(), cell.clone());
            let s = rt.block_on(campaign::run(
                &mut r,
                &mut p,
                inputs,
                out,
                settings,
                resume,
                stop,
                on_progress,
            ))?;
            Ok((s, Some(cell.motion_seconds())))
        }
        #[cfg(unix)]
        Running::Served(s) => {
            let cell = s.cell.as_ref().ok_or_else(|| {
                setup_failure(
                    plan,
                    trical_io::devices::DeviceError::Disconnected {
                        device: "simulated cell".into(),
                        reason: "closed".into(),
                    },
                )
            })?;
            s.rt.block_on(async {
                let (mut robot, mut probe) = connect(cell, plan).await?;
                let summary = campaign::run(
                    &mut robot,
                    &mut probe,
                    inputs,
                    out,
                    settings,
                    resume,
                    stop,
                    on_progress,
                )
                .await?;
                Ok((summary, None))
            })
        }
    }
}

/// A failure before the first pose (connecting, or a closed cell): nothing is on disk.
#[cfg(unix)]
fn setup_failure(
    plan: &trical_io::plan_file::PlanFile,
    source: trical_io::devices::DeviceError,
) -> CampaignError {
    CampaignError::Device {
        pose: 1,
        ball: plan.poses.first().map_or(0, |p| p.ball),
        source,
        done: 0,
        total: plan.poses.len(),
    }
}

/// Connect to the served cell exactly as `trical measure` connects to a real one (io's
/// one cell setup, with the `[probe]` section the served cell supplies).
#[cfg(unix)]
async fn connect(
    cell: &trical_io::simulated_cell::SimulatedCell,
    plan: &trical_io::plan_file::PlanFile,
) -> Result<
    (
        trical_io::kvp::link::KrlRobot,
        trical_io::sylvac::probe::SylvacProbe<tokio_serial::SerialStream>,
    ),
    CampaignError,
> {
    use trical_io::cell::CellError;
    let addr = cell.addr().to_string();
    trical_io::cell::connect_devices(&addr, &cell.probe_section())
        .await
        .map_err(|e| match e {
            CellError::Device { source, .. } => setup_failure(plan, source),
            other => setup_failure(
                plan,
                trical_io::devices::DeviceError::Protocol {
                    device: "simulated cell".into(),
                    reason: other.to_string(),
                },
            ),
        })
}

/// The Python exception of a cell setup error: a file's as [`io_err`], a cell file that
/// lacks what the operation needs a ModelError, a device a DeviceError.
pub(crate) fn cell_err(e: trical_io::cell::CellError) -> PyErr {
    use trical_io::cell::CellError;
    match e {
        CellError::File(io) => io_err(io),
        e @ (CellError::NoCollision { .. }
        | CellError::NoTracker { .. }
        | CellError::Driver { .. }) => crate::errors::ModelError::new_err(e.to_string()),
        e @ CellError::Device { .. } => DeviceError::new_err(e.to_string()),
        e @ CellError::Live { .. } => PyValueError::new_err(e.to_string()),
    }
}

/// What one `SimCell.measure` run recorded. Immutable.
#[pyclass(module = "trical", name = "Campaign", frozen)]
#[derive(Debug)]
pub struct Campaign {
    measurements: Measurements,
    summary: Summary,
    motion_s: Option<f64>,
}

#[pymethods]
impl Campaign {
    /// Every measurement in `measurements.csv` (this run's and, with resume, the earlier
    /// ones), in file order.
    #[getter]
    fn measurements(&self) -> Measurements {
        self.measurements.clone()
    }

    /// Poses measured in this run.
    #[getter]
    fn measured(&self) -> usize {
        self.summary.measured
    }

    /// Poses skipped because an earlier run recorded them (resume=True).
    #[getter]
    fn skipped(&self) -> usize {
        self.summary.skipped
    }

    /// Centring moves in this run.
    #[getter]
    fn centering_moves(&self) -> usize {
        self.summary.centering_moves
    }

    /// The measurements file.
    #[getter]
    fn csv(&self) -> PathBuf {
        self.summary.csv.clone()
    }

    /// The session trace (MCAP).
    #[getter]
    fn mcap(&self) -> PathBuf {
        self.summary.mcap.clone()
    }

    /// Simulated motion time of the in-process cell so far, s (None for a served cell).
    #[getter]
    fn motion_s(&self) -> Option<f64> {
        self.motion_s
    }

    fn __repr__(&self) -> String {
        format!(
            "Campaign(measured={}, skipped={}, centering_moves={}, csv={:?})",
            self.summary.measured,
            self.summary.skipped,
            self.summary.centering_moves,
            self.summary.csv.display().to_string()
        )
    }
}
