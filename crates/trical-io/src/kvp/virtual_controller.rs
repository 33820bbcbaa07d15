//! A virtual KUKA controller: a KUKAVARPROXY server on 127.0.0.1 in front of a "true"
//! robot, running the robot side of the KRL contract of `docs/formats.md` the way
//! `data/krl/trical.src` does on a real controller.
//!
//! Why it exists: the client, the [`crate::kvp::link::KrlRobot`] link and whole campaigns
//! are tested against it, byte for byte the protocol a real proxy speaks, quirks
//! included (an unknown variable is an empty value with status ok; status 0 when the
//! proxy lost its controller; idle clients dropped; at most 10 clients).
//!
//! The robot is [`CellPhysics`] (`trical_core::sim::physics`, the same physics as the
//! in-process cell): the controller *believes* its encoders, which end every motion
//! exactly at the commanded joints (`$AXIS_ACT`); the arm actually stands at those joints
//! plus a repeatability error ε drawn per move (σ per joint, seeded), and the true model
//! maps those actual joints to the actual TCP — what a simulated probe reads through
//! [`ControllerState::actual_tcp`] and [`ControllerState::readings_at`].
//!
//! Time: motion times are the physics' (axis speeds of the model, `TRICAL_VEL`); they and
//! the settle time are divided by [`VcOptions::time_scale`] so tests run in milliseconds.
//!
//! Faults for tests ([`Fault`]): drop every connection once, garbage replies, slow
//! replies, stale replies with other ids, and the "lost link" status 0.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Notify, Semaphore, watch};
use tokio::task::JoinHandle;
use trical_core::sim::physics::{CellPhysics, PhysicsOptions};
use trical_core::{Chain, Frame, RobotModel};

use crate::kvp::codec::{FrameBuffer, Mode, decode_request, encode_reply};
use crate::kvp::krl::{format_axis, format_frame, parse_axis, parse_frame, parse_int};

/// Wall-clock step of the motion animation (so `$AXIS_ACT` and the actual TCP move
/// during a motion, as on a robot).
const ANIMATION_STEP: Duration = Duration::from_millis(10);
/// Most animation steps per motion.
const MAX_ANIMATION_STEPS: u32 = 500;
/// The executor re-checks `TRICAL_SEQ` this often even without a wake-up.
const EXECUTOR_POLL: Duration = Duration::from_millis(50);
/// Most commands executed per wake-up of the executor (a bound on its inner loop).
const MAX_COMMANDS_PER_WAKE: usize = 64;

/// Settings of the virtual controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VcOptions {
    /// TCP port on 127.0.0.1; 0 for an ephemeral one (see [`VirtualController::addr`]).
    pub port: u16,
    /// Most clients served at once (KUKAVARPROXY: 10); more are closed on accept.
    pub max_clients: usize,
    /// A client that sends no complete request for this long is dropped (KUKAVARPROXY:
    /// about 30 s). Bytes that do not complete a request do not count: a client
    /// trickling one byte at a time cannot keep its slot. A client that does not read
    /// its replies for this long is dropped too.
    pub idle_timeout: Duration,
    /// Time acceleration: motion and settle times are divided by it (≥ 1 in tests).
    pub time_scale: f64,
    /// Settle time after each motion, robot time.
    pub settle: Duration,
    /// Repeatability: σ of the per-move joint error ε, degrees per joint.
    pub repeatability_deg: f64,
    /// Seed of the repeatability noise.
    pub seed: u64,
    /// Joints at start, degrees.
    pub initial_joints: [f64; 6],
}

impl Default for VcOptions {
    fn default() -> Self {
        Self {
            port: 0,
            max_clients: 10,
            idle_timeout: Duration::from_secs(30),
            time_scale: 1.0,
            settle: Duration::from_millis(300),
            repeatability_deg: 1e-3,
            seed: 1,
            initial_joints: [0.0, -90.0, 90.0, 0.0, 45.0, 0.0],
        }
    }
}

