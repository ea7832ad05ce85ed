//! Faults across processes: the router killed and restarted under running agents, an agent killed with SIGKILL, a
//! network partition (network namespaces, where the machine allows it), and many agents at once. Corrupt and truncated
//! policy uploads are in `bad_uploads.rs`.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use tests::agents::{Agent, AgentSpec, Fleet};
use tests::bins::binaries;
use tests::console_cli::{online_ids, row, Console};
use tests::mcap_read::{mcap_files, read_log, LogContents};
use tests::netns::Netns;
use tests::observer::{connect, next_state};
use tests::policies::write_policy;
use tests::ports::{free_port, tcp};
use tests::router::Router;
use tests::topology::Topology;

const WITHIN: Duration = Duration::from_secs(60);
/// PD ticks per second of the simulated robot.
const TICK_HZ: f64 = 400.0;

fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

fn strings(ids: &[&str]) -> Vec<String> {
    ids.iter().map(|s| s.to_string()).collect()
}

/// The newest log of an agent, read as far as it is flushed.
fn newest_log(agent: &Agent) -> LogContents {
    let dir = agent.log_dir.as_deref().expect("the agent records");
    let files = mcap_files(dir).expect("log dir");
    let last = files
        .last()
        .unwrap_or_else(|| panic!("no MCAP file in {}", dir.display()));
    read_log(last).expect("readable MCAP")
}

/// The recorded states of `agent` between two Unix-ns instants: there are plenty, and the control loop advanced.
fn assert_controlled(agent: &Agent, from_ns: u64, to_ns: u64) {
    let log = newest_log(agent);
    let during: Vec<_> = log
        .states
        .iter()
        .filter(|s| (from_ns..to_ns).contains(&s.log_time_ns))
        .collect();
    let secs = (to_ns - from_ns) as f64 * 1e-9;
    // 50 Hz state, 400 Hz ticks; a quarter of each allows for a loaded machine.
    assert!(
        during.len() as f64 >= 50.0 * secs * 0.25,
        "{} only has {} states in {secs:.1} s",
        agent.spec.id,
        during.len()
    );
    assert!(during
        .windows(2)
        .all(|w| w[1].tick >= w[0].tick && w[1].seq > w[0].seq));
    let span = during.last().map_or(0, |s| s.tick) - during.first().map_or(0, |s| s.tick);
    assert!(
        span as f64 >= TICK_HZ * secs * 0.25,
        "{}: ticks advanced {span} in {secs:.1} s",
        agent.spec.id
    );
}

#[test]
fn agents_keep_controlling_while_the_router_is_down_and_reconnect_when_it_returns() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let p0 = write_policy(scratch.path(), "p0", 1, 64).expect("policy");
    let mut router = Router::start().expect("router");
    let topology = Topology::ViaRouter {
        router: router.endpoint.clone(),
    };
    let specs = [
        AgentSpec::sim("r1").with_policy(&p0),
        AgentSpec::sim("r2").with_policy(&p0),
    ];
    let fleet = Fleet::start(topology, &specs).expect("agents start");
    let console = fleet.console().expect("console");
    let both = strings(&["r1", "r2"]);
    console
        .fleet_until("r1 and r2", WITHIN, |rows| online_ids(rows) == both)
        .expect("fleet online");
    let rt = tokio::runtime::Runtime::new().expect("tokio");
    let obs = rt
        .block_on(connect(&fleet.net_config(), "obs", WITHIN))
        .expect("observer");
    let before = rt
        .block_on(next_state(&obs, "r1", WITHIN))
        .expect("a state before the outage");

    router.kill9().expect("router killed");
    let down_at = unix_ns();
    let t_down = Instant::now();
    // Nobody can join the network now: the console says so (exit 4, unreachable).
    let mut quick = console.clone();
    quick.timeout_s = 1.0;
    quick
        .run(&["fleet", "--json"])
        .expect("runs")
        .expect_code(4);
    std::thread::sleep(Duration::from_secs(3).saturating_sub(t_down.elapsed()));
    let up_at = unix_ns();
    router.restart().expect("router restarts on the same port");

    // Everyone reconnects by themselves: the console sees both again, the observer gets states again.
    console
        .fleet_until("r1 and r2 back", WITHIN, |rows| online_ids(rows) == both)
        .unwrap_or_else(|e| panic!("{e}\n{}\n{}", fleet.output(), router.output()));
    let after = rt
        .block_on(next_state(&obs, "r1", WITHIN))
        .expect("states after the outage");
    let gap_ticks = after.state.tick - before.state.tick;
    assert!(
        gap_ticks as f64 >= TICK_HZ * 3.0 * 0.25,
        "the loop advanced only {gap_ticks} ticks across a 3 s outage"
    );
    // While the router was gone both agents kept controlling (their MCAP logs, flushed every 0.5 s).
    std::thread::sleep(Duration::from_millis(1200));
    for a in &fleet.agents {
        assert_controlled(a, down_at + 200_000_000, up_at);
    }
    rt.block_on(async { obs.close().await.ok() });
}

