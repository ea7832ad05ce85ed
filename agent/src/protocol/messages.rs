//! Versioned JSON payloads: the envelope rules (version field, size limits, decoding into a typed error), the state and
//! event publications, the error reply and the node's bad-input counters. Command, policy and log messages are in
//! [`super::command`] and [`super::transfer`].
//!
//! Every message is a JSON object with `"v": 1`. JSON because any language decodes it with its standard library and the
//! MCAP channels can carry the very same bytes with a jsonschema (agent/schema/*.json) for Foxglove.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::link::{EventKind, Snapshot};

/// The only payload version this build speaks.
pub const VERSION: u32 = 1;
/// Largest command request accepted (bytes).
pub const MAX_COMMAND_BYTES: usize = 16 * 1024;
/// Largest policy request JSON accepted; a chunk's bytes after it (`transfer::frame`) count against
/// [`super::transfer::MAX_CHUNK_BYTES`] instead.
pub const MAX_POLICY_REQUEST_BYTES: usize = 16 * 1024;
/// Largest log request accepted (bytes).
pub const MAX_LOG_REQUEST_BYTES: usize = 4 * 1024;

/// Why a payload was not understood; sent back as an [`ErrorReply`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// Over the size limit of its key.
    Oversized,
    /// Not JSON, or not the message that key takes.
    Malformed,
    /// A `"v"` this build does not speak.
    UnknownVersion,
    /// No payload at all.
    Empty,
    /// The node failed while handling it (a bug; the message says where).
    Internal,
}

/// A payload that could not be decoded.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{code:?}: {message}")]
pub struct WireError {
    pub code: ErrorCode,
    pub message: String,
}

/// The reply (a Zenoh error reply) to a payload the node could not decode.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct ErrorReply {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    pub code: ErrorCode,
    pub message: String,
}

impl From<&WireError> for ErrorReply {
    fn from(e: &WireError) -> ErrorReply {
        ErrorReply {
            v: VERSION,
            code: e.code,
            message: e.message.clone(),
        }
    }
}

#[derive(Deserialize)]
struct VersionProbe {
    v: Option<serde_json::Value>,
}

/// Decodes a payload of at most `limit` bytes that must carry `"v": 1`.
pub fn decode<T: DeserializeOwned>(bytes: &[u8], limit: usize) -> Result<T, WireError> {
    let err = |code, message: String| Err(WireError { code, message });
    if bytes.is_empty() {
        return err(ErrorCode::Empty, "the request has no payload".into());
    }
    if bytes.len() > limit {
        return err(
            ErrorCode::Oversized,
            format!("payload is {} bytes, the limit is {limit}", bytes.len()),
        );
    }
    // serde would also read a struct from a JSON array; only objects are messages.
    if bytes.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
        return err(ErrorCode::Malformed, "payload is not a JSON object".into());
    }
    let probe: VersionProbe = match serde_json::from_slice(bytes) {
        Ok(p) => p,
        Err(e) => return err(ErrorCode::Malformed, format!("not a JSON object: {e}")),
    };
    match probe.v {
        Some(serde_json::Value::Number(n)) if n.as_u64() == Some(VERSION as u64) => {}
        Some(v) => {
            return err(
                ErrorCode::UnknownVersion,
                format!("version {v} is not supported; this agent speaks v{VERSION}"),
            )
        }
        None => return err(ErrorCode::Malformed, "missing version field \"v\"".into()),
    }
    serde_json::from_slice(bytes).map_err(|e| WireError {
        code: ErrorCode::Malformed,
        message: e.to_string(),
    })
}

/// Encodes a message; our own types always serialise, so a failure is reported as an error payload text.
pub fn encode<T: Serialize>(msg: &T) -> Vec<u8> {
    serde_json::to_vec(msg).unwrap_or_else(|e| {
        format!("{{\"v\":{VERSION},\"code\":\"malformed\",\"message\":\"encode failed: {e}\"}}")
            .into_bytes()
    })
}

/// Bad-input and outcome counters of a node (also published in every [`StateMsg`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct NetCounters {
    pub oversized: u64,
    pub malformed: u64,
    pub unknown_version: u64,
    pub empty: u64,
    /// Well-formed requests refused (lease, sequence, expiry, argument, runtime or checksum reasons).
    pub refused: u64,
    pub acked: u64,
    /// Records the MCAP recorder dropped because its queue was full or it had stopped.
    pub log_dropped: u64,
}

/// `ars/robot/<id>/state`: the robot's state at the node's state rate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct StateMsg {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    pub robot: String,
    /// Counts publications since the node started.
    pub seq: u64,
    pub policy_id: String,
    pub state: Snapshot,
    pub net: NetCounters,
}

/// `ars/robot/<id>/event`: one event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct EventMsg {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    pub robot: String,
    /// Counts events since the node started; a gap means a subscriber missed one.
    pub seq: u64,
    /// Runtime clock (s) and tick of the event.
    pub time: f64,
    pub tick: u64,
    pub event: EventKind,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct Probe {
        #[allow(dead_code)]
        v: u32,
        x: u32,
    }

    #[test]
    fn decode_sorts_bad_payloads_by_reason() {
        let code = |b: &[u8]| decode::<Probe>(b, 64).map(|_| ()).unwrap_err().code;
        assert_eq!(code(b""), ErrorCode::Empty);
        assert_eq!(code(&[b' '; 65]), ErrorCode::Oversized);
        assert_eq!(code(b"{not json"), ErrorCode::Malformed);
        assert_eq!(code(b"[1,2]"), ErrorCode::Malformed);
        assert_eq!(code(br#"{"x":1}"#), ErrorCode::Malformed);
        assert_eq!(code(br#"{"v":2,"x":1}"#), ErrorCode::UnknownVersion);
        assert_eq!(code(br#"{"v":"1","x":1}"#), ErrorCode::UnknownVersion);
        assert_eq!(code(br#"{"v":1,"x":-1}"#), ErrorCode::Malformed);
        assert_eq!(decode::<Probe>(br#"{"v":1,"x":7}"#, 64).map(|p| p.x), Ok(7));
    }
}
