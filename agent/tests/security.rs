//! The secured fleet network of `zenoh/` in one process: a router-mode session with `zenoh/router-tls.json5`, agents,
//! an operator and the trainer as clients with the matching configs, all over mutual TLS on loopback with
//! user/password authentication. The certificates (a fleet CA, the router, one per client, and a rogue CA's) and the
//! credential files are made here in a temporary directory; no private key is in the repository.
//!
//! What it proves: without valid credentials (no client certificate, a certificate from another CA, a wrong password,
//! plain TCP) a client cannot even connect; an operator can command a robot but not deploy to it; the trainer can
//! deploy; an agent cannot command another robot (nor its own: agents only serve).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use agent::client::{Client, ClientError};
use agent::fake_link::FakeLink;
use agent::link::RobotLink;
use agent::net_config::NetConfig;
use agent::node::Node;
use agent::protocol::WireCommand;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};

mod common;
use common::net as net_fixtures;
use common::net::{rid as id, start_node};

fn policy_bytes() -> Vec<u8> {
    net_fixtures::policy_bytes(&[45, 16, 12], 1)
}

fn tls_endpoint() -> String {
    net_fixtures::endpoint("tls")
}

fn write(path: &Path, text: &str) {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).expect("mkdir");
    }
    std::fs::write(path, text).expect("write");
}

/// A self-signed CA: its certificate (PEM) and the issuer that signs with it.
fn ca(name: &str) -> (String, Issuer<'static, KeyPair>) {
    let mut p = CertificateParams::new(Vec::<String>::new()).expect("params");
    p.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    p.distinguished_name.push(DnType::CommonName, name);
    p.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    let key = KeyPair::generate().expect("ca key");
    let pem = p.self_signed(&key).expect("ca cert").pem();
    (pem, Issuer::new(p, key))
}

/// A leaf certificate + key signed by `issuer`, written as `<dir>/certs/<file>.{pem,key}`.
fn leaf(
    dir: &Path,
    file: &str,
    cn: &str,
    sans: &[&str],
    server: bool,
    issuer: &Issuer<'_, KeyPair>,
) {
    let sans: Vec<String> = sans.iter().map(|s| s.to_string()).collect();
    let mut p = CertificateParams::new(sans).expect("params");
    p.distinguished_name.push(DnType::CommonName, cn);
    p.extended_key_usages = vec![if server {
        ExtendedKeyUsagePurpose::ServerAuth
    } else {
        ExtendedKeyUsagePurpose::ClientAuth
    }];
    let key = KeyPair::generate().expect("key");
    let cert = p.signed_by(&key, issuer).expect("signed");
    write(&dir.join(format!("certs/{file}.pem")), &cert.pem());
    write(&dir.join(format!("certs/{file}.key")), &key.serialize_pem());
}

