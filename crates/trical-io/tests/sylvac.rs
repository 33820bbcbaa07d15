//! The Sylvac client, probe and virtual indicator against each other, over in-memory
//! duplex streams and (on unix) pseudo-terminals. Short timeouts and a time-accelerated
//! reply rate keep the whole file well under a few seconds.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt, DuplexStream, duplex};
use tokio::sync::watch;
use trical_io::devices::{DeviceError, Probe};
use trical_io::sylvac::client::{ClientConfig, ClientError, SylvacClient};
use trical_io::sylvac::probe::{SylvacProbe, TRICAL_PRESET_MM};
use trical_io::sylvac::protocol::{Axis, SylvacError};
use trical_io::sylvac::virtual_indicator::{
    Faults, FnSource, ProbeChannel, SignStyle, ValueFormat, ValueSource, VirtualConfig,
    VirtualHandle, spawn_with_faults,
};

const TIMEOUT: Duration = Duration::from_millis(60);

fn config(name: &str) -> ClientConfig {
    ClientConfig::new(name, TIMEOUT)
}

/// A fast instrument: 1 ms between replies instead of 125.
fn fast() -> VirtualConfig {
    VirtualConfig {
        min_interval: Duration::from_millis(1),
        ..VirtualConfig::default()
    }
}

fn on_duplex(
    source: impl ValueSource,
    vconf: VirtualConfig,
    faults: Faults,
) -> (SylvacClient<DuplexStream>, VirtualHandle) {
    let (a, b) = duplex(256);
    let handle = spawn_with_faults(b, source, vconf, faults);
    (SylvacClient::new(a, config("duplex")), handle)
}

#[cfg(unix)]
fn on_pty(
    source: impl ValueSource,
    vconf: VirtualConfig,
    faults: Faults,
) -> (SylvacClient<tokio_serial::SerialStream>, VirtualHandle) {
    let (master, slave) = tokio_serial::SerialStream::pair().unwrap();
    let handle = spawn_with_faults(master, source, vconf, faults);
    (SylvacClient::new(slave, config("pty")), handle)
}

/// A peer that answers each request line with the next scripted reply, verbatim.
fn scripted(replies: Vec<&'static [u8]>) -> SylvacClient<DuplexStream> {
    let (a, mut b) = duplex(256);
    tokio::spawn(async move {
        let mut buf = [0u8; 64];
        for reply in replies {
            // One request (ends in CR) per reply.
            loop {
                let Ok(n) = b.read(&mut buf).await else {
                    return;
                };
                if n == 0 {
                    return;
                }
                if buf[..n].contains(&b'\r') {
                    break;
                }
            }
            if b.write_all(reply).await.is_err() {
                return;
            }
        }
        // Keep the stream open until the client goes.
        let _ = b.read(&mut buf).await;
    });
    SylvacClient::new(a, config("scripted"))
}

#[tokio::test]
async fn values_in_several_formats_over_duplex() {
    let formats = [
        ValueFormat::default(),
        ValueFormat {
            int_digits: 1,
            decimals: 4,
            sign: SignStyle::MinusOnly,
        },
        ValueFormat {
            int_digits: 2,
            decimals: 4,
            sign: SignStyle::Space,
        },
    ];
    for format in formats {
        for v in [1.234, -0.0025, 12.5, 0.0, -6.35] {
            let vconf = VirtualConfig { format, ..fast() };
            let (mut c, h) = on_duplex(Some(v), vconf, Faults::default());
            let got = c.request_value().await.unwrap();
            assert!((got - v).abs() <= 0.5e-3, "{v} as {format:?} read {got}");
            h.shutdown().await;
        }
    }
}

#[tokio::test]
async fn raw_replies_of_protocols_md() {
    let mut c = scripted(vec![
        b"+001.234\r",
        b"-0.0025\r",
        b" 12.5000\r\n",
        b"\n6.350\r",
        b"ERR0\r",
        b"ERR3\r",
    ]);
    assert_eq!(c.request_value().await.unwrap(), 1.234);
    assert_eq!(c.request_value().await.unwrap(), -0.0025);
    assert_eq!(c.request_value().await.unwrap(), 12.5);
    assert_eq!(c.request_value().await.unwrap(), 6.35);
    assert_eq!(
        c.request_value().await,
        Err(ClientError::Sylvac(SylvacError::Sensor))
    );
    assert_eq!(
        c.request_value().await,
        Err(ClientError::Sylvac(SylvacError::OutOfRange))
    );
}

