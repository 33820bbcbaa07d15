//! The Sylvac indicator protocol (`docs/protocols.md`): ASCII commands ending in CR;
//! a value request `?` answers with an optional sign, digits, a point, digits, CR; errors
//! are `ERR0` (sensor) … `ERR3` (measuring range exceeded: for TriCal, the plunger is not
//! touching the ball or is pushed past its stroke).

use thiserror::Error;

/// What an indicator can answer instead of a value.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum SylvacError {
    /// `ERR0`: sensor error.
    #[error("indicator sensor error (ERR0)")]
    Sensor,
    /// `ERR1`: unknown command.
    #[error("indicator did not understand the command (ERR1)")]
    UnknownCommand,
    /// `ERR2`: parity error on the line.
    #[error(
        "indicator reported a parity error (ERR2): check 4800 baud, 7 data bits, even parity, 2 stop bits"
    )]
    Parity,
    /// `ERR3`: out of range — not touching, or past the stroke.
    #[error(
        "indicator out of range (ERR3): the plunger is not touching the ball or is past its stroke"
    )]
    OutOfRange,
    /// Anything else.
    #[error("garbage from the indicator: {0:?}")]
    Garbage(String),
}

/// The request for one value.
pub const REQUEST_VALUE: &[u8] = b"?\r";

/// A preset command (`PRE +6.350`), mm.
pub fn preset_command(mm: f64) -> String {
    format!("PRE {}{:.3}\r", if mm < 0.0 { '-' } else { '+' }, mm.abs())
}

/// Parse one reply line (without or with its CR) as a value in mm.
pub fn parse_value(line: &str) -> Result<f64, SylvacError> {
    let t = line.trim_end_matches(['\r', '\n']).trim_start_matches(' ');
    match t.to_ascii_uppercase().as_str() {
        "ERR0" => return Err(SylvacError::Sensor),
        "ERR1" => return Err(SylvacError::UnknownCommand),
        "ERR2" => return Err(SylvacError::Parity),
        "ERR3" => return Err(SylvacError::OutOfRange),
        _ => {}
    }
    let (sign, digits) = match t.as_bytes().first() {
        Some(b'+') => (1.0, &t[1..]),
        Some(b'-') => (-1.0, &t[1..]),
        _ => (1.0, t),
    };
    let well_formed = !digits.is_empty()
        && digits.bytes().all(|b| b.is_ascii_digit() || b == b'.')
        && digits.bytes().filter(|&b| b == b'.').count() <= 1
        && digits.bytes().any(|b| b.is_ascii_digit());
    if !well_formed {
        return Err(SylvacError::Garbage(t.chars().take(40).collect()));
    }
    // No dial indicator reads a metre: a longer number (a line of 300 digits parses to
    // infinity) is line noise, not a reading. The stroke itself is the campaign's check.
    digits
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v <= MAX_READING_MM)
        .map(|v| sign * v)
        .ok_or_else(|| SylvacError::Garbage(t.chars().take(40).collect()))
}

/// The largest magnitude a reply may carry, mm (far beyond any indicator's stroke).
pub const MAX_READING_MM: f64 = 1000.0;

/// Collects bytes from a serial line and yields CR-terminated lines.
#[derive(Debug, Default, Clone)]
pub struct LineBuffer {
    buf: Vec<u8>,
}

impl LineBuffer {
    /// Append received bytes.
    pub fn extend(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
        // A stuck line without CR must not grow without bound.
        if self.buf.len() > 4096 {
            let cut = self.buf.len() - 256;
            self.buf.drain(..cut);
        }
    }

    /// The next complete line (without CR), if any; non-ASCII bytes are replaced.
    pub fn next_line(&mut self) -> Option<String> {
        let pos = self.buf.iter().position(|&b| b == b'\r')?;
        let line: Vec<u8> = self.buf.drain(..=pos).collect();
        Some(
            String::from_utf8_lossy(&line[..line.len() - 1])
                .trim_start_matches('\n')
                .to_string(),
        )
    }
}