fn repo_config(name: &str) -> String {
    let path = format!("{}/../zenoh/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The fleet's files in a scratch directory: the shipped configs (plus an `agent-r2` variant of the agent's), the CA
/// and certificates, the router's dictionary and each client's credentials.
fn fleet_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let (ca_pem, issuer) = ca("ars fleet ca");
    write(&d.join("certs/ca.pem"), &ca_pem);
    leaf(
        d,
        "router",
        "router",
        &["localhost", "127.0.0.1"],
        true,
        &issuer,
    );
    for (file, cn) in [
        ("agent", "agent-r1"),
        ("agent-r2", "agent-r2"),
        ("operator", "operator"),
        ("trainer", "trainer"),
    ] {
        leaf(d, file, cn, &[cn], false, &issuer);
    }
    // A certificate for "operator" from a CA the router does not know.
    leaf(
        d,
        "rogue",
        "operator",
        &["operator"],
        false,
        &ca("rogue ca").1,
    );
    write(
        &d.join("credentials/router.txt"),
        "agent-r1:pw-agent-r1\nagent-r2:pw-agent-r2\noperator:pw-operator\ntrainer:pw-trainer\n",
    );
    for (file, line) in [
        ("agent", "agent-r1:pw-agent-r1"),
        ("agent-r2", "agent-r2:pw-agent-r2"),
        ("operator", "operator:pw-operator"),
        ("trainer", "trainer:pw-trainer"),
        ("wrong", "operator:guessed"),
    ] {
        write(
            &d.join(format!("credentials/{file}.txt")),
            &format!("{line}\n"),
        );
    }
    for name in [
        "router-tls.json5",
        "agent-tls.json5",
        "operator.json5",
        "trainer.json5",
    ] {
        write(&d.join(name), &repo_config(name));
    }
    let r2 = repo_config("agent-tls.json5")
        .replace("certs/agent.", "certs/agent-r2.")
        .replace("credentials/agent.txt", "credentials/agent-r2.txt");
    write(&d.join("agent-r2.json5"), &r2);
    let wrong_pw =
        repo_config("operator.json5").replace("credentials/operator.txt", "credentials/wrong.txt");
    write(&d.join("wrong-password.json5"), &wrong_pw);
    let rogue = repo_config("operator.json5").replace("certs/operator.", "certs/rogue.");
    write(&d.join("rogue-cert.json5"), &rogue);
    let no_cert = repo_config("operator.json5")
        .lines()
        .filter(|l| !l.contains("connect_certificate") && !l.contains("connect_private_key"))
        // Without a certificate the client offers none; the router's mTLS is what refuses it.
        .map(|l| l.replace("enable_mtls: true", "enable_mtls: false"))
        .collect::<Vec<_>>()
        .join("\n");
    assert!(no_cert.contains("enable_mtls: false"));
    write(&d.join("no-cert.json5"), &no_cert);
    dir
}

fn net(dir: &Path, config: &str, ep: &str) -> NetConfig {
    NetConfig {
        file: Some(dir.join(config)),
        mode: None,
        listen: Vec::new(),
        connect: vec![ep.to_string()],
    }
}

/// The router, with the shipped ACL plus robot r2's copy of robot r1's entries.
async fn router(dir: &Path, ep: &str) -> zenoh::Session {
    let cfg = NetConfig {
        file: Some(dir.join("router-tls.json5")),
        mode: None,
        listen: vec![ep.to_string()],
        connect: Vec::new(),
    };
    let mut c = cfg.zenoh_config().expect("router config loads");
    for list in ["rules", "subjects", "policies"] {
        let key = format!("access_control/{list}");
        let text = c.get_json(&key).expect("acl list");
        let mut items: Vec<serde_json::Value> = serde_json::from_str(&text).expect("json");
        let copies: Vec<serde_json::Value> = items
            .iter()
            .filter(|v| v["id"].as_str().is_some_and(|i| i.starts_with("agent-r1")))
            .map(|v| serde_json::from_str(&v.to_string().replace("r1", "r2")).expect("json"))
            .collect();
        assert!(!copies.is_empty(), "router-tls.json5 has agent-r1 {list}");
        items.extend(copies);
        c.insert_json5(&key, &serde_json::to_string(&items).expect("json"))
            .expect("acl set");
    }
    zenoh::open(c).await.expect("router opens")
}

async fn agent_node(dir: &Path, config: &str, robot: &str, ep: &str, link: Arc<FakeLink>) -> Node {
    start_node(robot, net(dir, config, ep), link, |_| {}).await
}

async fn client(dir: &Path, config: &str, operator: &str, ep: &str) -> Client {
    let mut c = Client::connect(&net(dir, config, ep), operator)
        .await
        .unwrap_or_else(|e| panic!("{operator} connects with {config}: {e}"));
    c.timeout = Duration::from_secs(2);
    c
}

/// Waits until `c` sees `robot`'s liveliness token through the router.
async fn sees(c: &Client, robot: &str) -> bool {
    for _ in 0..60 {
        if c.robots().await.is_ok_and(|r| r.contains(&id(robot))) {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    false
}

fn denied<T: std::fmt::Debug>(r: Result<T, ClientError>) {
    assert!(
        matches!(r, Err(ClientError::NoReply { .. } | ClientError::Zenoh(_))),
        "expected no answer through the router, got {r:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clients_without_valid_credentials_cannot_connect() {
    let dir = fleet_dir();
    let d = dir.path();
    let ep = tls_endpoint();
    let _router = router(d, &ep).await;
    for config in ["no-cert.json5", "rogue-cert.json5", "wrong-password.json5"] {
        let r = Client::connect(&net(d, config, &ep), "operator").await;
        assert!(r.is_err(), "{config} must not connect");
    }
    // Plain TCP to the TLS port.
    let plain = NetConfig {
        mode: Some("client".into()),
        ..NetConfig::loopback(&[], &[&ep.replace("tls/", "tcp/")])
    };
    assert!(
        Client::connect(&plain, "operator").await.is_err(),
        "plain tcp must not connect"
    );
    // And the right credentials do.
    let ok = client(d, "operator.json5", "operator", &ep).await;
    ok.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_operator_commands_but_cannot_deploy_and_the_trainer_deploys() {
    let dir = fleet_dir();
    let d = dir.path();
    let ep = tls_endpoint();
    let _router = router(d, &ep).await;
    let link = Arc::new(FakeLink::new("p0"));
    let node = agent_node(d, "agent-tls.json5", "r1", &ep, link.clone()).await;
    let ops = client(d, "operator.json5", "operator", &ep).await;
    assert!(
        sees(&ops, "r1").await,
        "the operator sees r1 through the router"
    );
    ops.acquire_lease(&id("r1"), Duration::from_secs(10))
        .await
        .expect("the operator may take the lease");
    ops.command_ok(&id("r1"), WireCommand::Stand)
        .await
        .expect("and command");
    let mut state = ops.subscribe_state(&id("r1")).await.expect("subscribe");
    let s = tokio::time::timeout(Duration::from_secs(5), state.next())
        .await
        .expect("state through the router")
        .expect("open")
        .expect("decodes");
    assert_eq!(s.robot, "r1");
    denied(
        ops.deploy_policy(&id("r1"), "from-operator", &policy_bytes(), |_, _| {})
            .await,
    );
    assert_eq!(link.policy_id(), "p0");
    ops.release_lease(&id("r1")).await.expect("release");

    let trainer = client(d, "trainer.json5", "trainer", &ep).await;
    assert!(sees(&trainer, "r1").await);
    trainer
        .acquire_lease(&id("r1"), Duration::from_secs(10))
        .await
        .expect("lease");
    trainer
        .deploy_policy(&id("r1"), "from-trainer", &policy_bytes(), |_, _| {})
        .await
        .expect("the trainer deploys");
    assert_eq!(link.policy_id(), "from-trainer");
    ops.close().await.expect("close");
    trainer.close().await.expect("close");
    node.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_agent_cannot_command_another_robot() {
    let dir = fleet_dir();
    let d = dir.path();
    let ep = tls_endpoint();
    let _router = router(d, &ep).await;
    let l1 = Arc::new(FakeLink::new("p0"));
    let l2 = Arc::new(FakeLink::new("p0"));
    let n1 = agent_node(d, "agent-tls.json5", "r1", &ep, l1.clone()).await;
    let n2 = agent_node(d, "agent-r2.json5", "r2", &ep, l2.clone()).await;
    // r1's identity, as a second session of the same robot.
    let rogue = client(d, "agent-tls.json5", "agent-r1", &ep).await;
    denied(
        rogue
            .acquire_lease(&id("r2"), Duration::from_secs(10))
            .await,
    );
    denied(rogue.command(&id("r2"), WireCommand::Estop).await);
    denied(
        rogue
            .acquire_lease(&id("r1"), Duration::from_secs(10))
            .await,
    );
    assert!(l2.applied_commands().is_empty() && l1.applied_commands().is_empty());
    // r2 is reachable: the operator's e-stop gets through.
    let ops = client(d, "operator.json5", "operator", &ep).await;
    assert!(sees(&ops, "r2").await && sees(&ops, "r1").await);
    ops.command_ok(&id("r2"), WireCommand::Estop)
        .await
        .expect("operator e-stop");
    assert_eq!(l2.applied_commands().len(), 1);
    rogue.close().await.expect("close");
    ops.close().await.expect("close");
    n1.close().await.expect("close");
    n2.close().await.expect("close");
}

#[test]
fn relative_paths_and_credentials_resolve_against_the_config_file() {
    let dir = fleet_dir();
    let d = dir.path();
    let c = net(d, "operator.json5", "tls/127.0.0.1:1")
        .zenoh_config()
        .expect("loads");
    let get = |k: &str| c.get_json(k).expect("key");
    let ca: PathBuf =
        serde_json::from_str::<String>(&get("transport/link/tls/root_ca_certificate"))
            .expect("string")
            .into();
    assert_eq!(ca, d.join("certs/ca.pem"));
    assert_eq!(get("transport/auth/usrpwd/user"), "\"operator\"");
    assert_eq!(get("transport/auth/usrpwd/password"), "\"pw-operator\"");
    assert_eq!(get("transport/auth/usrpwd/dictionary_file"), "null");
    // A client's credentials file holds one identity; anything else is an error that names the file.
    write(
        &d.join("credentials/operator.txt"),
        "someone:else\nanother:one\n",
    );
    let e = net(d, "operator.json5", "tls/127.0.0.1:1")
        .zenoh_config()
        .expect_err("two identities");
    let text = e.to_string();
    assert!(
        text.contains("operator.txt") && text.contains("found 2"),
        "{text}"
    );
    write(&d.join("credentials/operator.txt"), "no-colon\n");
    let e = net(d, "operator.json5", "tls/127.0.0.1:1")
        .zenoh_config()
        .expect_err("no password");
    assert!(e.to_string().contains("user:password"), "{e}");
}