/// A fault to inject (tests of the client's recovery).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// Drop every connection once, when this many more requests have arrived (the n-th
    /// is not answered).
    DropAllAfter(u64),
    /// Answer the next n requests with garbage bytes instead of a reply.
    Garbage(u32),
    /// Delay the replies to the next `count` requests.
    Slow {
        /// How many replies.
        count: u32,
        /// By how much.
        delay: Duration,
    },
    /// Send a reply with another id before each of the next n replies.
    Stale(u32),
    /// Report the proxy's link to the controller as lost (status 0 on every request
    /// but `PING`) or restored.
    LinkLost(bool),
    /// Freeze `$AXIS_ACT` at its current value (a broken encoder interface: the robot
    /// moves, the readback does not), or unfreeze it.
    FrozenAxisAct(bool),
    /// Report this A1 in `$AXIS_ACT` (e.g. 1e308: a corrupted readback), or the truth.
    AxisActA1(Option<f64>),
}

#[derive(Debug, Default)]
struct Faults {
    drop_in: Option<u64>,
    garbage: u32,
    slow: u32,
    slow_delay: Duration,
    stale: u32,
    link_lost: bool,
    frozen_axis: Option<[f64; 6]>,
    a1: Option<f64>,
}

/// Counters of the virtual controller.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct VcStats {
    /// Connections accepted (and served).
    pub connections: u64,
    /// Connections closed on accept because `max_clients` were served.
    pub rejected: u64,
    /// Connections dropped for idleness.
    pub idle_drops: u64,
    /// Connections closed to make room for a new client while every slot was taken
    /// (the one longest without a complete request).
    pub evicted: u64,
    /// Requests received.
    pub requests: u64,
    /// `PING` requests.
    pub pings: u64,
    /// Commands executed (motions and refusals).
    pub commands: u64,
}

#[derive(Debug, Default)]
struct Counters {
    connections: AtomicU64,
    rejected: AtomicU64,
    idle_drops: AtomicU64,
    evicted: AtomicU64,
    requests: AtomicU64,
    pings: AtomicU64,
    commands: AtomicU64,
}

#[derive(Debug)]
struct State {
    /// KRL globals by upper-case name (KRL names are case-insensitive).
    vars: BTreeMap<String, String>,
    /// What the encoders report, degrees.
    reported: [f64; 6],
    /// Where the arm actually is, degrees.
    actual: [f64; 6],
    /// The robot: its settled state, repeatability and timing.
    physics: CellPhysics,
}

#[derive(Debug)]
struct Shared {
    truth: RobotModel,
    chain: Chain,
    opts: VcOptions,
    state: Mutex<State>,
    faults: Mutex<Faults>,
    joints_tx: watch::Sender<[f64; 6]>,
    wake: Notify,
    kill: watch::Sender<u64>,
    counters: Counters,
}

/// Lock ignoring poisoning: the state stays consistent between statements, and a panic
/// in one connection task must not take the whole controller down.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn rad(q: &[f64; 6]) -> [f64; 6] {
    q.map(f64::to_radians)
}

/// The controller's state, shared with whoever simulates the rest of the cell (a probe
/// reads the actual TCP). Cheap to clone.
#[derive(Debug, Clone)]
pub struct ControllerState {
    shared: Arc<Shared>,
}

impl ControllerState {
    /// The true robot model.
    pub fn truth(&self) -> &RobotModel {
        &self.shared.truth
    }

    /// The true chain (compiled).
    pub fn chain(&self) -> &Chain {
        &self.shared.chain
    }

    /// Where the arm actually is (commanded joints plus the repeatability error), degrees.
    pub fn actual_joints(&self) -> [f64; 6] {
        lock(&self.shared.state).actual
    }

    /// What the encoders report (`$AXIS_ACT`), degrees.
    pub fn reported_joints(&self) -> [f64; 6] {
        lock(&self.shared.state).reported
    }

    /// The actual TCP in the world frame of the true model.
    pub fn actual_tcp(&self) -> Frame {
        let st = lock(&self.shared.state);
        st.physics.tcp_at(&st.actual)
    }

    /// What the cell's probe reads with the arm at `actual_deg` (see
    /// [`CellPhysics::readings_at`]; without an artifact: out of range).
    pub fn readings_at(&self, actual_deg: &[f64; 6]) -> [Option<f64>; 3] {
        lock(&self.shared.state).physics.readings_at(actual_deg)
    }

