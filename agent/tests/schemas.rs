//! The JSON Schemas in agent/schema/ are derived from the Rust types (`agent::protocol::schema`) and describe what
//! the types actually put on the wire: the committed files are exactly the derived schemas, every message variant,
//! serialised by serde, validates against its schema (the jsonschema crate), and wrong messages do not.
//!
//! `UPDATE_SCHEMAS=1 cargo test -p agent --test schemas` rewrites the committed files from the types.

use std::collections::BTreeSet;
use std::path::PathBuf;

use serde::Serialize;
use serde_json::{json, Value};

use agent::link::{EventKind, Mode, Snapshot};
use agent::protocol::schema;
use agent::protocol::*;

fn schema_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("schema")
}

#[test]
fn committed_schemas_are_the_derived_ones() {
    let update = std::env::var("UPDATE_SCHEMAS").is_ok_and(|v| v == "1");
    let derived = schema::all();
    let mut stale = Vec::new();
    for (name, s) in &derived {
        let path = schema_dir().join(format!("{name}.json"));
        let text = schema::file_text(s);
        if update {
            std::fs::write(&path, &text).expect("write schema file");
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            stale.push(format!("{name}.json"));
        }
    }
    // A file no type derives any more would go on describing a message that no longer exists.
    let names: BTreeSet<String> = derived.iter().map(|(n, _)| format!("{n}.json")).collect();
    for entry in std::fs::read_dir(schema_dir()).expect("schema directory") {
        let file = entry.expect("directory entry").file_name();
        let file = file.to_string_lossy();
        if file.ends_with(".json") && !names.contains(file.as_ref()) {
            stale.push(format!("{file} (derived from no type)"));
        }
    }
    assert!(
        stale.is_empty(),
        "agent/schema/ differs from the schemas derived from the Rust types: {stale:?}; regenerate with \
         `UPDATE_SCHEMAS=1 cargo test -p agent --test schemas` (and delete files derived from no type)"
    );
}

/// The derived schema `name`, with every object closed (`"additionalProperties": false` where the schema leaves it
/// open), so that a field serde writes but the schema does not list is an error too.
fn strict_schema(name: &str) -> Value {
    fn close(v: &mut Value) {
        match v {
            Value::Object(obj) => {
                if obj.contains_key("properties")
                    && !obj.contains_key("additionalProperties")
                    && !obj.contains_key("unevaluatedProperties")
                {
                    obj.insert("additionalProperties".into(), false.into());
                }
                obj.values_mut().for_each(close);
            }
            Value::Array(items) => items.iter_mut().for_each(close),
            _ => {}
        }
    }
    let (_, s) = schema::all()
        .into_iter()
        .find(|(n, _)| *n == name)
        .expect("a derived schema of that name");
    let mut v = s.to_value();
    close(&mut v);
    v
}

/// Errors of `msg` against schema `name`, as `instance path: message`.
fn errors<T: Serialize>(name: &str, msg: &T) -> Vec<String> {
    let v = serde_json::to_value(msg).expect("serialises");
    let validator = jsonschema::validator_for(&strict_schema(name)).expect("a valid schema");
    validator
        .iter_errors(&v)
        .map(|e| format!("{}: {e}", e.instance_path()))
        .collect()
}

/// The instance paths (JSON pointers) at which `msg` fails schema `name`.
fn error_paths(name: &str, msg: &Value) -> BTreeSet<String> {
    let validator = jsonschema::validator_for(&strict_schema(name)).expect("a valid schema");
    validator
        .iter_errors(msg)
        .map(|e| e.instance_path().to_string())
        .collect()
}

fn assert_valid<T: Serialize>(name: &str, msg: &T) {
    let errs = errors(name, msg);
    assert!(errs.is_empty(), "{name}: {errs:#?}");
}

fn auth() -> Auth {
    Auth {
        seq: 7,
        expires_at_ms: 1_700_000_000_000,
        operator: "ann".into(),
        lease: Some("00ff".into()),
    }
}

