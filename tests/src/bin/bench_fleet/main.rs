//! `bench_fleet`: the fleet's network figures, each beside an anchor measured in the same run on the same machine.
//!
//! - state → console latency p50/p99 (agent put time, from the sample's Zenoh timestamp, to the decoded `StateMsg` at a
//!   subscriber here) beside Zenoh's own one-way time in the same window (a plain put → subscriber → put ping-pong
//!   every 20 ms between two sessions of this process through the same router, RTT / 2);
//! - command round trip (`Client::command`, lease held) beside a plain Zenoh get to an echo queryable;
//! - policy push time to 10 agents (client library and `console deploy all`) beside the same bytes sent as plain gets;
//! - log pull MB/s beside `std::fs::copy` and a loopback TCP copy of the same file;
//! - N agents at once (default 50): state latency p50/p99 and CPU per agent, of the router and of this process.
//!
//! Agents use `--backend fake` (no physics), so the figures are the network side's. Everything goes through one
//! `ars-router`, all processes as Zenoh clients with timestamping on (`tests/zenoh/client-via-router.json5`).
//! Usage: `bench_fleet [--many N] [--seconds S]`.

mod anchors;

use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::builder::RangedU64ValueParser;
use clap::Parser;

use agent::protocol::WireCommand;

use anchors::{echo, get_rtt, ms, pingpong, plain_transfer, state_latencies, tcp_copy};
use tests::agents::{AgentSpec, Fleet};
use tests::cpu::{own_cpu_s, process_cpu_s};
use tests::observer::{connect, rid, wait_robots};
use tests::percentiles::Summary;
use tests::policies::tame_policy_bytes;
use tests::router::Router;
use tests::topology::Topology;

const WITHIN: Duration = Duration::from_secs(120);

#[derive(Parser)]
#[command(about = "The fleet's network figures, each beside an anchor measured in the same run")]
struct Args {
    /// N, the agents of the N-agents phase, 1..=200.
    #[arg(long, default_value_t = 50, value_parser = RangedU64ValueParser::<usize>::new().range(1..=200))]
    many: usize,
    /// Seconds the N-agents phase measures, in (0, 120].
    #[arg(long, default_value_t = 10.0, value_parser = seconds)]
    seconds: f64,
}

fn seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if v > 0.0 && v <= 120.0 {
        Ok(v)
    } else {
        Err(format!("must be in (0, 120], got {v}"))
    }
}

fn line(label: &str, s: &Summary) -> String {
    format!(
        "{label}: p50 {:.3} ms  p99 {:.3} ms  (n={})",
        s.p50, s.p99, s.n
    )
}

fn ratio(a: f64, b: f64) -> String {
    if b > 0.0 {
        format!("{:.2}x", a / b)
    } else {
        "n/a".into()
    }
}

