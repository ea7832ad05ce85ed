//! Handler tests without Zenoh: the bytes a query carries in, the reply bytes out, against a [`FakeLink`].

use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::{json, Value};

use super::shared::{unix_ms, Shared};
use super::{commands, deploy};
use crate::fake_link::FakeLink;
use crate::lease::LeaseTable;
use crate::link::{EventKind, Mode, RobotLink};
use crate::policy::RobotSpec;
use crate::protocol::transfer::{frame, sha256_hex};
use crate::protocol::{ErrorCode, ErrorReply, RobotId};
use crate::replay::ReplayGuard;

fn spec() -> RobotSpec {
    RobotSpec {
        name: "aidin8".into(),
        obs_dim: 45,
        act_dim: 12,
    }
}

pub(crate) fn policy_bytes(seed: u64) -> Vec<u8> {
    crate::policy::synth::policy_file_bytes(&[45, 16, 12], seed).expect("valid policy")
}

fn shared(link: Arc<FakeLink>) -> Shared {
    Shared {
        robot: RobotId::new("r1").expect("valid id"),
        link,
        spec: spec(),
        trusted_keys: None,
        link_timeout: Duration::from_millis(100),
        counters: Default::default(),
        lease: Mutex::new(LeaseTable::new()),
        guard: Mutex::new(ReplayGuard::new(30_000, 16)),
        upload: Mutex::new(None),
        next_upload: AtomicU64::new(1),
        node_events: Default::default(),
        recorder: None,
        log_dir: None,
    }
}

struct Op {
    name: &'static str,
    seq: u64,
    lease: Option<String>,
}

impl Op {
    fn new(name: &'static str) -> Op {
        Op {
            name,
            seq: 0,
            lease: None,
        }
    }
    fn auth(&mut self) -> Value {
        self.seq += 1;
        json!({"v": 1, "seq": self.seq, "expires_at_ms": unix_ms() + 5000, "operator": self.name, "lease": self.lease})
    }
    fn cmd(&mut self, sh: &Shared, command: Value) -> Value {
        let mut req = self.auth();
        req["command"] = command;
        let reply = reply_of(commands::handle(
            sh,
            &serde_json::to_vec(&req).expect("json"),
        ));
        if let Some(token) = reply["result"]["lease"]["token"].as_str() {
            self.lease = Some(token.to_string());
        }
        reply
    }
    fn policy(&mut self, sh: &Shared, op: Value) -> Value {
        let mut req = self.auth();
        req["op"] = op;
        reply_of(deploy::handle(sh, &serde_json::to_vec(&req).expect("json")))
    }
    /// A chunk operation with its bytes after the JSON.
    fn chunk(
        &mut self,
        sh: &Shared,
        upload: u64,
        offset: usize,
        data: &[u8],
        sha256: &str,
    ) -> Value {
        let mut req = self.auth();
        req["op"] = json!({"kind": "chunk", "upload": upload, "offset": offset, "sha256": sha256});
        let payload = frame(serde_json::to_vec(&req).expect("json"), data);
        reply_of(deploy::handle(sh, &payload))
    }
}

fn reply_of(r: Result<Vec<u8>, Vec<u8>>) -> Value {
    let bytes = r.expect("a normal reply");
    serde_json::from_slice(&bytes).expect("reply is JSON")
}

fn status(v: &Value) -> (&str, &str) {
    (
        v["result"]["status"].as_str().unwrap_or("?"),
        v["result"]["code"].as_str().unwrap_or(""),
    )
}

