//! A KUKAVARPROXY client (`docs/protocols.md`): read and write KRL globals over TCP.
//!
//! The proxy serves one request at a time, drops clients idle for ~30 s and reports an
//! unknown variable as an *empty value with status ok*. The client therefore:
//!
//! * keeps exactly one request in flight (the connection sits behind a mutex);
//! * matches replies by id and discards stale ones (a reply that arrives after its
//!   request timed out is read — and dropped — before the reply to the next request);
//! * reads whole frames through [`FrameBuffer`] (replies arrive in pieces or joined);
//! * turns an empty read value into [`KvpError::UnknownVariable`] and status 0 into
//!   [`KvpError::Failed`] (on a read: the proxy lost its link to the controller);
//! * reconnects once when the connection dropped and retries the request (reads and the
//!   writes of the KRL contract are idempotent: every write sets an absolute value);
//! * pings (`PING` → `PONG`) from a background task when idle for longer than
//!   [`KvpOptions::keepalive`], so the proxy does not drop us while a campaign waits on
//!   its indicators.

use std::net::SocketAddr;
use std::sync::{Arc, Weak};
use std::time::{Duration, Instant};

use thiserror::Error;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::Mutex;
use tokio::task::JoinHandle;

use crate::devices::DeviceError;
use crate::kvp::codec::{FrameBuffer, Mode, decode_reply, encode_request};

/// Most stale replies skipped while waiting for one reply before the stream is judged
/// out of step (a bound on the read loop besides the timeout).
const MAX_STALE_PER_REQUEST: usize = 64;

/// How long the keep-alive task sleeps between checks, as a fraction of the interval:
/// fine enough that a ping goes out well before the proxy's 30 s cut-off.
const KEEPALIVE_CHECKS_PER_INTERVAL: u32 = 4;

/// A KUKAVARPROXY failure.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum KvpError {
    /// The TCP connection could not be made.
    #[error("{addr}: cannot connect: {reason}")]
    Connect {
        /// The proxy's address.
        addr: String,
        /// Why.
        reason: String,
    },
    /// The connection dropped (EOF or an I/O error) and reconnecting did not help.
    #[error("{addr}: connection lost: {reason}")]
    Disconnected {
        /// The proxy's address.
        addr: String,
        /// Why.
        reason: String,
    },
    /// No reply within the timeout.
    #[error("{addr}: no reply to `{name}` within {timeout_ms} ms")]
    Timeout {
        /// The proxy's address.
        addr: String,
        /// The variable asked for.
        name: String,
        /// The timeout.
        timeout_ms: u64,
    },
    /// Bytes that are not a KUKAVARPROXY reply (the connection is reset afterwards).
    #[error("{addr}: bad reply: {reason}")]
    Protocol {
        /// The proxy's address.
        addr: String,
        /// What was wrong.
        reason: String,
    },
    /// A read came back empty: the variable does not exist on the controller.
    #[error("{addr}: unknown variable `{name}` (empty value)")]
    UnknownVariable {
        /// The proxy's address.
        addr: String,
        /// The variable.
        name: String,
    },
    /// Status 0: the proxy could not read/write the variable (on reads: it lost its
    /// link to the controller).
    #[error("{addr}: the proxy reports failure (status 0) for `{name}`")]
    Failed {
        /// The proxy's address.
        addr: String,
        /// The variable.
        name: String,
    },
}

impl KvpError {
    /// Whether the connection itself broke (worth one reconnect and retry).
    fn is_connection(&self) -> bool {
        matches!(self, KvpError::Disconnected { .. })
    }
}