#[tokio::test]
async fn every_err_code() {
    // ERR0: sensor, not retried.
    let sensor = Faults {
        sensor: true,
        ..Faults::default()
    };
    let (mut c, h) = on_duplex(Some(1.0), fast(), sensor);
    assert_eq!(
        c.request_value().await,
        Err(ClientError::Sylvac(SylvacError::Sensor))
    );
    assert_eq!(h.value_requests(), 1);

    // ERR1: an unknown command, and a model without PRE?.
    let no_pre = Faults {
        no_preset_query: true,
        ..Faults::default()
    };
    let (mut c, _h) = on_duplex(Some(1.0), fast(), no_pre);
    assert_eq!(
        c.command(b"FOO\r").await,
        Err(ClientError::Sylvac(SylvacError::UnknownCommand))
    );
    assert_eq!(
        c.read_preset().await,
        Err(ClientError::Sylvac(SylvacError::UnknownCommand))
    );

    // ERR2: parity, retried; fails once the retries are used up.
    let parity = |n| Faults {
        parity: n,
        ..Faults::default()
    };
    let (mut c, _h) = on_duplex(Some(2.5), fast(), parity(2));
    assert_eq!(c.request_value().await, Ok(2.5));
    let (mut c, _h) = on_duplex(Some(2.5), fast(), parity(3));
    assert_eq!(
        c.request_value().await,
        Err(ClientError::Sylvac(SylvacError::Parity))
    );

    // ERR3: not touching is a fact, asked once.
    let (mut c, h) = on_duplex(None, fast(), Faults::default());
    assert_eq!(
        c.request_value().await,
        Err(ClientError::Sylvac(SylvacError::OutOfRange))
    );
    assert_eq!(h.value_requests(), 1);
}

#[tokio::test]
async fn garbage_is_retried_then_reported() {
    let garbage = |n| Faults {
        garbage: n,
        ..Faults::default()
    };
    let (mut c, _h) = on_duplex(Some(-0.5), fast(), garbage(2));
    assert_eq!(c.request_value().await, Ok(-0.5));
    let (mut c, _h) = on_duplex(Some(-0.5), fast(), garbage(3));
    assert!(matches!(
        c.request_value().await,
        Err(ClientError::Sylvac(SylvacError::Garbage(_)))
    ));
    // The line is fine again afterwards.
    assert_eq!(c.request_value().await, Ok(-0.5));
}

#[tokio::test]
async fn a_slow_reply_is_a_timeout_within_the_configured_time() {
    let slow = Faults {
        delay: Some(Duration::from_millis(300)),
        ..Faults::default()
    };
    let (a, b) = duplex(256);
    let h = spawn_with_faults(b, Some(1.0), fast(), slow);
    let mut cfg = config("slow");
    cfg.retries = 1;
    let mut c = SylvacClient::new(a, cfg);
    let t0 = Instant::now();
    assert_eq!(c.request_value().await, Err(ClientError::Timeout(TIMEOUT)));
    let dt = t0.elapsed();
    // (1 + retries) timeouts, well before the slow reply.
    assert!(
        dt >= 2 * TIMEOUT && dt < 2 * TIMEOUT + Duration::from_millis(100),
        "{dt:?}"
    );

    // Once the link is quick again, the late replies are discarded, not taken for new ones.
    h.faults(|f| f.delay = None);
    tokio::time::sleep(Duration::from_millis(700)).await;
    assert_eq!(c.request_value().await, Ok(1.0));
}

#[tokio::test]
async fn a_stuck_indicator_keeps_answering_the_same_value() {
    let mut n = 0.0;
    let moving = FnSource(move || {
        n += 0.01;
        Some(n)
    });
    let (mut c, h) = on_duplex(moving, fast(), Faults::default());
    let a = c.request_value().await.unwrap();
    let b = c.request_value().await.unwrap();
    assert_ne!(a, b);
    h.faults(|f| f.stuck = true);
    let mut got = Vec::new();
    for _ in 0..4 {
        got.push(c.request_value().await.unwrap());
    }
    assert!(got.iter().all(|&g| g == b), "{got:?} should all be {b}");
    h.faults(|f| f.stuck = false);
    assert_ne!(c.request_value().await.unwrap(), b);
}

