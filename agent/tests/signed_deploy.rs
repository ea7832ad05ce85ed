//! Signed policies end to end over loopback Zenoh: a node with trusted keys stages a policy signed by one of them and
//! refuses unsigned, other-key and tampered uploads with their own refusal codes while the running policy stays; a node
//! without trusted keys behaves as before. The `agent` binary checks its start-up policy's signature. Key files that do
//! not parse say why.

use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use agent::client::{Client, ClientError};
use agent::fake_link::FakeLink;
use agent::link::{EventKind, RobotLink};
use agent::net_config::NetConfig;
use agent::node::Node;
use agent::policy::signature::signature_path;
use agent::policy::{SecretKey, SignatureError, TrustedKeys};
use agent::protocol::{RefusalCode, RobotId};

mod common;
use common::net::{self, rid, start_node};

fn r1() -> RobotId {
    rid("r1")
}

fn endpoint() -> String {
    net::endpoint("tcp")
}

fn policy_bytes(seed: u64) -> Vec<u8> {
    net::policy_bytes(&[45, 32, 12], seed)
}

async fn node(ep: &str, link: Arc<FakeLink>, trusted: Option<TrustedKeys>) -> Node {
    let net = NetConfig::loopback(&[ep], &[]);
    start_node("r1", net, link, |c| c.trusted_keys = trusted.map(Arc::new)).await
}

