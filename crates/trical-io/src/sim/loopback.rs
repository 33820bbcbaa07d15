//! The simulated cell on the real protocols over loopback: a [`VirtualController`]
//! (KUKAVARPROXY on 127.0.0.1) in front of the cell's physics
//! ([`trical_core::sim::physics::CellPhysics`], the same as [`crate::sim::in_process`]),
//! and three virtual Sylvac indicators whose readings follow the arm — whenever the
//! controller's actual joints change, the physics' readings there are published on one
//! `watch` channel that the three indicators read (axes +x, +y, +z).
//!
//! The indicators are served either on pseudo-terminals ([`SimulatedCell::start`], unix:
//! `tokio_serial::SerialStream::pair()`; the cell serves the master end and keeps the
//! slave end open, whose device path [`SimulatedCell::pty_paths`] gives to outside
//! clients such as `trical measure`), or on in-memory duplex streams
//! ([`SimulatedCell::start_in_process`], any platform) whose client ends are returned.
//!
//! Unlike [`crate::sim::in_process::SimCell`] (the physics behind the traits), this cell
//! is reached through the real clients: `KvpClient` + `KrlRobot` and three
//! `SylvacClient`s in a `SylvacProbe` ([`SimulatedCell::probe_section`] is the `[probe]`
//! section a cell file would give them).

use std::io;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncWrite, DuplexStream};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;
use trical_core::sim::physics::{CellPhysics, PhysicsOptions};
use trical_core::sim::{ProbeModel, Unmodelled};
use trical_core::{Artifact, RobotModel};

use crate::cell::ProbeSection;

use crate::kvp::virtual_controller::{ControllerState, Fault, VcOptions, VirtualController};
use crate::sylvac::virtual_indicator::{
    ProbeChannel, ValueSource, VirtualConfig, VirtualHandle, spawn,
};

/// Faults to inject into the cell.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CellFaults {
    /// The controller drops every connection once, at this many requests.
    pub controller_drop_after: Option<u64>,
    /// Indicator 2 sends garbage for the reply after every n-th value it reads (a flaky
    /// line; the client's retries ride over it).
    pub flaky_indicator_every: Option<u32>,
}

/// Settings of the simulated cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellOptions {
    /// Controller port on 127.0.0.1; 0 for an ephemeral one.
    pub port: u16,
    /// Time acceleration of motions, settling and the indicators' reply interval.
    pub time_scale: f64,
    /// Repeatability σ of the controller, degrees per joint and move.
    pub repeatability_deg: f64,
    /// The probe (tip, stroke, reading noise).
    pub probe: ProbeModel,
    /// Seed of the controller's and the probe's noise.
    pub seed: u64,
    /// Joints at start, degrees (`None`: the controller's default).
    pub initial_joints: Option<[f64; 6]>,
    /// Faults from the start.
    pub faults: CellFaults,
    /// Errors of the true robot no calibration model can represent.
    pub unmodelled: Unmodelled,
}

impl Default for CellOptions {
    fn default() -> Self {
        Self {
            port: 0,
            time_scale: 1.0,
            repeatability_deg: VcOptions::default().repeatability_deg,
            probe: ProbeModel::default(),
            seed: 1,
            initial_joints: None,
            faults: CellFaults::default(),
            unmodelled: Unmodelled::NONE,
        }
    }
}

/// A running simulated cell. Dropping it stops the controller, the indicators and the
/// tasks that feed them.
#[derive(Debug)]
pub struct SimulatedCell {
    controller: VirtualController,
    indicators: Vec<Arc<VirtualHandle>>,
    tasks: Vec<JoinHandle<()>>,
    flaky: Arc<AtomicU64>,
    readings: watch::Receiver<[Option<f64>; 3]>,
    #[cfg(unix)]
    pty_paths: Vec<String>,
    /// The slave devices of the ptys, held open (without a lock) so the master ends stay
    /// usable while no outside client has the device open.
    #[cfg(unix)]
    _pty_slaves: Vec<std::fs::File>,
}

