//! The session trace: JSON messages on four channels (`/indicators`, `/joints`,
//! `/commands`, `/events`), each with a jsonschema schema so Foxglove can plot it, and,
//! when the trace knows the robot and the artifact, the robot's link frames on `/tf`
//! (`foxglove.FrameTransforms`), the artifact, the target and the arm on `/scene`
//! (`foxglove.SceneUpdate`) and the campaign's progress on `/progress`.
//!
//! Everything goes through one Foxglove SDK context, so the MCAP file and the live view
//! (a Foxglove WebSocket server, [`TraceOptions::live`]) carry the same channels and
//! schemas. The context runs on a thread of its own, fed by a channel: recording never
//! blocks the cell, and a full disk becomes an error at `finish`, not a stalled robot.
//! The file is written without chunks or compression and flushed whenever the queue is
//! empty, so a killed session leaves every message before the kill readable, record by
//! record, by any MCAP reader (only the summary and footer are missing).

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use foxglove::messages::{FrameTransforms, SceneUpdate};
use foxglove::{
    Channel, ChannelBuilder, Context, McapWriteOptions, McapWriter, RawChannel, Schema,
};

use crate::files::IoError;
use crate::trace_scene::SceneSource;

/// The JSON channels of a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topic {
    /// Indicator readings (TCP-frame ball centre, mm; null = ERR3).
    Indicators = 0,
    /// Robot joints, degrees.
    Joints = 1,
    /// Commanded motions.
    Commands = 2,
    /// Campaign events (pose started, centred, recorded, failures).
    Events = 3,
    /// Progress: pose k of N, elapsed and estimated time left.
    Progress = 4,
}

const TOPICS: [(&str, &str); 5] = [
    (
        "/indicators",
        r#"{"type":"object","title":"trical.Indicators","properties":{"pose":{"type":"integer"},"iteration":{"type":"integer"},"r_mm":{"type":"array","items":{"type":["number","null"]}}}}"#,
    ),
    (
        "/joints",
        r#"{"type":"object","title":"trical.Joints","properties":{"pose":{"type":"integer"},"q_deg":{"type":"array","items":{"type":"number"}}}}"#,
    ),
    (
        "/commands",
        r#"{"type":"object","title":"trical.Command","properties":{"pose":{"type":"integer"},"kind":{"type":"string"},"target":{"type":"array","items":{"type":"number"}}}}"#,
    ),
    (
        "/events",
        r#"{"type":"object","title":"trical.Event","properties":{"pose":{"type":"integer"},"event":{"type":"string"},"detail":{"type":"string"}}}"#,
    ),
    (
        "/progress",
        r#"{"type":"object","title":"trical.Progress","properties":{"pose":{"type":"integer"},"ball":{"type":"integer"},"done":{"type":"integer"},"total":{"type":"integer"},"elapsed_s":{"type":"number"},"left_poses":{"type":"integer"},"left_s":{"type":["number","null"]},"left_from":{"type":"string"}}}"#,
    ),
];

/// The topic of the robot's link frames.
pub const TF_TOPIC: &str = "/tf";
/// The topic of the artifact, the target ball and the arm's skeleton.
pub const SCENE_TOPIC: &str = "/scene";

/// What a trace carries beyond the JSON channels, and where it is shown live.
#[derive(Debug, Clone, Default)]
pub struct TraceOptions {
    /// Serve the trace to Foxglove on this address while recording (port 0: any free
    /// port; [`Recorder::live_addr`] tells which). The server publishes only: it
    /// advertises no capability through which a client could send anything.
    pub live: Option<SocketAddr>,
    /// The robot and the artifact, for `/tf` and `/scene` (`None`: no 3D channels).
    pub scene: Option<SceneSource>,
    /// The campaign's estimated cell time, s: the time left before the first pose of the
    /// session has been timed.
    pub estimated_s: Option<f64>,
}

/// Why a trace could not start.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The file could not be created.
    #[error(transparent)]
    File(#[from] IoError),
    /// The live view could not listen.
    #[error("live view on {addr}: {reason}")]
    Live {
        /// The address asked for.
        addr: SocketAddr,
        /// Why not.
        reason: String,
    },
}