async fn operator(ep: &str) -> Client {
    let c = Client::connect(&NetConfig::loopback(&[], &[ep]), "ops")
        .await
        .expect("client connects");
    for _ in 0..100 {
        if c.robots().await.is_ok_and(|r| r.contains(&r1())) {
            c.acquire_lease(&r1(), Duration::from_secs(30))
                .await
                .expect("lease");
            return c;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("robot r1 never appeared");
}

fn refusal<T: std::fmt::Debug>(r: Result<T, ClientError>) -> (RefusalCode, String) {
    match r {
        Err(ClientError::Refused { code, reason }) => (code, reason),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_policies_signed_by_a_trusted_key_are_staged() {
    let ops = SecretKey::from_seed([11; 32]);
    let stranger = SecretKey::from_seed([22; 32]);
    let trusted = TrustedKeys::new(vec![ops.public()], "test".as_ref()).expect("a key");
    let ep = endpoint();
    let link = Arc::new(FakeLink::new("p0"));
    let node = node(&ep, link.clone(), Some(trusted)).await;
    let c = operator(&ep).await;
    let mut events = c.subscribe_events(&r1()).await.expect("subscribe");
    let robot = r1();
    let bytes = policy_bytes(1);

    let (code, reason) = refusal(c.deploy_policy(&robot, "unsigned", &bytes, |_, _| {}).await);
    assert_eq!(code, RefusalCode::SignatureRequired);
    assert!(reason.contains(&ops.public().key_id()), "{reason}");
    assert_eq!(link.policy_id(), "p0");

    let other = stranger.sign(&bytes);
    let (code, reason) = refusal(
        c.deploy_signed_policy(&robot, "stranger", &bytes, Some(&other), |_, _| {})
            .await,
    );
    assert_eq!(code, RefusalCode::BadSignature);
    assert!(reason.contains("does not trust"), "{reason}");
    assert_eq!(link.policy_id(), "p0");

    // One flipped byte in the weights, sent with the signature of the original: every chunk checksum and the file
    // SHA-256 are right (the client computes them), only the signature catches it.
    let good = ops.sign(&bytes);
    let mut tampered = bytes.clone();
    let at = tampered.len() / 2;
    tampered[at] ^= 0x01;
    let (code, reason) = refusal(
        c.deploy_signed_policy(&robot, "tampered", &tampered, Some(&good), |_, _| {})
            .await,
    );
    assert_eq!(code, RefusalCode::BadSignature);
    assert!(reason.contains("does not match"), "{reason}");
    assert_eq!(link.policy_id(), "p0");

    let staged = c
        .deploy_signed_policy(&robot, "signed", &bytes, Some(&good), |_, _| {})
        .await
        .expect("a signed policy is staged");
    assert_eq!(
        (staged.policy_id.as_str(), staged.previous.as_str()),
        ("signed", "p0")
    );
    assert_eq!(link.policy_id(), "signed");

    let rejected = tokio::time::timeout(Duration::from_secs(5), async {
        while let Some(Ok(e)) = events.next().await {
            if let EventKind::PolicyRejected { policy_id, reason } = e.event {
                return Some((policy_id, reason));
            }
        }
        None
    })
    .await
    .expect("an event within 5 s")
    .expect("a policy_rejected event");
    assert_eq!(rejected.0, "tampered");
    assert_eq!(node.counters().refused, 3);
    c.close().await.expect("close");
    node.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_trusted_keys_unsigned_and_signed_policies_are_both_staged() {
    let ep = endpoint();
    let link = Arc::new(FakeLink::new("p0"));
    let node = node(&ep, link.clone(), None).await;
    let c = operator(&ep).await;
    let bytes = policy_bytes(2);
    c.deploy_policy(&r1(), "plain", &bytes, |_, _| {})
        .await
        .expect("unsigned accepted");
    assert_eq!(link.policy_id(), "plain");
    let sig = SecretKey::from_seed([5; 32]).sign(&bytes);
    c.deploy_signed_policy(&r1(), "also", &bytes, Some(&sig), |_, _| {})
        .await
        .expect("a signature it cannot check is ignored");
    assert_eq!(link.policy_id(), "also");
    c.close().await.expect("close");
    node.close().await.expect("close");
}

#[test]
fn trusted_key_files_that_do_not_parse_say_why() {
    let dir = tempfile::tempdir().expect("tempdir");
    let secret = SecretKey::from_seed([3; 32]);
    // A secret key saved under a .pub name.
    let wrong = dir.path().join("oops.pub");
    std::fs::write(&wrong, secret.to_text()).expect("write");
    let e = TrustedKeys::load(dir.path()).expect_err("a secret key is not a public key");
    let text = e.to_string();
    assert!(
        text.contains("oops.pub") && text.contains("this is a secret key"),
        "{text}"
    );
    let missing = dir.path().join("none.pub");
    assert!(matches!(
        TrustedKeys::load(&missing),
        Err(SignatureError::Io { .. })
    ));
    let truncated = dir.path().join("short");
    let pub_text = secret.public().to_text();
    std::fs::write(&truncated, &pub_text[..pub_text.len() - 10]).expect("write");
    let e = TrustedKeys::load(&truncated).expect_err("truncated");
    assert!(e.to_string().contains("expected 64 hex digits"), "{e}");
}

/// Runs the agent binary with a fake backend until it says it is up (Ok) or exits (Err with its stderr).
fn run_agent(policy: &std::path::Path, keys: &std::path::Path) -> Result<(), String> {
    use std::io::{BufRead, BufReader};
    let mut child = Command::new(env!("CARGO_BIN_EXE_agent"))
        .args([
            "--robot-id",
            "r1",
            "--backend",
            "fake",
            "--listen",
            &endpoint(),
        ])
        .arg("--policy")
        .arg(policy)
        .arg("--trusted-keys")
        .arg(keys)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("agent binary starts");
    let stderr = child.stderr.take().expect("piped stderr");
    let mut text = String::new();
    let mut up = false;
    for line in BufReader::new(stderr).lines() {
        let Ok(line) = line else { break };
        text.push_str(&line);
        text.push('\n');
        if line.contains(": up") {
            up = true;
            break;
        }
    }
    if up {
        // Ours, by pid; SIGKILL is fine for a fake backend with no log directory.
        let _ = child.kill();
    }
    let _ = child.wait();
    if up {
        Ok(())
    } else {
        Err(text)
    }
}

#[test]
fn the_agent_binary_refuses_an_unsigned_or_tampered_start_up_policy() {
    let dir = tempfile::tempdir().expect("tempdir");
    let ops = SecretKey::from_seed([9; 32]);
    let keys = dir.path().join("ops.pub");
    ops.public().save(&keys).expect("pub");
    let policy = dir.path().join("p.arspol");
    let bytes = policy_bytes(3);
    std::fs::write(&policy, &bytes).expect("policy");

    let err = run_agent(&policy, &keys).expect_err("unsigned start-up policy");
    assert!(
        err.contains("not signed by a trusted key") && err.contains("p.arspol.sig"),
        "{err}"
    );

    ops.sign(&bytes)
        .save(&signature_path(&policy))
        .expect("sig");
    run_agent(&policy, &keys).expect("signed start-up policy runs");

    let mut tampered = bytes.clone();
    tampered[bytes.len() / 3] ^= 0x80;
    std::fs::write(&policy, &tampered).expect("tampered");
    let err = run_agent(&policy, &keys).expect_err("tampered start-up policy");
    assert!(err.contains("does not match"), "{err}");
}