impl From<KvpError> for DeviceError {
    fn from(e: KvpError) -> Self {
        match e {
            KvpError::Connect { addr, reason } | KvpError::Disconnected { addr, reason } => {
                DeviceError::Disconnected {
                    device: addr,
                    reason,
                }
            }
            KvpError::Timeout {
                addr, timeout_ms, ..
            } => DeviceError::Timeout {
                device: addr,
                timeout_ms,
            },
            KvpError::Protocol { addr, reason } => DeviceError::Protocol {
                device: addr,
                reason,
            },
            KvpError::UnknownVariable { addr, name } => DeviceError::Protocol {
                device: addr,
                reason: format!(
                    "unknown variable `{name}` (is it declared in $config.dat? see data/krl/)"
                ),
            },
            KvpError::Failed { addr, name } => DeviceError::Disconnected {
                device: addr,
                reason: format!(
                    "the proxy reports status 0 for `{name}` (lost its link to the controller?)"
                ),
            },
        }
    }
}

/// Client settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KvpOptions {
    /// Reply (and connect) timeout.
    pub timeout: Duration,
    /// Ping when idle for longer than this (`None`: never). The proxy drops clients idle
    /// for more than ~30 s, hence 20 s by default.
    pub keepalive: Option<Duration>,
    /// The first request id (ids then increment, wrapping at u16). Tests use it to cross
    /// the wrap; 1 otherwise.
    pub first_id: u16,
}

impl Default for KvpOptions {
    fn default() -> Self {
        Self {
            timeout: Duration::from_secs(2),
            keepalive: Some(Duration::from_secs(20)),
            first_id: 1,
        }
    }
}

/// Counters, for diagnostics and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct KvpStats {
    /// Connections made (the first and every reconnect).
    pub connects: u64,
    /// Replies with another id that were discarded.
    pub stale_discarded: u64,
    /// Keep-alive pings sent.
    pub pings: u64,
    /// Requests answered.
    pub replies: u64,
}

/// The connection and its bookkeeping: one per client, behind a mutex so that exactly one
/// request (the caller's or the keep-alive's) is in flight.
#[derive(Debug)]
struct Conn {
    addr: SocketAddr,
    opts: KvpOptions,
    stream: Option<TcpStream>,
    buf: FrameBuffer,
    next_id: u16,
    last_io: Instant,
    consecutive_timeouts: u32,
    stats: KvpStats,
}

impl Conn {
    fn addr_s(&self) -> String {
        self.addr.to_string()
    }

    /// The next request id; wraps at u16 (the proxy echoes whatever it gets).
    fn take_id(&mut self) -> u16 {
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        id
    }

    async fn connect(&mut self) -> Result<(), KvpError> {
        let connect = TcpStream::connect(self.addr);
        let stream = match tokio::time::timeout(self.opts.timeout, connect).await {
            Ok(Ok(s)) => s,
            Ok(Err(e)) => {
                return Err(KvpError::Connect {
                    addr: self.addr_s(),
                    reason: e.to_string(),
                });
            }
            Err(_) => {
                return Err(KvpError::Connect {
                    addr: self.addr_s(),
                    reason: format!("no connection within {} ms", self.opts.timeout.as_millis()),
                });
            }
        };
        // Frames are small and latency matters more than throughput.
        let _ = stream.set_nodelay(true);
        self.stream = Some(stream);
        self.buf = FrameBuffer::default();
        self.last_io = Instant::now();
        self.consecutive_timeouts = 0;
        self.stats.connects += 1;
        Ok(())
    }

    fn reset(&mut self) {
        self.stream = None;
        self.buf = FrameBuffer::default();
    }

    /// One request with one reconnect-and-retry if the connection dropped.
    async fn transact(
        &mut self,
        mode: Mode,
        name: &str,
        value: Option<&str>,
    ) -> Result<String, KvpError> {
        let mut last = None;
        for _attempt in 0..2 {
            if self.stream.is_none() {
                self.connect().await?;
            }
            match self.once(mode, name, value).await {
                Ok(v) => return Ok(v),
                Err(e) if e.is_connection() => {
                    self.reset();
                    last = Some(e);
                }
                Err(e) => return Err(e),
            }
        }
        Err(last.unwrap_or_else(|| KvpError::Disconnected {
            addr: self.addr_s(),
            reason: "connection lost twice".into(),
        }))
    }