/// Open a pty slave device without locking it and without making it the controlling
/// terminal.
#[cfg(unix)]
fn hold_open(path: &str) -> io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    // O_NOCTTY on Linux (0o400 on the common architectures). The BSDs and macOS never
    // make a terminal the controlling one on open, and elsewhere only a session leader
    // without one could acquire it: 0 there.
    #[cfg(all(
        target_os = "linux",
        any(
            target_arch = "x86",
            target_arch = "x86_64",
            target_arch = "aarch64",
            target_arch = "arm",
            target_arch = "riscv64"
        )
    ))]
    const O_NOCTTY: i32 = 0o400;
    #[cfg(not(all(
        target_os = "linux",
        any(
            target_arch = "x86",
            target_arch = "x86_64",
            target_arch = "aarch64",
            target_arch = "arm",
            target_arch = "riscv64"
        )
    )))]
    const O_NOCTTY: i32 = 0;
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(O_NOCTTY)
        .open(path)
        .map_err(|e| io::Error::other(format!("{path}: {e}")))
}

/// Indicator source that reports every `every`-th reading on `tick` (the flaky line).
struct FlakySource {
    inner: ProbeChannel,
    every: u32,
    count: u32,
    tick: mpsc::UnboundedSender<()>,
}

impl ValueSource for FlakySource {
    fn reading(&mut self) -> Option<f64> {
        self.count = self.count.wrapping_add(1);
        if self.every > 0 && self.count.is_multiple_of(self.every) {
            let _ = self.tick.send(());
        }
        self.inner.reading()
    }
}

impl SimulatedCell {
    /// Start the cell with its indicators on pseudo-terminals (see
    /// [`SimulatedCell::pty_paths`]). Must be called inside a tokio runtime.
    #[cfg(unix)]
    pub async fn start(
        truth: RobotModel,
        artifact: &Artifact,
        opts: CellOptions,
    ) -> io::Result<SimulatedCell> {
        use tokio_serial::SerialPort;
        let mut masters = Vec::with_capacity(3);
        let mut slaves = Vec::with_capacity(3);
        let mut paths = Vec::with_capacity(3);
        for _ in 0..3 {
            let (master, slave) = tokio_serial::SerialStream::pair()
                .map_err(|e| io::Error::other(format!("pseudo-terminal: {e}")))?;
            let path = slave
                .name()
                .ok_or_else(|| io::Error::other("pseudo-terminal without a device path"))?;
            // The slave end from `pair()` holds an exclusive flock, which would keep outside
            // clients (which lock the port exclusively) out: hold the device open with a
            // plain, unlocked descriptor instead, so the master end never sees a hang-up.
            let holder = hold_open(&path)?;
            drop(slave);
            masters.push(master);
            slaves.push(holder);
            paths.push(path);
        }
        let streams: [tokio_serial::SerialStream; 3] = masters
            .try_into()
            .map_err(|_| io::Error::other("three pseudo-terminals expected"))?;
        let mut cell = Self::launch(truth, artifact, opts, streams).await?;
        cell.pty_paths = paths;
        cell._pty_slaves = slaves;
        Ok(cell)
    }

    /// Start the cell with its indicators on in-memory streams; returns the client ends
    /// (indicators 1, 2, 3). Must be called inside a tokio runtime.
    pub async fn start_in_process(
        truth: RobotModel,
        artifact: &Artifact,
        opts: CellOptions,
    ) -> io::Result<(SimulatedCell, [DuplexStream; 3])> {
        let (a, a2) = tokio::io::duplex(4096);
        let (b, b2) = tokio::io::duplex(4096);
        let (c, c2) = tokio::io::duplex(4096);
        let cell = Self::launch(truth, artifact, opts, [a2, b2, c2]).await?;
        Ok((cell, [a, b, c]))
    }

