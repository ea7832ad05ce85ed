//! Pulling one log file in chunks: resume from a partial download, report progress, verify the robot's SHA-256,
//! and only then give the file its final name. Any `ChunkSource` (the fixture, the Zenoh client) can use it.

use std::future::Future;
use std::io::Write;
use std::path::{Path, PathBuf};

use agent::protocol::transfer::sha256_hex;
use tokio::sync::mpsc;

use crate::link::messages::{LogEntry, PullProgress, PulledLog};
use crate::link::source::LinkError;

/// Bytes asked for per request.
pub const CHUNK_BYTES: u64 = 64 * 1024;

/// Where the bytes of one remote file come from.
pub trait ChunkSource: Sync {
    /// Up to `len` bytes at `offset`; empty only at the end of the file.
    fn chunk(
        &self,
        offset: u64,
        len: u64,
    ) -> impl Future<Output = Result<Vec<u8>, LinkError>> + Send;
}

/// The final and the partial path of `entry` from `robot` in `dest_dir`.
pub fn paths(dest_dir: &Path, robot: &str, entry: &LogEntry) -> (PathBuf, PathBuf) {
    // Only the file name part: a robot cannot make us write outside `dest_dir`.
    let name = Path::new(&entry.name)
        .file_name()
        .map_or_else(|| "log.mcap".into(), |n| n.to_string_lossy().into_owned());
    let fin = dest_dir.join(format!("{robot}_{name}"));
    let part = dest_dir.join(format!("{robot}_{name}.part"));
    (fin, part)
}

/// Pulls `entry` into `dest_dir`. A `.part` file from an interrupted pull is continued; a checksum mismatch
/// deletes it so the next pull starts clean.
pub async fn pull<S: ChunkSource>(
    source: &S,
    robot: &str,
    entry: &LogEntry,
    dest_dir: &Path,
    progress: &mpsc::Sender<PullProgress>,
) -> Result<PulledLog, LinkError> {
    let io = |action: &'static str, path: &Path| {
        let path = path.to_path_buf();
        move |source| LinkError::Io {
            action,
            path,
            source,
        }
    };
    std::fs::create_dir_all(dest_dir).map_err(io("create", dest_dir))?;
    let (fin, part) = paths(dest_dir, robot, entry);
    let mut have = std::fs::metadata(&part).map_or(0, |m| m.len());
    if have > entry.bytes {
        // Longer than the remote file: not a prefix of it.
        std::fs::remove_file(&part).map_err(io("remove", &part))?;
        have = 0;
    }
    let resumed_from = have;
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&part)
        .map_err(io("open", &part))?;
    // Progress is best effort: a closed receiver does not stop the pull.
    let _ = progress.try_send(PullProgress {
        done: have,
        total: entry.bytes,
    });
    while have < entry.bytes {
        let bytes = source
            .chunk(have, CHUNK_BYTES.min(entry.bytes - have))
            .await?;
        if bytes.is_empty() {
            break;
        }
        file.write_all(&bytes).map_err(io("write", &part))?;
        have += bytes.len() as u64;
        let _ = progress.try_send(PullProgress {
            done: have,
            total: entry.bytes,
        });
    }
    file.sync_all().map_err(io("sync", &part))?;
    drop(file);
    let content = std::fs::read(&part).map_err(io("read back", &part))?;
    let found = sha256_hex(&content);
    if found != entry.sha256.to_lowercase() {
        std::fs::remove_file(&part).map_err(io("remove", &part))?;
        return Err(LinkError::Checksum {
            path: fin,
            expected: entry.sha256.clone(),
            found,
        });
    }
    std::fs::rename(&part, &fin).map_err(io("rename", &fin))?;
    Ok(PulledLog {
        path: fin,
        bytes: content.len() as u64,
        resumed_from,
        sha256: found,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};

    struct Bytes {
        data: Vec<u8>,
        /// Fail after this many chunks (simulates a dropped link).
        fail_after: Option<u32>,
        served: AtomicU32,
    }

    impl ChunkSource for Bytes {
        async fn chunk(&self, offset: u64, len: u64) -> Result<Vec<u8>, LinkError> {
            let n = self.served.fetch_add(1, Ordering::SeqCst);
            if self.fail_after.is_some_and(|k| n >= k) {
                return Err(LinkError::Timeout {
                    robot: "r1".into(),
                    timeout_ms: 1,
                });
            }
            let start = (offset as usize).min(self.data.len());
            let end = (start + len as usize).min(self.data.len());
            Ok(self.data[start..end].to_vec())
        }
    }

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("console-pull-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn entry(data: &[u8]) -> LogEntry {
        LogEntry {
            name: "../../etc/x.mcap".into(),
            bytes: data.len() as u64,
            sha256: sha256_hex(data),
        }
    }

    #[tokio::test]
    async fn interrupted_pull_resumes_and_verifies() {
        let data: Vec<u8> = (0..200_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let dir = temp_dir("resume");
        let (tx, mut rx) = mpsc::channel(64);
        let flaky = Bytes {
            data: data.clone(),
            fail_after: Some(2),
            served: AtomicU32::new(0),
        };
        let first = pull(&flaky, "r1", &entry(&data), &dir, &tx).await;
        assert!(matches!(first, Err(LinkError::Timeout { .. })));
        let good = Bytes {
            data: data.clone(),
            fail_after: None,
            served: AtomicU32::new(0),
        };
        let done = pull(&good, "r1", &entry(&data), &dir, &tx).await;
        let done = done.map_err(|e| e.to_string());
        let Ok(done) = done else {
            panic!("{done:?}");
        };
        assert_eq!(done.resumed_from, 2 * CHUNK_BYTES);
        assert_eq!(done.path, dir.join("r1_x.mcap"), "stays inside dest_dir");
        assert_eq!(std::fs::read(&done.path).ok(), Some(data.clone()));
        let mut last = None;
        while let Ok(p) = rx.try_recv() {
            last = Some(p);
        }
        assert_eq!(
            last,
            Some(PullProgress {
                done: 200_000,
                total: 200_000
            })
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[tokio::test]
    async fn checksum_mismatch_is_an_error_and_discards_the_part() {
        let data = vec![1u8; 1000];
        let dir = temp_dir("sum");
        let mut e = entry(&data);
        e.sha256 = sha256_hex(b"something else");
        let src = Bytes {
            data,
            fail_after: None,
            served: AtomicU32::new(0),
        };
        let (tx, _rx) = mpsc::channel(4);
        let r = pull(&src, "r1", &e, &dir, &tx).await;
        assert!(matches!(r, Err(LinkError::Checksum { .. })));
        assert!(!paths(&dir, "r1", &e).1.exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
