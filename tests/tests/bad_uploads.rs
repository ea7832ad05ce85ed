//! Bad policy uploads to a running simulated agent: a corrupt file and a truncated file (transferred intact, refused by
//! the agent's loader), a truncated upload, a chunk failing its checksum and a file not matching its announced SHA-256
//! (each refused with its code at the protocol level), the console refusing a corrupt file before sending it — and
//! through all of it the old policy keeps running. (The other faults are in `faults.rs`.)

use std::time::Duration;

use agent::client::{Client, ClientError};
use agent::link::EventKind;
use agent::protocol::transfer::{encode_policy_request, sha256_hex};
use agent::protocol::{
    PolicyOp, PolicyReply, PolicyRequest, PolicyResult, RefusalCode, RobotId, VERSION,
};

use tests::agents::{AgentSpec, Fleet};
use tests::console_cli::row;
use tests::observer::{connect, next_state, rid, wait_robots};
use tests::policies::{corrupted, tame_policy_bytes, truncated, write_policy};
use tests::topology::Topology;

const WITHIN: Duration = Duration::from_secs(60);

fn strings(ids: &[&str]) -> Vec<String> {
    ids.iter().map(|s| s.to_string()).collect()
}

/// Sends one raw policy operation with a fresh auth block.
async fn policy_op(c: &Client, robot: &RobotId, op: PolicyOp) -> PolicyResult {
    let req = PolicyRequest {
        v: VERSION,
        auth: c.auth(robot),
        op,
    };
    let bytes = encode_policy_request(&req);
    let reply = c
        .request_raw(&robot.policy_key(), bytes)
        .await
        .expect("a policy reply");
    serde_json::from_slice::<PolicyReply>(&reply)
        .expect("a PolicyReply")
        .result
}

fn refusal_code(r: &PolicyResult) -> Option<RefusalCode> {
    match r {
        PolicyResult::Refused { code, .. } => Some(*code),
        _ => None,
    }
}

/// Begins an upload of `announced` (size and SHA-256) and sends `sent` as the chunks, `bad_chunk_sum` spoiling the first
/// chunk's checksum; returns the last result (the commit's if it got that far).
async fn upload(
    c: &Client,
    robot: &RobotId,
    announced: &[u8],
    sent: &[u8],
    bad_chunk_sum: bool,
) -> PolicyResult {
    let begin = PolicyOp::Begin {
        policy_id: "bad".into(),
        size: announced.len() as u64,
        sha256: sha256_hex(announced),
        signature: None,
    };
    let upload = match policy_op(c, robot, begin).await {
        PolicyResult::Started { upload, .. } => upload,
        other => return other,
    };
    let mut offset = 0usize;
    for chunk in sent.chunks(agent::protocol::MAX_CHUNK_BYTES) {
        let sha256 = if bad_chunk_sum {
            sha256_hex(b"nope")
        } else {
            sha256_hex(chunk)
        };
        let op = PolicyOp::Chunk {
            upload,
            offset: offset as u64,
            data: chunk.to_vec(),
            sha256,
        };
        let r = policy_op(c, robot, op).await;
        if !matches!(r, PolicyResult::Received { .. }) {
            return r;
        }
        offset += chunk.len();
    }
    policy_op(c, robot, PolicyOp::Commit { upload }).await
}

#[test]
fn corrupt_and_truncated_uploads_are_refused_and_the_old_policy_keeps_running() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let p0 = write_policy(scratch.path(), "p0", 1, 64).expect("policy");
    let fleet =
        Fleet::start(Topology::Peers, &[AgentSpec::sim("r1").with_policy(&p0)]).expect("agent");
    let rt = tokio::runtime::Runtime::new().expect("tokio");
    let robot = rid("r1").expect("id");
    let good = tame_policy_bytes(5, 64).expect("bytes");
    let rejected = rt.block_on(async {
        let ann = connect(&fleet.net_config(), "ann", WITHIN)
            .await
            .expect("client");
        wait_robots(&ann, &strings(&["r1"]), WITHIN)
            .await
            .expect("sees r1");
        let mut events = ann.subscribe_events(&robot).await.expect("events");
        ann.acquire_lease(&robot, Duration::from_secs(30))
            .await
            .expect("lease");
        let before = next_state(&ann, "r1", WITHIN).await.expect("state");
        assert_eq!(before.policy_id, "p0");

        // A corrupt file and a truncated file, each transferred intact: the agent's loader refuses them.
        for bad in [corrupted(&good), truncated(&good)] {
            match ann.deploy_policy(&robot, "bad", &bad, |_, _| {}).await {
                Err(ClientError::Refused {
                    code: RefusalCode::BadPolicy,
                    ..
                }) => {}
                other => panic!("expected bad_policy, got {other:?}"),
            }
        }
        // A truncated upload (half the announced bytes, then commit), a chunk failing its checksum, and a file whose
        // bytes do not match the announced SHA-256.
        let half = &good[..good.len() / 2];
        let r = upload(&ann, &robot, &good, half, false).await;
        assert_eq!(refusal_code(&r), Some(RefusalCode::BadUpload), "{r:?}");
        let r = upload(&ann, &robot, &good, &good, true).await;
        assert_eq!(refusal_code(&r), Some(RefusalCode::Checksum), "{r:?}");
        let r = upload(&ann, &robot, &good, &corrupted(&good), false).await;
        assert_eq!(refusal_code(&r), Some(RefusalCode::Checksum), "{r:?}");

        // The old policy still runs and the loop advances.
        let a = next_state(&ann, "r1", WITHIN).await.expect("state");
        tokio::time::sleep(Duration::from_millis(300)).await;
        let b = next_state(&ann, "r1", WITHIN).await.expect("state");
        assert_eq!((a.policy_id.as_str(), b.policy_id.as_str()), ("p0", "p0"));
        assert!(b.state.tick > a.state.tick);

        // The node still takes a good upload afterwards.
        let staged = ann
            .deploy_policy(&robot, "p1", &good, |_, _| {})
            .await
            .expect("good upload");
        assert_eq!(
            (staged.policy_id.as_str(), staged.previous.as_str()),
            ("p1", "p0")
        );

        let mut rejected = 0;
        let end = tokio::time::Instant::now() + Duration::from_secs(10);
        while rejected < 2 {
            match tokio::time::timeout_at(end, events.next()).await {
                Ok(Some(Ok(e))) if matches!(e.event, EventKind::PolicyRejected { .. }) => {
                    rejected += 1
                }
                Ok(Some(_)) => {}
                _ => break,
            }
        }
        ann.release_lease(&robot).await.ok();
        ann.close().await.ok();
        rejected
    });
    assert_eq!(rejected, 2, "one policy_rejected event per bad file");

    // The console checks a file before sending it: a corrupt one is bad data (exit 5) and nothing changes.
    let bad_file = scratch.path().join("corrupt.arspol");
    std::fs::write(&bad_file, corrupted(&good)).expect("write");
    let console = fleet.console().expect("console");
    let bad_s = bad_file.display().to_string();
    console
        .run(&["deploy", "r1", &bad_s])
        .expect("runs")
        .expect_code(5);
    let rows = console.fleet().expect("fleet");
    assert_eq!(
        row(&rows, "r1").map(|r| r["policy_id"].clone()),
        Some("p1".into())
    );
}
