//! Client side of the chunked transfers: policy deploy (with progress) and rollback, log list and pull (resuming a
//! partial local file, verifying every chunk and the whole file).

use std::collections::VecDeque;
use std::fs::OpenOptions;
use std::io::{Read, Write};
use std::path::Path;

use sha2::{Digest, Sha256};

use super::{Client, ClientError};
use crate::policy::PolicySignature;
use crate::protocol::transfer::{decode_log_reply, encode_policy_request, sha256_hex};
use crate::protocol::{
    LogFileInfo, LogOp, LogReply, LogRequest, LogResult, PolicyOp, PolicyReply, PolicyRequest,
    PolicyResult, RobotId, WireSignature, MAX_CHUNK_BYTES, VERSION,
};

/// A policy the robot now runs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Staged {
    pub policy_id: String,
    /// The one kept for rollback.
    pub previous: String,
    /// The tick the new policy ran from.
    pub tick: u64,
}

/// How a log pull went.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PullReport {
    /// Bytes in the local file.
    pub size: u64,
    /// Bytes already present locally when this pull started.
    pub resumed_from: u64,
    /// False if the progress callback stopped the pull early (call again to resume).
    pub complete: bool,
    /// SHA-256 of the whole file, verified against the robot's (only when complete).
    pub sha256: Option<String>,
}

fn refused<T>(result: PolicyResult) -> Result<T, ClientError> {
    match result {
        PolicyResult::Refused { code, reason, .. } => Err(ClientError::Refused { code, reason }),
        other => Err(ClientError::Protocol(format!("unexpected reply {other:?}"))),
    }
}

impl Client {
    async fn policy(&self, robot: &RobotId, op: PolicyOp) -> Result<PolicyResult, ClientError> {
        let req = PolicyRequest {
            v: VERSION,
            auth: self.auth(robot),
            op,
        };
        let bytes = self
            .request_raw(&robot.policy_key(), encode_policy_request(&req))
            .await?;
        let reply: PolicyReply =
            serde_json::from_slice(&bytes).map_err(|e| ClientError::Decode(e.to_string()))?;
        Ok(reply.result)
    }

    /// Uploads `bytes` as policy `policy_id` in checksummed chunks and commits it; `progress(sent, total)` after each
    /// chunk. Needs the lease. On any refusal the robot keeps its running policy. Unsigned: a robot with trusted keys
    /// refuses it; see [`Client::deploy_signed_policy`].
    pub async fn deploy_policy(
        &self,
        robot: &RobotId,
        policy_id: &str,
        bytes: &[u8],
        progress: impl FnMut(u64, u64),
    ) -> Result<Staged, ClientError> {
        self.deploy_signed_policy(robot, policy_id, bytes, None, progress)
            .await
    }

    /// [`Client::deploy_policy`] with a detached signature over `bytes` (needed by robots with trusted keys).
    pub async fn deploy_signed_policy(
        &self,
        robot: &RobotId,
        policy_id: &str,
        bytes: &[u8],
        signature: Option<&PolicySignature>,
        mut progress: impl FnMut(u64, u64),
    ) -> Result<Staged, ClientError> {
        let total = bytes.len() as u64;
        let begin = PolicyOp::Begin {
            policy_id: policy_id.to_string(),
            size: total,
            sha256: sha256_hex(bytes),
            signature: signature.map(WireSignature::from),
        };
        let (upload, max_chunk) = match self.policy(robot, begin).await? {
            PolicyResult::Started { upload, max_chunk } => (upload, max_chunk.max(1) as usize),
            other => return refused(other),
        };
        let chunk_len = max_chunk.min(MAX_CHUNK_BYTES);
        let mut offset = 0usize;
        while offset < bytes.len() {
            let end = (offset + chunk_len).min(bytes.len());
            let chunk = &bytes[offset..end];
            let op = PolicyOp::Chunk {
                upload,
                offset: offset as u64,
                data: chunk.to_vec(),
                sha256: sha256_hex(chunk),
            };
            match self.policy(robot, op).await? {
                PolicyResult::Received { received, .. } if received == end as u64 => {}
                other => {
                    let _ = self.policy(robot, PolicyOp::Abort { upload }).await;
                    return refused(other);
                }
            }
            offset = end;
            progress(offset as u64, total);
        }
        match self.policy(robot, PolicyOp::Commit { upload }).await? {
            PolicyResult::Staged {
                policy_id,
                previous,
                tick,
            } => Ok(Staged {
                policy_id,
                previous,
                tick,
            }),
            other => refused(other),
        }
    }

    /// Swaps the robot back to its previous policy; returns the policy now running and the tick.
    pub async fn rollback_policy(&self, robot: &RobotId) -> Result<(String, u64), ClientError> {
        match self.policy(robot, PolicyOp::Rollback).await? {
            PolicyResult::RolledBack { policy_id, tick } => Ok((policy_id, tick)),
            other => refused(other),
        }
    }

    async fn log(&self, robot: &RobotId, op: LogOp) -> Result<LogResult, ClientError> {
        let request = serde_json::to_vec(&LogRequest { v: VERSION, op })
            .map_err(|e| ClientError::Protocol(e.to_string()))?;
        let bytes = self.request_raw(&robot.log_key(), request).await?;
        let reply: LogReply =
            decode_log_reply(&bytes).map_err(|e| ClientError::Decode(e.to_string()))?;
        match reply.result {
            LogResult::Refused { code, reason } => Err(ClientError::Refused { code, reason }),
            ok => Ok(ok),
        }
    }