#[tokio::test]
async fn replies_are_rate_limited() {
    let vconf = VirtualConfig {
        min_interval: Duration::from_millis(40),
        ..VirtualConfig::default()
    };
    let (mut c, _h) = on_duplex(Some(1.0), vconf, Faults::default());
    let t0 = Instant::now();
    for _ in 0..4 {
        c.request_value().await.unwrap();
    }
    assert!(
        t0.elapsed() >= Duration::from_millis(120),
        "{:?}",
        t0.elapsed()
    );
}

#[tokio::test]
async fn a_dropped_link_is_disconnected_not_a_panic() {
    let (mut c, h) = on_duplex(Some(1.0), fast(), Faults::default());
    assert_eq!(c.request_value().await, Ok(1.0));
    h.drop_link();
    tokio::time::sleep(Duration::from_millis(10)).await;
    assert!(matches!(
        c.request_value().await,
        Err(ClientError::Disconnected(_))
    ));
    assert!(matches!(
        c.request_value().await,
        Err(ClientError::Disconnected(_))
    ));

    // Dropped in the middle of a request.
    let cut = Faults {
        drop_on_request: true,
        ..Faults::default()
    };
    let (mut c, _h) = on_duplex(Some(1.0), fast(), cut);
    assert!(matches!(
        c.request_value().await,
        Err(ClientError::Disconnected(_))
    ));
}

#[tokio::test]
async fn a_lost_stream_is_reopened() {
    let opened = Arc::new(Mutex::new(Vec::<VirtualHandle>::new()));
    let (a, b) = duplex(256);
    opened
        .lock()
        .unwrap()
        .push(spawn_with_faults(b, Some(3.0), fast(), Faults::default()));
    let reg = opened.clone();
    let mut c = SylvacClient::with_reopen(
        a,
        config("reopen"),
        Box::new(move || {
            let (a, b) = duplex(256);
            reg.lock()
                .unwrap()
                .push(spawn_with_faults(b, Some(4.0), fast(), Faults::default()));
            Ok(a)
        }),
    );
    assert_eq!(c.request_value().await, Ok(3.0));
    opened.lock().unwrap()[0].drop_link();
    tokio::time::sleep(Duration::from_millis(10)).await;
    assert_eq!(c.request_value().await, Ok(4.0));
    assert_eq!(opened.lock().unwrap().len(), 2);

    // A failing re-open is reported as the loss, with both reasons.
    let (a, b) = duplex(256);
    drop(b);
    let mut c = SylvacClient::with_reopen(
        a,
        config("gone"),
        Box::new(|| Err(std::io::Error::other("no such port"))),
    );
    match c.request_value().await {
        Err(ClientError::Disconnected(reason)) => assert!(reason.contains("no such port")),
        other => panic!("{other:?}"),
    }
}

#[cfg(unix)]
#[tokio::test]
async fn over_a_pty() {
    let formats = [
        ValueFormat::default(),
        ValueFormat {
            int_digits: 1,
            decimals: 4,
            sign: SignStyle::MinusOnly,
        },
    ];
    for format in formats {
        let vconf = VirtualConfig { format, ..fast() };
        let (mut c, h) = on_pty(Some(-1.25), vconf, Faults::default());
        assert_eq!(c.request_value().await, Ok(-1.25));
        h.faults(|f| f.garbage = 1);
        assert_eq!(c.request_value().await, Ok(-1.25));
        h.faults(|f| f.sensor = true);
        assert_eq!(
            c.request_value().await,
            Err(ClientError::Sylvac(SylvacError::Sensor))
        );
        h.faults(|f| {
            f.sensor = false;
            f.delay = Some(Duration::from_millis(400));
        });
        let t0 = Instant::now();
        assert_eq!(c.request_value().await, Err(ClientError::Timeout(TIMEOUT)));
        assert!(t0.elapsed() < 3 * TIMEOUT + Duration::from_millis(100));
        h.drop_link();
        tokio::time::sleep(Duration::from_millis(10)).await;
        assert!(matches!(
            c.request_value().await,
            Err(ClientError::Disconnected(_))
        ));
    }
    let (mut c, _h) = on_pty(None, fast(), Faults::default());
    assert_eq!(
        c.request_value().await,
        Err(ClientError::Sylvac(SylvacError::OutOfRange))
    );
}

