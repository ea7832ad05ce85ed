//! Malformed payloads at every queryable of a node (`cmd`, `policy`, `log`), in-process over real Zenoh on loopback:
//! random bytes, truncated JSON, wrong versions, huge numbers, wrong types, random JSON, oversized payloads. Each query
//! must be answered — a typed reply or an `ErrorReply` — and counted exactly once in the node's counters; the node
//! keeps serving a well-formed command afterwards.

use std::sync::Arc;
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use serde_json::{json, Value};

use agent::client::{Client, ClientError};
use agent::fake_link::FakeLink;
use agent::net_config::NetConfig;
use agent::node::{unix_ms, Node, NodeConfig};
use agent::policy::RobotSpec;
use agent::protocol::messages::{
    MAX_COMMAND_BYTES, MAX_LOG_REQUEST_BYTES, MAX_POLICY_REQUEST_BYTES,
};
use agent::protocol::{
    CommandReply, CommandResult, ErrorReply, LogReply, NetCounters, PolicyReply, RobotId,
    WireCommand, VERSION,
};

use tests::observer::wait_robots;
use tests::ports::free_endpoint;

/// Cases per strategy and queryable.
const CASES: u32 = 48;

#[derive(Clone, Copy, Debug)]
enum Queryable {
    Cmd,
    Policy,
    Log,
}

const ALL: [Queryable; 3] = [Queryable::Cmd, Queryable::Policy, Queryable::Log];

impl Queryable {
    fn key(self, robot: &RobotId) -> String {
        match self {
            Queryable::Cmd => robot.cmd_key(),
            Queryable::Policy => robot.policy_key(),
            Queryable::Log => robot.log_key(),
        }
    }

    fn limit(self) -> usize {
        match self {
            Queryable::Cmd => MAX_COMMAND_BYTES,
            Queryable::Policy => MAX_POLICY_REQUEST_BYTES,
            Queryable::Log => MAX_LOG_REQUEST_BYTES,
        }
    }

    /// Well-formed requests for this key, the material the strategies break.
    fn templates(self) -> Vec<Value> {
        let auth = |v: Value| {
            let mut v = v;
            v["v"] = json!(VERSION);
            v["seq"] = json!(7);
            v["expires_at_ms"] = json!(unix_ms() + 5_000);
            // Not the checking client's operator: a mutated payload may leave this one's sequence number or lease
            // anywhere.
            v["operator"] = json!("fuzz");
            v
        };
        match self {
            Queryable::Cmd => vec![
                auth(json!({"command": {"kind": "stand"}})),
                auth(json!({"command": {"kind": "lease_acquire", "ttl_ms": 1000}})),
                auth(json!({"lease": "tok", "command": {"kind": "disturb",
                    "disturbance": {"kind": "push", "delta_v": [0.1, 0.0, 0.0]}}})),
            ],
            Queryable::Policy => vec![
                auth(
                    json!({"op": {"kind": "begin", "policy_id": "x", "size": 10, "sha256": "0".repeat(64)}}),
                ),
                auth(
                    json!({"op": {"kind": "chunk", "upload": 1, "offset": 0, "data": "aGVsbG8=",
                    "sha256": "0".repeat(64)}}),
                ),
                auth(json!({"op": {"kind": "commit", "upload": 1}})),
            ],
            Queryable::Log => vec![
                json!({"v": VERSION, "op": {"kind": "list"}}),
                json!({"v": VERSION, "op": {"kind": "stat", "name": "a.mcap"}}),
                json!({"v": VERSION, "op": {"kind": "fetch", "name": "a.mcap", "offset": 0, "len": 10}}),
            ],
        }
    }
}

