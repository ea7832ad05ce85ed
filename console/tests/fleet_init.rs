//! `console fleet init` / `console fleet add` end to end: a fleet is made in a temporary folder, copied elsewhere (its
//! paths are relative), and its router config opens a TLS router on loopback; agents, operators and the trainer join
//! with the generated configs, and the ACL holds — each robot serves only itself, an operator commands but cannot
//! deploy, the trainer deploys, a robot cannot command another, a wrong password or a mixed-up identity gets nothing.
//! Then the files themselves: the configs are the shipped ones for the shipped fleet, runs again change nothing,
//! `add` keeps what exists, bad names and foreign or broken folders are refused, secrets are 0600.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use agent::client::{Client, ClientError};
use agent::fake_link::FakeLink;
use agent::link::RobotLink;
use agent::net_config::NetConfig;
use agent::node::{Node, NodeConfig};
use agent::policy::RobotSpec;
use agent::protocol::{RobotId, WireCommand};

use console::exit_code::Exit;
use console::fleet_init::{self, AddOptions, Change, FleetError, InitOptions};
use console::link::messages::{OperatorCommand, Reply};
use console::link::source::FleetLink;
use console::link::zenoh_link::{LinkOptions, ZenohLink};

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

fn init(
    dir: &Path,
    robots: &[&str],
    operators: Option<&[&str]>,
) -> Result<fleet_init::Report, FleetError> {
    fleet_init::init(&InitOptions {
        dir: dir.to_path_buf(),
        robots: names(robots),
        operators: operators.map(names),
        ..InitOptions::default()
    })
}

fn add(dir: &Path, robots: &[&str], operators: &[&str]) -> Result<fleet_init::Report, FleetError> {
    fleet_init::add(&AddOptions {
        dir: dir.to_path_buf(),
        robots: names(robots),
        operators: names(operators),
    })
}

/// Every file under `dir` (relative path → bytes).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).expect("read dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).expect("under root").to_path_buf();
                out.insert(rel, std::fs::read(&p).expect("read"));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn copy_dir(from: &Path, to: &Path) {
    for (rel, bytes) in snapshot(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().expect("parent")).expect("mkdir");
        std::fs::write(p, bytes).expect("write");
    }
}

