//! `ars/robot/<id>/policy` and `ars/robot/<id>/log`: chunked policy upload (begin, chunk, commit, abort, rollback) and
//! log listing and chunked fetch. A chunk's bytes travel raw: the payload is the JSON message, one NUL byte (which
//! JSON text never holds), then the bytes ([`frame`], [`unframe`]); checksums are lowercase hex SHA-256.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::command::{Auth, RefusalCode};
use super::messages::{decode, ErrorCode, WireError, MAX_POLICY_REQUEST_BYTES};
use crate::policy::{PolicySignature, SignatureError};

/// Largest chunk in either direction (bytes).
pub const MAX_CHUNK_BYTES: usize = 256 * 1024;

/// Lowercase hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// Separates a payload's JSON message from the raw bytes after it.
pub const DATA_SEPARATOR: u8 = 0;

/// `json`, the separator, then `data`.
pub fn frame(mut json: Vec<u8>, data: &[u8]) -> Vec<u8> {
    json.reserve(1 + data.len());
    json.push(DATA_SEPARATOR);
    json.extend_from_slice(data);
    json
}

/// The JSON message of a payload, and the bytes after its separator if it has one.
pub fn unframe(payload: &[u8]) -> (&[u8], Option<&[u8]>) {
    match payload.iter().position(|&b| b == DATA_SEPARATOR) {
        Some(i) => (&payload[..i], Some(&payload[i + 1..])),
        None => (payload, None),
    }
}

/// A policy request as it travels: a chunk's bytes after its JSON.
pub fn encode_policy_request(req: &PolicyRequest) -> Vec<u8> {
    let json = super::messages::encode(req);
    match &req.op {
        PolicyOp::Chunk { data, .. } => frame(json, data),
        _ => json,
    }
}

/// Reads a policy request: the JSON within the request limit, a chunk's bytes (≤ [`MAX_CHUNK_BYTES`]) after it,
/// and no bytes after any other operation.
pub fn decode_policy_request(payload: &[u8]) -> Result<PolicyRequest, WireError> {
    let (json, data) = unframe(payload);
    let mut req: PolicyRequest = decode(json, MAX_POLICY_REQUEST_BYTES)?;
    match (&mut req.op, data) {
        (_, Some(d)) if d.len() > MAX_CHUNK_BYTES => Err(WireError {
            code: ErrorCode::Oversized,
            message: format!("chunk of {} bytes, the limit is {MAX_CHUNK_BYTES}", d.len()),
        }),
        (PolicyOp::Chunk { data, .. }, Some(d)) => {
            *data = d.to_vec();
            Ok(req)
        }
        (_, None) => Ok(req),
        (_, Some(_)) => Err(WireError {
            code: ErrorCode::Malformed,
            message: "only a chunk carries bytes after its JSON".into(),
        }),
    }
}

/// A log reply as it travels: a chunk's bytes after its JSON.
pub fn encode_log_reply(reply: &LogReply) -> Vec<u8> {
    let json = super::messages::encode(reply);
    match &reply.result {
        LogResult::Chunk { data, .. } => frame(json, data),
        _ => json,
    }
}

/// Reads a log reply; a chunk's bytes come from after its JSON.
pub fn decode_log_reply(payload: &[u8]) -> Result<LogReply, serde_json::Error> {
    let (json, data) = unframe(payload);
    let mut reply: LogReply = serde_json::from_slice(json)?;
    if let (LogResult::Chunk { data: into, .. }, Some(d)) = (&mut reply.result, data) {
        *into = d.to_vec();
    }
    Ok(reply)
}

/// A detached ed25519 signature over the whole policy file (see `policy::signature`), as it travels in `begin`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct WireSignature {
    /// 16 hex digits: the first 8 bytes of the SHA-256 of the signer's public key.
    #[cfg_attr(feature = "schema", schemars(pattern("^[0-9a-f]{16}$")))]
    pub key_id: String,
    /// 128 hex digits: the 64-byte signature.
    #[cfg_attr(feature = "schema", schemars(pattern("^[0-9a-fA-F]{128}$")))]
    pub ed25519: String,
}

impl From<&PolicySignature> for WireSignature {
    fn from(s: &PolicySignature) -> WireSignature {
        WireSignature {
            key_id: s.key_id.clone(),
            ed25519: s.signature_hex(),
        }
    }
}

impl TryFrom<&WireSignature> for PolicySignature {
    type Error = SignatureError;
    fn try_from(w: &WireSignature) -> Result<PolicySignature, SignatureError> {
        PolicySignature::from_hex(&w.key_id, &w.ed25519)
    }
}

