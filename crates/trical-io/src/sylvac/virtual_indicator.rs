//! A virtual Sylvac indicator: a task that serves one byte stream (a pseudo-terminal end,
//! a duplex end) the way a real instrument answers on its Opto-RS cable, so the client,
//! the probe and the whole cell can be exercised without hardware — including the faults
//! a real line has (garbage, slow or missing replies, a stuck plunger, a pulled cable).
//!
//! The value comes from a pluggable [`ValueSource`]: the simulated cell publishes
//! `ProbeModel::readings` into a `watch` channel ([`ProbeChannel`]), a test sets a
//! shared value, or a closure computes one. The instrument adds its own zero shift
//! (`PRE` applies the stored preset) on top of the source, as a real one does.

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::{Notify, watch};
use tokio::task::JoinHandle;
use tokio::time::Instant;

use super::protocol::{LineBuffer, parse_value};

/// Where a virtual indicator's raw reading comes from, mm; None = out of range (`ERR3`).
pub trait ValueSource: Send + 'static {
    /// The reading now.
    fn reading(&mut self) -> Option<f64>;
}

/// A fixed reading.
impl ValueSource for Option<f64> {
    fn reading(&mut self) -> Option<f64> {
        *self
    }
}

/// The latest reading published on a watch channel.
impl ValueSource for watch::Receiver<Option<f64>> {
    fn reading(&mut self) -> Option<f64> {
        *self.borrow_and_update()
    }
}

/// A reading shared with a test or a simulator.
impl ValueSource for Arc<Mutex<Option<f64>>> {
    fn reading(&mut self) -> Option<f64> {
        *lock(self)
    }
}

/// A reading computed by a closure.
pub struct FnSource<F>(pub F);

impl<F: FnMut() -> Option<f64> + Send + 'static> ValueSource for FnSource<F> {
    fn reading(&mut self) -> Option<f64> {
        (self.0)()
    }
}

impl<F> fmt::Debug for FnSource<F> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("FnSource(..)")
    }
}

/// One indicator of a simulated probe: the simulated cell sends the three readings of
/// `ProbeModel::readings` (indicator order) on one watch channel, each virtual indicator
/// picks its own.
#[derive(Debug, Clone)]
pub struct ProbeChannel {
    rx: watch::Receiver<[Option<f64>; 3]>,
    index: usize,
}

impl ProbeChannel {
    /// Indicator `index` (0, 1, 2) of the readings on `rx`.
    pub fn new(rx: watch::Receiver<[Option<f64>; 3]>, index: usize) -> Self {
        Self { rx, index }
    }
}

impl ValueSource for ProbeChannel {
    fn reading(&mut self) -> Option<f64> {
        self.rx
            .borrow_and_update()
            .get(self.index)
            .copied()
            .flatten()
    }
}

/// How the sign is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignStyle {
    /// `+001.234`, `-001.234`.
    Always,
    /// ` 001.234`, `-001.234`.
    Space,
    /// `001.234`, `-001.234`.
    MinusOnly,
}

/// The reply format (it depends on unit and resolution on a real instrument, which is why
/// the client parses rather than assumes a width).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ValueFormat {
    /// Integer digits, zero-padded.
    pub int_digits: usize,
    /// Decimals.
    pub decimals: usize,
    /// Sign.
    pub sign: SignStyle,
}

impl Default for ValueFormat {
    /// `+001.234`, as in `docs/protocols.md`.
    fn default() -> Self {
        Self {
            int_digits: 3,
            decimals: 3,
            sign: SignStyle::Always,
        }
    }
}

impl ValueFormat {
    /// One value as the instrument sends it, without CR.
    pub fn format(&self, mm: f64) -> String {
        let scale = 10f64.powi(i32::try_from(self.decimals).unwrap_or(6));
        let rounded = (mm * scale).round() / scale;
        // A value that rounds to zero is shown unsigned-positive, never `-000.000`.
        let negative = rounded < 0.0;
        let sign = match (negative, self.sign) {
            (true, _) => "-",
            (false, SignStyle::Always) => "+",
            (false, SignStyle::Space) => " ",
            (false, SignStyle::MinusOnly) => "",
        };
        let width = self.int_digits + usize::from(self.decimals > 0) + self.decimals;
        format!(
            "{sign}{:0width$.prec$}",
            rounded.abs(),
            width = width,
            prec = self.decimals
        )
    }
}

/// Settings of a virtual instrument.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualConfig {
    /// Shortest time between two replies: 125 ms is the ~8 replies/s of a Bluetooth
    /// instrument; tests shorten it (time acceleration) to stay fast.
    pub min_interval: Duration,
    /// Reply format.
    pub format: ValueFormat,
    /// What `ID?` answers.
    pub id: String,
}

impl Default for VirtualConfig {
    fn default() -> Self {
        Self {
            min_interval: Duration::from_millis(125),
            format: ValueFormat::default(),
            id: "VIRTUAL-SYLVAC".into(),
        }
    }
}