/// Any JSON value, a few levels deep.
fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        any::<f64>().prop_filter_map("finite", |f| serde_json::Number::from_f64(f)
            .map(Value::Number)),
        ".{0,24}".prop_map(Value::String),
    ];
    leaf.prop_recursive(3, 24, 5, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{0,8}", inner, 0..5)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

/// Every (path, value) of a JSON tree's object fields, depth first.
fn paths(v: &Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    if let Value::Object(m) = v {
        for (k, child) in m {
            prefix.push(k.clone());
            out.push(prefix.clone());
            paths(child, prefix, out);
            prefix.pop();
        }
    }
}

fn set(v: &mut Value, path: &[String], to: Value) {
    let mut at = v;
    for k in path {
        at = &mut at[k.as_str()];
    }
    *at = to;
}

/// A template with the field at a chosen path replaced.
fn mutate(template: &Value, pick: prop::sample::Index, to: Value) -> Value {
    let mut all = Vec::new();
    paths(template, &mut Vec::new(), &mut all);
    let mut v = template.clone();
    if !all.is_empty() {
        set(&mut v, &all[pick.index(all.len())], to);
    }
    v
}

/// Numbers no field can hold (overflowing, negative, fractional, out of f64 range), as raw JSON text.
const HUGE: [&str; 9] = [
    "18446744073709551616",
    "99999999999999999999999999999999999999",
    "-1",
    "-9223372036854775809",
    "1.5",
    "1e400",
    "-1e400",
    "1e-400",
    "4294967296",
];

/// Payload strategies for one queryable; each yields raw bytes.
fn strategies(q: Queryable) -> Vec<(&'static str, BoxedStrategy<Vec<u8>>)> {
    let templates = q.templates();
    let pick_template = move || prop::sample::select(templates.clone());
    let limit = q.limit();
    vec![
        (
            "random bytes",
            prop::collection::vec(any::<u8>(), 0..600).boxed(),
        ),
        (
            "truncated JSON",
            (pick_template(), any::<prop::sample::Index>())
                .prop_map(|(t, i)| {
                    let text = t.to_string().into_bytes();
                    text[..i.index(text.len())].to_vec()
                })
                .boxed(),
        ),
        (
            "wrong version",
            (
                pick_template(),
                prop_oneof![
                    (2u64..u64::MAX).prop_map(Value::from),
                    Just(json!(0)),
                    Just(json!(-1)),
                    Just(json!(1.5)),
                    Just(json!("1")),
                    Just(Value::Null),
                    Just(json!([1])),
                ],
            )
                .prop_map(|(mut t, v)| {
                    t["v"] = v;
                    t.to_string().into_bytes()
                })
                .boxed(),
        ),
        (
            "huge numbers",
            (
                pick_template(),
                any::<prop::sample::Index>(),
                prop::sample::select(HUGE.to_vec()),
            )
                .prop_map(|(t, pick, raw)| {
                    // A sentinel string in the chosen field, then swapped for raw number text.
                    let marked = mutate(&t, pick, json!("\u{1}NUM\u{1}"));
                    marked
                        .to_string()
                        .replace("\"\\u0001NUM\\u0001\"", raw)
                        .into_bytes()
                })
                .boxed(),
        ),
        (
            "wrong types",
            (pick_template(), any::<prop::sample::Index>(), json_value())
                .prop_map(|(t, pick, to)| mutate(&t, pick, to).to_string().into_bytes())
                .boxed(),
        ),
        (
            "random JSON",
            json_value()
                .prop_map(|v| v.to_string().into_bytes())
                .boxed(),
        ),
        (
            "oversized",
            (pick_template(), 1usize..4096)
                .prop_map(move |(mut t, extra)| {
                    t["pad"] = json!("x".repeat(limit + extra));
                    t.to_string().into_bytes()
                })
                .boxed(),
        ),
    ]
}

fn total(c: &NetCounters) -> u64 {
    c.oversized + c.malformed + c.unknown_version + c.empty + c.refused + c.acked
}

/// Sends one payload; the query must be answered with this key's reply type or an error reply, and counted once.
async fn probe(
    node: &Node,
    client: &Client,
    robot: &RobotId,
    q: Queryable,
    payload: Vec<u8>,
) -> Result<(), String> {
    let before = total(&node.counters());
    let answer = client.request_raw(&q.key(robot), payload).await;
    let after = total(&node.counters());
    match answer {
        Ok(bytes) => {
            let decoded = match q {
                Queryable::Cmd => serde_json::from_slice::<CommandReply>(&bytes).map(|_| ()),
                Queryable::Policy => serde_json::from_slice::<PolicyReply>(&bytes).map(|_| ()),
                Queryable::Log => serde_json::from_slice::<LogReply>(&bytes).map(|_| ()),
            };
            decoded.map_err(|e| format!("{q:?} reply does not decode: {e}"))?;
        }
        Err(ClientError::Remote(ErrorReply { v, .. })) if v == VERSION => {}
        Err(other) => return Err(format!("{q:?}: no proper answer: {other}")),
    }
    if after != before + 1 {
        return Err(format!(
            "{q:?}: counted {} times",
            after as i64 - before as i64
        ));
    }
    Ok(())
}

#[test]
fn every_queryable_answers_and_counts_every_malformed_payload() {
    let rt = tokio::runtime::Runtime::new().expect("tokio");
    let logs = tempfile::tempdir().expect("tempdir");
    std::fs::write(logs.path().join("a.mcap"), vec![7u8; 4096]).expect("a log to fetch");
    let ep = free_endpoint().expect("port");
    let robot = RobotId::new("p1").expect("id");
    let spec = RobotSpec {
        name: "aidin8".into(),
        obs_dim: sim::OBS_DIM,
        act_dim: sim::ACTION_DIM,
    };
    let (node, client) = rt.block_on(async {
        let mut cfg = NodeConfig::new(robot.clone(), spec, NetConfig::loopback(&[&ep], &[]));
        cfg.log_dir = Some(logs.path().to_path_buf());
        let node = Node::start(cfg, Arc::new(FakeLink::new("p0")))
            .await
            .expect("node");
        let mut client = Client::connect(&NetConfig::loopback(&[], &[&ep]), "prop")
            .await
            .expect("client");
        client.timeout = Duration::from_secs(10);
        wait_robots(&client, &["p1".to_string()], Duration::from_secs(20))
            .await
            .expect("node visible");
        (node, client)
    });

    let queries = std::cell::Cell::new(0u64);
    for q in ALL {
        for (name, strategy) in strategies(q) {
            let mut runner = TestRunner::new(Config {
                cases: CASES,
                failure_persistence: None,
                ..Config::default()
            });
            let result = runner.run(&strategy, |payload| {
                queries.set(queries.get() + 1);
                rt.block_on(probe(&node, &client, &robot, q, payload))
                    .map_err(TestCaseError::fail)
            });
            if let Err(e) = result {
                panic!("{q:?} / {name}: {e}");
            }
        }
    }
    let c = node.counters();
    let queries = queries.get();
    assert!(queries >= u64::from(CASES) * 21, "{queries} queries");
    assert!(
        c.malformed > 0 && c.unknown_version > 0 && c.oversized > 0,
        "{c:?}"
    );

    // Still serving: a well-formed take-over (a fuzzed payload may hold the lease) and a command are acked.
    rt.block_on(async {
        client
            .take_over_lease(&robot, Duration::from_secs(5))
            .await
            .expect("lease");
        match client.command_ok(&robot, WireCommand::Stand).await {
            Ok(CommandResult::Ack { .. }) => {}
            other => panic!("no ack after the storm: {other:?}"),
        }
        client.close().await.ok();
        node.close().await.ok();
    });
}
