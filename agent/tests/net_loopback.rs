//! The node and the client library over real Zenoh sessions on loopback TCP (no scouting): commands, leases, bad
//! payloads, state and events, liveliness, policy deploy and log pull with resume.

use std::sync::Arc;
use std::time::Duration;

use agent::client::{Client, ClientError, Presence};
use agent::fake_link::FakeLink;
use agent::link::{EventKind, Mode, RobotLink};
use agent::net_config::NetConfig;
use agent::protocol::{CommandResult, ErrorCode, RefusalCode, RobotId, WireCommand};

mod common;
use common::mcap::{python_read, python_read_foxglove};
use common::net::{self, rid, start_node};

const WIDE: [usize; 5] = [45, 512, 256, 128, 12];

fn r1() -> RobotId {
    rid("r1")
}

fn endpoint() -> String {
    net::endpoint("tcp")
}

fn policy_bytes(seed: u64) -> Vec<u8> {
    net::policy_bytes(&WIDE, seed)
}

async fn client(ep: &str, operator: &str) -> Client {
    let c = Client::connect(&NetConfig::loopback(&[], &[ep]), operator)
        .await
        .expect("client connects");
    for _ in 0..100 {
        if c.robots().await.is_ok_and(|r| r.contains(&r1())) {
            return c;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("robot r1 never appeared to {operator}");
}

async fn next(w: &mut agent::client::RobotWatch) -> Option<Presence> {
    tokio::time::timeout(Duration::from_secs(5), w.next())
        .await
        .ok()
        .flatten()
}

fn refused_code(r: Result<CommandResult, ClientError>) -> RefusalCode {
    match r {
        Err(ClientError::Refused { code, .. }) => code,
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_round_trip_with_acks_refusals_and_error_replies() {
    let ep = endpoint();
    let link = Arc::new(FakeLink::new("p0"));
    let node = start_node("r1", NetConfig::loopback(&[&ep], &[]), link.clone(), |_| {}).await;
    let ann = client(&ep, "ann").await;
    let robot = r1();
    assert_eq!(
        refused_code(ann.command_ok(&robot, WireCommand::Recover).await),
        RefusalCode::LeaseRequired
    );
    ann.acquire_lease(&robot, Duration::from_secs(5))
        .await
        .expect("lease");
    match ann.command_ok(&robot, WireCommand::Recover).await {
        Ok(CommandResult::Ack { mode, .. }) => assert_eq!(mode, Mode::Recover),
        other => panic!("no ack: {other:?}"),
    }
    assert_eq!(link.snapshot().mode, Mode::Recover);
    // Payloads the node cannot decode get error replies and counters, and the node keeps serving.
    let key = robot.cmd_key();
    for (payload, want) in [
        (b"{{{".to_vec(), ErrorCode::Malformed),
        (
            br#"{"v":2,"seq":1,"expires_at_ms":1,"operator":"a","command":{"kind":"estop"}}"#
                .to_vec(),
            ErrorCode::UnknownVersion,
        ),
        (vec![b'x'; 100_000], ErrorCode::Oversized),
    ] {
        match ann.request_raw(&key, payload).await {
            Err(ClientError::Remote(e)) => assert_eq!(e.code, want),
            other => panic!("expected an error reply, got {other:?}"),
        }
    }
    let c = node.counters();
    assert_eq!((c.malformed, c.unknown_version, c.oversized), (1, 1, 1));
    assert_eq!((c.acked, c.refused), (2, 1));
    assert!(ann.command_ok(&robot, WireCommand::Stand).await.is_ok());
    ann.close().await.expect("close");
    node.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lease_conflict_take_over_event_and_estop_from_anyone() {
    let ep = endpoint();
    let link = Arc::new(FakeLink::new("p0"));
    let node = start_node("r1", NetConfig::loopback(&[&ep], &[]), link.clone(), |_| {}).await;
    let (ann, bob) = (client(&ep, "ann").await, client(&ep, "bob").await);
    let robot = r1();
    let mut events = ann.subscribe_events(&robot).await.expect("subscribe");
    ann.acquire_lease(&robot, Duration::from_secs(5))
        .await
        .expect("lease");
    match bob.acquire_lease(&robot, Duration::from_secs(5)).await {
        Err(ClientError::Refused {
            code: RefusalCode::LeaseHeld,
            reason,
        }) => assert!(reason.contains("ann")),
        other => panic!("expected lease_held, got {other:?}"),
    }
    // E-stop needs no lease.
    assert!(bob.command_ok(&robot, WireCommand::Estop).await.is_ok());
    assert_eq!(link.snapshot().mode, Mode::Estop);
    bob.take_over_lease(&robot, Duration::from_secs(5))
        .await
        .expect("take over");
    assert_eq!(
        refused_code(ann.command_ok(&robot, WireCommand::Rearm).await),
        RefusalCode::LeaseHeld
    );
    assert!(bob.command_ok(&robot, WireCommand::Rearm).await.is_ok());
    let mut seen = Vec::new();
    let wait = tokio::time::timeout(Duration::from_secs(5), async {
        while let Some(Ok(e)) = events.next().await {
            seen.push(e.event.clone());
            if matches!(e.event, EventKind::LeaseTakenOver { .. }) {
                break;
            }
        }
    });
    wait.await.expect("take-over event within 5 s");
    assert!(seen.contains(&EventKind::LeaseTakenOver {
        from: "ann".into(),
        to: "bob".into()
    }));
    assert!(seen.iter().any(|e| matches!(
        e,
        EventKind::ModeChanged {
            to: Mode::Estop,
            ..
        }
    )));
    node.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn discovery_that_cannot_ask_is_an_error_not_an_empty_fleet() {
    let ep = endpoint();
    let c = Client::connect(&NetConfig::loopback(&[&ep], &[]), "asker")
        .await
        .expect("client");
    let nobody = c.discover_robots(Duration::from_millis(300), &[]).await;
    assert!(
        nobody.is_ok_and(|ids| ids.is_empty()),
        "an open session answers: nobody"
    );
    c.session().close().await.expect("close the session");
    let r = c.discover_robots(Duration::from_millis(300), &[]).await;
    assert!(r.is_err(), "a closed session cannot ask, got {r:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn state_is_published_and_liveliness_tracks_the_robot() {
    let ep = endpoint();
    // The client listens and the node connects, so the client outlives the node.
    let watcher = Client::connect(&NetConfig::loopback(&[&ep], &[]), "watch")
        .await
        .expect("client");
    let mut watch = watcher.watch_robots().await.expect("watch");
    let link = Arc::new(FakeLink::new("p0"));
    let node = start_node("r1", NetConfig::loopback(&[], &[&ep]), link, |_| {}).await;
    assert_eq!(next(&mut watch).await, Some(Presence::Appeared(r1())));
    let mut state = watcher.subscribe_state(&r1()).await.expect("subscribe");
    let a = tokio::time::timeout(Duration::from_secs(5), state.next())
        .await
        .expect("state")
        .expect("open")
        .expect("decodes");
    let b = tokio::time::timeout(Duration::from_secs(5), state.next())
        .await
        .expect("state")
        .expect("open")
        .expect("decodes");
    assert_eq!(
        (a.robot.as_str(), a.policy_id.as_str(), a.v),
        ("r1", "p0", 1)
    );
    assert!(b.seq > a.seq && b.state.tick >= a.state.tick);
    node.close().await.expect("close");
    assert_eq!(next(&mut watch).await, Some(Presence::Gone(r1())));
    watcher.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_policy_deploys_in_chunks_a_bad_one_is_refused_and_rollback_works() {
    let ep = endpoint();
    let link = Arc::new(FakeLink::new("p0"));
    let node = start_node("r1", NetConfig::loopback(&[&ep], &[]), link.clone(), |_| {}).await;
    let ann = client(&ep, "ann").await;
    let robot = r1();
    let good = policy_bytes(3);
    assert!(
        good.len() > 2 * agent::protocol::MAX_CHUNK_BYTES,
        "{} bytes is not a multi-chunk file",
        good.len()
    );
    // Without the lease the upload does not even start.
    match ann.deploy_policy(&robot, "p1", &good, |_, _| {}).await {
        Err(ClientError::Refused {
            code: RefusalCode::LeaseRequired,
            ..
        }) => {}
        other => panic!("expected lease_required, got {other:?}"),
    }
    ann.acquire_lease(&robot, Duration::from_secs(10))
        .await
        .expect("lease");
    let mut progress = Vec::new();
    let staged = ann
        .deploy_policy(&robot, "p1", &good, |s, t| progress.push((s, t)))
        .await
        .expect("deployed");
    assert_eq!(
        (staged.policy_id.as_str(), staged.previous.as_str()),
        ("p1", "p0")
    );
    assert!(progress.len() >= 3, "{progress:?}");
    assert_eq!(
        progress.last(),
        Some(&(good.len() as u64, good.len() as u64))
    );
    assert_eq!(link.policy_id(), "p1");
    let mut bad = policy_bytes(4);
    let n = bad.len();
    bad[n - 1] ^= 0xff; // breaks the file's own SHA-256 trailer; the transfer itself is intact
    match ann.deploy_policy(&robot, "p2", &bad, |_, _| {}).await {
        Err(ClientError::Refused {
            code: RefusalCode::BadPolicy,
            ..
        }) => {}
        other => panic!("expected bad_policy, got {other:?}"),
    }
    assert_eq!(link.policy_id(), "p1");
    assert_eq!(ann.rollback_policy(&robot).await.expect("rollback").0, "p0");
    assert_eq!(link.policy_id(), "p0");
    node.close().await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_log_is_pulled_byte_exact_with_a_resume_in_the_middle() {
    let ep = endpoint();
    let logs = tempfile::tempdir().expect("tempdir");
    let blob: Vec<u8> = (0..700_000u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    std::fs::write(logs.path().join("r1-1.mcap"), &blob).expect("write log");
    let net = NetConfig::loopback(&[&ep], &[]);
    let log_dir = logs.path().to_path_buf();
    let node = start_node("r1", net, Arc::new(FakeLink::new("p0")), |c| {
        c.log_dir = Some(log_dir)
    })
    .await;
    let ann = client(&ep, "ann").await;
    let robot = r1();
    let files = ann.list_logs(&robot).await.expect("list");
    let old = files
        .iter()
        .find(|f| f.name == "r1-1.mcap")
        .expect("listed");
    assert_eq!((old.size, old.active), (blob.len() as u64, false));
    assert!(
        files.iter().any(|f| f.active),
        "the recorder's own file is listed as active: {files:?}"
    );
    let out = tempfile::tempdir().expect("tempdir");
    let dest = out.path().join("pulled.mcap");
    let first = ann
        .pull_log(&robot, "r1-1.mcap", &dest, |_, _| false)
        .await
        .expect("first chunk");
    assert!(!first.complete && first.size > 0 && first.size < blob.len() as u64);
    let rest = ann
        .pull_log(&robot, "r1-1.mcap", &dest, |_, _| true)
        .await
        .expect("resumed pull");
    assert_eq!(
        (rest.resumed_from, rest.size, rest.complete),
        (first.size, blob.len() as u64, true)
    );
    assert_eq!(std::fs::read(&dest).expect("read"), blob);
    // A wrong local prefix is caught by the whole-file checksum.
    let bent = out.path().join("bent.mcap");
    std::fs::write(&bent, [blob[0] ^ 1]).expect("write");
    assert!(matches!(
        ann.pull_log(&robot, "r1-1.mcap", &bent, |_, _| true).await,
        Err(ClientError::Checksum(_))
    ));
    match ann
        .pull_log(&robot, "../etc.mcap", &dest, |_, _| true)
        .await
    {
        Err(ClientError::Refused {
            code: RefusalCode::InvalidArgument,
            ..
        }) => {}
        other => panic!("expected invalid_argument, got {other:?}"),
    }
    node.close().await.expect("close");
}

/// A log in the MCAP format cut after `whole` flushed chunks of 10 messages, in the middle of the next.
fn cut_log(whole: usize) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .create(std::io::Cursor::new(Vec::new()))
        .expect("writer");
    let schema = w
        .add_schema("ars.StateMsg", "jsonschema", b"{}")
        .expect("schema");
    let ch = w
        .add_channel(schema, "ars/robot/r1/state", "json", &Default::default())
        .expect("channel");
    for i in 0..10 * (whole as u64 + 1) {
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: i,
            publish_time: i,
        };
        w.write_to_known_channel(&header, format!("{{\"seq\":{i}}}").as_bytes())
            .expect("message");
        if i % 10 == 9 {
            w.flush().expect("flush");
        }
    }
    w.finish().expect("finish");
    let bytes = w.into_inner().into_inner();
    // The last chunk starts after the first `whole`; cut where the data section ends, inside that chunk.
    let stream: Vec<_> = mcap::read::LinearReader::new(&bytes)
        .expect("reads")
        .map(|r| r.expect("record"))
        .collect();
    let chunk_ends: Vec<usize> = {
        let mut at = 8usize;
        let mut ends = Vec::new();
        for r in &stream {
            let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().expect("8 bytes"));
            at += 9 + len as usize;
            if matches!(r, mcap::records::Record::Chunk { .. }) {
                ends.push(at);
            }
        }
        ends
    };
    bytes[..chunk_ends[whole] - 20].to_vec()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unfinished_log_is_recovered_at_start_and_the_active_one_pulls_as_a_finished_mcap() {
    let ep = endpoint();
    let logs = tempfile::tempdir().expect("tempdir");
    let cut = logs.path().join("r1-1.mcap");
    std::fs::write(&cut, cut_log(2)).expect("write the cut log");
    assert!(
        python_read(&cut).is_err(),
        "make_reader opens a log cut mid-chunk"
    );
    let net = NetConfig::loopback(&[&ep], &[]);
    let log_dir = logs.path().to_path_buf();
    let description = Arc::new(sim::Robot::aidin8().expect("aidin8"));
    let with_description = description.clone();
    let node = start_node("r1", net, Arc::new(FakeLink::new("p0")), move |c| {
        c.log_dir = Some(log_dir);
        c.description = Some(with_description);
    })
    .await;
    // Recovered before recording started: the two flushed chunks' 20 messages, readable by the standard reader.
    let read = python_read(&cut).expect("make_reader opens the recovered log");
    assert_eq!(read["messages"], 20);
    assert_eq!(read["summary_messages"], 20);

    // The file being recorded, pulled while it grows: a finished MCAP up to its last flushed chunk.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let ann = client(&ep, "ann").await;
    let robot = r1();
    let files = ann.list_logs(&robot).await.expect("list");
    let active = files.iter().find(|f| f.active).expect("an active log");
    let out = tempfile::tempdir().expect("tempdir");
    let dest = out.path().join("active.mcap");
    let pulled = ann
        .pull_log(&robot, &active.name, &dest, |_, _| true)
        .await
        .expect("pull of the active log");
    assert!(pulled.complete);
    let read = python_read(&dest).expect("make_reader opens the pulled active log");
    assert!(
        read["messages"].as_u64().unwrap_or(0) > 10,
        "state recorded for 1.5 s: {read}"
    );
    assert!(read["topics"]
        .as_array()
        .is_some_and(|t| t.iter().any(|t| t == "ars/robot/r1/state")));

    // Foxglove draws it: every message decodes with Foxglove's published schemas; a transform for every link of
    // one tree under `world`, at the state rate; the scene draws every link that has a shape, in the link's frame.
    let fx = python_read_foxglove(&dest).expect("every message decodes");
    let states = fx["ars/robot/r1/state"]["messages"].as_u64().unwrap_or(0);
    let tf = &fx["ars/robot/r1/tf"];
    // The pulled copy of the active file can end between a state sample and its transforms: one apart at most.
    let near = |n: &serde_json::Value| {
        n.as_u64()
            .is_some_and(|n| n.abs_diff(states) <= 1 && n > 10)
    };
    assert!(near(&tf["messages"]), "{fx}");
    let frames = tf["frames"].as_object().expect("frames");
    let kin = sim::Kinematics::new(&description);
    assert_eq!(frames.len(), kin.len());
    let roots: Vec<_> = frames.iter().filter(|(_, p)| *p == "world").collect();
    assert_eq!(roots.len(), 1, "{frames:?}");
    assert!(frames
        .values()
        .all(|p| p == "world" || frames.contains_key(p.as_str().unwrap_or(""))));
    let scene = &fx["ars/robot/r1/scene"];
    assert_eq!(scene["messages"], 1, "the scene once per file: {fx}");
    let drawn = (0..kin.len())
        .filter(|&l| !description.link_shapes(l).is_empty())
        .count();
    assert_eq!(scene["entities"].as_array().map(Vec::len), Some(drawn));
    assert!(scene["frames"].as_array().is_some_and(|f| f
        .iter()
        .all(|f| frames.contains_key(f.as_str().unwrap_or("")))));
    assert!(near(&fx["ars/robot/r1/contacts"]["messages"]), "{fx}");
    node.close().await.expect("close");
}