fn read(dir: &Path, rel: &str) -> String {
    std::fs::read_to_string(dir.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn write(dir: &Path, rel: &str, text: &str) {
    std::fs::write(dir.join(rel), text).unwrap_or_else(|e| panic!("{rel}: {e}"));
}

fn rid(s: &str) -> RobotId {
    RobotId::new(s).expect("valid id")
}

fn spec() -> RobotSpec {
    RobotSpec {
        name: "aidin8".into(),
        obs_dim: 45,
        act_dim: 12,
    }
}

fn policy_bytes() -> Vec<u8> {
    agent::policy::synth::policy_file_bytes(&[45, 16, 12], 1).expect("valid policy")
}

/// A client config of the fleet, dialling `ep` instead of its own endpoint.
fn net(dir: &Path, config: &str, ep: &str) -> NetConfig {
    NetConfig {
        file: Some(dir.join(config)),
        connect: vec![ep.to_string()],
        ..NetConfig::default()
    }
}

async fn node(dir: &Path, robot: &str, ep: &str, link: Arc<FakeLink>) -> Node {
    let cfg = NodeConfig::new(
        rid(robot),
        spec(),
        net(dir, &format!("agent-{robot}.json5"), ep),
    );
    Node::start(cfg, link)
        .await
        .unwrap_or_else(|e| panic!("agent {robot} joins: {e}"))
}

async fn client(dir: &Path, config: &str, ep: &str) -> Client {
    let mut c = Client::connect(&net(dir, config, ep), "tester")
        .await
        .unwrap_or_else(|e| panic!("{config} connects: {e}"));
    c.timeout = Duration::from_secs(2);
    c
}

/// Waits until `c` sees every robot of `robots` through the router.
async fn sees(c: &Client, robots: &[&str]) -> bool {
    for _ in 0..80 {
        if let Ok(alive) = c.robots().await {
            if robots.iter().all(|r| alive.contains(&rid(r))) {
                return true;
            }
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    false
}

fn denied<T: std::fmt::Debug>(what: &str, r: Result<T, ClientError>) {
    assert!(
        matches!(r, Err(ClientError::NoReply { .. } | ClientError::Zenoh(_))),
        "{what}: expected no answer through the router, got {r:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_generated_fleet_is_secured_end_to_end() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let made = tmp.path().join("fleet");
    init(&made, &["r1", "r_2"], Some(&["ops1", "ops2"])).expect("init");
    // A robot added later gets a certificate from the same CA and its own ACL entries.
    add(&made, &["r7"], &[]).expect("add");
    // The folder works wherever it is copied to.
    let d = &tmp.path().join("copied");
    copy_dir(&made, d);

    let ep = format!(
        "tls/127.0.0.1:{}",
        agent::loopback::free_port().expect("a free port")
    );
    let router = NetConfig {
        file: Some(d.join("router-tls.json5")),
        listen: vec![ep.clone()],
        ..NetConfig::default()
    };
    let _router = router
        .open()
        .await
        .expect("the generated router config opens");

    let (l1, l2, l7) = (
        Arc::new(FakeLink::new("p0")),
        Arc::new(FakeLink::new("p0")),
        Arc::new(FakeLink::new("p0")),
    );
    let n1 = node(d, "r1", &ep, l1.clone()).await;
    let n2 = node(d, "r_2", &ep, l2.clone()).await;
    let n7 = node(d, "r7", &ep, l7.clone()).await;

    // An operator sees every robot, commands one, and cannot deploy.
    let ops = client(d, "ops1.json5", &ep).await;
    assert!(
        sees(&ops, &["r1", "r_2", "r7"]).await,
        "ops1 sees the agents through the router"
    );
    ops.acquire_lease(&rid("r1"), Duration::from_secs(10))
        .await
        .expect("the operator takes r1's lease");
    ops.command_ok(&rid("r1"), WireCommand::Stand)
        .await
        .expect("and commands it");
    assert_eq!(l1.applied_commands().len(), 1);
    denied(
        "an operator's deploy",
        ops.deploy_policy(&rid("r1"), "from-operator", &policy_bytes(), |_, _| {})
            .await,
    );
    assert_eq!(l1.policy_id(), "p0");
    ops.release_lease(&rid("r1")).await.expect("release");

    // The second operator, through the console's own link, commands the robot `add` made.
    let mut opts = LinkOptions::new(net(d, "ops2.json5", &ep), "ops2");
    opts.timeout = Duration::from_secs(2);
    let link = ZenohLink::connect(opts)
        .await
        .expect("ops2's console joins");
    assert_eq!(link.wait_for_robots(3, Duration::from_secs(8)).await, 3);
    let r = link.send("r7", OperatorCommand::Stand).await;
    assert!(matches!(r, Ok(Reply::Ack)), "{r:?}");
    assert_eq!(l7.applied_commands().len(), 1);
    link.close().await;

    // The trainer deploys.
    let trainer = client(d, "trainer.json5", &ep).await;
    assert!(sees(&trainer, &["r1"]).await);
    trainer
        .acquire_lease(&rid("r1"), Duration::from_secs(10))
        .await
        .expect("the trainer takes the lease");
    trainer
        .deploy_policy(&rid("r1"), "from-trainer", &policy_bytes(), |_, _| {})
        .await
        .expect("the trainer deploys");
    assert_eq!(l1.policy_id(), "from-trainer");

    // A robot's identity cannot command another robot.
    let rogue = client(d, "agent-r1.json5", &ep).await;
    denied(
        "r1 leasing r_2",
        rogue
            .acquire_lease(&rid("r_2"), Duration::from_secs(10))
            .await,
    );
    denied(
        "r1 e-stopping r_2",
        rogue.command(&rid("r_2"), WireCommand::Estop).await,
    );
    assert!(l2.applied_commands().is_empty());

    // A wrong password is refused at the door.
    write(d, "credentials/wrong.txt", "ops1:not-the-password\n");
    write(
        d,
        "wrong-password.json5",
        &read(d, "ops1.json5").replace("credentials/ops1.txt", "credentials/wrong.txt"),
    );
    let wrong = Client::connect(&net(d, "wrong-password.json5", &ep), "tester").await;
    assert!(wrong.is_err(), "a wrong password must not connect");

    // One operator's certificate with another's password is neither of them: it joins (both are valid) but matches
    // no subject of the ACL, so it may not command.
    write(
        d,
        "mixed.json5",
        &read(d, "ops1.json5").replace("credentials/ops1.txt", "credentials/ops2.txt"),
    );
    if let Ok(mut mixed) = Client::connect(&net(d, "mixed.json5", &ep), "tester").await {
        mixed.timeout = Duration::from_secs(2);
        denied(
            "a mixed identity's lease",
            mixed
                .acquire_lease(&rid("r7"), Duration::from_secs(10))
                .await,
        );
        mixed.close().await.expect("close");
    }
    assert_eq!(l7.applied_commands().len(), 1);

    rogue.close().await.expect("close");
    trainer.close().await.expect("close");
    ops.close().await.expect("close");
    for n in [n1, n2, n7] {
        n.close().await.expect("close");
    }
}

/// The generated configs of the shipped fleet (robot r1, `operator`, `trainer`) are, key for key, the annotated
/// configs in `zenoh/`.
#[test]
fn the_shipped_fleet_gets_the_shipped_configs() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let d = tmp.path();
    init(d, &["r1"], None).expect("init");
    let shipped = |name: &str| {
        let path = format!("{}/../zenoh/{name}", env!("CARGO_MANIFEST_DIR"));
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
    };
    write(d, "shipped-router.json5", &shipped("router-tls.json5"));
    write(d, "shipped-operator.json5", &shipped("operator.json5"));
    write(d, "shipped-trainer.json5", &shipped("trainer.json5"));
    // The shipped agent config is robot r1's under generic file names.
    write(
        d,
        "shipped-agent.json5",
        &shipped("agent-tls.json5")
            .replace("certs/agent.", "certs/agent-r1.")
            .replace("credentials/agent.txt", "credentials/agent-r1.txt"),
    );
    for (made, original) in [
        ("router-tls.json5", "shipped-router.json5"),
        ("operator.json5", "shipped-operator.json5"),
        ("trainer.json5", "shipped-trainer.json5"),
        ("agent-r1.json5", "shipped-agent.json5"),
    ] {
        let load = |f: &str| {
            NetConfig {
                file: Some(d.join(f)),
                ..NetConfig::default()
            }
            .zenoh_config()
            .unwrap_or_else(|e| panic!("{f} loads: {e}"))
        };
        let (a, b) = (load(made), load(original));
        for key in [
            "mode",
            "listen",
            "connect",
            "scouting",
            "transport",
            "access_control",
        ] {
            let (x, y) = (a.get_json(key), b.get_json(key));
            assert!(x.is_ok(), "{made}: {key}");
            assert_eq!(x.ok(), y.ok(), "{made} vs zenoh/{original}: {key}");
        }
    }
}

#[test]
fn runs_again_keep_every_file_and_add_keeps_what_exists() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let d = tmp.path();
    let first = init(d, &["r1", "r2"], Some(&["ops1"])).expect("init");
    assert!(
        first.with(Change::Kept).next().is_none(),
        "a new fleet: everything made"
    );
    let before = snapshot(d);
    for f in [
        "fleet.json",
        "router-tls.json5",
        "agent-r1.json5",
        "agent-r2.json5",
        "ops1.json5",
        "trainer.json5",
        "certs/ca.pem",
        "certs/ca.key",
        "certs/router.pem",
        "certs/router.key",
        "certs/agent-r1.pem",
        "certs/agent-r1.key",
        "certs/ops1.key",
        "certs/trainer.key",
        "credentials/router.txt",
        "credentials/agent-r2.txt",
        "credentials/ops1.txt",
        "credentials/trainer.txt",
    ] {
        assert!(before.contains_key(Path::new(f)), "{f} made");
    }
    assert_eq!(before.len(), 23, "and nothing else: {:?}", before.keys());
    // The router's dictionary holds each client's own line.
    let dict = read(d, "credentials/router.txt");
    for s in ["agent-r1", "agent-r2", "ops1", "trainer"] {
        let own = read(d, &format!("credentials/{s}.txt"));
        assert!(
            own.starts_with(&format!("{s}:")) && own.len() == s.len() + 1 + 32 + 1,
            "{own}"
        );
        assert!(
            dict.lines().any(|l| format!("{l}\n") == own),
            "{s} in router.txt"
        );
    }

    // Again, with the same or fewer names: not one byte changes.
    let again = init(d, &["r1", "r2"], Some(&["ops1"])).expect("again");
    assert!(again
        .with(Change::Created)
        .chain(again.with(Change::Updated))
        .next()
        .is_none());
    init(d, &["r2"], None).expect("fewer names");
    assert_eq!(snapshot(d), before);

    // Another trainer is refused, and changes nothing.
    let other = fleet_init::init(&InitOptions {
        dir: d.to_path_buf(),
        trainer: Some("ci".into()),
        ..InitOptions::default()
    })
    .expect_err("a fleet has one trainer");
    assert_eq!(other.exit(), Exit::Usage, "{other}");
    assert_eq!(snapshot(d), before);

    // `add`: the new robot and operator get their files; what existed is kept, the router's lists grow.
    let added = add(d, &["r7"], &["ops9"]).expect("add");
    let after = snapshot(d);
    for (rel, bytes) in &before {
        let generated = ["fleet.json", "router-tls.json5", "credentials/router.txt"];
        if generated.iter().any(|g| Path::new(g) == rel) {
            continue;
        }
        assert_eq!(after.get(rel), Some(bytes), "{} kept", rel.display());
    }
    let dict_after = read(d, "credentials/router.txt");
    assert!(dict_after.starts_with(&dict), "existing passwords kept");
    assert_eq!(dict_after.lines().count(), 6);
    for f in [
        "certs/agent-r7.pem",
        "certs/agent-r7.key",
        "credentials/agent-r7.txt",
        "agent-r7.json5",
        "certs/ops9.pem",
        "ops9.json5",
    ] {
        assert!(added.with(Change::Created).any(|c| c == f), "{f} created");
    }
    let router = read(d, "router-tls.json5");
    for id in [
        "agent-r7-publish",
        "agent-r7-serve",
        "agent-r7-queries-in",
        "agent-r7-alive",
        "\"ops9\"",
    ] {
        assert!(router.contains(id), "{id} in the router's ACL");
    }
    // Adding it again is a no-op.
    add(d, &["r7"], &[]).expect("add again");
    assert_eq!(snapshot(d), after);

    // A certificate removed (its key kept) is issued again for the same key; a client file removed is written again
    // from the router's dictionary.
    let key = read(d, "certs/agent-r1.key");
    let cert = read(d, "certs/agent-r1.pem");
    let pw = read(d, "credentials/agent-r2.txt");
    std::fs::remove_file(d.join("certs/agent-r1.pem")).expect("rm");
    std::fs::remove_file(d.join("credentials/agent-r2.txt")).expect("rm");
    let redo = init(d, &[], None).expect("completes");
    assert_eq!(read(d, "certs/agent-r1.key"), key);
    assert_ne!(read(d, "certs/agent-r1.pem"), cert, "a new certificate");
    assert_eq!(read(d, "credentials/agent-r2.txt"), pw, "the same password");
    let mut created: Vec<&str> = redo.with(Change::Created).collect();
    created.sort_unstable();
    assert_eq!(created, ["certs/agent-r1.pem", "credentials/agent-r2.txt"]);

    // The CA's certificate removed, its key kept: a new one with the same name and key, under which the kept
    // certificates still check.
    std::fs::remove_file(d.join("certs/ca.pem")).expect("rm");
    let redo = init(d, &[], None).expect("a new CA certificate");
    assert_eq!(
        redo.with(Change::Created).collect::<Vec<_>>(),
        ["certs/ca.pem"]
    );
    init(d, &[], None).expect("the kept certificates check under it");
}

#[cfg(unix)]
#[test]
fn keys_and_passwords_are_private() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().expect("tempdir");
    let d = tmp.path();
    init(d, &["r1"], Some(&["ops1"])).expect("init");
    add(d, &["r2"], &[]).expect("add");
    let mode = |rel: &str| {
        std::fs::metadata(d.join(rel))
            .expect("meta")
            .permissions()
            .mode()
            & 0o777
    };
    for rel in snapshot(d).keys() {
        let rel = rel.to_string_lossy();
        let secret = rel.ends_with(".key") || rel.starts_with("credentials/");
        if secret {
            assert_eq!(mode(&rel), 0o600, "{rel}");
        } else {
            assert_eq!(mode(&rel) & 0o022, 0, "{rel} writable by others");
        }
    }
    assert_eq!(mode("certs"), 0o700);
    assert_eq!(mode("credentials"), 0o700);
    // A key made readable by others is made private again on the next run, its bytes kept.
    let key = read(d, "certs/agent-r1.key");
    std::fs::set_permissions(
        d.join("certs/agent-r1.key"),
        std::fs::Permissions::from_mode(0o644),
    )
    .expect("chmod");
    let r = init(d, &[], None).expect("again");
    assert_eq!(mode("certs/agent-r1.key"), 0o600);
    assert_eq!(read(d, "certs/agent-r1.key"), key);
    assert!(
        r.notes.iter().any(|n| n.contains("certs/agent-r1.key")),
        "{:?}",
        r.notes
    );
}

#[test]
fn bad_names_are_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let d = &tmp.path().join("fleet");
    // (robots, operators, what the error says)
    type Case = (
        &'static [&'static str],
        Option<&'static [&'static str]>,
        &'static str,
    );
    let cases: [Case; 5] = [
        (&["r 1"], None, "robot id \"r 1\""),
        (&["r1", "r/2"], None, "'/'"),
        (&["r1"], Some(&["agent-r1"]), "operator name \"agent-r1\""),
        (&["r1"], Some(&["router"]), "operator name \"router\""),
        (&["r1"], Some(&["trainer"]), "trainer is in the fleet twice"),
    ];
    for (robots, operators, says) in cases {
        let e = init(d, robots, operators).expect_err("refused");
        assert_eq!(e.exit(), Exit::Usage, "{e}");
        assert!(e.to_string().contains(says), "{e} / {says}");
        assert!(!d.exists(), "nothing written for {robots:?} {operators:?}");
    }
    let e = add(d, &["r7"], &[]).expect_err("no fleet yet");
    assert!(matches!(e, FleetError::NoFleet(_)), "{e}");
    init(d, &["r1"], None).expect("init");
    let before = snapshot(d);
    for (robots, operators) in [(&["bad id"][..], &[][..]), (&[], &["ca"]), (&[], &[])] {
        let e = add(d, robots, operators).expect_err("refused");
        assert_eq!(e.exit(), Exit::Usage, "{e}");
    }
    assert_eq!(snapshot(d), before);
}