    /// A channel of the actual joints (degrees), updated during and after every motion.
    pub fn watch_joints(&self) -> watch::Receiver<[f64; 6]> {
        self.shared.joints_tx.subscribe()
    }

    /// A KRL global as the proxy would return it (`None`: unknown).
    pub fn var(&self, name: &str) -> Option<String> {
        self.shared.read_var(&name.trim().to_ascii_uppercase())
    }

    /// Inject a fault.
    pub fn inject(&self, fault: Fault) {
        let now = lock(&self.shared.state).reported;
        let mut f = lock(&self.shared.faults);
        match fault {
            Fault::DropAllAfter(n) => f.drop_in = Some(n.max(1)),
            Fault::Garbage(n) => f.garbage = n,
            Fault::Slow { count, delay } => {
                f.slow = count;
                f.slow_delay = delay;
            }
            Fault::Stale(n) => f.stale = n,
            Fault::LinkLost(lost) => f.link_lost = lost,
            Fault::FrozenAxisAct(frozen) => f.frozen_axis = frozen.then_some(now),
            Fault::AxisActA1(a1) => f.a1 = a1,
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> VcStats {
        let c = &self.shared.counters;
        VcStats {
            connections: c.connections.load(Ordering::Relaxed),
            rejected: c.rejected.load(Ordering::Relaxed),
            idle_drops: c.idle_drops.load(Ordering::Relaxed),
            evicted: c.evicted.load(Ordering::Relaxed),
            requests: c.requests.load(Ordering::Relaxed),
            pings: c.pings.load(Ordering::Relaxed),
            commands: c.commands.load(Ordering::Relaxed),
        }
    }
}

/// What a connection does with one request.
struct Answer {
    bytes: Vec<u8>,
    delay: Option<Duration>,
    drop_all: bool,
}

/// The INT globals of the contract, with their start values.
const INT_VARS: [(&str, i64); 6] = [
    ("TRICAL_VEL", 10),
    ("TRICAL_CMD", 0),
    ("TRICAL_SEQ", 0),
    ("TRICAL_ACK", 0),
    ("TRICAL_ERR", 0),
    ("$OV_PRO", 100),
];

impl Shared {
    fn read_var(&self, name: &str) -> Option<String> {
        let st = lock(&self.state);
        match name {
            "$AXIS_ACT" => {
                let f = lock(&self.faults);
                let mut q = f.frozen_axis.unwrap_or(st.reported);
                if let Some(a1) = f.a1 {
                    q[0] = a1;
                }
                Some(format_axis(&q))
            }
            "$POS_ACT" => {
                // Relative to the robot's base (KUKA $BASE = robot root), mm and degrees,
                // A B C = Rz Ry Rx.
                let tcp = self.chain.base.inverse() * self.chain.tcp(&rad(&st.reported));
                let [a, b, c] = tcp.zyx().map(f64::to_degrees);
                Some(format_frame(&[tcp.p[0], tcp.p[1], tcp.p[2], a, b, c]))
            }
            _ => st.vars.get(name).cloned(),
        }
    }

    /// Store a write; the normalised value, or `None` (status 0) when the variable is
    /// unknown, read-only or the value does not parse as its type.
    fn write_var(&self, name: &str, value: &str) -> Option<String> {
        let normalised = match name {
            "TRICAL_AXIS" => format_axis(&parse_axis(value).ok()?),
            "TRICAL_FRAME" => format_frame(&parse_frame(value).ok()?),
            "$OV_PRO" => {
                let v = parse_int(value).ok().filter(|v| (0..=100).contains(v))?;
                v.to_string()
            }
            n if INT_VARS.iter().any(|(k, _)| *k == n) => {
                let v = parse_int(value)
                    .ok()
                    .filter(|v| i32::try_from(*v).is_ok())?;
                v.to_string()
            }
            _ => return None,
        };
        let mut st = lock(&self.state);
        let changed = st.vars.get(name) != Some(&normalised);
        st.vars.insert(name.to_string(), normalised.clone());
        drop(st);
        if name == "TRICAL_SEQ" && changed {
            self.wake.notify_one();
        }
        Some(normalised)
    }

    fn answer(&self, req: &crate::kvp::codec::Request) -> Answer {
        self.counters.requests.fetch_add(1, Ordering::Relaxed);
        let mut delay = None;
        let mut prefix = Vec::new();
        let link_lost;
        {
            let mut f = lock(&self.faults);
            if let Some(n) = f.drop_in {
                if n <= 1 {
                    f.drop_in = None;
                    return Answer {
                        bytes: Vec::new(),
                        delay: None,
                        drop_all: true,
                    };
                }
                f.drop_in = Some(n - 1);
            }
            if f.garbage > 0 {
                f.garbage -= 1;
                // A header with a consistent length but a body that is no reply.
                let mut g = req.id.to_be_bytes().to_vec();
                g.extend_from_slice(&[0x00, 0x05, 0xde, 0xad, 0xbe, 0xef, 0x42]);
                return Answer {
                    bytes: g,
                    delay: None,
                    drop_all: false,
                };
            }
            if f.slow > 0 {
                f.slow -= 1;
                delay = Some(f.slow_delay);
            }
            if f.stale > 0 {
                f.stale -= 1;
                prefix =
                    encode_reply(req.id.wrapping_sub(1), 0, b"STALE", true).unwrap_or_default();
            }
            link_lost = f.link_lost;
        }
        let name = req.name.trim().to_ascii_uppercase();
        let (value, ok) = if name == "PING" {
            self.counters.pings.fetch_add(1, Ordering::Relaxed);
            (Some("PONG".to_string()), true)
        } else if link_lost {
            (None, false)
        } else {
            match req.mode {
                // The real quirk: unknown → empty value, status ok.
                Mode::Read => (self.read_var(&name), true),
                Mode::Write => {
                    let v = self.write_var(&name, req.value.as_deref().unwrap_or(""));
                    let ok = v.is_some();
                    (v, ok)
                }
            }
        };
        let value = value.unwrap_or_default();
        let reply = encode_reply(req.id, req.mode as u8, value.as_bytes(), ok)
            .or_else(|_| encode_reply(req.id, req.mode as u8, b"", false))
            .unwrap_or_default();
        prefix.extend_from_slice(&reply);
        Answer {
            bytes: prefix,
            delay,
            drop_all: false,
        }
    }
}

/// A running virtual controller. Dropping it stops the server and the motion executor.
#[derive(Debug)]
pub struct VirtualController {
    addr: SocketAddr,
    state: ControllerState,
    shutdown: watch::Sender<bool>,
    tasks: Vec<JoinHandle<()>>,
}

impl VirtualController {
    /// Start serving on 127.0.0.1 (never another interface: it moves nothing, but it must
    /// not answer the network as if it were a robot).
    pub async fn start(truth: RobotModel, opts: VcOptions) -> std::io::Result<VirtualController> {
        let physics = CellPhysics::new(
            &truth,
            None,
            opts.initial_joints,
            PhysicsOptions {
                seed: opts.seed,
                repeatability_deg: opts.repeatability_deg,
                settle_s: opts.settle.as_secs_f64(),
                ..PhysicsOptions::default()
            },
        );
        Self::start_with_physics(truth, physics, opts).await
    }

    /// Start serving on 127.0.0.1 with a given physics (the simulated cell's, with its
    /// artifact and probe); its joints are the start joints, `opts`' repeatability and seed
    /// are not used.
    pub async fn start_with_physics(
        truth: RobotModel,
        physics: CellPhysics,
        opts: VcOptions,
    ) -> std::io::Result<VirtualController> {
        let initial = physics.joints_reported();
        let listener = TcpListener::bind(("127.0.0.1", opts.port)).await?;
        let addr = listener.local_addr()?;
        let chain = Chain::new(&truth);
        let mut vars = BTreeMap::new();
        for (k, v) in INT_VARS {
            vars.insert(k.to_string(), v.to_string());
        }
        vars.insert("TRICAL_AXIS".to_string(), format_axis(&initial));
        vars.insert("TRICAL_FRAME".to_string(), format_frame(&[0.0; 6]));
        let state = State {
            vars,
            reported: initial,
            actual: physics.joints_actual(),
            physics,
        };
        let (joints_tx, _) = watch::channel(state.actual);
        let (kill, _) = watch::channel(0u64);
        let shared = Arc::new(Shared {
            truth,
            chain,
            opts,
            state: Mutex::new(state),
            faults: Mutex::new(Faults::default()),
            joints_tx,
            wake: Notify::new(),
            kill,
            counters: Counters::default(),
        });
        let (shutdown, _) = watch::channel(false);
        let tasks = vec![
            tokio::spawn(accept_loop(
                listener,
                Arc::clone(&shared),
                shutdown.subscribe(),
            )),
            tokio::spawn(executor(Arc::clone(&shared), shutdown.subscribe())),
        ];
        Ok(VirtualController {
            addr,
            state: ControllerState { shared },
            shutdown,
            tasks,
        })
    }

    /// The bound address (127.0.0.1:port).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The shared state (actual joints and TCP, the truth, faults, counters).
    pub fn state(&self) -> ControllerState {
        self.state.clone()
    }

    /// The actual TCP (world frame, true model).
    pub fn actual_tcp(&self) -> Frame {
        self.state.actual_tcp()
    }

    /// Inject a fault.
    pub fn inject(&self, fault: Fault) {
        self.state.inject(fault);
    }

    /// Counters so far.
    pub fn stats(&self) -> VcStats {
        self.state.stats()
    }

    /// Stop and wait for the server tasks.
    pub async fn shutdown(mut self) {
        let _ = self.shutdown.send(true);
        for t in self.tasks.drain(..) {
            let _ = t.await;
        }
    }
}

impl Drop for VirtualController {
    fn drop(&mut self) {
        let _ = self.shutdown.send(true);
    }
}

/// A served connection in the slot table: when it last completed a request, and how to
/// make it leave.
struct SlotEntry {
    last_request: std::time::Instant,
    evict: Arc<Notify>,
}

/// The connections being served, by id.
type SlotTable = Arc<Mutex<std::collections::BTreeMap<u64, SlotEntry>>>;

/// One connection's handle on the slot table.
struct Slot {
    id: u64,
    table: SlotTable,
    evict: Arc<Notify>,
}

impl Slot {
    /// A complete request arrived: the connection is active.
    fn touch(&self) {
        if let Some(e) = lock(&self.table).get_mut(&self.id) {
            e.last_request = std::time::Instant::now();
        }
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        lock(&self.table).remove(&self.id);
    }
}

/// Every slot is taken: ask the connection longest without a complete request to leave,
/// if that is longer than `grace` (an active client is never evicted). Whether one was.
fn evict_stalest(table: &SlotTable, grace: Duration) -> bool {
    let t = lock(table);
    let stalest = t.values().min_by_key(|e| e.last_request);
    match stalest {
        Some(e) if e.last_request.elapsed() >= grace => {
            e.evict.notify_one();
            true
        }
        _ => false,
    }
}

/// Accept clients until shutdown; at most `max_clients` at once. When every slot is
/// taken, the connection longest without a complete request (a quarter of the idle
/// timeout at least) makes room: one slow or stuck client cannot hold every slot.
async fn accept_loop(
    listener: TcpListener,
    shared: Arc<Shared>,
    mut shutdown: watch::Receiver<bool>,
) {
    let slots = Arc::new(Semaphore::new(shared.opts.max_clients));
    let table = SlotTable::default();
    let mut next_id = 0u64;
    let grace = shared.opts.idle_timeout / 4;
    loop {
        tokio::select! {
            r = listener.accept() => match r {
                Ok((stream, _)) => {
                    next_id += 1;
                    let evict = Arc::new(Notify::new());
                    let slot = Slot { id: next_id, table: Arc::clone(&table), evict: Arc::clone(&evict) };
                    let (shared, shutdown, slots) = (Arc::clone(&shared), shutdown.clone(), Arc::clone(&slots));
                    let permit = match Arc::clone(&slots).try_acquire_owned() {
                        Ok(p) => Some(p),
                        Err(_) if evict_stalest(&table, grace) => None,
                        Err(_) => {
                            shared.counters.rejected.fetch_add(1, Ordering::Relaxed);
                            drop(stream);
                            continue;
                        }
                    };
                    tokio::spawn(async move {
                        let permit = match permit {
                            Some(p) => p,
                            None => match tokio::time::timeout(Duration::from_secs(1), slots.acquire_owned()).await {
                                Ok(Ok(p)) => {
                                    shared.counters.evicted.fetch_add(1, Ordering::Relaxed);
                                    p
                                }
                                _ => {
                                    shared.counters.rejected.fetch_add(1, Ordering::Relaxed);
                                    return;
                                }
                            },
                        };
                        shared.counters.connections.fetch_add(1, Ordering::Relaxed);
                        lock(&slot.table).insert(slot.id, SlotEntry { last_request: std::time::Instant::now(), evict });
                        serve(stream, shared, shutdown, &slot).await;
                        drop(slot);
                        drop(permit);
                    });
                }
                // Out of file descriptors and the like: wait a little, do not spin.
                Err(_) => tokio::time::sleep(Duration::from_millis(10)).await,
            },
            _ = shutdown.changed() => return,
        }
    }
}

/// Serve one client, one request at a time. Ends on EOF, an I/O error, a request that
/// does not decode, the idle timeout (no complete request within it, or a reply the
/// client does not read within it), an injected drop or shutdown.
async fn serve(
    mut stream: TcpStream,
    shared: Arc<Shared>,
    mut shutdown: watch::Receiver<bool>,
    slot: &Slot,
) {
    let _ = stream.set_nodelay(true);
    let mut kill = shared.kill.subscribe();
    let mut fb = FrameBuffer::default();
    let mut chunk = [0u8; 4096];
    let idle = shared.opts.idle_timeout;
    let mut deadline = tokio::time::Instant::now() + idle;
    loop {
        while let Some(frame) = fb.next_frame() {
            deadline = tokio::time::Instant::now() + idle;
            slot.touch();
            let Ok(req) = decode_request(&frame) else {
                return;
            };
            let answer = shared.answer(&req);
            if answer.drop_all {
                shared.kill.send_modify(|g| *g = g.wrapping_add(1));
                return;
            }
            if let Some(d) = answer.delay {
                tokio::select! {
                    _ = tokio::time::sleep(d) => {}
                    _ = kill.changed() => return,
                    _ = shutdown.changed() => return,
                }
            }
            // One write per reply: clients such as py-openshowvar read a reply with a
            // single recv. A client that does not read it within the timeout is gone.
            match tokio::time::timeout(idle, stream.write_all(&answer.bytes)).await {
                Ok(Ok(())) => {}
                Ok(Err(_)) => return,
                Err(_) => {
                    shared.counters.idle_drops.fetch_add(1, Ordering::Relaxed);
                    return;
                }
            }
        }
        tokio::select! {
            r = tokio::time::timeout_at(deadline, stream.read(&mut chunk)) => match r {
                Ok(Ok(0)) | Ok(Err(_)) => return,
                Ok(Ok(n)) => fb.extend(&chunk[..n]),
                Err(_) => {
                    shared.counters.idle_drops.fetch_add(1, Ordering::Relaxed);
                    return;
                }
            },
            () = slot.evict.notified() => return,
            _ = kill.changed() => return,
            _ = shutdown.changed() => return,
        }
    }
}

/// A planned motion: from the current joints to the target, and how long it takes.
struct Motion {
    seq: i64,
    from_reported: [f64; 6],
    from_actual: [f64; 6],
    to_reported: [f64; 6],
    to_actual: [f64; 6],
    /// Motion time, robot seconds (without settling).
    seconds: f64,
}

fn int_var(st: &State, name: &str) -> Option<i64> {
    st.vars.get(name).and_then(|v| parse_int(v).ok())
}

impl Shared {
    /// The next command if `TRICAL_SEQ <> TRICAL_ACK`: a motion, or the refusal code
    /// (already acknowledged).
    fn next_command(&self) -> Option<Result<Motion, ()>> {
        let mut st = lock(&self.state);
        let seq = int_var(&st, "TRICAL_SEQ")?;
        let ack = int_var(&st, "TRICAL_ACK")?;
        if seq == ack {
            return None;
        }
        self.counters.commands.fetch_add(1, Ordering::Relaxed);
        match self.plan(&mut st, seq) {
            Ok(m) => Some(Ok(m)),
            Err(code) => {
                st.vars.insert("TRICAL_ERR".into(), code.to_string());
                st.vars.insert("TRICAL_ACK".into(), seq.to_string());
                Some(Err(()))
            }
        }
    }

    /// What `trical.src` does with one command, up to the motion itself: the physics
    /// executes it (refusals are its `TRICAL_ERR` codes), the executor animates it.
    fn plan(&self, st: &mut State, seq: i64) -> Result<Motion, i64> {
        let vel = int_var(st, "TRICAL_VEL").filter(|v| (1..=100).contains(v));
        let Some(vel) = vel.and_then(|v| u8::try_from(v).ok()) else {
            return Err(3);
        };
        let m = match int_var(st, "TRICAL_CMD") {
            Some(1) => {
                let q = st
                    .vars
                    .get("TRICAL_AXIS")
                    .and_then(|v| parse_axis(v).ok())
                    .ok_or(3)?;
                st.physics.move_ptp(q, vel)
            }
            Some(2) => {
                let f = st
                    .vars
                    .get("TRICAL_FRAME")
                    .and_then(|v| parse_frame(v).ok())
                    .ok_or(3)?;
                let delta = Frame::from_xyz_zyx(
                    [f[0], f[1], f[2]],
                    [f[3], f[4], f[5]].map(f64::to_radians),
                );
                st.physics.move_tool(&delta, vel)
            }
            _ => return Err(3),
        }
        .map_err(|r| r.code())?;
        Ok(Motion {
            seq,
            from_reported: m.from_reported,
            from_actual: m.from_actual,
            to_reported: m.to_reported,
            to_actual: m.to_actual,
            seconds: m.seconds,
        })
    }

    fn scaled(&self, seconds: f64) -> Duration {
        let s = seconds / self.opts.time_scale.max(1e-9);
        Duration::try_from_secs_f64(s).unwrap_or(Duration::ZERO)
    }

    fn set_joints(&self, reported: [f64; 6], actual: [f64; 6]) {
        let mut st = lock(&self.state);
        st.reported = reported;
        st.actual = actual;
        drop(st);
        self.joints_tx.send_replace(actual);
    }
}

/// The KRL program's loop: wait for `TRICAL_SEQ <> TRICAL_ACK`, move, settle, set
/// `TRICAL_ERR` and `TRICAL_ACK`. Runs until shutdown.
async fn executor(shared: Arc<Shared>, mut shutdown: watch::Receiver<bool>) {
    loop {
        tokio::select! {
            _ = shared.wake.notified() => {}
            _ = tokio::time::sleep(EXECUTOR_POLL) => {}
            _ = shutdown.changed() => return,
        }
        for _ in 0..MAX_COMMANDS_PER_WAKE {
            let Some(cmd) = shared.next_command() else {
                break;
            };
            let Ok(m) = cmd else { continue };
            let wall = shared.scaled(m.seconds);
            let steps = ((wall.as_secs_f64() / ANIMATION_STEP.as_secs_f64()).ceil() as u32)
                .clamp(1, MAX_ANIMATION_STEPS);
            for k in 1..=steps {
                tokio::select! {
                    _ = tokio::time::sleep(wall / steps) => {}
                    _ = shutdown.changed() => return,
                }
                let t = f64::from(k) / f64::from(steps);
                let lerp = |a: &[f64; 6], b: &[f64; 6]| -> [f64; 6] {
                    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
                };
                shared.set_joints(
                    lerp(&m.from_reported, &m.to_reported),
                    lerp(&m.from_actual, &m.to_actual),
                );
            }
            shared.set_joints(m.to_reported, m.to_actual);
            tokio::select! {
                _ = tokio::time::sleep(shared.scaled(shared.opts.settle.as_secs_f64())) => {}
                _ = shutdown.changed() => return,
            }
            let mut st = lock(&shared.state);
            st.vars.insert("TRICAL_ERR".into(), "0".into());
            st.vars.insert("TRICAL_ACK".into(), m.seq.to_string());
        }
    }
}
