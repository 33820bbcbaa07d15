//! Where the live view of a campaign listens (`trical measure --live [ADDR]`, Python
//! `SimCell.measure(live=...)`): one rule for every front end.
//!
//! The view shows the cell to whoever connects, so it stays on this PC (loopback)
//! unless the cell file's `[live] bind` names another address: a person at the keyboard
//! cannot open the cell to the plant network by a flag alone. It only publishes; nothing
//! a client sends can move the robot ([`crate::recorder::TraceOptions::live`]).

use std::net::{Ipv4Addr, SocketAddr};

use thiserror::Error;

/// The address of `--live` without a value, Foxglove's own default.
pub const DEFAULT_ADDR: SocketAddr =
    SocketAddr::new(std::net::IpAddr::V4(Ipv4Addr::LOCALHOST), 8765);

/// Why the live view cannot listen where it was asked to.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum LiveAddrError {
    /// Not an `IP:PORT` address.
    #[error("{what}: `{value}` is not an IP:PORT address (e.g. 127.0.0.1:8765)")]
    Syntax {
        /// Where the value came from (`--live`, `[live] bind`).
        what: &'static str,
        /// The value.
        value: String,
    },
    /// Beyond loopback without the cell file's consent.
    #[error(
        "--live {addr}: the live view listens on loopback (127.0.0.1 or ::1) unless the cell \
         file's [live] bind names the address{}",
        .allowed.map(|a| format!(" (it names {a})")).unwrap_or_default()
    )]
    NotAllowed {
        /// The address asked for.
        addr: SocketAddr,
        /// The address the cell file allows, if any.
        allowed: Option<SocketAddr>,
    },
}

/// Parse an `IP:PORT` address.
pub fn parse(what: &'static str, value: &str) -> Result<SocketAddr, LiveAddrError> {
    value
        .trim()
        .parse::<SocketAddr>()
        .map_err(|_| LiveAddrError::Syntax {
            what,
            value: value.to_string(),
        })
}

/// The address the live view listens on: `requested` (`--live ADDR`; `None` for a bare
/// `--live`) or else the cell file's `allowed` address or else [`DEFAULT_ADDR`]. A
/// requested address off loopback must be the one the cell file names (any port 0 of
/// loopback is fine: the system picks a free port).
pub fn address(
    requested: Option<&str>,
    allowed: Option<SocketAddr>,
) -> Result<SocketAddr, LiveAddrError> {
    let Some(text) = requested.filter(|t| !t.trim().is_empty()) else {
        return Ok(allowed.unwrap_or(DEFAULT_ADDR));
    };
    let addr = parse("--live", text)?;
    if addr.ip().is_loopback() || Some(addr) == allowed {
        Ok(addr)
    } else {
        Err(LiveAddrError::NotAllowed { addr, allowed })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_unless_the_cell_file_names_the_address() {
        assert_eq!(address(None, None).unwrap(), DEFAULT_ADDR);
        assert_eq!(address(Some(""), None).unwrap(), DEFAULT_ADDR);
        let lan: SocketAddr = "192.168.1.20:8765".parse().unwrap();
        assert_eq!(address(None, Some(lan)).unwrap(), lan);
        assert_eq!(address(Some("192.168.1.20:8765"), Some(lan)).unwrap(), lan);
        assert_eq!(
            address(Some("127.0.0.1:0"), None).unwrap().to_string(),
            "127.0.0.1:0"
        );
        assert!(address(Some("[::1]:9000"), None).is_ok());
        for (asked, allowed) in [
            ("0.0.0.0:8765", None),
            ("192.168.1.20:8765", None),
            ("192.168.1.20:9999", Some(lan)),
            ("[::]:8765", Some(lan)),
        ] {
            let e = address(Some(asked), allowed).unwrap_err();
            assert!(matches!(e, LiveAddrError::NotAllowed { .. }), "{asked}");
            assert!(e.to_string().contains("[live] bind"), "{e}");
        }
        let e = address(Some("localhost:8765"), None).unwrap_err();
        assert!(e.to_string().contains("`localhost:8765`"), "{e}");
        assert!(address(Some("127.0.0.1"), None).is_err());
    }
}