/// Where the campaign is, for `/progress`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProgressNote {
    /// Pose number (1-based) now being measured; 0 before the first.
    pub pose: usize,
    /// Its ball.
    pub ball: u32,
    /// Poses recorded, earlier sessions included.
    pub done: usize,
    /// Poses planned.
    pub total: usize,
    /// Poses recorded in this session (the rate of the estimate).
    pub measured_now: usize,
    /// This session's poses not recorded when it started: those of the placement and
    /// payload it measures (the others wait for their own sessions, so they are not in
    /// its time left).
    pub session_poses: usize,
}

enum Msg {
    Record(Topic, u64, String),
    Robot(u64, [f64; 6]),
    Target(u64, u32, String),
    Progress(u64, ProgressNote),
    Finish,
}

/// A running recorder.
#[derive(Debug)]
pub struct Recorder {
    tx: mpsc::Sender<Msg>,
    handle: Option<JoinHandle<Result<(), String>>>,
    path: PathBuf,
    live: Option<SocketAddr>,
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

fn at_time(t_ns: u64) -> foxglove::PartialMetadata {
    foxglove::PartialMetadata {
        log_time: Some(t_ns),
    }
}

/// The trace file: a buffered file that keeps its first write error for `finish` (the
/// SDK's sink only logs what it cannot write).
struct TraceFile {
    file: BufWriter<File>,
    error: Arc<Mutex<Option<String>>>,
}

impl TraceFile {
    fn keep<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r
            && let Ok(mut slot) = self.error.lock()
        {
            slot.get_or_insert_with(|| e.to_string());
        }
        r
    }
}

impl Write for TraceFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.file.write(buf);
        self.keep(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.file.flush();
        self.keep(r)
    }
}

impl Seek for TraceFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        let r = self.file.seek(pos);
        self.keep(r)
    }
}

/// The channels of one trace, on its own context.
struct Channels {
    json: Vec<Arc<RawChannel>>,
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
}

impl Channels {
    fn new(ctx: &Arc<Context>) -> Result<Channels, String> {
        let mut json = Vec::new();
        for (topic, schema) in TOPICS {
            let ch = ChannelBuilder::new(topic)
                .context(ctx)
                .message_encoding("json")
                .schema(Schema::new(&topic[1..], "jsonschema", schema.as_bytes()))
                .build_raw()
                .map_err(|e| e.to_string())?;
            json.push(ch);
        }
        Ok(Channels {
            json,
            tf: ChannelBuilder::new(TF_TOPIC).context(ctx).build(),
            scene: ChannelBuilder::new(SCENE_TOPIC).context(ctx).build(),
        })
    }
}

/// The writer thread's state: the context's sinks, the channels and the scene.
struct Writer {
    ctx: Arc<Context>,
    mcap: foxglove::McapWriterHandle<TraceFile>,
    server: Option<foxglove::WebSocketServerHandle>,
    channels: Channels,
    scene: Option<SceneSource>,
    started: Instant,
    estimated_s: Option<f64>,
    error: Arc<Mutex<Option<String>>>,
}

impl Writer {
    /// Open the file and the live view; the address the live view got.
    fn open(path: &Path, opts: TraceOptions) -> Result<(Writer, Option<SocketAddr>), TraceError> {
        let file_err = |e: String| {
            TraceError::File(IoError::Write {
                path: path.to_path_buf(),
                cause: std::io::Error::other(e),
            })
        };
        let ctx = Context::new();
        let channels = Channels::new(&ctx).map_err(file_err)?;
        // The server first: an address in use leaves no file behind.
        let (server, live) = match opts.live {
            Some(addr) => {
                let h = foxglove::WebSocketServer::new()
                    .name("trical")
                    .bind(addr.ip().to_string(), addr.port())
                    .context(&ctx)
                    .start_blocking()
                    .map_err(|e| TraceError::Live {
                        addr,
                        reason: e.to_string(),
                    })?;
                let got = SocketAddr::new(addr.ip(), h.port());
                (Some(h), Some(got))
            }
            None => (None, None),
        };
        let file = File::create(path).map_err(|cause| IoError::Write {
            path: path.to_path_buf(),
            cause,
        })?;
        let error = Arc::new(Mutex::new(None));
        let mcap = McapWriter::with_options(
            McapWriteOptions::new()
                .compression(None)
                .use_chunks(false)
                .profile("trical"),
        )
        .context(&ctx)
        .create(TraceFile {
            file: BufWriter::new(file),
            error: error.clone(),
        })
        .map_err(|e| file_err(e.to_string()))?;
        let w = Writer {
            ctx,
            mcap,
            server,
            channels,
            scene: opts.scene,
            started: Instant::now(),
            estimated_s: opts.estimated_s,
            error,
        };
        Ok((w, live))
    }