#[test]
fn every_message_validates_against_its_schema() {
    assert_valid(
        "state",
        &StateMsg {
            v: 1,
            robot: "r1".into(),
            seq: 3,
            policy_id: "p".into(),
            state: Snapshot::default(),
            net: NetCounters::default(),
        },
    );
    for event in [
        EventKind::ModeChanged {
            from: Mode::Damp,
            to: Mode::Estop,
            cause: "op".into(),
        },
        EventKind::FallDetected,
        EventKind::Recovered { duration_s: 1.5 },
        EventKind::PolicySwapped {
            from: "a".into(),
            to: "b".into(),
        },
        EventKind::PolicyRolledBack {
            from: "b".into(),
            to: "a".into(),
        },
        EventKind::NonFiniteAction,
        EventKind::LeaseTakenOver {
            from: "a".into(),
            to: "b".into(),
        },
        EventKind::PolicyRejected {
            policy_id: "p".into(),
            reason: "r".into(),
        },
        EventKind::RecorderStopped {
            reason: "disk".into(),
        },
        EventKind::LogRecovered {
            name: "r1-1.mcap".into(),
            messages: 120,
            lost_bytes: 4000,
        },
        EventKind::Error {
            message: "m".into(),
        },
    ] {
        assert_valid(
            "event",
            &EventMsg {
                v: 1,
                robot: "r1".into(),
                seq: 1,
                time: 0.5,
                tick: 9,
                event,
            },
        );
    }
    let drop: sim::Disturbance =
        serde_json::from_value(json!({"kind": "drop", "height": 1.0, "rpy": [0, 1, 0]}))
            .expect("drop");
    for command in [
        WireCommand::Recover,
        WireCommand::Damp,
        WireCommand::Stand,
        WireCommand::Estop,
        WireCommand::Rearm,
        WireCommand::Disturb { disturbance: drop },
        WireCommand::Disturb {
            disturbance: sim::Disturbance::Kick {
                force: [1.0; 3],
                point: [0.0; 3],
                duration: 0.1,
            },
        },
        WireCommand::LeaseAcquire { ttl_ms: 1000 },
        WireCommand::LeaseRenew { ttl_ms: 1000 },
        WireCommand::LeaseRelease,
        WireCommand::LeaseTakeOver { ttl_ms: 1000 },
    ] {
        assert_valid(
            "command_request",
            &CommandRequest {
                v: 1,
                auth: auth(),
                command,
            },
        );
    }
    let grant = LeaseGrant {
        holder: "ann".into(),
        token: "ab".into(),
        expires_at_ms: 5,
    };
    for result in [
        CommandResult::Ack {
            tick: 1,
            mode: Mode::Stand,
            lease: Some(grant),
        },
        CommandResult::Ack {
            tick: 1,
            mode: Mode::Stand,
            lease: None,
        },
        CommandResult::Refused {
            code: RefusalCode::StaleSeq,
            reason: "r".into(),
        },
    ] {
        assert_valid(
            "command_reply",
            &CommandReply {
                v: 1,
                seq: 7,
                result,
            },
        );
    }
    let hash = "a".repeat(64);
    for op in [
        PolicyOp::Begin {
            policy_id: "p".into(),
            size: 10,
            sha256: hash.clone(),
            signature: None,
        },
        PolicyOp::Begin {
            policy_id: "p".into(),
            size: 10,
            sha256: hash.clone(),
            signature: Some(WireSignature {
                key_id: "0123456789abcdef".into(),
                ed25519: "b".repeat(128),
            }),
        },
        PolicyOp::Chunk {
            upload: 1,
            offset: 0,
            data: "AA==".into(),
            sha256: hash.clone(),
        },
        PolicyOp::Commit { upload: 1 },
        PolicyOp::Abort { upload: 1 },
        PolicyOp::Rollback,
    ] {
        assert_valid(
            "policy_request",
            &PolicyRequest {
                v: 1,
                auth: auth(),
                op,
            },
        );
    }
    for result in [
        PolicyResult::Started {
            upload: 1,
            max_chunk: 10,
        },
        PolicyResult::Received {
            upload: 1,
            received: 10,
        },
        PolicyResult::Staged {
            policy_id: "p".into(),
            previous: "q".into(),
            tick: 3,
        },
        PolicyResult::Aborted { upload: 1 },
        PolicyResult::RolledBack {
            policy_id: "q".into(),
            tick: 4,
        },
        PolicyResult::Refused {
            code: RefusalCode::Checksum,
            reason: "r".into(),
            expected_offset: Some(0),
        },
        PolicyResult::Refused {
            code: RefusalCode::SignatureRequired,
            reason: "r".into(),
            expected_offset: None,
        },
        PolicyResult::Refused {
            code: RefusalCode::BadSignature,
            reason: "r".into(),
            expected_offset: None,
        },
    ] {
        assert_valid(
            "policy_reply",
            &PolicyReply {
                v: 1,
                seq: 7,
                result,
            },
        );
    }
    for op in [
        LogOp::List,
        LogOp::Stat {
            name: "a.mcap".into(),
        },
        LogOp::Fetch {
            name: "a.mcap".into(),
            offset: 0,
            len: 10,
        },
    ] {
        assert_valid("log_request", &LogRequest { v: 1, op });
    }
    let info = LogFileInfo {
        name: "a.mcap".into(),
        size: 1,
        modified_ms: 2,
        active: true,
    };
    for result in [
        LogResult::Files { files: vec![info] },
        LogResult::Stat {
            name: "a.mcap".into(),
            size: 1,
            sha256: hash.clone(),
        },
        LogResult::Chunk {
            name: "a.mcap".into(),
            offset: 0,
            data: "AA==".into(),
            sha256: hash,
            file_size: 1,
            eof: true,
        },
        LogResult::Refused {
            code: RefusalCode::NotFound,
            reason: "r".into(),
        },
    ] {
        assert_valid("log_reply", &LogReply { v: 1, result });
    }
    for code in [
        ErrorCode::Oversized,
        ErrorCode::Malformed,
        ErrorCode::UnknownVersion,
        ErrorCode::Empty,
        ErrorCode::Internal,
    ] {
        assert_valid(
            "error_reply",
            &ErrorReply {
                v: 1,
                code,
                message: "m".into(),
            },
        );
    }
}