    pub async fn list_logs(&self, robot: &RobotId) -> Result<Vec<LogFileInfo>, ClientError> {
        match self.log(robot, LogOp::List).await? {
            LogResult::Files { files } => Ok(files),
            other => Err(ClientError::Protocol(format!("unexpected reply {other:?}"))),
        }
    }

    /// Pulls log `name` into `dest`, continuing after whatever `dest` already holds. Every chunk is checked against
    /// its SHA-256 and the finished file against the robot's. `progress(have, total)` after each chunk; returning false
    /// stops early (the report says `complete: false`; call again to resume).
    pub async fn pull_log(
        &self,
        robot: &RobotId,
        name: &str,
        dest: &Path,
        mut progress: impl FnMut(u64, u64) -> bool,
    ) -> Result<PullReport, ClientError> {
        let (size, sha256) = match self.log(robot, LogOp::Stat { name: name.into() }).await? {
            LogResult::Stat { size, sha256, .. } => (size, sha256),
            other => return Err(ClientError::Protocol(format!("unexpected reply {other:?}"))),
        };
        let mut file = OpenOptions::new().create(true).append(true).open(dest)?;
        let resumed_from = file.metadata()?.len();
        if resumed_from > size {
            return Err(ClientError::Protocol(format!(
                "{} holds {resumed_from} bytes, more than the robot's {size}",
                dest.display()
            )));
        }
        let mut have = resumed_from;
        // Up to PULL_WINDOW fetches in flight, written in order as they arrive: one at a time, each chunk waited
        // out its whole round trip through the router.
        let mut next = have;
        let mut in_flight = VecDeque::with_capacity(PULL_WINDOW);
        let stop = |in_flight: &mut VecDeque<tokio::task::JoinHandle<_>>| {
            in_flight.drain(..).for_each(|h| h.abort());
        };
        while have < size {
            while in_flight.len() < PULL_WINDOW && next < size {
                let len = (size - next).min(MAX_CHUNK_BYTES as u64);
                in_flight.push_back(tokio::spawn(fetch(
                    self.session.clone(),
                    robot.log_key(),
                    self.timeout,
                    name.to_string(),
                    next,
                    len,
                )));
                next += len;
            }
            let Some(first) = in_flight.pop_front() else {
                break;
            };
            let data = match first.await {
                Ok(Ok(data)) => data,
                Ok(Err(e)) => {
                    stop(&mut in_flight);
                    return Err(e);
                }
                Err(e) => {
                    stop(&mut in_flight);
                    return Err(ClientError::Protocol(format!("fetch task failed: {e}")));
                }
            };
            file.write_all(&data)?;
            have += data.len() as u64;
            if !progress(have, size) && have < size {
                stop(&mut in_flight);
                file.flush()?;
                return Ok(PullReport {
                    size: have,
                    resumed_from,
                    complete: false,
                    sha256: None,
                });
            }
        }
        file.flush()?;
        let local = file_sha256(dest)?;
        if local != sha256 {
            return Err(ClientError::Checksum(format!(
                "{} has SHA-256 {local}, the robot's {name} has {sha256}",
                dest.display()
            )));
        }
        Ok(PullReport {
            size: have,
            resumed_from,
            complete: true,
            sha256: Some(local),
        })
    }
}

/// Chunk fetches a pull keeps in flight.
const PULL_WINDOW: usize = 8;

/// One chunk of a log, checked against its own SHA-256.
async fn fetch(
    session: zenoh::Session,
    key: String,
    timeout: std::time::Duration,
    name: String,
    offset: u64,
    len: u64,
) -> Result<Vec<u8>, ClientError> {
    let op = LogOp::Fetch {
        name: name.clone(),
        offset,
        len,
    };
    let request = serde_json::to_vec(&LogRequest { v: VERSION, op })
        .map_err(|e| ClientError::Protocol(e.to_string()))?;
    let bytes = super::query(&session, &key, request, timeout).await?;
    let reply = decode_log_reply(&bytes).map_err(|e| ClientError::Decode(e.to_string()))?;
    match reply.result {
        LogResult::Chunk {
            offset: at,
            data,
            sha256,
            ..
        } if at == offset && data.len() as u64 == len => {
            if sha256_hex(&data) != sha256 {
                return Err(ClientError::Checksum(format!(
                    "chunk at {offset} of {name}"
                )));
            }
            Ok(data)
        }
        LogResult::Refused { code, reason } => Err(ClientError::Refused { code, reason }),
        other => Err(ClientError::Protocol(format!(
            "unexpected reply to the fetch at {offset}: {}",
            short(&other)
        ))),
    }
}

/// A reply for an error message, without a chunk's bytes.
fn short(r: &LogResult) -> String {
    match r {
        LogResult::Chunk {
            name, offset, data, ..
        } => format!("chunk of {name} at {offset}, {} bytes", data.len()),
        other => format!("{other:?}"),
    }
}

fn file_sha256(path: &Path) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok(hex::encode(h.finalize()));
        }
        h.update(&buf[..n]);
    }
}