/// How a reading maps to a TCP-frame coordinate: `+x`, `-z`, …
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Axis {
    /// 0, 1, 2 for x, y, z.
    pub index: usize,
    /// +1 or −1.
    pub sign: i8,
}

impl Axis {
    /// Parse `+x`, `-y`, …
    pub fn parse(s: &str) -> Option<Axis> {
        let (sign, rest) = match s.as_bytes().first()? {
            b'+' => (1, &s[1..]),
            b'-' => (-1, &s[1..]),
            _ => return None,
        };
        let index = match rest {
            "x" | "X" => 0,
            "y" | "Y" => 1,
            "z" | "Z" => 2,
            _ => return None,
        };
        Some(Axis { index, sign })
    }
}

/// The ball centre in the TCP frame (mm) from three readings and their axes; None if two
/// readings claim the same coordinate.
pub fn ball_in_tcp(readings: &[f64; 3], axes: &[Axis; 3]) -> Option<[f64; 3]> {
    let mut r = [f64::NAN; 3];
    for (v, a) in readings.iter().zip(axes) {
        if !r[a.index].is_nan() {
            return None;
        }
        r[a.index] = f64::from(a.sign) * v;
    }
    Some(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_number_no_indicator_can_read_is_garbage_not_infinity() {
        let long = format!("+{}.0", "9".repeat(320));
        assert!(matches!(parse_value(&long), Err(SylvacError::Garbage(_))));
        assert!(matches!(
            parse_value("-1000.001"),
            Err(SylvacError::Garbage(_))
        ));
        assert_eq!(parse_value("-999.5\r").unwrap(), -999.5);
    }

    #[test]
    fn values_and_errors_of_protocols_md() {
        assert_eq!(parse_value("+001.234\r").unwrap(), 1.234);
        assert_eq!(parse_value("-0.0025\r").unwrap(), -0.0025);
        assert_eq!(parse_value(" 12.5000").unwrap(), 12.5);
        assert_eq!(parse_value("6.350").unwrap(), 6.35);
        assert_eq!(parse_value("ERR0\r"), Err(SylvacError::Sensor));
        assert_eq!(parse_value("ERR1"), Err(SylvacError::UnknownCommand));
        assert_eq!(parse_value("err2"), Err(SylvacError::Parity));
        assert_eq!(parse_value("ERR3\r"), Err(SylvacError::OutOfRange));
        for g in [
            "",
            "+",
            "1.2.3",
            "abc",
            "+1e3",
            "--1.0",
            "\u{fffd}\u{fffd}",
            "1,5",
        ] {
            assert!(
                matches!(parse_value(g), Err(SylvacError::Garbage(_))),
                "{g:?}"
            );
        }
        assert_eq!(preset_command(6.35), "PRE +6.350\r");
    }

    #[test]
    fn lines_arrive_in_pieces() {
        let mut lb = LineBuffer::default();
        lb.extend(b"+001.2");
        assert_eq!(lb.next_line(), None);
        lb.extend(b"34\r-0.0025\rERR");
        assert_eq!(lb.next_line().as_deref(), Some("+001.234"));
        assert_eq!(lb.next_line().as_deref(), Some("-0.0025"));
        assert_eq!(lb.next_line(), None);
        lb.extend(&[0xff; 5000]);
        assert!(lb.next_line().is_none());
    }

    #[test]
    fn readings_map_to_the_tcp_frame_by_axes() {
        let axes = [
            Axis::parse("+x").unwrap(),
            Axis::parse("-z").unwrap(),
            Axis::parse("+y").unwrap(),
        ];
        assert_eq!(ball_in_tcp(&[1.0, 2.0, 3.0], &axes), Some([1.0, 3.0, -2.0]));
        let dup = [
            Axis::parse("+x").unwrap(),
            Axis::parse("-x").unwrap(),
            Axis::parse("+y").unwrap(),
        ];
        assert_eq!(ball_in_tcp(&[1.0, 2.0, 3.0], &dup), None);
        assert!(Axis::parse("x").is_none() && Axis::parse("+w").is_none());
    }
}
