//! The JSON Schemas of the wire messages (feature `schema`), derived from the Rust types by schemars.
//!
//! `agent/schema/*.json` are these schemas as committed files: the MCAP recorder embeds them and clients in other
//! languages read them. `agent/tests/schemas.rs` fails when a committed file differs from [`all`], and rewrites the
//! files when run with `UPDATE_SCHEMAS=1`.

use std::borrow::Cow;

use schemars::generate::SchemaSettings;
use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};

use super::{
    CommandReply, CommandRequest, ErrorReply, EventMsg, LogReply, LogRequest, PolicyReply,
    PolicyRequest, StateMsg, VERSION,
};
use crate::link::Mode;

/// Lowercase hex SHA-256, as every checksum on the wire is written.
pub(crate) const SHA256_HEX: &str = "^[0-9a-f]{64}$";

/// Every wire message's schema: `(file stem in agent/schema/, schema)`. Each title is the MCAP schema name.
pub fn all() -> Vec<(&'static str, Schema)> {
    vec![
        ("state", message::<StateMsg>("ars.StateMsg")),
        ("event", message::<EventMsg>("ars.EventMsg")),
        (
            "command_request",
            message::<CommandRequest>("ars.CommandRequest"),
        ),
        ("command_reply", message::<CommandReply>("ars.CommandReply")),
        (
            "policy_request",
            message::<PolicyRequest>("ars.PolicyRequest"),
        ),
        ("policy_reply", message::<PolicyReply>("ars.PolicyReply")),
        ("log_request", message::<LogRequest>("ars.LogRequest")),
        ("log_reply", message::<LogReply>("ars.LogReply")),
        ("error_reply", message::<ErrorReply>("ars.ErrorReply")),
    ]
}

/// The text of a committed schema file: pretty-printed JSON with a trailing newline.
pub fn file_text(schema: &Schema) -> String {
    // Keys sorted whether or not some build turns on serde_json's `preserve_order`, so the text never depends on it.
    let mut value = schema.as_value().clone();
    value.sort_all_objects();
    format!("{value:#}\n")
}

fn message<T: JsonSchema>(title: &str) -> Schema {
    // Inlined: one self-contained schema per message, no `$ref`s for a viewer or a hand-written decoder to resolve.
    let mut schema = SchemaSettings::draft2020_12()
        .with(|s| s.inline_subschemas = true)
        .with_transform(plain_descriptions)
        .into_generator()
        .into_root_schema_for::<T>();
    schema.insert("title".into(), title.into());
    schema
}

/// Descriptions come from doc comments: their intra-doc links (``[`StateMsg`]``) mean nothing outside rustdoc.
fn plain_descriptions(schema: &mut Schema) {
    if let Some(serde_json::Value::String(text)) = schema.get_mut("description") {
        *text = text.replace("[`", "`").replace("`]", "`");
    }
    schemars::transform::transform_subschemas(&mut plain_descriptions, schema);
}

/// The `"v"` field of every message: the one version this build speaks.
pub(crate) fn version(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "type": "integer",
        "const": VERSION,
        "description": "Payload version.",
    })
}

// `Mode` (runtime) and `sim::Disturbance` carry no derive of their own: their schemas come from the mirrors below.
// The serde `remote` derive matches every variant and field of the real type, so a mirror that falls behind no
// longer compiles.

impl JsonSchema for Mode {
    fn schema_name() -> Cow<'static, str> {
        "Mode".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        ModeSchema::json_schema(generator)
    }
}

#[derive(serde::Serialize, JsonSchema)]
#[serde(remote = "Mode", rename_all = "snake_case")]
#[allow(dead_code)] // never built: it only describes `Mode`
enum ModeSchema {
    Damp,
    Stand,
    Recover,
    Estop,
}

/// Sim-only disturbance; out-of-range arguments are refused with `invalid_argument`.
#[derive(serde::Serialize, JsonSchema)]
#[serde(
    remote = "sim::Disturbance",
    tag = "kind",
    rename_all = "snake_case",
    deny_unknown_fields
)]
#[allow(dead_code)] // never built: it only describes `sim::Disturbance`
pub(crate) enum DisturbanceSchema {
    /// A force (N, world frame) at a point of the base (m, base frame) held for `duration` (s).
    Kick {
        force: [f32; 3],
        point: [f32; 3],
        #[schemars(extend("exclusiveMinimum" = 0), range(max = sim::disturbance::MAX_DURATION))]
        duration: f32,
    },
    /// An impulse (N·s, world frame) at a point of the base, delivered over `duration` (s) as a constant force.
    Impulse {
        impulse: [f32; 3],
        point: [f32; 3],
        #[schemars(extend("exclusiveMinimum" = 0), range(max = sim::disturbance::MAX_DURATION))]
        duration: f32,
    },
    /// A change of the base velocity (m/s, world frame).
    Push { delta_v: [f32; 3] },
    /// Turns the robot over in place and drops it from `height` (m) above the terrain.
    Flip {
        #[schemars(range(min = 0, max = sim::disturbance::MAX_HEIGHT))]
        height: f32,
    },
    /// Puts the robot at rest at `height` (m) above the terrain with roll, pitch, yaw (rad).
    Drop {
        #[schemars(range(min = 0, max = sim::disturbance::MAX_HEIGHT))]
        height: f32,
        rpy: [f32; 3],
        /// Joint angles (rad); absent or null keeps them.
        #[serde(default)]
        q: Option<[f32; sim::NUM_JOINTS]>,
    },
}
