//! The KUKAVARPROXY frame codec (`docs/protocols.md`): big-endian u16 fields.
//!
//! | frame | bytes |
//! |---|---|
//! | read request | `id`, `len = 3 + N`, `0x00`, `N`, name |
//! | write request | `id`, `len = 3 + N + 2 + M`, `0x01`, `N`, name, `M`, value |
//! | reply | `id`, `len`, mode, `L`, value, `0x00 0x01`, status |
//!
//! `len` counts every byte after itself. Replies arrive in pieces or several in one read:
//! [`FrameBuffer`] collects bytes and yields whole frames.

use thiserror::Error;

/// A malformed frame.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum CodecError {
    /// A name or value too long for a u16 length field.
    #[error("{what} of {len} bytes does not fit a KUKAVARPROXY frame")]
    TooLong {
        /// Which field.
        what: &'static str,
        /// Its length.
        len: usize,
    },
    /// The length fields of a frame disagree.
    #[error("malformed frame (id {id}): {reason}")]
    Malformed {
        /// The frame's id.
        id: u16,
        /// What is wrong.
        reason: String,
    },
}

/// Read or write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Read a variable.
    Read = 0,
    /// Write a variable.
    Write = 1,
}

/// A request frame.
pub fn encode_request(
    id: u16,
    mode: Mode,
    name: &str,
    value: Option<&str>,
) -> Result<Vec<u8>, CodecError> {
    let n = name.len();
    let m = value.map_or(0, str::len);
    let len = match mode {
        Mode::Read => 3 + n,
        Mode::Write => 3 + n + 2 + m,
    };
    if n > u16::MAX as usize {
        return Err(CodecError::TooLong {
            what: "variable name",
            len: n,
        });
    }
    if len > u16::MAX as usize {
        return Err(CodecError::TooLong {
            what: "value",
            len: m,
        });
    }
    let mut out = Vec::with_capacity(4 + len);
    out.extend_from_slice(&id.to_be_bytes());
    out.extend_from_slice(&(len as u16).to_be_bytes());
    out.push(mode as u8);
    out.extend_from_slice(&(n as u16).to_be_bytes());
    out.extend_from_slice(name.as_bytes());
    if mode == Mode::Write {
        out.extend_from_slice(&(m as u16).to_be_bytes());
        out.extend_from_slice(value.unwrap_or("").as_bytes());
    }
    Ok(out)
}

/// A decoded reply.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// The request id it answers.
    pub id: u16,
    /// Read (0) or write (1).
    pub mode: u8,
    /// The value (a KRL literal).
    pub value: Vec<u8>,
    /// Whether the proxy reports success (status byte 1).
    pub ok: bool,
}

/// Encode a reply (for the simulated controller).
pub fn encode_reply(id: u16, mode: u8, value: &[u8], ok: bool) -> Result<Vec<u8>, CodecError> {
    let l = value.len();
    if l + 6 > u16::MAX as usize {
        return Err(CodecError::TooLong {
            what: "value",
            len: l,
        });
    }
    let mut out = Vec::with_capacity(l + 10);
    out.extend_from_slice(&id.to_be_bytes());
    out.extend_from_slice(&((l + 6) as u16).to_be_bytes());
    out.push(mode);
    out.extend_from_slice(&(l as u16).to_be_bytes());
    out.extend_from_slice(value);
    out.extend_from_slice(&[0x00, 0x01, u8::from(ok)]);
    Ok(out)
}

/// A decoded request (for the simulated controller).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// Request id.
    pub id: u16,
    /// Read or write.
    pub mode: Mode,
    /// Variable name.
    pub name: String,
    /// Value (writes).
    pub value: Option<String>,
}

/// Collects bytes from a stream and yields whole frames (`4 + len` bytes each).
#[derive(Debug, Default, Clone)]
pub struct FrameBuffer {
    buf: Vec<u8>,
}

impl FrameBuffer {
    /// Append received bytes.
    pub fn extend(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next whole frame, if one has arrived.
    pub fn next_frame(&mut self) -> Option<Vec<u8>> {
        if self.buf.len() < 4 {
            return None;
        }
        let len = u16::from_be_bytes([self.buf[2], self.buf[3]]) as usize;
        if self.buf.len() < 4 + len {
            return None;
        }
        Some(self.buf.drain(..4 + len).collect())
    }

    /// Bytes waiting.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }
}

fn u16_at(f: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_be_bytes([*f.get(at)?, *f.get(at + 1)?]))
}

/// Decode a whole reply frame.
pub fn decode_reply(f: &[u8]) -> Result<Reply, CodecError> {
    let id = u16_at(f, 0).unwrap_or(0);
    let bad = |reason: String| CodecError::Malformed { id, reason };
    let len = u16_at(f, 2).ok_or_else(|| bad("shorter than its header".into()))? as usize;
    if f.len() != 4 + len {
        return Err(bad(format!(
            "length field {len} but {} bytes after it",
            f.len().saturating_sub(4)
        )));
    }
    let mode = *f.get(4).ok_or_else(|| bad("no mode byte".into()))?;
    let l = u16_at(f, 5).ok_or_else(|| bad("no value length".into()))? as usize;
    if len != l + 6 {
        return Err(bad(format!(
            "value length {l} does not match frame length {len}"
        )));
    }
    let value = f[7..7 + l].to_vec();
    let tail = &f[7 + l..];
    if tail.len() != 3 || tail[0] != 0 || tail[1] != 1 {
        return Err(bad("reply does not end in 00 01 status".into()));
    }
    Ok(Reply {
        id,
        mode,
        value,
        ok: tail[2] == 1,
    })
}