    fn handle(&mut self, m: Msg) {
        match m {
            Msg::Record(t, time, json) => {
                self.channels.json[t as usize].log_with_meta(json.as_bytes(), at_time(time));
            }
            Msg::Robot(time, q) => {
                if let Some(s) = &mut self.scene {
                    // One forward kinematics for both topics.
                    let world = s.world_frames(&q);
                    self.channels
                        .tf
                        .log_with_time(&s.transforms(&world, time), time);
                    self.channels
                        .scene
                        .log_with_time(&s.skeleton(&world, time), time);
                }
            }
            Msg::Target(time, ball, label) => {
                if let Some(s) = &self.scene {
                    let msg = s.artifact(Some(ball), &label, time);
                    self.channels.scene.log_with_time(&msg, time);
                }
            }
            Msg::Progress(time, p) => {
                let json = self.progress_json(&p);
                self.channels.json[Topic::Progress as usize]
                    .log_with_meta(json.as_bytes(), at_time(time));
            }
            Msg::Finish => {}
        }
    }

    /// `/progress`: this session's poses left, and the time they take from its rate once
    /// a pose has been timed, from the campaign's estimated cell time a pose before.
    fn progress_json(&self, p: &ProgressNote) -> String {
        let elapsed = self.started.elapsed().as_secs_f64();
        let left = p.session_poses.saturating_sub(p.measured_now);
        let left_poses = left as f64;
        let (left_s, from) = if p.measured_now > 0 {
            (Some(elapsed / p.measured_now as f64 * left_poses), "rate")
        } else {
            let per_pose = self.estimated_s.map(|t| t / p.total.max(1) as f64);
            (per_pose.map(|t| t * left_poses), "estimate")
        };
        serde_json::json!({
            "pose": p.pose,
            "ball": p.ball,
            "done": p.done,
            "total": p.total,
            "elapsed_s": elapsed,
            "left_poses": left,
            "left_s": left_s,
            "left_from": from,
        })
        .to_string()
    }

    /// Flush what is queued so far (a kill after this loses nothing before it).
    fn flush(&self) {
        if let Err(e) = self.mcap.flush()
            && let Ok(mut slot) = self.error.lock()
        {
            slot.get_or_insert_with(|| e.to_string());
        }
    }

    fn close(self) -> Result<(), String> {
        if let Some(s) = self.server {
            // The server's tasks end on the SDK's own runtime; waiting for them here
            // would block on clients that do not close.
            s.stop().detach_all();
        }
        let closed = self.mcap.close().map(drop).map_err(|e| e.to_string());
        drop(self.ctx);
        let first = self.error.lock().ok().and_then(|mut s| s.take());
        closed?;
        first.map_or(Ok(()), Err)
    }
}

impl Recorder {
    /// Start recording to `path` (created or replaced): the JSON channels only.
    pub fn start(path: &Path) -> Result<Recorder, TraceError> {
        Recorder::start_with(path, TraceOptions::default())
    }

