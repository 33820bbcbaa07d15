//! The TriCal probe: three Sylvac indicators, each reading one coordinate of the ball
//! centre in the tool frame (the cell file's `axes`), read concurrently — over Bluetooth
//! an indicator answers about 8 times a second, so reading one after the other would
//! triple the time of every centring step.

use tokio::io::{AsyncRead, AsyncWrite};
use tokio_serial::SerialStream;

use super::client::{ClientError, SylvacClient, open_serial};
use super::protocol::{Axis, SylvacError, ball_in_tcp};
use crate::cell::ProbeSection;
use crate::devices::{DeviceError, Probe};
use std::time::Duration;

/// The TriCal mastering preset, mm: (38.1 − 25.4)/2, so that with the 1.5-in master ball
/// in the socket preset, a reading is 0 when a 1-in ball's centre sits on the TCP.
pub const TRICAL_PRESET_MM: f64 = 6.350;

/// A probe that cannot be set up from its configuration.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ProbeSetupError {
    /// The `[probe]` section is inconsistent.
    #[error("cell [probe]: {0}")]
    Config(String),
    /// A port could not be opened.
    #[error(transparent)]
    Open(DeviceError),
}

/// Three indicators and the TCP-frame coordinate each one reads.
#[derive(Debug)]
pub struct SylvacProbe<S> {
    clients: [SylvacClient<S>; 3],
    axes: [Axis; 3],
}

impl<S: AsyncRead + AsyncWrite + Unpin> SylvacProbe<S> {
    /// A probe from three clients (indicators 1, 2, 3) and their axes; refuses axes that
    /// leave a coordinate unmeasured, since the centring would then chase a blind axis.
    pub fn new(clients: [SylvacClient<S>; 3], axes: [Axis; 3]) -> Result<Self, ProbeSetupError> {
        if ball_in_tcp(&[0.0; 3], &axes).is_none() {
            return Err(ProbeSetupError::Config(format!(
                "axes {axes:?} claim the same coordinate twice"
            )));
        }
        Ok(Self { clients, axes })
    }

    /// The axes of indicators 1, 2, 3.
    pub fn axes(&self) -> [Axis; 3] {
        self.axes
    }

    /// The clients of indicators 1, 2, 3 (for commands beyond reading and mastering).
    pub fn clients_mut(&mut self) -> &mut [SylvacClient<S>; 3] {
        &mut self.clients
    }

    /// The three raw readings in indicator order (not mapped to axes), mm; None for
    /// `ERR3`. Concurrent: the slowest indicator sets the pace, not the sum.
    pub async fn readings(&mut self) -> Result<[Option<f64>; 3], DeviceError> {
        let [a, b, c] = &mut self.clients;
        let (ra, rb, rc) = tokio::join!(a.request_value(), b.request_value(), c.request_value());
        let names = [a.name(), b.name(), c.name()];
        let mut out = [None; 3];
        for (k, r) in [ra, rb, rc].into_iter().enumerate() {
            out[k] = match r {
                Ok(v) => Some(v),
                Err(ClientError::Sylvac(SylvacError::OutOfRange)) => None,
                Err(e) => return Err(e.to_device_error(names[k], k + 1)),
            };
        }
        Ok(out)
    }

    /// TriCal mastering (`docs/protocols.md`), with the master ball in the socket: preset
    /// all three indicators to `preset_mm` (normally [`TRICAL_PRESET_MM`]) concurrently,
    /// verify each read-back, then check all three touch. Returns the read-backs in
    /// indicator order. Refuses (an `Indicator` error naming the indicator) when a
    /// read-back is more than `MASTER_TOLERANCE_MM` off: a mastering that did not take
    /// would offset every later measurement.
    pub async fn master(&mut self, preset_mm: f64) -> Result<[f64; 3], DeviceError> {
        let [a, b, c] = &mut self.clients;
        let (ra, rb, rc) = tokio::join!(
            a.master(preset_mm),
            b.master(preset_mm),
            c.master(preset_mm)
        );
        let names = [a.name(), b.name(), c.name()];
        let mut out = [0.0; 3];
        for (k, r) in [ra, rb, rc].into_iter().enumerate() {
            out[k] = r.map_err(|e| e.to_device_error(names[k], k + 1))?;
        }
        let now = self.readings().await?;
        if let Some(k) = now.iter().position(Option::is_none) {
            return Err(DeviceError::Indicator {
                index: k + 1,
                reason: format!(
                    "{}: out of range (ERR3) right after mastering: is the master ball in the socket?",
                    self.clients[k].name()
                ),
            });
        }
        Ok(out)
    }
}

impl SylvacProbe<SerialStream> {
    /// Open the three serial ports of a cell's `[probe]` section (7E2 at its baud rate).
    /// Must be called inside a tokio runtime.
    pub fn open(section: &ProbeSection) -> Result<Self, ProbeSetupError> {
        let [p1, p2, p3] = section.ports.as_slice() else {
            return Err(ProbeSetupError::Config(format!(
                "3 ports expected, {} given",
                section.ports.len()
            )));
        };
        let axes = parse_axes(&section.axes)?;
        let timeout = Duration::from_millis(section.timeout_ms);
        let open = |port: &str| {
            open_serial(port, section.baud, timeout)
                .map_err(|e| ProbeSetupError::Open(e.to_device_error(port, 0)))
        };
        Self::new([open(p1)?, open(p2)?, open(p3)?], axes)
    }
}

/// The cell file's `axes` (`["+x", "+y", "+z"]`).
pub fn parse_axes(axes: &[String]) -> Result<[Axis; 3], ProbeSetupError> {
    let parsed: Vec<Axis> = axes
        .iter()
        .map(|s| {
            Axis::parse(s.trim()).ok_or_else(|| {
                ProbeSetupError::Config(format!("axis {s:?} is not one of +x, -x, +y, …"))
            })
        })
        .collect::<Result<_, _>>()?;
    <[Axis; 3]>::try_from(parsed)
        .map_err(|v| ProbeSetupError::Config(format!("3 axes expected, {} given", v.len())))
}

impl<S: AsyncRead + AsyncWrite + Unpin> Probe for SylvacProbe<S> {
    /// The ball centre in the TCP frame, mm; None where the indicator reads that
    /// coordinate is out of range.
    async fn read(&mut self) -> Result<[Option<f64>; 3], DeviceError> {
        let raw = self.readings().await?;
        // NaN stands for "no reading" through `ball_in_tcp`; a device cannot produce NaN
        // (parse_value accepts digits only).
        let values = raw.map(|r| r.unwrap_or(f64::NAN));
        let centre = ball_in_tcp(&values, &self.axes).ok_or_else(|| DeviceError::Protocol {
            device: "probe".into(),
            reason: "axes claim the same coordinate twice".into(),
        })?;
        Ok(centre.map(|v| (!v.is_nan()).then_some(v)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_from_the_cell_file() {
        let a = parse_axes(&["+x".into(), "-z".into(), " +y".into()]).unwrap();
        assert_eq!(a[1], Axis { index: 2, sign: -1 });
        assert!(parse_axes(&["+x".into(), "+y".into()]).is_err());
        assert!(parse_axes(&["+x".into(), "+y".into(), "z".into()]).is_err());
    }

    #[test]
    fn open_refuses_a_bad_section() {
        let section = ProbeSection {
            ports: vec!["COM1".into(), "COM2".into()],
            baud: 4800,
            axes: vec!["+x".into(), "+y".into(), "+z".into()],
            timeout_ms: 100,
        };
        assert!(matches!(
            SylvacProbe::open(&section),
            Err(ProbeSetupError::Config(_))
        ));
    }
}