#[test]
fn wrong_messages_fail_their_schema() {
    let paths =
        |name: &str, msg: &Value| -> Vec<String> { error_paths(name, msg).into_iter().collect() };
    let mut state = serde_json::to_value(StateMsg {
        v: 1,
        robot: "r1".into(),
        seq: 3,
        policy_id: "p".into(),
        state: Snapshot::default(),
        net: NetCounters::default(),
    })
    .expect("serialises");
    assert!(paths("state", &state).is_empty());
    state["state"]["mode"] = json!("flying");
    state["state"]["q"] = json!([0.0, 1.0]);
    state["state"]["policy_slot"] = json!(2);
    state["net"]["extra"] = json!(0);
    assert_eq!(
        paths("state", &state),
        ["/net", "/state/mode", "/state/policy_slot", "/state/q"]
    );
    let cmd =
        json!({"v": 2, "seq": 1, "expires_at_ms": 1, "operator": "a", "command": {"kind": "fly"}});
    assert_eq!(paths("command_request", &cmd), ["/command", "/v"]);
    let lease = |command: Value| json!({"v": 1, "seq": 1, "expires_at_ms": 1, "operator": "a", "command": command});
    // Out of range, an unknown field of a closed (deny_unknown_fields) command, a disturbance outside its limits.
    for command in [
        json!({"kind": "lease_acquire", "ttl_ms": 100}),
        json!({"kind": "lease_renew", "ttl_ms": 1000, "extra": 1}),
        json!({"kind": "disturb", "disturbance": {"kind": "flip", "height": 9.0}}),
        json!({"kind": "disturb", "disturbance": {"kind": "push", "delta_v": [1.0, 0.0]}}),
    ] {
        assert_eq!(
            paths("command_request", &lease(command.clone())),
            ["/command"],
            "{command}"
        );
    }
    assert_eq!(
        paths(
            "command_request",
            &json!({"v": 1, "seq": 1, "expires_at_ms": 1, "operator": "",
                                         "command": {"kind": "estop"}})
        ),
        ["/operator"]
    );
    let begin = json!({"v": 1, "seq": 1, "expires_at_ms": 1, "operator": "a",
                       "op": {"kind": "begin", "policy_id": "p", "size": 1, "sha256": "ABC"}});
    assert_eq!(paths("policy_request", &begin), ["/op"]);
    let fetch = json!({"v": 1, "op": {"kind": "fetch", "name": "a", "offset": 0, "len": MAX_CHUNK_BYTES + 1}});
    assert_eq!(paths("log_request", &fetch), ["/op"]);
    assert_eq!(
        paths(
            "error_reply",
            &json!({"v": 1, "code": "teapot", "message": "m"})
        ),
        ["/code"]
    );
}
