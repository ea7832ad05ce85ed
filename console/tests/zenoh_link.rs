//! `ZenohLink` against a real in-process agent (the agent binary's Runtime on a wall-clock SimBackend plus a
//! Node, on loopback TCP): command acks, refusals with their reason, liveliness and state, a verified log pull,
//! and `console demo --headless` run as a function.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use agent::net_config::NetConfig;
use agent::node::{Node, NodeConfig};
use agent::protocol::RobotId;
use agent::robot::{Clock, SimBackend, SimBackendConfig};
use agent::runtime::{Runtime, RuntimeConfig};
use tokio::sync::mpsc;

use console::demo::{headless, DemoOptions};
use console::link::messages::{Mode, OperatorCommand, Reply, Update};
use console::link::source::{FleetLink, LinkError};
use console::link::zenoh_link::{LinkOptions, ZenohLink};
use console::policy_info::default_spec;

fn endpoint() -> String {
    agent::loopback::free_endpoint().expect("a free port")
}

struct Agent {
    node: Node,
    runtime: Runtime,
}

/// Robot `r1` without a policy, recording into `log_dir` if given.
async fn start_agent(ep: &str, log_dir: Option<&Path>) -> Agent {
    let model = Arc::new(sim::Robot::aidin8().expect("shipped robot"));
    let backend = SimBackend::new(
        model,
        SimBackendConfig {
            clock: Clock::Wall,
            ..SimBackendConfig::default()
        },
    )
    .expect("sim backend");
    let (runtime, handle) =
        Runtime::spawn(Box::new(backend), None, RuntimeConfig::default()).expect("runtime");
    let robot = RobotId::new("r1".to_string()).expect("valid id");
    let mut cfg = NodeConfig::new(robot, default_spec(), NetConfig::loopback(&[ep], &[]));
    cfg.log_dir = log_dir.map(Path::to_path_buf);
    let node = Node::start(cfg, Arc::new(handle)).await.expect("node");
    Agent { node, runtime }
}

async fn connect(ep: &str) -> ZenohLink {
    let mut opts = LinkOptions::new(NetConfig::loopback(&[], &[ep]), "tester");
    opts.timeout = Duration::from_secs(2);
    let link = ZenohLink::connect(opts).await.expect("link");
    assert_eq!(link.wait_for_robots(1, Duration::from_secs(5)).await, 1);
    link
}

async fn stop(link: ZenohLink, agent: Agent) {
    link.close().await;
    agent.node.close().await.expect("node closes");
    agent.runtime.shutdown().expect("control thread stops");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_are_acked_or_refused_with_the_robots_reason() {
    let ep = endpoint();
    let agent = start_agent(&ep, None).await;
    let link = connect(&ep).await;
    let mut updates = link.updates();

    // The lease is taken on first use: stand needs it and is acked.
    let stand = link.send("r1", OperatorCommand::Stand).await;
    assert!(matches!(stand, Ok(Reply::Ack)), "{stand:?}");
    // No policy loaded: the runtime refuses recover and says why.
    match link.send("r1", OperatorCommand::Recover).await {
        Ok(Reply::Refused(why)) => assert!(why.contains("policy"), "reason: {why}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
    // Disturbances map onto the sim's wire type and are applied.
    let push = OperatorCommand::Disturb(console::link::messages::Disturbance::Push {
        delta_v: [0.2, 0.0, 0.0],
    });
    assert!(matches!(link.send("r1", push).await, Ok(Reply::Ack)));
    assert!(matches!(
        link.send("ghost", OperatorCommand::Damp).await,
        Err(LinkError::UnknownRobot(_))
    ));

    // Liveliness, then state samples showing the new mode and our lease.
    let mut appeared = false;
    let mut seen_stand = false;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(5);
    while !(appeared && seen_stand) {
        match tokio::time::timeout_at(deadline, updates.recv()).await {
            Ok(Some(Update::Appeared { robot })) => appeared |= robot == "r1",
            Ok(Some(Update::State(s))) if s.mode == Mode::Stand => {
                assert_eq!(s.robot, "r1");
                assert_eq!(s.lease_holder.as_deref(), Some("tester"));
                assert!(s.tau_limit[0] > 0.0);
                seen_stand = true;
            }
            Ok(Some(_)) => {}
            other => panic!("stream ended or timed out: {other:?} (appeared {appeared})"),
        }
    }
    drop(updates);
    stop(link, agent).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recorded_log_is_listed_pulled_and_verified() {
    let logs = tempfile::tempdir().expect("temp dir");
    let dest = tempfile::tempdir().expect("temp dir");
    let ep = endpoint();
    let agent = start_agent(&ep, Some(logs.path())).await;
    let link = connect(&ep).await;

    // The recorder flushes at least once a second; wait for bytes on disk.
    let mut entry = None;
    for _ in 0..50 {
        let list = link.logs_list("r1").await.expect("log list");
        if let Some(e) = list.into_iter().find(|e| e.bytes > 0) {
            entry = Some(e);
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let entry = entry.expect("a recorded log with data");
    assert_eq!(entry.sha256.len(), 64);

    let (tx, mut rx) = mpsc::channel(256);
    let pulled = link
        .logs_pull("r1", &entry.name, dest.path(), tx)
        .await
        .expect("pull");
    let bytes = std::fs::read(&pulled.path).expect("pulled file");
    assert_eq!(bytes.len() as u64, pulled.bytes);
    let sum = agent::protocol::transfer::sha256_hex(&bytes);
    assert_eq!(sum, pulled.sha256);
    assert!(pulled.path.starts_with(dest.path()));
    let mut last = None;
    while let Ok(p) = rx.try_recv() {
        last = Some(p);
    }
    let last = last.expect("progress reported");
    assert_eq!(last.done, last.total);

    let missing = link
        .logs_pull("r1", "nope.mcap", dest.path(), mpsc::channel(4).0)
        .await;
    assert!(
        matches!(missing, Err(LinkError::NoSuchLog { .. })),
        "{missing:?}"
    );
    stop(link, agent).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn headless_demo_reports_two_robots_online() {
    let opts = DemoOptions {
        robots: 2,
        ..DemoOptions::default()
    };
    let mut out = Vec::new();
    let summary = headless(&opts, 2.0, &mut out).await.expect("demo runs");
    let text = String::from_utf8_lossy(&out);
    assert_eq!(summary.robots, 2);
    assert_eq!(summary.online, 2, "{text}");
    assert!(summary.samples.iter().all(|(_, n)| *n > 10), "{text}");
    assert!(text.contains("online: 2 of 2"), "{text}");
}

/// A published robot runs in the demo with its own shipped policy (`policies/a1/`); a robot with none of its own
/// gets no policy rather than the default robot's.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn headless_demo_runs_another_robot_without_a_foreign_policy() {
    for (robot, own) in [("a1", true), ("anymal_b", false)] {
        let opts = DemoOptions {
            robots: 1,
            robot: sim::Robot::shipped_dir().join(format!("{robot}.toml")),
            ..DemoOptions::default()
        };
        let mut out = Vec::new();
        let summary = headless(&opts, 2.0, &mut out).await.expect("demo runs");
        let text = String::from_utf8_lossy(&out);
        assert_eq!(summary.online, 1, "{robot}: {text}");
        match &summary.policy {
            Some(p) => {
                assert!(own, "{robot} ran {}", p.path.display());
                assert!(
                    p.path.ends_with(format!("policies/{robot}/ars.arspol")),
                    "{}",
                    p.path.display()
                );
            }
            None => assert!(!own, "{robot}: {text}"),
        }
    }
}