async fn small_fleet(router: &Router) -> Result<()> {
    let topology = Topology::ViaRouter {
        router: router.endpoint.clone(),
    };
    let ids: Vec<String> = (1..=10).map(|i| format!("f{i:02}")).collect();
    let mut specs: Vec<AgentSpec> = ids.iter().map(|id| AgentSpec::fake(id)).collect();
    specs[0].record = true;
    let fleet = Fleet::start(topology, &specs).context("10 agents")?;
    let net = fleet.net_config();
    let client = connect(&net, "bench", WITHIN).await?;
    wait_robots(&client, &ids, WITHIN).await?;
    let (_echo, echo_tasks) = echo(&net).await?;

    // State → console latency vs plain put/sub, same run.
    let state_size = {
        let mut s = client.subscribe_state(&rid("f01")?).await?;
        let msg = s.next().await.context("a state")?.context("decodes")?;
        serde_json::to_vec(&msg)?.len()
    };
    // Both in the same window: the anchor sees the same machine load as the state stream.
    let (lat, anchor) = tokio::join!(
        state_latencies(client.session(), 10.0),
        pingpong(client.session(), state_size, 450, Duration::from_millis(20)),
    );
    let (lat, anchor) = (Summary::of(&lat?), Summary::of(&anchor?));
    println!("== state → console (10 agents at 50 Hz, {state_size}-byte messages)");
    println!("{}", line("state latency (put → decoded here)", &lat));
    println!(
        "{}",
        line(
            "zenoh put/sub one-way, same window (ping-pong RTT/2)",
            &anchor
        )
    );
    println!(
        "ratio: p50 {}  p99 {}",
        ratio(lat.p50, anchor.p50),
        ratio(lat.p99, anchor.p99)
    );

    // Command round trip vs plain get.
    let f01 = rid("f01")?;
    client.acquire_lease(&f01, Duration::from_secs(60)).await?;
    let mut cmd = Vec::new();
    for i in 0..320 {
        let t = Instant::now();
        client.command_ok(&f01, WireCommand::Stand).await?;
        if i >= 20 {
            cmd.push(ms(t.elapsed()));
        }
    }
    let cmd = Summary::of(&cmd);
    let get = Summary::of(&get_rtt(client.session(), 200, 300).await?);
    println!("== command round trip (stand, lease held, f01)");
    println!("{}", line("Client::command", &cmd));
    println!("{}", line("zenoh get to an echo queryable (200 B)", &get));
    println!(
        "ratio: p50 {}  p99 {}",
        ratio(cmd.p50, get.p50),
        ratio(cmd.p99, get.p99)
    );
    client.release_lease(&f01).await?;

    // Policy push to 10 agents.
    let policy = tame_policy_bytes(11, 512)?;
    let mb = policy.len() as f64 / 1e6;
    let t = Instant::now();
    for id in &ids {
        let r = rid(id)?;
        client.acquire_lease(&r, Duration::from_secs(60)).await?;
        client
            .deploy_policy(&r, "bench", &policy, |_, _| {})
            .await?;
        client.release_lease(&r).await?;
    }
    let lib = t.elapsed();
    let dir = tempfile::tempdir()?;
    let file = dir.path().join("bench2.arspol");
    std::fs::write(&file, &policy)?;
    let mut console = fleet.console()?;
    console.timeout_s = 10.0;
    let t = Instant::now();
    let run = console.run(&["deploy", "all", &file.display().to_string()])?;
    let cli = t.elapsed();
    if run.code != 0 {
        bail!("console deploy all failed:\n{}", run.describe());
    }
    let plain = plain_transfer(client.session(), &policy, ids.len()).await?;
    println!("== policy push to 10 agents ({mb:.2} MB each)");
    println!(
        "client library, sequential: {:.0} ms total, {:.1} ms per robot, {:.1} MB/s",
        ms(lib),
        ms(lib) / 10.0,
        mb * 10.0 / lib.as_secs_f64()
    );
    println!(
        "console deploy all (process start, discovery, leases included): {:.0} ms",
        ms(cli)
    );
    println!("same bytes as plain zenoh gets: {:.0} ms", ms(plain));
    println!(
        "ratio library / plain: {}  console / plain: {}",
        ratio(ms(lib), ms(plain)),
        ratio(ms(cli), ms(plain))
    );

    // Log pull vs file and TCP copies of the same file.
    let log_dir = fleet.agents[0].log_dir.clone().context("f01 records")?;
    let big = log_dir.join("big.mcap");
    let blob: Vec<u8> = (0..32u32 << 20)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    std::fs::write(&big, &blob)?;
    let mbytes = blob.len() as f64 / 1e6;
    let dest = dir.path().join("pulled.mcap");
    let t = Instant::now();
    let report = client
        .pull_log(&f01, "big.mcap", &dest, |_, _| true)
        .await?;
    let pull = t.elapsed();
    if !report.complete || report.size != blob.len() as u64 {
        bail!("pull incomplete: {report:?}");
    }
    let t = Instant::now();
    std::fs::copy(&big, dir.path().join("copied.mcap"))?;
    let copy = t.elapsed();
    let tcp = tcp_copy(&big, &dir.path().join("tcp.mcap"))?;
    let rate = |d: Duration| mbytes / d.as_secs_f64();
    println!("== log pull ({mbytes:.1} MB)");
    println!(
        "Client::pull_log (chunked, per-chunk and whole-file SHA-256): {:.1} MB/s",
        rate(pull)
    );
    println!(
        "std::fs::copy: {:.1} MB/s;  loopback TCP copy: {:.1} MB/s",
        rate(copy),
        rate(tcp)
    );
    println!(
        "ratio pull / fs::copy: {}  pull / TCP: {}",
        ratio(rate(pull), rate(copy)),
        ratio(rate(pull), rate(tcp))
    );

    for t in echo_tasks {
        t.abort();
    }
    client.close().await?;
    Ok(())
}