/// A policy operation.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PolicyOp {
    /// Announces an upload of `size` bytes whose SHA-256 is `sha256`; replaces any unfinished upload.
    Begin {
        policy_id: String,
        size: u64,
        #[cfg_attr(feature = "schema", schemars(pattern(super::schema::SHA256_HEX)))]
        sha256: String,
        /// Required by a robot configured with trusted keys; ignored (not checkable) by one without.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        signature: Option<WireSignature>,
    },
    /// The bytes at `offset` (which must equal the bytes received so far) with their own SHA-256; the bytes
    /// follow this message's JSON in the payload, after one NUL byte.
    Chunk {
        upload: u64,
        offset: u64,
        /// Travels after the JSON, not in it.
        #[serde(skip)]
        data: Vec<u8>,
        #[cfg_attr(feature = "schema", schemars(pattern(super::schema::SHA256_HEX)))]
        sha256: String,
    },
    /// Checks size and overall SHA-256, validates the policy file and stages it; the runtime swaps at a tick boundary.
    Commit {
        upload: u64,
    },
    Abort {
        upload: u64,
    },
    /// Swaps back to the previous policy.
    Rollback,
}

/// A policy request; needs the lease.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct PolicyRequest {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    #[serde(flatten)]
    pub auth: Auth,
    pub op: PolicyOp,
}

/// How a policy operation went.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum PolicyResult {
    Started {
        upload: u64,
        max_chunk: u64,
    },
    Received {
        upload: u64,
        received: u64,
    },
    /// The new policy runs from `tick`; `previous` is kept for rollback.
    Staged {
        policy_id: String,
        previous: String,
        tick: u64,
    },
    Aborted {
        upload: u64,
    },
    RolledBack {
        policy_id: String,
        tick: u64,
    },
    Refused {
        code: RefusalCode,
        reason: String,
        /// For a chunk at the wrong offset: where the node expects the next one (resume from there).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        expected_offset: Option<u64>,
    },
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct PolicyReply {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    pub seq: u64,
    pub result: PolicyResult,
}

/// A log operation; read-only, needs no lease.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LogOp {
    List,
    /// Size and whole-file SHA-256 (of the bytes present now, for the file being written).
    Stat {
        name: String,
    },
    /// Up to `len` (≤ [`MAX_CHUNK_BYTES`]) bytes from `offset`.
    Fetch {
        name: String,
        offset: u64,
        #[cfg_attr(feature = "schema", schemars(range(max = MAX_CHUNK_BYTES)))]
        len: u64,
    },
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct LogRequest {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    pub op: LogOp,
}

/// One MCAP file in the log directory.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct LogFileInfo {
    pub name: String,
    pub size: u64,
    /// Unix time (ms) of the last modification.
    pub modified_ms: u64,
    /// True for the file the recorder is writing now.
    pub active: bool,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum LogResult {
    Files {
        files: Vec<LogFileInfo>,
    },
    Stat {
        name: String,
        size: u64,
        #[cfg_attr(feature = "schema", schemars(pattern(super::schema::SHA256_HEX)))]
        sha256: String,
    },
    /// The chunk's bytes follow this message's JSON in the payload, after one NUL byte.
    Chunk {
        name: String,
        offset: u64,
        /// Travels after the JSON, not in it.
        #[serde(skip)]
        data: Vec<u8>,
        #[cfg_attr(feature = "schema", schemars(pattern(super::schema::SHA256_HEX)))]
        sha256: String,
        file_size: u64,
        eof: bool,
    },
    Refused {
        code: RefusalCode,
        reason: String,
    },
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct LogReply {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    pub result: LogResult,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_matches_the_reference_value() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    fn chunk_request(data: Vec<u8>) -> PolicyRequest {
        PolicyRequest {
            v: super::super::VERSION,
            auth: Auth {
                seq: 1,
                expires_at_ms: 2,
                operator: "ann".into(),
                lease: None,
            },
            op: PolicyOp::Chunk {
                upload: 3,
                offset: 0,
                sha256: sha256_hex(&data),
                data,
            },
        }
    }

    #[test]
    fn chunk_bytes_travel_raw_after_the_json() {
        // Every byte value, NUL among them, comes back as it was.
        let data: Vec<u8> = (0..=255u8).cycle().take(3000).collect();
        let req = chunk_request(data.clone());
        let payload = encode_policy_request(&req);
        assert_eq!(
            payload.len(),
            super::super::messages::encode(&req).len() + 1 + 3000
        );
        assert_eq!(decode_policy_request(&payload), Ok(req));
        let reply = LogReply {
            v: super::super::VERSION,
            result: LogResult::Chunk {
                name: "r1-1.mcap".into(),
                offset: 7,
                sha256: sha256_hex(&data),
                data,
                file_size: 4000,
                eof: false,
            },
        };
        assert_eq!(
            decode_log_reply(&encode_log_reply(&reply)).ok(),
            Some(reply)
        );
    }

    #[test]
    fn bytes_after_anything_but_a_chunk_or_over_the_limit_are_refused() {
        let mut req = chunk_request(vec![1]);
        req.op = PolicyOp::Rollback;
        let payload = frame(super::super::messages::encode(&req), b"x");
        assert_eq!(
            decode_policy_request(&payload).map_err(|e| e.code),
            Err(ErrorCode::Malformed)
        );
        let big = encode_policy_request(&chunk_request(vec![0; MAX_CHUNK_BYTES + 1]));
        assert_eq!(
            decode_policy_request(&big).map_err(|e| e.code),
            Err(ErrorCode::Oversized)
        );
    }
}