#[test]
fn foreign_or_broken_folders_are_refused() {
    let tmp = tempfile::tempdir().expect("tempdir");
    // Not a fleet, not empty: the router's config would be written over whatever is there.
    let foreign = tmp.path().join("zenoh");
    std::fs::create_dir(&foreign).expect("mkdir");
    write(&foreign, "router-tls.json5", "{}");
    let e = init(&foreign, &["r1"], None).expect_err("not a fleet");
    assert!(matches!(e, FleetError::NotAFleet(_)), "{e}");
    assert_eq!(read(&foreign, "router-tls.json5"), "{}");

    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    init(&a, &["r1"], None).expect("fleet a");
    init(&b, &["r1"], None).expect("fleet b");
    let inconsistent = |dir: &Path, says: &str| {
        let before = snapshot(dir);
        let e = init(dir, &[], None).expect_err("inconsistent");
        assert_eq!(e.exit(), Exit::BadData, "{e}");
        assert!(e.to_string().contains(says), "{e} / {says}");
        assert_eq!(snapshot(dir), before, "nothing written");
    };
    // Robot r1's certificate and key from another fleet: another CA signed them.
    let (cert, key) = (
        read(&a, "certs/agent-r1.pem"),
        read(&a, "certs/agent-r1.key"),
    );
    write(&a, "certs/agent-r1.pem", &read(&b, "certs/agent-r1.pem"));
    write(&a, "certs/agent-r1.key", &read(&b, "certs/agent-r1.key"));
    inconsistent(&a, "not signed by this fleet's CA");
    // Another node's certificate in its place.
    write(&a, "certs/agent-r1.pem", &read(&a, "certs/operator.pem"));
    write(&a, "certs/agent-r1.key", &read(&a, "certs/operator.key"));
    inconsistent(&a, "common name is Some(\"operator\")");
    // A certificate whose key is missing.
    write(&a, "certs/agent-r1.pem", &cert);
    std::fs::remove_file(a.join("certs/agent-r1.key")).expect("rm");
    inconsistent(&a, "certs/agent-r1.key is missing");
    write(&a, "certs/agent-r1.key", &key);
    // The CA's key gone: nothing more can be signed.
    std::fs::rename(a.join("certs/ca.key"), tmp.path().join("ca.key")).expect("mv");
    inconsistent(&a, "its key certs/ca.key is missing");
    std::fs::rename(tmp.path().join("ca.key"), a.join("certs/ca.key")).expect("mv");
    // A client's password that is not the router's.
    let pw = read(&a, "credentials/operator.txt");
    write(&a, "credentials/operator.txt", "operator:something-else\n");
    inconsistent(&a, "not the one in credentials/router.txt");
    write(&a, "credentials/operator.txt", &pw);
    // The router's certificate names other hosts than asked for.
    let e = fleet_init::init(&InitOptions {
        dir: a.clone(),
        router_hosts: names(&["router.lan"]),
        ..InitOptions::default()
    })
    .expect_err("the router certificate names localhost");
    assert!(e.to_string().contains("remove certs/router.pem"), "{e}");
    init(&a, &[], None).expect("whole again");
}