    async fn launch<S>(
        truth: RobotModel,
        artifact: &Artifact,
        opts: CellOptions,
        streams: [S; 3],
    ) -> io::Result<SimulatedCell>
    where
        S: AsyncRead + AsyncWrite + Unpin + Send + 'static,
    {
        let vc_opts = VcOptions {
            port: opts.port,
            time_scale: opts.time_scale,
            repeatability_deg: opts.repeatability_deg,
            seed: opts.seed,
            initial_joints: opts
                .initial_joints
                .unwrap_or(VcOptions::default().initial_joints),
            ..VcOptions::default()
        };
        let physics = CellPhysics::new(
            &truth,
            Some(artifact),
            vc_opts.initial_joints,
            PhysicsOptions {
                seed: opts.seed,
                repeatability_deg: opts.repeatability_deg,
                probe: opts.probe,
                unmodelled: opts.unmodelled,
                settle_s: vc_opts.settle.as_secs_f64(),
                ..PhysicsOptions::default()
            },
        );
        let vc = VirtualController::start_with_physics(truth, physics, vc_opts).await?;
        if let Some(n) = opts.faults.controller_drop_after {
            vc.inject(Fault::DropAllAfter(n));
        }
        let state = vc.state();
        let mut joints = state.watch_joints();
        let first = *joints.borrow_and_update();
        let (tx, rx) = watch::channel(state.readings_at(&first));
        let mut tasks = vec![tokio::spawn(feed(state, joints, tx))];

        let interval = Duration::try_from_secs_f64(
            VirtualConfig::default().min_interval.as_secs_f64() / opts.time_scale.max(1e-9),
        )
        .unwrap_or(Duration::ZERO);
        let config = |k: usize| VirtualConfig {
            min_interval: interval,
            id: format!("VIRTUAL-SYLVAC-{}", k + 1),
            ..VirtualConfig::default()
        };
        let flaky = Arc::new(AtomicU64::new(0));
        let mut indicators = Vec::with_capacity(3);
        for (k, stream) in streams.into_iter().enumerate() {
            let channel = ProbeChannel::new(rx.clone(), k);
            match opts.faults.flaky_indicator_every.filter(|n| *n > 0) {
                Some(every) if k == 1 => {
                    let (tick, mut ticks) = mpsc::unbounded_channel();
                    let source = FlakySource {
                        inner: channel,
                        every,
                        count: 0,
                        tick,
                    };
                    let handle = Arc::new(spawn(stream, source, config(k)));
                    let h = Arc::clone(&handle);
                    let counter = Arc::clone(&flaky);
                    // Ends when the indicator (and with it the sender) is gone.
                    tasks.push(tokio::spawn(async move {
                        while ticks.recv().await.is_some() {
                            h.faults(|f| f.garbage = f.garbage.saturating_add(1));
                            counter.fetch_add(1, Ordering::Relaxed);
                        }
                    }));
                    indicators.push(handle);
                }
                _ => indicators.push(Arc::new(spawn(stream, channel, config(k)))),
            }
        }
        Ok(SimulatedCell {
            controller: vc,
            indicators,
            tasks,
            flaky,
            readings: rx,
            #[cfg(unix)]
            pty_paths: Vec::new(),
            #[cfg(unix)]
            _pty_slaves: Vec::new(),
        })
    }

    /// The controller's address (127.0.0.1:port).
    pub fn addr(&self) -> SocketAddr {
        self.controller.addr()
    }

    /// The controller's shared state (actual joints and TCP, the truth, counters).
    pub fn controller(&self) -> ControllerState {
        self.controller.state()
    }

    /// Inject a controller fault now.
    pub fn inject(&self, fault: Fault) {
        self.controller.inject(fault);
    }

    /// The indicators' controls (1, 2, 3), e.g. to inject more faults.
    pub fn indicators(&self) -> &[Arc<VirtualHandle>] {
        &self.indicators
    }

    /// The readings the indicators currently see (raw, before any preset), mm.
    pub fn readings(&self) -> [Option<f64>; 3] {
        *self.readings.borrow()
    }

    /// Garbage replies scheduled on the flaky indicator so far.
    pub fn flaky_injections(&self) -> u64 {
        self.flaky.load(Ordering::Relaxed)
    }

    /// The device paths of the three indicators' pseudo-terminals (empty for an
    /// in-process cell).
    #[cfg(unix)]
    pub fn pty_paths(&self) -> &[String] {
        &self.pty_paths
    }

    /// The `[probe]` section a cell file gives for this cell's indicators (its
    /// pseudo-terminals, 4800 baud, axes +x +y +z, the default reply timeout), so clients
    /// connect to it exactly as to a real cell.
    #[cfg(unix)]
    pub fn probe_section(&self) -> ProbeSection {
        ProbeSection {
            ports: self.pty_paths.clone(),
            ..ProbeSection::default()
        }
    }
}

impl Drop for SimulatedCell {
    fn drop(&mut self) {
        for h in &self.indicators {
            h.drop_link();
        }
        for t in &self.tasks {
            t.abort();
        }
    }
}

/// Publish the probe readings whenever the arm moves; ends when the controller is gone
/// or nobody listens any more.
async fn feed(
    state: ControllerState,
    mut joints: watch::Receiver<[f64; 6]>,
    tx: watch::Sender<[Option<f64>; 3]>,
) {
    loop {
        tokio::select! {
            r = joints.changed() => if r.is_err() { return },
            _ = tx.closed() => return,
        }
        let q = *joints.borrow_and_update();
        tx.send_replace(state.readings_at(&q));
    }
}
