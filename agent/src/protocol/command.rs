//! `ars/robot/<id>/cmd`: command requests (mode changes, sim disturbances, lease operations) and their replies, plus the
//! [`Auth`] block that every state-changing request (commands and policy operations) carries.

use serde::{Deserialize, Serialize};

#[cfg(feature = "schema")]
use crate::lease::{MAX_TTL_MS, MIN_TTL_MS};
use crate::link::Mode;

/// Who sends a request, under which lease, in which order and until when it is valid.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Auth {
    /// Strictly increasing per operator; a request with a sequence number at or below the last accepted one is refused.
    pub seq: u64,
    /// Unix time (ms) after which the request must not be applied.
    pub expires_at_ms: u64,
    /// Operator name (1..=64 printable characters).
    #[cfg_attr(
        feature = "schema",
        schemars(length(min = 1, max = crate::replay::MAX_OPERATOR_LEN))
    )]
    pub operator: String,
    /// The token of the lease the operator holds on this robot; not needed for `estop` and lease acquire/take-over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lease: Option<String>,
}

/// What to do. `estop` is accepted from anyone; everything else needs the lease.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WireCommand {
    Recover,
    Damp,
    Stand,
    Estop,
    Rearm,
    /// Sim-only kick / impulse / push / flip / drop; out-of-range arguments are refused.
    Disturb {
        #[cfg_attr(
            feature = "schema",
            schemars(with = "super::schema::DisturbanceSchema")
        )]
        disturbance: sim::Disturbance,
    },
    /// Take the lease if it is free (or expired, or already ours) for `ttl_ms`.
    LeaseAcquire {
        #[cfg_attr(feature = "schema", schemars(range(min = MIN_TTL_MS, max = MAX_TTL_MS)))]
        ttl_ms: u64,
    },
    /// Extend our lease by `ttl_ms` from now (the heartbeat).
    LeaseRenew {
        #[cfg_attr(feature = "schema", schemars(range(min = MIN_TTL_MS, max = MAX_TTL_MS)))]
        ttl_ms: u64,
    },
    LeaseRelease,
    /// Take the lease from whoever holds it; announced with a `lease_taken_over` event.
    LeaseTakeOver {
        #[cfg_attr(feature = "schema", schemars(range(min = MIN_TTL_MS, max = MAX_TTL_MS)))]
        ttl_ms: u64,
    },
}

impl WireCommand {
    /// True for the commands that need no lease.
    pub fn lease_free(&self) -> bool {
        matches!(
            self,
            WireCommand::Estop
                | WireCommand::LeaseAcquire { .. }
                | WireCommand::LeaseTakeOver { .. }
        )
    }
}

/// A command request.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct CommandRequest {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    #[serde(flatten)]
    pub auth: Auth,
    pub command: WireCommand,
}

/// Why a well-formed request was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum RefusalCode {
    /// The command needs a lease and the request carries none (or the robot has no lease holder).
    LeaseRequired,
    /// Another operator holds the lease.
    LeaseHeld,
    /// The token is not the current lease's.
    BadLease,
    /// The sequence number is not above the operator's last accepted one (a replay or reordering).
    StaleSeq,
    /// The expiry has passed.
    Expired,
    /// The expiry is further in the future than the node allows.
    ExpiryTooFar,
    /// An argument is out of range (the reason names it).
    InvalidArgument,
    /// The runtime refused it (e.g. estop latched, disturbance on hardware).
    Runtime,
    /// A chunk or the whole upload failed its SHA-256 check.
    Checksum,
    /// The upload is not in the state this operation needs (unknown id, wrong offset, incomplete).
    BadUpload,
    /// The policy file failed validation.
    BadPolicy,
    /// The robot only accepts signed policies (it has trusted keys) and the upload carries no signature.
    SignatureRequired,
    /// The signature is by a key the robot does not trust, or does not match the policy bytes.
    BadSignature,
    /// A log file does not exist.
    NotFound,
    /// The node's own I/O failed (the reason says how).
    Io,
}

/// The lease as the node sees it after a lease operation.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct LeaseGrant {
    pub holder: String,
    pub token: String,
    /// Unix time (ms) the lease runs out unless renewed.
    pub expires_at_ms: u64,
}

/// How a command went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum CommandResult {
    Ack {
        /// Runtime tick and mode after applying (lease operations report the current ones).
        tick: u64,
        mode: Mode,
        /// Set by lease acquire / renew / take-over.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        lease: Option<LeaseGrant>,
    },
    Refused {
        code: RefusalCode,
        reason: String,
    },
}

/// The reply to a [`CommandRequest`], echoing its sequence number.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct CommandReply {
    #[cfg_attr(feature = "schema", schemars(schema_with = "super::schema::version"))]
    pub v: u32,
    pub seq: u64,
    pub result: CommandResult,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::messages::{decode, ErrorCode, MAX_COMMAND_BYTES};

    #[test]
    fn a_command_request_reads_from_plain_json() {
        let json = br#"{"v":1,"seq":3,"expires_at_ms":1000,"operator":"ann","lease":"ab",
                        "command":{"kind":"disturb","disturbance":{"kind":"push","delta_v":[1,0,0]}}}"#;
        let req: CommandRequest = decode(json, MAX_COMMAND_BYTES).expect("valid request");
        assert_eq!(req.auth.seq, 3);
        assert_eq!(req.auth.lease.as_deref(), Some("ab"));
        assert_eq!(
            req.command,
            WireCommand::Disturb {
                disturbance: sim::Disturbance::Push {
                    delta_v: [1.0, 0.0, 0.0]
                }
            }
        );
        let bad =
            br#"{"v":1,"seq":3,"expires_at_ms":1000,"operator":"ann","command":{"kind":"fly"}}"#;
        assert_eq!(
            decode::<CommandRequest>(bad, MAX_COMMAND_BYTES)
                .map(|_| ())
                .unwrap_err()
                .code,
            ErrorCode::Malformed
        );
    }
}
