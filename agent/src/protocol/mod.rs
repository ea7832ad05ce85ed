//! The wire protocol between an agent and its clients (console, trainer, tests): one key-expression tree and versioned
//! JSON messages, decodable without Rust (JSON Schemas in `agent/schema/`, derived from these types by the `schema`
//! module, feature `schema`).
//!
//! | key                     | kind        | request → reply / payload                                   |
//! |-------------------------|-------------|-------------------------------------------------------------|
//! | `ars/robot/<id>/state`  | publication | [`StateMsg`] at the state rate (default 50 Hz)              |
//! | `ars/robot/<id>/event`  | publication | [`EventMsg`]                                                |
//! | `ars/robot/<id>/cmd`    | queryable   | [`CommandRequest`] → [`CommandReply`]                       |
//! | `ars/robot/<id>/policy` | queryable   | [`PolicyRequest`] → [`PolicyReply`]                         |
//! | `ars/robot/<id>/log`    | queryable   | [`LogRequest`] → [`LogReply`]                               |
//! | `ars/alive/<id>`        | liveliness  | token held while the agent runs                             |
//!
//! Every message has `"v": 1`. A payload that is empty, over its key's size limit, not the expected JSON, or of another
//! version gets a Zenoh *error* reply carrying an [`ErrorReply`] and bumps a counter (published in [`NetCounters`]). A
//! well-formed request always gets a normal reply: an ack, or a refusal with a [`RefusalCode`] and a readable reason.
//! Commands and policy operations carry an [`Auth`] block: operator, lease token, a per-operator strictly increasing
//! sequence number and an absolute expiry (unix ms); stale or expired ones are refused. E-stop needs no lease.

pub mod command;
pub mod keys;
pub mod messages;
#[cfg(feature = "schema")]
pub mod schema;
pub mod transfer;

pub use command::{
    Auth, CommandReply, CommandRequest, CommandResult, LeaseGrant, RefusalCode, WireCommand,
};
pub use keys::{KeyError, RobotId};
pub use messages::{
    decode, encode, ErrorCode, ErrorReply, EventMsg, NetCounters, StateMsg, WireError, VERSION,
};
pub use transfer::{
    LogFileInfo, LogOp, LogReply, LogRequest, LogResult, PolicyOp, PolicyReply, PolicyRequest,
    PolicyResult, WireSignature, MAX_CHUNK_BYTES,
};
