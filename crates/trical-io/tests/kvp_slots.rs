//! The virtual controller's client slots (issue 12, item 9): the idle timer counts
//! complete requests, not bytes, and one slow client cannot hold every slot.

use std::path::Path;
use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use trical_io::kvp::client::{KvpClient, KvpOptions};
use trical_io::kvp::virtual_controller::{VcOptions, VirtualController};

fn truth() -> trical_core::RobotModel {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/robots/kr6-r700-sixx-thesis.toml");
    trical_io::read_robot(&p).unwrap()
}

/// Connect and trickle a request that never completes: a 4-byte header announcing 200
/// bytes, then one byte every `every`, until the controller closes the connection or
/// `limit` has passed. How long the connection lived.
async fn trickle(addr: std::net::SocketAddr, every: Duration, limit: Duration) -> Duration {
    let t0 = Instant::now();
    let mut s = TcpStream::connect(addr).await.unwrap();
    if s.write_all(&[0, 1, 0, 200]).await.is_err() {
        return t0.elapsed();
    }
    let mut buf = [0u8; 16];
    while t0.elapsed() < limit {
        if s.write_all(b"a").await.is_err() {
            break;
        }
        // Closed by the controller: read gives 0 (or an error).
        if let Ok(Ok(0) | Err(_)) = tokio::time::timeout(every, s.read(&mut buf)).await {
            break;
        }
    }
    t0.elapsed()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_byte_trickling_client_is_dropped_after_the_idle_timeout() {
    let vc = VirtualController::start(
        truth(),
        VcOptions {
            idle_timeout: Duration::from_millis(300),
            ..VcOptions::default()
        },
    )
    .await
    .unwrap();
    // One byte every 50 ms for up to 3 s: without a complete request it is idle.
    let lived = trickle(vc.addr(), Duration::from_millis(50), Duration::from_secs(3)).await;
    assert!(lived < Duration::from_millis(1500), "lived {lived:?}");
    assert!(lived >= Duration::from_millis(250), "lived {lived:?}");
    assert_eq!(vc.stats().idle_drops, 1);
    vc.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_clients_holding_every_slot_make_room_for_an_active_one() {
    let vc = VirtualController::start(
        truth(),
        VcOptions {
            max_clients: 2,
            idle_timeout: Duration::from_secs(8),
            ..VcOptions::default()
        },
    )
    .await
    .unwrap();
    let addr = vc.addr();
    let slow: Vec<_> = (0..2)
        .map(|_| {
            tokio::spawn(trickle(
                addr,
                Duration::from_millis(100),
                Duration::from_secs(6),
            ))
        })
        .collect();
    // Both slots taken for longer than a quarter of the idle timeout.
    tokio::time::sleep(Duration::from_millis(2500)).await;
    let t0 = Instant::now();
    let c = KvpClient::connect_with(
        addr,
        KvpOptions {
            timeout: Duration::from_secs(2),
            keepalive: None,
            first_id: 1,
        },
    )
    .await
    .unwrap();
    let v = c.read("$AXIS_ACT").await.unwrap();
    assert!(v.contains("A1"), "{v}");
    assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());
    assert_eq!(vc.stats().evicted, 1);
    // One slow client was closed long before its 6 s; the other still had its slot.
    let mut lived: Vec<Duration> = Vec::new();
    for h in slow {
        lived.push(h.await.unwrap());
    }
    lived.sort();
    assert!(lived[0] < Duration::from_secs(4), "{lived:?}");
    assert!(lived[1] >= Duration::from_secs(5), "{lived:?}");
    vc.shutdown().await;
}