#[cfg(unix)]
#[tokio::test]
async fn open_serial_sets_7e2() {
    use tokio_serial::{SerialPort, StopBits};
    let (master, slave) = tokio_serial::SerialStream::pair().unwrap();
    let name = slave.name().unwrap();
    let mut c = trical_io::sylvac::client::open_serial(&name, 4800, TIMEOUT).unwrap();
    drop(slave);
    let port = c.stream_mut().unwrap();
    // A Linux pty forces 8 data bits without parity whatever is asked (the kernel's
    // pty_set_termios), so of 7E2 only the stop bits (and the rate) are observable here.
    assert_eq!(port.stop_bits().unwrap(), StopBits::Two);
    assert_eq!(port.baud_rate().unwrap(), 4800);
    let _h = spawn_with_faults(master, Some(6.35), fast(), Faults::default());
    assert_eq!(c.request_value().await, Ok(6.35));
    assert!(trical_io::sylvac::client::open_serial("/dev/no-such-tty", 4800, TIMEOUT).is_err());
}

fn axes(s: [&str; 3]) -> [Axis; 3] {
    s.map(|a| Axis::parse(a).unwrap())
}

/// Three virtual indicators on duplex streams.
fn probe_of(
    sources: [Option<f64>; 3],
    faults: [Faults; 3],
    vconf: VirtualConfig,
    ax: [&str; 3],
) -> (SylvacProbe<DuplexStream>, Vec<VirtualHandle>) {
    let mut handles = Vec::new();
    let mut k = 0;
    let clients = faults.map(|f| {
        let (a, b) = duplex(256);
        handles.push(spawn_with_faults(b, sources[k], vconf.clone(), f));
        k += 1;
        SylvacClient::new(a, ClientConfig::new(format!("ind{k}"), TIMEOUT * 3))
    });
    (SylvacProbe::new(clients, axes(ax)).unwrap(), handles)
}

#[tokio::test]
async fn the_probe_maps_axes_and_err3() {
    let (mut p, _h) = probe_of(
        [Some(1.0), Some(2.0), None],
        Default::default(),
        fast(),
        ["+y", "-x", "+z"],
    );
    assert_eq!(p.read().await.unwrap(), [Some(-2.0), Some(1.0), None]);
    assert_eq!(p.readings().await.unwrap(), [Some(1.0), Some(2.0), None]);

    // Two indicators on one coordinate would leave another unmeasured.
    let (a, _) = duplex(8);
    let (b, _) = duplex(8);
    let (c, _) = duplex(8);
    let cl = [a, b, c].map(|s| SylvacClient::new(s, config("x")));
    assert!(SylvacProbe::new(cl, axes(["+x", "-x", "+z"])).is_err());
}

#[tokio::test]
async fn the_probe_reads_three_concurrently() {
    let slowish = || Faults {
        delay: Some(Duration::from_millis(80)),
        ..Faults::default()
    };
    let (mut p, h) = probe_of(
        [Some(0.1), Some(0.2), Some(0.3)],
        [slowish(), slowish(), slowish()],
        fast(),
        ["+x", "+y", "+z"],
    );
    let t0 = Instant::now();
    assert_eq!(p.read().await.unwrap(), [Some(0.1), Some(0.2), Some(0.3)]);
    let dt = t0.elapsed();
    assert!(dt < Duration::from_millis(200), "sequential? {dt:?}");
    assert!(h.iter().all(|h| h.value_requests() == 1));
}

#[tokio::test]
async fn the_probe_maps_errors_to_device_errors() {
    let sensor = Faults {
        sensor: true,
        ..Faults::default()
    };
    let (mut p, _h) = probe_of(
        [Some(0.0); 3],
        [Faults::default(), sensor, Faults::default()],
        fast(),
        ["+x", "+y", "+z"],
    );
    match p.read().await {
        Err(DeviceError::Indicator { index: 2, reason }) => {
            assert!(
                reason.contains("ind2") && reason.contains("ERR0"),
                "{reason}"
            )
        }
        other => panic!("{other:?}"),
    }

    let slow = Faults {
        delay: Some(Duration::from_millis(1000)),
        ..Faults::default()
    };
    let (mut p, _h) = probe_of(
        [Some(0.0); 3],
        [Faults::default(), Faults::default(), slow],
        fast(),
        ["+x", "+y", "+z"],
    );
    for c in p.clients_mut() {
        c.config_mut().retries = 0;
    }
    match p.read().await {
        Err(DeviceError::Timeout { device, timeout_ms }) => {
            assert_eq!((device.as_str(), timeout_ms), ("ind3", 180))
        }
        other => panic!("{other:?}"),
    }

    let (mut p, h) = probe_of(
        [Some(0.0); 3],
        Default::default(),
        fast(),
        ["+x", "+y", "+z"],
    );
    h[0].drop_link();
    tokio::time::sleep(Duration::from_millis(10)).await;
    assert!(matches!(
        p.read().await,
        Err(DeviceError::Disconnected { device, .. }) if device == "ind1"
    ));
}