/// Faults to inject; change them at any time through [`VirtualHandle::faults`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    /// The next this many replies are line noise (non-ASCII bytes and a CR).
    pub garbage: u32,
    /// The next this many replies are `ERR2` (parity error).
    pub parity: u32,
    /// Every value request answers `ERR0` (sensor error).
    pub sensor: bool,
    /// Every reply waits this long first (beyond the client's timeout: a slow link).
    pub delay: Option<Duration>,
    /// Value requests keep answering the last value sent (a stuck plunger or a frozen
    /// display), whatever the source says.
    pub stuck: bool,
    /// `PRE +x` and `PRE` are echoed but have no effect (a model or firmware that
    /// ignores presets): mastering must notice.
    pub ignore_preset: bool,
    /// `PRE?` answers `ERR1` (a model without it).
    pub no_preset_query: bool,
    /// Set-commands are not echoed (a simplex instrument).
    pub no_echo: bool,
    /// The next request closes the stream instead of being answered (a pulled cable).
    pub drop_on_request: bool,
}

/// Control of a running virtual indicator.
#[derive(Debug)]
pub struct VirtualHandle {
    faults: Arc<Mutex<Faults>>,
    state: Arc<Mutex<Display>>,
    requests: Arc<AtomicU64>,
    close: Arc<Notify>,
    task: JoinHandle<()>,
}

impl VirtualHandle {
    /// Change the faults.
    pub fn faults(&self, change: impl FnOnce(&mut Faults)) {
        change(&mut lock(&self.faults));
    }

    /// Close the stream now (the peer sees end-of-file or an I/O error).
    pub fn drop_link(&self) {
        self.close.notify_one();
    }

    /// The stored preset, mm.
    pub fn stored_preset(&self) -> f64 {
        lock(&self.state).preset
    }

    /// Value requests (`?`, `PRI`) received so far.
    pub fn value_requests(&self) -> u64 {
        self.requests.load(Ordering::Relaxed)
    }

    /// Whether the task has ended (link dropped, peer gone).
    pub fn is_finished(&self) -> bool {
        self.task.is_finished()
    }

    /// Stop the instrument (closing its stream end) and wait for it.
    pub async fn shutdown(self) {
        self.close.notify_one();
        let _ = self.task.await;
    }
}

/// The instrument's own zero shift on top of the source.
#[derive(Debug, Clone, Copy, Default)]
struct Display {
    /// Stored preset, mm (`PRE +x`).
    preset: f64,
    /// Added to the raw reading once a preset was applied (`PRE`).
    offset: f64,
    /// The last value sent (what a stuck display keeps showing).
    last: Option<f64>,
}

/// Start a virtual indicator serving `stream` with readings from `source`.
pub fn spawn<S, V>(stream: S, source: V, config: VirtualConfig) -> VirtualHandle
where
    S: AsyncRead + AsyncWrite + Unpin + Send + 'static,
    V: ValueSource,
{
    spawn_with_faults(stream, source, config, Faults::default())
}

/// Start a virtual indicator with faults from the first request on.
pub fn spawn_with_faults<S, V>(
    stream: S,
    source: V,
    config: VirtualConfig,
    faults: Faults,
) -> VirtualHandle
where
    S: AsyncRead + AsyncWrite + Unpin + Send + 'static,
    V: ValueSource,
{
    let faults = Arc::new(Mutex::new(faults));
    let state = Arc::new(Mutex::new(Display::default()));
    let requests = Arc::new(AtomicU64::new(0));
    let close = Arc::new(Notify::new());
    let instrument = Instrument {
        source,
        config,
        faults: faults.clone(),
        state: state.clone(),
        requests: requests.clone(),
        close: close.clone(),
        last_reply: None,
    };
    let task = tokio::spawn(instrument.serve(stream));
    VirtualHandle {
        faults,
        state,
        requests,
        close,
        task,
    }
}

/// A poisoned lock only means a test thread panicked while holding it; the data (plain
/// numbers and flags) is still meaningful.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

struct Instrument<V> {
    source: V,
    config: VirtualConfig,
    faults: Arc<Mutex<Faults>>,
    state: Arc<Mutex<Display>>,
    requests: Arc<AtomicU64>,
    close: Arc<Notify>,
    last_reply: Option<Instant>,
}

/// What to do with one received line.
enum Action {
    Reply(Vec<u8>),
    Silent,
    Close,
}

impl<V: ValueSource> Instrument<V> {
    async fn serve<S: AsyncRead + AsyncWrite + Unpin>(mut self, mut stream: S) {
        let mut lines = LineBuffer::default();
        let mut buf = [0u8; 256];
        loop {
            while let Some(line) = lines.next_line() {
                match self.handle(&line) {
                    Action::Silent => {}
                    Action::Close => return,
                    Action::Reply(bytes) => {
                        if !self.pace().await {
                            return;
                        }
                        if stream.write_all(&bytes).await.is_err() || stream.flush().await.is_err()
                        {
                            return;
                        }
                        self.last_reply = Some(Instant::now());
                    }
                }
            }
            tokio::select! {
                _ = self.close.notified() => return,
                r = stream.read(&mut buf) => match r {
                    Ok(0) | Err(_) => return,
                    Ok(n) => lines.extend(&buf[..n]),
                },
            }
        }
    }

