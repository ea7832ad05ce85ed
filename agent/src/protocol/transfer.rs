//! `ars/robot/<id>/policy` and `ars/robot/<id>/log`: chunked policy upload (begin, chunk, commit, abort, rollback) and
//! log listing and chunked fetch. Bytes travel as standard base64 with padding; checksums are lowercase hex SHA-256.

use base64::Engine;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::command::{Auth, RefusalCode};
use crate::policy::{PolicySignature, SignatureError};

/// Largest decoded chunk in either direction (bytes).
pub const MAX_CHUNK_BYTES: usize = 256 * 1024;

/// Lowercase hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

pub fn b64_encode(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// Chunk data that is not standard base64.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("chunk data is not base64: {0}")]
pub struct NotBase64(#[from] base64::DecodeError);

pub fn b64_decode(text: &str) -> Result<Vec<u8>, NotBase64> {
    Ok(base64::engine::general_purpose::STANDARD.decode(text)?)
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
    /// The bytes at `offset` (which must equal the bytes received so far) with their own SHA-256.
    Chunk {
        upload: u64,
        offset: u64,
        #[cfg_attr(feature = "schema", schemars(extend("contentEncoding" = "base64")))]
        data: String,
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
    Chunk {
        name: String,
        offset: u64,
        #[cfg_attr(feature = "schema", schemars(extend("contentEncoding" = "base64")))]
        data: String,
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
    fn sha256_and_base64_match_reference_values() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(b64_encode(b"hello"), "aGVsbG8=");
        assert_eq!(b64_decode("aGVsbG8="), Ok(b"hello".to_vec()));
        assert!(b64_decode("a*b").is_err());
    }
}