#[tokio::test]
async fn mastering_presets_and_verifies() {
    let (mut p, h) = probe_of(
        [Some(0.2), Some(-0.4), Some(1.1)],
        Default::default(),
        fast(),
        ["+x", "+y", "+z"],
    );
    let back = p.master(TRICAL_PRESET_MM).await.unwrap();
    assert_eq!(back, [TRICAL_PRESET_MM; 3]);
    assert!(h.iter().all(|h| h.stored_preset() == TRICAL_PRESET_MM));
    // The preset shifted the zero: the master ball now reads +6.350 everywhere.
    assert_eq!(p.readings().await.unwrap(), [Some(TRICAL_PRESET_MM); 3]);

    // A model without PRE? is verified on its display instead.
    let no_query = Faults {
        no_preset_query: true,
        ..Faults::default()
    };
    let (mut p, _h) = probe_of(
        [Some(0.2), Some(-0.4), Some(1.1)],
        [no_query.clone(), no_query.clone(), no_query],
        fast(),
        ["+x", "+y", "+z"],
    );
    assert_eq!(
        p.master(TRICAL_PRESET_MM).await.unwrap(),
        [TRICAL_PRESET_MM; 3]
    );
}

#[tokio::test]
async fn mastering_refuses_a_disagreeing_read_back() {
    let ignores = Faults {
        ignore_preset: true,
        ..Faults::default()
    };
    let (mut p, _h) = probe_of(
        [Some(0.2), Some(-0.4), Some(1.1)],
        [Faults::default(), ignores.clone(), Faults::default()],
        fast(),
        ["+x", "+y", "+z"],
    );
    match p.master(TRICAL_PRESET_MM).await {
        Err(DeviceError::Indicator { index: 2, reason }) => {
            assert!(reason.contains("preset read back"), "{reason}")
        }
        other => panic!("{other:?}"),
    }

    // Ignoring presets without PRE?: the display gives it away.
    let ignores_blind = Faults {
        no_preset_query: true,
        ..ignores
    };
    let (mut p, _h) = probe_of(
        [Some(0.2), Some(-0.4), Some(1.1)],
        [Faults::default(), Faults::default(), ignores_blind],
        fast(),
        ["+x", "+y", "+z"],
    );
    assert!(matches!(
        p.master(TRICAL_PRESET_MM).await,
        Err(DeviceError::Indicator { index: 3, .. })
    ));

    // Not touching the master ball: refused, not mastered.
    let (mut p, _h) = probe_of(
        [Some(0.2), None, Some(1.1)],
        Default::default(),
        fast(),
        ["+x", "+y", "+z"],
    );
    assert!(matches!(
        p.master(TRICAL_PRESET_MM).await,
        Err(DeviceError::Indicator { index: 2, .. })
    ));
}

#[tokio::test]
async fn a_simulated_cell_drives_the_indicators() {
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use trical_core::sim::ProbeModel;

    let model = ProbeModel {
        noise_mm: 0.0,
        ..ProbeModel::default()
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let (tx, rx) = watch::channel([None; 3]);
    let mut handles = Vec::new();
    let clients = [0, 1, 2].map(|k| {
        let (a, b) = duplex(256);
        handles.push(spawn_with_faults(
            b,
            ProbeChannel::new(rx.clone(), k),
            fast(),
            Faults::default(),
        ));
        SylvacClient::new(a, config("sim"))
    });
    let mut p = SylvacProbe::new(clients, axes(["+x", "+y", "+z"])).unwrap();

    tx.send(model.readings(&Vector3::new(0.1, -0.2, 0.3), &mut rng))
        .unwrap();
    assert_eq!(p.read().await.unwrap(), [Some(0.1), Some(-0.2), Some(0.3)]);
    // Far off to the side: the x indicator's tip misses the ball.
    tx.send(model.readings(&Vector3::new(0.0, 6.0, 0.0), &mut rng))
        .unwrap();
    let r = p.read().await.unwrap();
    assert_eq!(r[0], None);
    drop(handles);
}