    /// Send one request and wait for the reply with its id.
    async fn once(
        &mut self,
        mode: Mode,
        name: &str,
        value: Option<&str>,
    ) -> Result<String, KvpError> {
        let id = self.take_id();
        let frame = encode_request(id, mode, name, value).map_err(|e| KvpError::Protocol {
            addr: self.addr_s(),
            reason: e.to_string(),
        })?;
        let addr = self.addr_s();
        let timeout = self.opts.timeout;
        let deadline = tokio::time::Instant::now() + timeout;
        let Some(stream) = self.stream.as_mut() else {
            return Err(KvpError::Disconnected {
                addr,
                reason: "not connected".into(),
            });
        };
        let disconnected = |addr: &str, reason: String| KvpError::Disconnected {
            addr: addr.to_string(),
            reason,
        };
        match tokio::time::timeout_at(deadline, stream.write_all(&frame)).await {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(disconnected(&addr, format!("write: {e}"))),
            Err(_) => return Err(self.timed_out(name)),
        }
        let mut stale = 0usize;
        let mut chunk = [0u8; 1024];
        // Bounded by the deadline (every await below is) and by MAX_STALE_PER_REQUEST.
        loop {
            while let Some(f) = self.buf.next_frame() {
                let reply = match decode_reply(&f) {
                    Ok(r) => r,
                    Err(e) => {
                        // Framing is lost: start afresh on the next request.
                        self.reset();
                        return Err(KvpError::Protocol {
                            addr,
                            reason: e.to_string(),
                        });
                    }
                };
                if reply.id != id {
                    stale += 1;
                    self.stats.stale_discarded += 1;
                    if stale > MAX_STALE_PER_REQUEST {
                        self.reset();
                        return Err(KvpError::Protocol {
                            addr,
                            reason: format!("{stale} replies with other ids than {id}"),
                        });
                    }
                    continue;
                }
                self.last_io = Instant::now();
                self.consecutive_timeouts = 0;
                self.stats.replies += 1;
                if !reply.ok {
                    return Err(KvpError::Failed {
                        addr,
                        name: name.to_string(),
                    });
                }
                let text = String::from_utf8_lossy(&reply.value).into_owned();
                if mode == Mode::Read && text.is_empty() {
                    return Err(KvpError::UnknownVariable {
                        addr,
                        name: name.to_string(),
                    });
                }
                return Ok(text);
            }
            let Some(stream) = self.stream.as_mut() else {
                return Err(disconnected(&addr, "not connected".into()));
            };
            match tokio::time::timeout_at(deadline, stream.read(&mut chunk)).await {
                Ok(Ok(0)) => return Err(disconnected(&addr, "closed by the proxy".into())),
                Ok(Ok(n)) => self.buf.extend(&chunk[..n]),
                Ok(Err(e)) => return Err(disconnected(&addr, format!("read: {e}"))),
                Err(_) => return Err(self.timed_out(name)),
            }
        }
    }

    /// A timeout keeps the connection (the late reply is discarded as stale by the next
    /// request) unless it is the second in a row: then the proxy is presumed hung and the
    /// next request reconnects.
    fn timed_out(&mut self, name: &str) -> KvpError {
        self.consecutive_timeouts += 1;
        if self.consecutive_timeouts >= 2 {
            self.reset();
        }
        KvpError::Timeout {
            addr: self.addr_s(),
            name: name.to_string(),
            timeout_ms: self.opts.timeout.as_millis() as u64,
        }
    }
}

/// A KUKAVARPROXY client. Cheap to share by reference; every call holds the connection
/// for the whole request, so calls from several tasks are serialised.
#[derive(Debug)]
pub struct KvpClient {
    conn: Arc<Mutex<Conn>>,
    addr: SocketAddr,
    keepalive: Option<JoinHandle<()>>,
}

impl KvpClient {
    /// Connect to a proxy (`host:port` resolved once) with default options except the
    /// timeout.
    pub async fn connect(addr: SocketAddr, timeout: Duration) -> Result<KvpClient, KvpError> {
        Self::connect_with(
            addr,
            KvpOptions {
                timeout,
                ..KvpOptions::default()
            },
        )
        .await
    }

