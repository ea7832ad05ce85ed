//! Reading an agent's MCAP log, finished or not: a `kill -9`ed agent leaves a file without its summary and end magic,
//! readable up to the last flushed chunk. Only the state channel is decoded here (tick, seq, policy).

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::HarnessError;

/// One recorded state message.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedState {
    /// Record time (Unix ns).
    pub log_time_ns: u64,
    pub seq: u64,
    pub tick: u64,
    pub policy_id: String,
}

/// What a log holds.
#[derive(Clone, Debug, Default)]
pub struct LogContents {
    pub states: Vec<LoggedState>,
    /// Messages on any channel.
    pub messages: usize,
    /// Whether the reader stopped at an unreadable record (an unfinished file) rather than the end.
    pub stopped_early: bool,
}

/// The `*.mcap` files in `dir`, sorted by name (the recorder's names sort by start time).
pub fn mcap_files(dir: &Path) -> Result<Vec<PathBuf>, HarnessError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    Ok(files)
}

/// Reads every message up to the first unreadable record.
pub fn read_log(path: &Path) -> Result<LogContents, HarnessError> {
    let bytes = std::fs::read(path)?;
    let parse = |message: String| HarnessError::Parse {
        what: path.display().to_string(),
        message,
    };
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .map_err(|e| parse(format!("not an MCAP file: {e}")))?;
    let mut out = LogContents::default();
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(_) => {
                out.stopped_early = true;
                break;
            }
        };
        out.messages += 1;
        if !m.channel.topic.ends_with("/state") {
            continue;
        }
        let v: Value = serde_json::from_slice(&m.data)
            .map_err(|e| parse(format!("state message is not JSON: {e}")))?;
        let num = |x: &Value, what: &str| {
            x.as_u64()
                .ok_or_else(|| parse(format!("state message without {what}: {v}")))
        };
        out.states.push(LoggedState {
            log_time_ns: m.log_time,
            seq: num(&v["seq"], "seq")?,
            tick: num(&v["state"]["tick"], "state.tick")?,
            policy_id: v["policy_id"].as_str().unwrap_or_default().to_string(),
        });
    }
    Ok(out)
}