/// The binary: files only (no network), exit codes as documented.
#[test]
fn the_binary_makes_a_fleet_and_exits_2_on_bad_input() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("fleet");
    let console = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_console"))
            .args(args)
            .output()
            .expect("console runs")
    };
    let d = dir.to_str().expect("utf-8 path");
    let ok = console(&["fleet", "init", "--robots", "r1,r2", "--dir", d]);
    let out = String::from_utf8_lossy(&ok.stdout);
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{out} {}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(
        out.contains("created")
            && out.contains("robots r1, r2; operators operator; trainer trainer"),
        "{out}"
    );
    let again = console(&["fleet", "add", "r2", "--dir", d]);
    assert_eq!(again.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&again.stdout).contains("kept"));
    let bad = console(&["fleet", "add", "r 7", "--dir", d]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("robot id"));
    let nothing = console(&["fleet", "add", "--dir", d]);
    assert_eq!(nothing.status.code(), Some(2));
    let none = console(&[
        "fleet",
        "add",
        "r7",
        "--dir",
        tmp.path().join("nope").to_str().expect("utf-8"),
    ]);
    assert_eq!(none.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&none.stderr).contains("no fleet here"));
    std::fs::remove_file(dir.join("certs/agent-r1.key")).expect("rm");
    let broken = console(&["fleet", "init", "--dir", d]);
    assert_eq!(
        broken.status.code(),
        Some(5),
        "{}",
        String::from_utf8_lossy(&broken.stderr)
    );
}
