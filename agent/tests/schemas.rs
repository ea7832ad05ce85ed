//! The JSON Schemas in agent/schema/ describe what the Rust types actually put on the wire: every message variant,
//! serialised by serde, validates against its schema (with a small validator for the keywords the schemas use), and
//! wrong messages do not.

use serde::Serialize;
use serde_json::{json, Value};

use agent::link::{EventKind, Mode, Snapshot};
use agent::protocol::*;

fn schema(name: &str) -> Value {
    let path = format!("{}/schema/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("schema file");
    serde_json::from_str(&text).expect("schema is JSON")
}

/// Errors of `v` against schema `s` (keywords: type, const, enum, required, properties, items, minItems, maxItems,
/// oneOf, minimum, maximum).
fn check(s: &Value, v: &Value, at: &str, errs: &mut Vec<String>) {
    if let Some(t) = s.get("type").and_then(Value::as_str) {
        let ok = match t {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "string" => v.is_string(),
            "integer" => v.is_i64() || v.is_u64(),
            "number" => v.is_number(),
            "boolean" => v.is_boolean(),
            "null" => v.is_null(),
            _ => false,
        };
        if !ok {
            errs.push(format!("{at}: {v} is not {t}"));
            return;
        }
    }
    if let Some(c) = s.get("const") {
        if c != v && !(c.is_number() && v.as_f64() == c.as_f64()) {
            errs.push(format!("{at}: {v} != {c}"));
        }
    }
    if let Some(e) = s.get("enum").and_then(Value::as_array) {
        if !e.contains(v) {
            errs.push(format!("{at}: {v} not in {e:?}"));
        }
    }
    if let (Some(min), Some(x)) = (s.get("minimum").and_then(Value::as_f64), v.as_f64()) {
        if x < min {
            errs.push(format!("{at}: {x} < {min}"));
        }
    }
    if let (Some(max), Some(x)) = (s.get("maximum").and_then(Value::as_f64), v.as_f64()) {
        if x > max {
            errs.push(format!("{at}: {x} > {max}"));
        }
    }
    if let Some(obj) = v.as_object() {
        for r in s
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            if !obj.contains_key(r.as_str().unwrap_or("")) {
                errs.push(format!("{at}: missing {r}"));
            }
        }
        if let Some(props) = s.get("properties").and_then(Value::as_object) {
            for (k, sub) in props {
                if let Some(x) = obj.get(k) {
                    check(sub, x, &format!("{at}.{k}"), errs);
                }
            }
            for k in obj.keys() {
                if !props.contains_key(k) {
                    errs.push(format!("{at}: undocumented field {k}"));
                }
            }
        }
    }
    if let Some(arr) = v.as_array() {
        let n = arr.len() as u64;
        if s.get("minItems")
            .and_then(Value::as_u64)
            .is_some_and(|m| n < m)
            || s.get("maxItems")
                .and_then(Value::as_u64)
                .is_some_and(|m| n > m)
        {
            errs.push(format!("{at}: {n} items"));
        }
        if let Some(items) = s.get("items") {
            for (i, x) in arr.iter().enumerate() {
                check(items, x, &format!("{at}[{i}]"), errs);
            }
        }
    }
    if let Some(alts) = s.get("oneOf").and_then(Value::as_array) {
        let matching = alts
            .iter()
            .filter(|a| {
                let mut e = Vec::new();
                check(a, v, at, &mut e);
                e.is_empty()
            })
            .count();
        if matching != 1 {
            errs.push(format!("{at}: {v} matches {matching} of oneOf"));
        }
    }
}

fn errors<T: Serialize>(name: &str, msg: &T) -> Vec<String> {
    let v = serde_json::to_value(msg).expect("serialises");
    let mut errs = Vec::new();
    check(&schema(name), &v, name, &mut errs);
    errs
}

fn assert_valid<T: Serialize>(name: &str, msg: &T) {
    let errs = errors(name, msg);
    assert!(errs.is_empty(), "{errs:#?}");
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
    let mut state = serde_json::to_value(StateMsg {
        v: 1,
        robot: "r1".into(),
        seq: 3,
        policy_id: "p".into(),
        state: Snapshot::default(),
        net: NetCounters::default(),
    })
    .expect("serialises");
    state["state"]["mode"] = json!("flying");
    state["state"]["q"] = json!([0.0, 1.0]);
    assert_eq!(
        errors("state", &state).len(),
        2,
        "{:?}",
        errors("state", &state)
    );
    let cmd =
        json!({"v": 2, "seq": 1, "expires_at_ms": 1, "operator": "a", "command": {"kind": "fly"}});
    assert_eq!(
        errors("command_request", &cmd).len(),
        2,
        "{:?}",
        errors("command_request", &cmd)
    );
}