#[test]
fn commands_need_the_lease_and_are_acked_with_the_new_mode() {
    let link = Arc::new(FakeLink::new("p0"));
    let sh = shared(link.clone());
    let mut ann = Op::new("ann");
    assert_eq!(
        status(&ann.cmd(&sh, json!({"kind": "stand"}))),
        ("refused", "lease_required")
    );
    assert_eq!(
        status(&ann.cmd(&sh, json!({"kind": "lease_acquire", "ttl_ms": 5000}))).0,
        "ack"
    );
    let r = ann.cmd(&sh, json!({"kind": "stand"}));
    assert_eq!(status(&r).0, "ack");
    assert_eq!(r["result"]["mode"], "stand");
    assert_eq!(r["seq"], ann.seq);
    assert_eq!(link.snapshot().mode, Mode::Stand);
    let c = sh.counters();
    assert_eq!((c.acked, c.refused), (2, 1));
}

#[test]
fn a_second_operator_is_refused_until_it_takes_over_which_makes_an_event() {
    let sh = shared(Arc::new(FakeLink::new("p0")));
    let (mut ann, mut bob) = (Op::new("ann"), Op::new("bob"));
    ann.cmd(&sh, json!({"kind": "lease_acquire", "ttl_ms": 5000}));
    let r = bob.cmd(&sh, json!({"kind": "lease_acquire", "ttl_ms": 5000}));
    assert_eq!(status(&r), ("refused", "lease_held"));
    assert!(r["result"]["reason"].as_str().unwrap_or("").contains("ann"));
    // Bob presenting Ann's token does not help: the lease is bound to the operator.
    bob.lease = ann.lease.clone();
    assert_eq!(
        status(&bob.cmd(&sh, json!({"kind": "recover"}))),
        ("refused", "lease_held")
    );
    assert_eq!(
        status(&bob.cmd(&sh, json!({"kind": "lease_take_over", "ttl_ms": 5000}))).0,
        "ack"
    );
    assert_eq!(status(&bob.cmd(&sh, json!({"kind": "recover"}))).0, "ack");
    assert_eq!(
        status(&ann.cmd(&sh, json!({"kind": "damp"}))),
        ("refused", "lease_held")
    );
    let events = std::mem::take(&mut *super::shared::lock(&sh.node_events));
    assert_eq!(
        events,
        vec![EventKind::LeaseTakenOver {
            from: "ann".into(),
            to: "bob".into()
        }]
    );
}

#[test]
fn estop_is_accepted_from_anyone_and_latches_until_rearm() {
    let link = Arc::new(FakeLink::new("p0"));
    let sh = shared(link.clone());
    let (mut ann, mut eve) = (Op::new("ann"), Op::new("eve"));
    ann.cmd(&sh, json!({"kind": "lease_acquire", "ttl_ms": 5000}));
    ann.cmd(&sh, json!({"kind": "recover"}));
    let r = eve.cmd(&sh, json!({"kind": "estop"}));
    assert_eq!(
        (status(&r).0, &r["result"]["mode"]),
        ("ack", &json!("estop"))
    );
    let r = ann.cmd(&sh, json!({"kind": "recover"}));
    assert_eq!(status(&r), ("refused", "runtime"));
    assert!(r["result"]["reason"]
        .as_str()
        .unwrap_or("")
        .contains("latched"));
    assert_eq!(
        status(&eve.cmd(&sh, json!({"kind": "rearm"}))),
        ("refused", "lease_held")
    );
    assert_eq!(
        ann.cmd(&sh, json!({"kind": "rearm"}))["result"]["mode"],
        "damp"
    );
}

#[test]
fn replayed_and_expired_commands_are_refused() {
    let sh = shared(Arc::new(FakeLink::new("p0")));
    let mut ann = Op::new("ann");
    ann.cmd(&sh, json!({"kind": "lease_acquire", "ttl_ms": 5000}));
    let mut req = ann.auth();
    req["command"] = json!({"kind": "stand"});
    let bytes = serde_json::to_vec(&req).expect("json");
    assert_eq!(status(&reply_of(commands::handle(&sh, &bytes))).0, "ack");
    assert_eq!(
        status(&reply_of(commands::handle(&sh, &bytes))),
        ("refused", "stale_seq")
    );
    let mut old = ann.auth();
    old["expires_at_ms"] = json!(unix_ms() - 1);
    old["command"] = json!({"kind": "estop"});
    let r = reply_of(commands::handle(
        &sh,
        &serde_json::to_vec(&old).expect("json"),
    ));
    assert_eq!(status(&r), ("refused", "expired"));
    let mut far = ann.auth();
    far["expires_at_ms"] = json!(unix_ms() + 3_600_000);
    far["command"] = json!({"kind": "estop"});
    let r = reply_of(commands::handle(
        &sh,
        &serde_json::to_vec(&far).expect("json"),
    ));
    assert_eq!(status(&r), ("refused", "expiry_too_far"));
}

