//! The log queryable's logic: list the MCAP files of the log directory, give a file's size and SHA-256, and serve a
//! chunk at any offset (so a client resumes a partial pull where it stopped). Only plain `*.mcap` names directly in the
//! log directory are served.
//!
//! The file being recorded has no summary yet and its open chunk's length is a placeholder that is written later, so
//! its bytes are neither a valid MCAP nor stable. A `stat` of it takes a finished copy up to its last flushed chunk
//! ([`crate::mcap_recover::snapshot`]) into `.pull/` in the log directory, and `fetch`es of that name serve the copy
//! until a `stat` finds the file finished.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

use sha2::{Digest, Sha256};

use crate::protocol::messages::MAX_LOG_REQUEST_BYTES;
use crate::protocol::transfer::{encode_log_reply, sha256_hex};
use crate::protocol::{
    decode, LogFileInfo, LogOp, LogReply, LogRequest, LogResult, RefusalCode, MAX_CHUNK_BYTES,
    VERSION,
};

use super::shared::Shared;

/// Longest log file name served.
const MAX_NAME_LEN: usize = 128;

fn refused(code: RefusalCode, reason: impl ToString) -> LogResult {
    LogResult::Refused {
        code,
        reason: reason.to_string(),
    }
}

/// True for a plain `*.mcap` file name (no separators, no `..`, no hidden files).
pub fn safe_name(name: &str) -> bool {
    name.len() <= MAX_NAME_LEN
        && name.ends_with(".mcap")
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

/// Handles one `log` query payload: `Ok` is a [`LogReply`], `Err` an error reply.
pub(crate) fn handle(sh: &Shared, bytes: &[u8]) -> Result<Vec<u8>, Vec<u8>> {
    let req: LogRequest = decode(bytes, MAX_LOG_REQUEST_BYTES).map_err(|e| sh.bad(&e))?;
    let result = match &sh.log_dir {
        None => refused(RefusalCode::NotFound, "this agent records no logs"),
        Some(dir) => execute(sh, dir, &req.op),
    };
    sh.counters
        .bump_refused(matches!(result, LogResult::Refused { .. }));
    Ok(encode_log_reply(&LogReply { v: VERSION, result }))
}

fn resolve(dir: &Path, name: &str) -> Result<PathBuf, LogResult> {
    if !safe_name(name) {
        return Err(refused(
            RefusalCode::InvalidArgument,
            format!("{name:?} is not a log file name"),
        ));
    }
    let path = dir.join(name);
    if !path.is_file() {
        return Err(refused(
            RefusalCode::NotFound,
            format!("no log file {name:?}"),
        ));
    }
    Ok(path)
}

fn execute(sh: &Shared, dir: &Path, op: &LogOp) -> LogResult {
    let io = |e: std::io::Error| refused(RefusalCode::Io, e);
    match op {
        LogOp::List => match list(dir, sh.recorder.as_ref().and_then(|r| r.active_file())) {
            Ok(files) => LogResult::Files { files },
            Err(e) => io(e),
        },
        LogOp::Stat { name } => {
            let path = match resolve(dir, name) {
                Ok(p) => p,
                Err(r) => return r,
            };
            let active = sh.recorder.as_ref().and_then(|r| r.active_file());
            let path = match refresh_snapshot(dir, name, active.as_deref() == Some(name.as_str())) {
                Ok(Some(copy)) => copy,
                Ok(None) => path,
                Err(e) => return refused(RefusalCode::Io, e),
            };
            match digest(&path) {
                Ok((size, sha256)) => LogResult::Stat {
                    name: name.clone(),
                    size,
                    sha256,
                },
                Err(e) => io(e),
            }
        }
        LogOp::Fetch { name, offset, len } => {
            let path = match resolve(dir, name) {
                Ok(p) => p,
                Err(r) => return r,
            };
            if *len == 0 || *len > MAX_CHUNK_BYTES as u64 {
                return refused(
                    RefusalCode::InvalidArgument,
                    format!("len {len} is outside 1..={MAX_CHUNK_BYTES}"),
                );
            }
            let copy = snapshot_path(dir, name);
            let path = if copy.is_file() { copy } else { path };
            match read_at(&path, *offset, *len as usize) {
                Ok(Some((data, file_size))) => LogResult::Chunk {
                    name: name.clone(),
                    offset: *offset,
                    sha256: sha256_hex(&data),
                    eof: offset + data.len() as u64 >= file_size,
                    data,
                    file_size,
                },
                Ok(None) => refused(
                    RefusalCode::InvalidArgument,
                    format!("offset {offset} is past the end of {name:?}"),
                ),
                Err(e) => io(e),
            }
        }
    }
}

/// Where the finished copy of an active log is kept for its pull.
fn snapshot_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(".pull").join(name)
}

/// For the active log, a fresh finished copy (its path); for any other, none, and a stale copy removed.
fn refresh_snapshot(dir: &Path, name: &str, active: bool) -> Result<Option<PathBuf>, String> {
    let copy = snapshot_path(dir, name);
    if !active {
        match std::fs::remove_file(&copy) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(format!("removing {}: {e}", copy.display())),
        }
        return Ok(None);
    }
    let bytes = crate::mcap_recover::snapshot(&dir.join(name)).map_err(|e| e.to_string())?;
    let parent = dir.join(".pull");
    std::fs::create_dir_all(&parent).map_err(|e| format!("creating {}: {e}", parent.display()))?;
    crate::atomic_file::write(&copy, &bytes).map_err(|e| e.to_string())?;
    Ok(Some(copy))
}

fn list(dir: &Path, active: Option<String>) -> std::io::Result<Vec<LogFileInfo>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let Ok(name) = entry.file_name().into_string() else {
            continue;
        };
        let meta = entry.metadata()?;
        if !meta.is_file() || !safe_name(&name) {
            continue;
        }
        let modified_ms = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_millis() as u64);
        files.push(LogFileInfo {
            active: active.as_deref() == Some(name.as_str()),
            name,
            size: meta.len(),
            modified_ms,
        });
    }
    files.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(files)
}

/// Size and SHA-256 of the bytes in the file now.
fn digest(path: &Path) -> std::io::Result<(u64, String)> {
    let mut f = File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 64 * 1024];
    let mut size = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok((size, hex::encode(h.finalize())));
        }
        size += n as u64;
        h.update(&buf[..n]);
    }
}

/// Up to `len` bytes at `offset` and the file size; `None` if `offset` is past the end.
fn read_at(path: &Path, offset: u64, len: usize) -> std::io::Result<Option<(Vec<u8>, u64)>> {
    let mut f = File::open(path)?;
    let size = f.metadata()?.len();
    if offset > size {
        return Ok(None);
    }
    f.seek(SeekFrom::Start(offset))?;
    let mut data = Vec::with_capacity(len.min((size - offset) as usize));
    f.take(len as u64).read_to_end(&mut data)?;
    Ok(Some((data, size)))
}

#[cfg(test)]
mod tests {
    use super::safe_name;

    #[test]
    fn only_plain_mcap_names_are_served() {
        assert!(safe_name("r1-1700000000000.mcap"));
        for bad in [
            "../x.mcap",
            "a/b.mcap",
            ".hidden.mcap",
            "x.txt",
            "x.mcap/",
            "/etc/passwd",
        ] {
            assert!(!safe_name(bad), "{bad:?} accepted");
        }
    }
}