/// Decode a whole request frame.
pub fn decode_request(f: &[u8]) -> Result<Request, CodecError> {
    let id = u16_at(f, 0).unwrap_or(0);
    let bad = |reason: String| CodecError::Malformed { id, reason };
    let len = u16_at(f, 2).ok_or_else(|| bad("shorter than its header".into()))? as usize;
    if f.len() != 4 + len || len < 3 {
        return Err(bad("length field does not match the frame".into()));
    }
    let mode = match f[4] {
        0 => Mode::Read,
        1 => Mode::Write,
        m => return Err(bad(format!("unknown mode {m}"))),
    };
    let n = u16_at(f, 5).ok_or_else(|| bad("no name length".into()))? as usize;
    let name = f
        .get(7..7 + n)
        .ok_or_else(|| bad("name runs past the frame".into()))?;
    let name = String::from_utf8_lossy(name).into_owned();
    let value = match mode {
        Mode::Read => {
            if len != 3 + n {
                return Err(bad("read request with trailing bytes".into()));
            }
            None
        }
        Mode::Write => {
            let m = u16_at(f, 7 + n).ok_or_else(|| bad("no value length".into()))? as usize;
            if len != 3 + n + 2 + m {
                return Err(bad("value length does not match the frame".into()));
            }
            Some(String::from_utf8_lossy(&f[9 + n..9 + n + m]).into_owned())
        }
    };
    Ok(Request {
        id,
        mode,
        name,
        value,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace()
            .map(|b| u8::from_str_radix(b, 16).unwrap())
            .collect()
    }

    #[test]
    fn the_frames_of_protocols_md() {
        // read $OV_PRO, id 1
        assert_eq!(
            encode_request(1, Mode::Read, "$OV_PRO", None).unwrap(),
            hex("00 01 00 0a 00 00 07 24 4f 56 5f 50 52 4f")
        );
        // reply "100"
        let r = decode_reply(&hex("00 01 00 09 00 00 03 31 30 30 00 01 01")).unwrap();
        assert_eq!(
            (r.id, r.mode, r.value.as_slice(), r.ok),
            (1, 0, &b"100"[..], true)
        );
        // write $OV_PRO = 10, id 2
        assert_eq!(
            encode_request(2, Mode::Write, "$OV_PRO", Some("10")).unwrap(),
            hex("00 02 00 0e 01 00 07 24 4f 56 5f 50 52 4f 00 02 31 30")
        );
        // replies ok / failed
        let ok = decode_reply(&hex("00 02 00 08 01 00 02 31 30 00 01 01")).unwrap();
        assert!(ok.ok && ok.value == b"10");
        let failed = decode_reply(&hex("00 02 00 08 01 00 02 31 30 00 01 00")).unwrap();
        assert!(!failed.ok);
        assert_eq!(
            encode_reply(1, 0, b"100", true).unwrap(),
            hex("00 01 00 09 00 00 03 31 30 30 00 01 01")
        );
        let req = decode_request(&hex(
            "00 02 00 0e 01 00 07 24 4f 56 5f 50 52 4f 00 02 31 30",
        ))
        .unwrap();
        assert_eq!(
            (req.id, req.mode, req.name.as_str(), req.value.as_deref()),
            (2, Mode::Write, "$OV_PRO", Some("10"))
        );
    }

    #[test]
    fn partial_and_joined_frames() {
        let a = encode_reply(7, 0, b"PONG", true).unwrap();
        let b = encode_reply(8, 0, b"{E6AXIS: A1 0.0}", true).unwrap();
        let mut joined = a.clone();
        joined.extend_from_slice(&b);
        let mut fb = FrameBuffer::default();
        // In pieces of 3 bytes.
        let mut got = Vec::new();
        for chunk in joined.chunks(3) {
            fb.extend(chunk);
            while let Some(f) = fb.next_frame() {
                got.push(decode_reply(&f).unwrap());
            }
        }
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].value, b"PONG");
        assert_eq!(got[1].id, 8);
        assert_eq!(fb.pending(), 0);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(decode_reply(&hex("00 01 00 05 00 00 09 31 30")).is_err());
        assert!(decode_reply(&hex("00")).is_err());
        assert!(decode_reply(&hex("00 01 00 09 00 00 03 31 30 30 07 07 01")).is_err());
        assert!(decode_request(&hex("00 01 00 03 05 00 00")).is_err());
        assert!(decode_request(&hex("00 01 00 0a 00 00 ff 24 4f 56 5f 50 52 4f")).is_err());
        assert!(encode_request(1, Mode::Write, "X", Some(&"v".repeat(70_000))).is_err());
    }
}
