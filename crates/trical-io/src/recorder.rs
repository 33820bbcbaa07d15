//! The session trace: an MCAP file with JSON messages on four channels (`/indicators`,
//! `/joints`, `/commands`, `/events`), each with a jsonschema schema so Foxglove can plot
//! it. The MCAP writer is synchronous (`Write + Seek`), so it runs on a thread of its own,
//! fed by a channel: recording never blocks the cell, and a full disk becomes an error
//! at `finish`, not a stalled robot.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{SystemTime, UNIX_EPOCH};

use crate::files::IoError;

/// The channels of a session.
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
}

const TOPICS: [(&str, &str); 4] = [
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
];

enum Msg {
    Record(Topic, u64, String),
    Finish,
}

/// A running recorder.
#[derive(Debug)]
pub struct Recorder {
    tx: mpsc::Sender<Msg>,
    handle: Option<JoinHandle<Result<(), String>>>,
    path: PathBuf,
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

impl Recorder {
    /// Start recording to `path` (created or replaced).
    pub fn start(path: &Path) -> Result<Recorder, IoError> {
        let err = |e: String| IoError::Write {
            path: path.to_path_buf(),
            cause: std::io::Error::other(e),
        };
        let file = std::fs::File::create(path).map_err(|cause| IoError::Write {
            path: path.to_path_buf(),
            cause,
        })?;
        let mut w = mcap::Writer::with_options(
            BufWriter::new(file),
            mcap::WriteOptions::new()
                .compression(None)
                .profile("trical"),
        )
        .map_err(|e| err(e.to_string()))?;
        let mut ids = [0u16; 4];
        for (k, (topic, schema)) in TOPICS.iter().enumerate() {
            let sid = w
                .add_schema(&topic[1..], "jsonschema", schema.as_bytes())
                .map_err(|e| err(e.to_string()))?;
            ids[k] = w
                .add_channel(sid, topic, "json", &BTreeMap::new())
                .map_err(|e| err(e.to_string()))?;
        }
        let (tx, rx) = mpsc::channel::<Msg>();
        let handle = std::thread::spawn(move || -> Result<(), String> {
            let mut seq = 0u32;
            let mut first_error = None;
            while let Ok(m) = rx.recv() {
                match m {
                    Msg::Record(t, time, json) => {
                        seq = seq.wrapping_add(1);
                        let header = mcap::records::MessageHeader {
                            channel_id: ids[t as usize],
                            sequence: seq,
                            log_time: time,
                            publish_time: time,
                        };
                        if let Err(e) = w.write_to_known_channel(&header, json.as_bytes()) {
                            first_error.get_or_insert(e.to_string());
                        }
                    }
                    Msg::Finish => break,
                }
            }
            w.finish().map_err(|e| e.to_string())?;
            first_error.map_or(Ok(()), Err)
        });
        Ok(Recorder {
            tx,
            handle: Some(handle),
            path: path.to_path_buf(),
        })
    }

    /// Record a JSON message now.
    pub fn record(&self, topic: Topic, json: String) {
        // A closed channel means the writer thread failed; `finish` reports why.
        let _ = self.tx.send(Msg::Record(topic, now_ns(), json));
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
}