async fn many(router: &Router, n: usize, secs: f64) -> Result<()> {
    let topology = Topology::ViaRouter {
        router: router.endpoint.clone(),
    };
    let ids: Vec<String> = (1..=n).map(|i| format!("m{i:03}")).collect();
    let specs: Vec<AgentSpec> = ids.iter().map(|id| AgentSpec::fake(id)).collect();
    let t = Instant::now();
    let fleet = Fleet::start(topology, &specs).with_context(|| format!("{n} agents"))?;
    let client = connect(&fleet.net_config(), "bench", WITHIN).await?;
    wait_robots(&client, &ids, WITHIN).await?;
    let startup = t.elapsed();
    let (_echo, echo_tasks) = echo(&fleet.net_config()).await?;
    let pids: Vec<u32> = fleet.agents.iter().map(|a| a.proc.pid()).collect();
    let router_pid = router.pid().context("router running")?;
    let cpu0: Vec<f64> = pids
        .iter()
        .map(|p| process_cpu_s(*p))
        .collect::<Result<_, _>>()?;
    let r0 = process_cpu_s(router_pid)?;
    let me0 = own_cpu_s();
    let t = Instant::now();
    let rounds = (secs * 40.0) as usize;
    let (lat, anchor) = tokio::join!(
        state_latencies(client.session(), secs),
        pingpong(client.session(), 700, rounds, Duration::from_millis(20)),
    );
    let wall = t.elapsed().as_secs_f64();
    let cpu1: Vec<f64> = pids
        .iter()
        .map(|p| process_cpu_s(*p))
        .collect::<Result<_, _>>()?;
    let r1 = process_cpu_s(router_pid)?;
    let me1 = own_cpu_s();
    let (lat, anchor) = (Summary::of(&lat?), Summary::of(&anchor?));
    let per_agent: Vec<f64> = cpu0
        .iter()
        .zip(&cpu1)
        .map(|(a, b)| (b - a) / wall * 100.0)
        .collect();
    let per = Summary::of(&per_agent);
    let total: f64 = per_agent.iter().sum();
    println!(
        "== {n} agents at once (fake backend, 50 Hz state each); started and discovered in {:.1} s",
        startup.as_secs_f64()
    );
    println!("{}", line("state latency (put → decoded here)", &lat));
    println!(
        "{}",
        line("zenoh put/sub one-way, same window (RTT/2)", &anchor)
    );
    println!(
        "ratio: p50 {}  p99 {}",
        ratio(lat.p50, anchor.p50),
        ratio(lat.p99, anchor.p99)
    );
    println!(
        "CPU (% of one core over {wall:.1} s, ping-pong included): per agent p50 {:.1}  max {:.1}  all agents {:.0};  router {:.1};  this process (subscriber) {:.1}",
        per.p50,
        per.max,
        total,
        (r1 - r0) / wall * 100.0,
        (me1 - me0) / wall * 100.0
    );
    for t in echo_tasks {
        t.abort();
    }
    client.close().await?;
    drop(fleet);
    Ok(())
}

fn main() -> Result<()> {
    let a = Args::parse();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let router = Router::start()?;
    println!(
        "bench_fleet: agents, router and this process on {} CPUs",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    rt.block_on(small_fleet(&router))?;
    rt.block_on(many(&router, a.many, a.seconds))?;
    Ok(())
}