#[test]
fn disturbances_are_range_checked_and_refused_by_hardware() {
    let sh = shared(Arc::new(FakeLink::new("p0")));
    let mut ann = Op::new("ann");
    ann.cmd(&sh, json!({"kind": "lease_acquire", "ttl_ms": 5000}));
    let push =
        json!({"kind": "disturb", "disturbance": {"kind": "push", "delta_v": [1.0, 0.0, 0.0]}});
    assert_eq!(status(&ann.cmd(&sh, push.clone())).0, "ack");
    let huge =
        json!({"kind": "disturb", "disturbance": {"kind": "push", "delta_v": [100.0, 0.0, 0.0]}});
    assert_eq!(status(&ann.cmd(&sh, huge)), ("refused", "invalid_argument"));
    let hw = shared(Arc::new(FakeLink::hardware("p0")));
    let mut ann = Op::new("ann");
    ann.cmd(&hw, json!({"kind": "lease_acquire", "ttl_ms": 5000}));
    let r = ann.cmd(&hw, push);
    assert_eq!(status(&r), ("refused", "runtime"));
    assert!(r["result"]["reason"]
        .as_str()
        .unwrap_or("")
        .contains("sim-only"));
}

#[test]
fn bad_payloads_get_error_replies_and_are_counted() {
    let sh = shared(Arc::new(FakeLink::new("p0")));
    let code = |bytes: &[u8]| -> ErrorCode {
        let err = commands::handle(&sh, bytes).expect_err("an error reply");
        serde_json::from_slice::<ErrorReply>(&err)
            .expect("error reply is JSON")
            .code
    };
    assert_eq!(code(b""), ErrorCode::Empty);
    assert_eq!(code(b"\xff\xfe garbage"), ErrorCode::Malformed);
    assert_eq!(code(br#"{"v":1,"seq":1}"#), ErrorCode::Malformed);
    assert_eq!(
        code(br#"{"v":9,"seq":1,"expires_at_ms":1,"operator":"a","command":{"kind":"estop"}}"#),
        ErrorCode::UnknownVersion
    );
    assert_eq!(code(&vec![b' '; 20_000]), ErrorCode::Oversized);
    let c = sh.counters();
    assert_eq!(
        (c.empty, c.malformed, c.unknown_version, c.oversized),
        (1, 2, 1, 1)
    );
    assert_eq!((c.acked, c.refused), (0, 0));
}

fn upload(ann: &mut Op, sh: &Shared, id: &str, bytes: &[u8], announce: &str) -> (u64, Value) {
    let r = ann.policy(
        sh,
        json!({"kind": "begin", "policy_id": id, "size": bytes.len(), "sha256": announce}),
    );
    let up = r["result"]["upload"].as_u64().expect("started");
    let mut last = r;
    for (i, chunk) in bytes.chunks(1000).enumerate() {
        last = ann.chunk(sh, up, i * 1000, chunk, &sha256_hex(chunk));
        assert_eq!(status(&last).0, "received");
    }
    (up, last)
}

#[test]
fn a_good_upload_is_staged_and_can_be_rolled_back() {
    let link = Arc::new(FakeLink::new("p0"));
    let sh = shared(link.clone());
    let mut ann = Op::new("ann");
    ann.cmd(&sh, json!({"kind": "lease_acquire", "ttl_ms": 5000}));
    let bytes = policy_bytes(1);
    let (up, _) = upload(&mut ann, &sh, "p1", &bytes, &sha256_hex(&bytes));
    let r = ann.policy(&sh, json!({"kind": "commit", "upload": up}));
    assert_eq!(status(&r).0, "staged", "{r}");
    assert_eq!(
        (
            r["result"]["policy_id"].as_str(),
            r["result"]["previous"].as_str()
        ),
        (Some("p1"), Some("p0"))
    );
    assert_eq!(link.policy_id(), "p1");
    let r = ann.policy(&sh, json!({"kind": "rollback"}));
    assert_eq!(
        (status(&r).0, r["result"]["policy_id"].as_str()),
        ("rolled_back", Some("p0"))
    );
    assert_eq!(link.policy_id(), "p0");
    // Without the lease nothing is accepted.
    let mut bob = Op::new("bob");
    let r = bob.policy(&sh, json!({"kind": "rollback"}));
    assert_eq!(status(&r), ("refused", "lease_held"));
}

#[test]
fn corrupt_truncated_and_invalid_uploads_are_refused_and_the_old_policy_stays() {
    let link = Arc::new(FakeLink::new("p0"));
    let sh = shared(link.clone());
    let mut ann = Op::new("ann");
    ann.cmd(&sh, json!({"kind": "lease_acquire", "ttl_ms": 5000}));
    let bytes = policy_bytes(2);
    // A chunk whose data does not match its checksum.
    let r = ann.policy(&sh, json!({"kind": "begin", "policy_id": "p1", "size": bytes.len(), "sha256": sha256_hex(&bytes)}));
    let up = r["result"]["upload"].as_u64().expect("started");
    let mut bent = bytes[..1000].to_vec();
    bent[10] ^= 1;
    let r = ann.chunk(&sh, up, 0, &bent, &sha256_hex(&bytes[..1000]));
    assert_eq!(status(&r), ("refused", "checksum"));
    assert_eq!(r["result"]["expected_offset"], 0);
    // A chunk at the wrong offset says where to resume.
    let r = ann.chunk(&sh, up, 1000, &bytes[..10], &sha256_hex(&bytes[..10]));
    assert_eq!(
        (status(&r), &r["result"]["expected_offset"]),
        (("refused", "bad_upload"), &json!(0))
    );
    // Truncated: commit before all bytes arrived.
    let r = ann.policy(&sh, json!({"kind": "begin", "policy_id": "p1", "size": bytes.len(), "sha256": sha256_hex(&bytes)}));
    let up = r["result"]["upload"].as_u64().expect("started");
    let half = &bytes[..1000];
    ann.chunk(&sh, up, 0, half, &sha256_hex(half));
    let r = ann.policy(&sh, json!({"kind": "commit", "upload": up}));
    assert_eq!(status(&r), ("refused", "bad_upload"));
    assert!(r["result"]["reason"]
        .as_str()
        .unwrap_or("")
        .contains("incomplete"));
    // Whole-file checksum mismatch (every chunk fine).
    let (up, _) = upload(&mut ann, &sh, "p1", &bytes, &sha256_hex(b"something else"));
    assert_eq!(
        status(&ann.policy(&sh, json!({"kind": "commit", "upload": up}))),
        ("refused", "checksum")
    );
    // Intact transfer of a file that is not a valid policy.
    let mut broken = bytes.clone();
    broken[20] ^= 0x55;
    let (up, _) = upload(&mut ann, &sh, "p1", &broken, &sha256_hex(&broken));
    let r = ann.policy(&sh, json!({"kind": "commit", "upload": up}));
    assert_eq!(status(&r), ("refused", "bad_policy"));
    assert_eq!(link.policy_id(), "p0");
    let events = std::mem::take(&mut *super::shared::lock(&sh.node_events));
    assert!(
        matches!(&events[..], [EventKind::PolicyRejected { policy_id, .. }] if policy_id == "p1")
    );
}