    /// Start recording to `path` with `opts` (the 3D channels, the live view).
    pub fn start_with(path: &Path, opts: TraceOptions) -> Result<Recorder, TraceError> {
        let stopped = || {
            TraceError::File(IoError::Write {
                path: path.to_path_buf(),
                cause: std::io::Error::other("the trace writer thread stopped"),
            })
        };
        let (tx, rx) = mpsc::channel::<Msg>();
        let (ready_tx, ready_rx) = mpsc::sync_channel(1);
        let file = path.to_path_buf();
        // The SDK's server starts its own runtime: from a thread outside the caller's.
        let handle = std::thread::spawn(move || -> Result<(), String> {
            let mut w = match Writer::open(&file, opts) {
                Ok((w, live)) => {
                    let _ = ready_tx.send(Ok(live));
                    w
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return Ok(());
                }
            };
            while let Ok(m) = rx.recv() {
                let mut finish = matches!(m, Msg::Finish);
                w.handle(m);
                while !finish && let Ok(m) = rx.try_recv() {
                    finish = matches!(m, Msg::Finish);
                    w.handle(m);
                }
                w.flush();
                if finish {
                    break;
                }
            }
            w.close()
        });
        let live = ready_rx.recv().map_err(|_| stopped())??;
        Ok(Recorder {
            tx,
            handle: Some(handle),
            path: path.to_path_buf(),
            live,
        })
    }

    /// Where the live view listens (`None`: no live view).
    pub fn live_addr(&self) -> Option<SocketAddr> {
        self.live
    }

    /// Record a JSON message now.
    pub fn record(&self, topic: Topic, json: String) {
        // A closed channel means the writer thread failed; `finish` reports why.
        let _ = self.tx.send(Msg::Record(topic, now_ns(), json));
    }

    /// The robot is at joints `q_deg` (as read back): `/tf` and the arm on `/scene`.
    pub fn robot_at(&self, q_deg: [f64; 6]) {
        let _ = self.tx.send(Msg::Robot(now_ns(), q_deg));
    }

    /// The ball now measured, labelled on `/scene`.
    pub fn target(&self, ball: u32, label: String) {
        let _ = self.tx.send(Msg::Target(now_ns(), ball, label));
    }

    /// Where the campaign is, on `/progress`.
    pub fn progress(&self, note: ProgressNote) {
        let _ = self.tx.send(Msg::Progress(now_ns(), note));
    }

    /// Close the file (summary, index); reports any write error of the session.
    pub fn finish(mut self) -> Result<(), IoError> {
        self.close()
    }

    fn close(&mut self) -> Result<(), IoError> {
        let _ = self.tx.send(Msg::Finish);
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(Ok(()))) | None => Ok(()),
            Some(Ok(Err(e))) => Err(IoError::Write {
                path: self.path.clone(),
                cause: std::io::Error::other(e),
            }),
            Some(Err(_)) => Err(IoError::Write {
                path: self.path.clone(),
                cause: std::io::Error::other("the MCAP writer thread panicked"),
            }),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_session_file_reads_back_with_schemas_and_messages() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("session.mcap");
        let r = Recorder::start(&p).unwrap();
        r.record(
            Topic::Indicators,
            r#"{"pose":1,"iteration":0,"r_mm":[0.1,null,0.0]}"#.into(),
        );
        r.record(Topic::Joints, r#"{"pose":1,"q_deg":[0,0,0,0,0,0]}"#.into());
        r.record(
            Topic::Events,
            r#"{"pose":1,"event":"recorded","detail":""}"#.into(),
        );
        r.finish().unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let mut topics = Vec::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            assert_eq!(m.channel.message_encoding, "json");
            let schema = m.channel.schema.as_ref().unwrap();
            assert_eq!(schema.encoding, "jsonschema");
            let _: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            topics.push(m.channel.topic.clone());
        }
        assert_eq!(topics, ["/indicators", "/joints", "/events"]);
    }

    /// A live view on an address already in use is refused before the file is
    /// created, naming the address.
    #[test]
    fn an_address_in_use_is_refused_before_anything_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = taken.local_addr().unwrap();
        let p = dir.path().join("session.mcap");
        let opts = TraceOptions {
            live: Some(addr),
            ..TraceOptions::default()
        };
        let e = Recorder::start_with(&p, opts).unwrap_err();
        assert!(matches!(e, TraceError::Live { .. }), "{e}");
        assert!(e.to_string().contains(&addr.to_string()), "{e}");
        assert!(!p.exists());
    }
}