    /// Wait out the injected delay and the reply-rate limit; false if told to close
    /// meanwhile.
    async fn pace(&mut self) -> bool {
        let delay = lock(&self.faults).delay.unwrap_or_default();
        let mut at = Instant::now() + delay;
        if let Some(last) = self.last_reply {
            at = at.max(last + self.config.min_interval);
        }
        tokio::select! {
            _ = self.close.notified() => false,
            _ = tokio::time::sleep_until(at) => true,
        }
    }

    /// The reply to one command line.
    fn handle(&mut self, line: &str) -> Action {
        let cmd = line.trim().to_ascii_uppercase();
        if cmd.is_empty() {
            return Action::Silent;
        }
        let faults = {
            let mut faults = lock(&self.faults);
            if faults.drop_on_request {
                faults.drop_on_request = false;
                return Action::Close;
            }
            if faults.garbage > 0 {
                faults.garbage -= 1;
                return Action::Reply(vec![0xfe, b'#', 0x93, b'1', b'.', 0xff, b'x', b'\r']);
            }
            if faults.parity > 0 {
                faults.parity -= 1;
                return Action::Reply(b"ERR2\r".to_vec());
            }
            faults.clone()
        };
        let echo = if faults.no_echo {
            Action::Silent
        } else {
            Action::Reply(format!("{}\r", line.trim()).into_bytes())
        };
        let text = |s: &str| Action::Reply(format!("{s}\r").into_bytes());
        let fmt = self.config.format;
        match cmd.as_str() {
            "?" | "PRI" => {
                self.requests.fetch_add(1, Ordering::Relaxed);
                if faults.sensor {
                    return text("ERR0");
                }
                let mut st = lock(&self.state);
                let value = if faults.stuck && st.last.is_some() {
                    st.last
                } else {
                    self.source.reading().map(|raw| raw + st.offset)
                };
                match value {
                    Some(v) => {
                        st.last = Some(v);
                        text(&fmt.format(v))
                    }
                    None => text("ERR3"),
                }
            }
            "PRE?" if faults.no_preset_query => text("ERR1"),
            "PRE?" => text(&fmt.format(lock(&self.state).preset)),
            "PRE" => {
                // Apply the preset: the display now shows it for the current position.
                let Some(raw) = self.source.reading() else {
                    return text("ERR3");
                };
                if !faults.ignore_preset {
                    let mut st = lock(&self.state);
                    st.offset = st.preset - raw;
                }
                echo
            }
            c if c.starts_with("PRE") => match parse_value(c[3..].trim()) {
                Ok(v) => {
                    if !faults.ignore_preset {
                        lock(&self.state).preset = v;
                    }
                    echo
                }
                Err(_) => text("ERR1"),
            },
            "MM" | "IN" | "RES1" | "RES2" | "RES3" | "KEY0" | "KEY1" | "OUT0" | "OUT1" | "SBY"
            | "OFF" | "RST" => echo,
            "UNI?" => text("MM"),
            "RES?" => text("RES1"),
            "ID?" => text(&self.config.id),
            "VER?" => text("V1.0"),
            "BAT?" => text("BAT1"),
            _ => text("ERR1"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_look_like_a_real_instrument() {
        let f = ValueFormat::default();
        assert_eq!(f.format(1.234), "+001.234");
        assert_eq!(f.format(-0.0004), "+000.000");
        assert_eq!(f.format(-12.3456), "-012.346");
        let g = ValueFormat {
            int_digits: 1,
            decimals: 4,
            sign: SignStyle::MinusOnly,
        };
        assert_eq!(g.format(-0.0025), "-0.0025");
        assert_eq!(g.format(6.35), "6.3500");
        let s = ValueFormat {
            int_digits: 2,
            decimals: 4,
            sign: SignStyle::Space,
        };
        assert_eq!(s.format(12.5), " 12.5000");
        for v in [1.234, -0.0025, 12.5, 6.35, -6.0] {
            for fmt in [f, g, s] {
                let back = parse_value(&fmt.format(v)).unwrap();
                assert!((back - v).abs() <= 0.5e-3, "{v} {fmt:?}");
            }
        }
    }

    #[test]
    fn sources_are_pluggable() {
        let (tx, rx) = watch::channel([Some(1.0), None, Some(3.0)]);
        let mut c = ProbeChannel::new(rx, 2);
        assert_eq!(c.reading(), Some(3.0));
        tx.send([Some(1.0), None, Some(-3.0)]).unwrap();
        assert_eq!(c.reading(), Some(-3.0));
        let mut n = 0.0;
        let mut f = FnSource(move || {
            n += 1.0;
            Some(n)
        });
        assert_eq!((f.reading(), f.reading()), (Some(1.0), Some(2.0)));
        let shared = Arc::new(Mutex::new(Some(0.5)));
        let mut s = shared.clone();
        *shared.lock().unwrap() = None;
        assert_eq!(s.reading(), None);
    }
}