#[test]
fn a_killed_agent_leaves_a_readable_log_and_the_console_marks_it_gone() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let p0 = write_policy(scratch.path(), "p0", 1, 64).expect("policy");
    let router = Router::start().expect("router");
    let topology = Topology::ViaRouter {
        router: router.endpoint.clone(),
    };
    let specs = [
        AgentSpec::sim("r1").with_policy(&p0),
        AgentSpec::sim("r2").with_policy(&p0),
    ];
    let mut fleet = Fleet::start(topology, &specs).expect("agents start");
    let console = fleet.console().expect("console");
    console
        .fleet_until("r1 and r2", WITHIN, |rows| {
            online_ids(rows) == strings(&["r1", "r2"])
        })
        .expect("fleet online");
    let mut watch = console.spawn(&["watch", "r2"]).expect("watch starts");
    watch
        .wait_for_output("r2 mode=", WITHIN)
        .expect("watch streams r2");
    // Let the recorder flush a few times.
    std::thread::sleep(Duration::from_millis(1500));

    let r2 = fleet.agent("r2").expect("r2");
    let status = r2.proc.kill9().expect("kill -9");
    let killed_at = unix_ns();
    assert!(status.code().is_none(), "killed by a signal: {status}");

    // The watching console sees it leave (exit 4), a fresh `console fleet` no longer lists it.
    let code = watch
        .wait(Duration::from_secs(30))
        .expect("watch ends")
        .code();
    assert_eq!(code, Some(4), "{}", watch.output());
    assert!(
        watch.stderr_text().contains("left the network"),
        "{}",
        watch.output()
    );
    let rows = console
        .fleet_until("only r1", WITHIN, |rows| {
            online_ids(rows) == strings(&["r1"])
        })
        .expect("r2 gone");
    assert!(row(&rows, "r2").is_none(), "{rows:?}");

    // Its log reads back to within about a second of the kill (flushed every 0.5 s), in order.
    let r2 = fleet.agent("r2").expect("r2");
    let log = newest_log(r2);
    assert!(log.states.len() >= 50, "only {} states", log.states.len());
    assert!(log
        .states
        .windows(2)
        .all(|w| w[1].seq > w[0].seq && w[1].tick >= w[0].tick));
    let last = log.states.last().map_or(0, |s| s.log_time_ns);
    let lag_s = killed_at.saturating_sub(last) as f64 * 1e-9;
    assert!(lag_s < 2.0, "the log ends {lag_s:.2} s before the kill");
    assert!(log.states.iter().all(|s| s.policy_id == "p0"));
}

#[test]
fn a_partitioned_agent_keeps_controlling_and_rejoins_when_the_link_heals() {
    let ns = match Netns::create() {
        Ok(ns) => ns,
        Err(reason) => {
            eprintln!("SKIPPED a_partitioned_agent_keeps_controlling_and_rejoins_when_the_link_heals: {reason}");
            return;
        }
    };
    let scratch = tempfile::tempdir().expect("tempdir");
    let p0 = write_policy(scratch.path(), "p0", 1, 64).expect("policy");
    let port = free_port().expect("port");
    let outside = format!("tcp/{}:{port}", ns.host_ip);
    let router =
        Router::start_on(vec![tcp(free_port().expect("port")), outside.clone()]).expect("router");
    let mut spec = AgentSpec::sim("r1").with_policy(&p0);
    spec.prefix = ns.exec_prefix();
    let mut agent = Agent::spawn(
        &spec,
        &Topology::ViaRouter { router: outside },
        &[],
        scratch.path(),
    )
    .expect("agent spawns in the namespace");
    agent.wait_up().expect("agent up");
    let bins = binaries().expect("binaries");
    let console = Console::new(
        &bins.console,
        Topology::ViaRouter {
            router: router.endpoint.clone(),
        }
        .console_args(&[]),
    );
    let r1 = strings(&["r1"]);
    console
        .fleet_until("r1", WITHIN, |rows| online_ids(rows) == r1)
        .unwrap_or_else(|e| panic!("{e}\n{}", agent.proc.output()));

    ns.partition().expect("partition");
    let cut_at = unix_ns();
    // The router drops it when its Zenoh lease (10 s by default) runs out.
    console
        .fleet_until("r1 gone", WITHIN, |rows| online_ids(rows).is_empty())
        .expect("the console stops listing r1");
    let healed_at = unix_ns();
    ns.heal().expect("heal");
    console
        .fleet_until("r1 back", WITHIN, |rows| online_ids(rows) == r1)
        .unwrap_or_else(|e| panic!("{e}\n{}", agent.proc.output()));
    std::thread::sleep(Duration::from_millis(1200));
    assert_controlled(&agent, cut_at + 200_000_000, healed_at);
}

/// Fifty agents (fake backend: no physics, so the machine's CPU is spent on the network side) through one router
/// (about 10 s on 2 cores). `bench_fleet` measures their state latency and CPU.
#[test]
fn fifty_agents_at_once_all_show_up_and_answer() {
    let router = Router::start().expect("router");
    let topology = Topology::ViaRouter {
        router: router.endpoint.clone(),
    };
    let ids: Vec<String> = (1..=50).map(|i| format!("f{i:02}")).collect();
    let specs: Vec<AgentSpec> = ids.iter().map(|id| AgentSpec::fake(id)).collect();
    let fleet = Fleet::start(topology, &specs).expect("50 agents start");
    let mut console = fleet.console().expect("console");
    console.timeout_s = 10.0;
    let rows = console
        .fleet_until("all 50", Duration::from_secs(120), |rows| {
            online_ids(rows) == ids
        })
        .expect("all online");
    assert_eq!(rows.len(), 50);
    for id in ["f01", "f25", "f50"] {
        console
            .run(&["cmd", id, "stand"])
            .expect("runs")
            .expect_code(0);
    }
}