    /// Connect with explicit options.
    pub async fn connect_with(addr: SocketAddr, opts: KvpOptions) -> Result<KvpClient, KvpError> {
        let mut conn = Conn {
            addr,
            opts,
            stream: None,
            buf: FrameBuffer::default(),
            next_id: opts.first_id,
            last_io: Instant::now(),
            consecutive_timeouts: 0,
            stats: KvpStats::default(),
        };
        conn.connect().await?;
        let conn = Arc::new(Mutex::new(conn));
        let keepalive = opts
            .keepalive
            .map(|every| tokio::spawn(keepalive(Arc::downgrade(&conn), every)));
        Ok(KvpClient {
            conn,
            addr,
            keepalive,
        })
    }

    /// Resolve `host:port` (e.g. from `cell.toml`) and connect.
    pub async fn connect_str(addr: &str, opts: KvpOptions) -> Result<KvpClient, KvpError> {
        let resolved = tokio::net::lookup_host(addr)
            .await
            .map_err(|e| KvpError::Connect {
                addr: addr.to_string(),
                reason: e.to_string(),
            })?
            .next()
            .ok_or_else(|| KvpError::Connect {
                addr: addr.to_string(),
                reason: "the name resolves to no address".into(),
            })?;
        Self::connect_with(resolved, opts).await
    }

    /// The proxy's address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Read a variable; its value as the KRL literal the proxy returns.
    pub async fn read(&self, name: &str) -> Result<String, KvpError> {
        self.conn
            .lock()
            .await
            .transact(Mode::Read, name, None)
            .await
    }

    /// Write a variable; returns the value the proxy echoes.
    pub async fn write(&self, name: &str, value: &str) -> Result<String, KvpError> {
        self.conn
            .lock()
            .await
            .transact(Mode::Write, name, Some(value))
            .await
    }

    /// Counters so far.
    pub async fn stats(&self) -> KvpStats {
        self.conn.lock().await.stats
    }
}

impl Drop for KvpClient {
    fn drop(&mut self) {
        if let Some(task) = self.keepalive.take() {
            task.abort();
        }
    }
}

/// Ping whenever the connection has been idle for `every`. Runs until the client is
/// dropped (the weak reference no longer upgrades, or the task is aborted).
async fn keepalive(conn: Weak<Mutex<Conn>>, every: Duration) {
    let check = (every / KEEPALIVE_CHECKS_PER_INTERVAL).max(Duration::from_millis(1));
    loop {
        tokio::time::sleep(check).await;
        let Some(conn) = conn.upgrade() else { return };
        let mut c = conn.lock().await;
        if c.last_io.elapsed() < every {
            continue;
        }
        c.stats.pings += 1;
        // Errors are left to the next real request, which reconnects; but a broken
        // connection is not kept, and the idle clock restarts so we do not spin.
        match c.transact(Mode::Read, "PING", None).await {
            Ok(v) if v.trim() == "PONG" => {}
            _ => c.reset(),
        }
        c.last_io = Instant::now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_wrap_at_u16() {
        let mut c = Conn {
            addr: "127.0.0.1:7000".parse().unwrap(),
            opts: KvpOptions::default(),
            stream: None,
            buf: FrameBuffer::default(),
            next_id: u16::MAX,
            last_io: Instant::now(),
            consecutive_timeouts: 0,
            stats: KvpStats::default(),
        };
        assert_eq!(c.take_id(), u16::MAX);
        assert_eq!(c.take_id(), 0);
        assert_eq!(c.take_id(), 1);
    }

    #[test]
    fn errors_map_to_device_errors() {
        let d: DeviceError = KvpError::UnknownVariable {
            addr: "a".into(),
            name: "X".into(),
        }
        .into();
        assert!(matches!(d, DeviceError::Protocol { .. }));
        let d: DeviceError = KvpError::Timeout {
            addr: "a".into(),
            name: "X".into(),
            timeout_ms: 5,
        }
        .into();
        assert_eq!(
            d,
            DeviceError::Timeout {
                device: "a".into(),
                timeout_ms: 5
            }
        );
    }
}
