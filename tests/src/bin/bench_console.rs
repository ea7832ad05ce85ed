//! `bench_console`: the console over the network, at fleet scale. N fake-backend agents (default 50, each
//! publishing state at 50 Hz) and one `ars-router` run as processes on loopback; this process is the console: its
//! real `ZenohLink` (a Zenoh client of the router) feeds the real UI loop (`console::runtime::run`), which draws into a
//! ratatui `TestBackend` at the console's normal frame rate (20 frames/s).
//!
//! Three phases on the same link, in one run: the anchor, streaming alone (the link's subscriptions decoding every
//! state into the app, drawing one frame every 2 s), then the fleet table and the robot detail view (charts) drawn at
//! the frame rate. Each prints frames/s, updates/s, this process's CPU seconds per wall second (getrusage: the console
//! only; the agents and the router are other processes) and resident memory (VmRSS, and the peak VmHWM at the end).
//! Before the link opens, the harness alone (child processes' output readers) is measured too, so it can be told
//! apart.
//!
//! `cargo build --release -p tests --bins && target/release/bench_console [--robots N] [--seconds S] [--fps F]`

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::builder::RangedU64ValueParser;
use clap::Parser;
use ratatui::backend::TestBackend;
use ratatui::Terminal;

use console::app::App;
use console::keymap::Action;
use console::link::messages::Update;
use console::link::zenoh_link::{LinkOptions, ZenohLink};
use console::policy_info::default_spec;
use console::runtime::{self, RunOptions, RunStats};
use tests::agents::{AgentSpec, Fleet};
use tests::cpu::own_cpu_s;
use tests::router::Router;
use tests::topology::Topology;

const WITHIN: Duration = Duration::from_secs(120);
/// The TUI's size: a large terminal, as the render bench (`console/benches/render.rs`) draws.
const WIDTH: u16 = 160;
const HEIGHT: u16 = 50;

#[derive(Parser)]
#[command(
    about = "The console over the network: fake-backend agents through a router into the real UI loop"
)]
struct Args {
    /// Fake-backend agents, 1..=200.
    #[arg(long, default_value_t = 50, value_parser = RangedU64ValueParser::<usize>::new().range(1..=200))]
    robots: usize,
    /// Seconds per phase, in (0, 120].
    #[arg(long, default_value_t = 10.0, value_parser = seconds)]
    seconds: f64,
    /// Target frames per second, in [1, 120].
    #[arg(long, default_value_t = 20.0, value_parser = fps)]
    fps: f64,
}

fn seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if v > 0.0 && v <= 120.0 {
        Ok(v)
    } else {
        Err(format!("must be in (0, 120], got {v}"))
    }
}

fn fps(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if (1.0..=120.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("must be in [1, 120], got {v}"))
    }
}

/// `VmRSS` / `VmHWM` of this process from /proc/self/status, in MiB.
fn status_mib(key: &str) -> f64 {
    let kib = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        });
    kib.map_or(f64::NAN, |k| k / 1024.0)
}

struct Phase {
    name: &'static str,
    stats: RunStats,
    wall: Duration,
    cpu_s: f64,
    rss_mib: f64,
}

impl Phase {
    fn cpu_per_s(&self) -> f64 {
        self.cpu_s / self.wall.as_secs_f64()
    }

    fn print(&self, anchor: Option<&Phase>) {
        let ratio = anchor.map_or(String::new(), |a| {
            format!(
                "  ({:.2}× streaming alone)",
                self.cpu_per_s() / a.cpu_per_s()
            )
        });
        println!(
            "{:<34} {:>6.1} frames/s  {:>7.0} updates/s  CPU {:.3} s/s{ratio}  VmRSS {:.1} MiB",
            self.name,
            self.stats.frames as f64 / self.wall.as_secs_f64(),
            self.stats.updates as f64 / self.wall.as_secs_f64(),
            self.cpu_per_s(),
            self.rss_mib,
        );
    }
}

/// One run of the UI loop on `link` for `seconds` at `fps`, optionally on the first robot's detail view.
async fn phase(
    link: &Arc<ZenohLink>,
    name: &'static str,
    fps: f64,
    detail: Option<&str>,
    seconds: f64,
) -> Result<Phase> {
    let mut terminal = Terminal::new(TestBackend::new(WIDTH, HEIGHT)).context("test backend")?;
    let mut app = App::new(default_spec(), PathBuf::from("pulled-logs"));
    if let Some(robot) = detail {
        // Selected before its stream starts, then its detail view opened: the charts fill as samples arrive.
        app.on_update(
            &Update::Appeared {
                robot: robot.into(),
            },
            Duration::ZERO,
        );
        app.handle(Action::Enter);
    }
    let opts = RunOptions {
        fps,
        keys: false,
        stop_after: Some(Duration::from_secs_f64(seconds)),
    };
    let (w0, c0) = (Instant::now(), own_cpu_s());
    let stats = runtime::run(&mut terminal, link.clone(), &mut app, opts).await?;
    Ok(Phase {
        name,
        stats,
        wall: w0.elapsed(),
        cpu_s: own_cpu_s() - c0,
        rss_mib: status_mib("VmRSS:"),
    })
}

async fn bench(a: &Args) -> Result<()> {
    let router = Router::start().context("router")?;
    let topology = Topology::ViaRouter {
        router: router.endpoint.clone(),
    };
    let ids: Vec<String> = (1..=a.robots).map(|i| format!("b{i:02}")).collect();
    let specs: Vec<AgentSpec> = ids.iter().map(|id| AgentSpec::fake(id)).collect();
    let t = Instant::now();
    let fleet = Fleet::start(topology, &specs).context("agents")?;
    println!(
        "{} fake-backend agents up in {:.1} s (state at 50 Hz each, through one ars-router, all Zenoh clients)",
        a.robots,
        t.elapsed().as_secs_f64()
    );

    // The harness alone: child output readers, no link yet.
    let (w0, c0) = (Instant::now(), own_cpu_s());
    tokio::time::sleep(Duration::from_secs(2)).await;
    println!(
        "{:<34} CPU {:.3} s/s  VmRSS {:.1} MiB",
        "harness alone (no link)",
        (own_cpu_s() - c0) / w0.elapsed().as_secs_f64(),
        status_mib("VmRSS:")
    );

    let mut opts = LinkOptions::new(fleet.net_config(), "bench");
    opts.timeout = Duration::from_secs(10);
    let link = Arc::new(ZenohLink::connect(opts).await.context("console link")?);
    let seen = link.wait_for_robots(a.robots, WITHIN).await;
    if seen < a.robots {
        bail!("the link sees {seen} of {} robots", a.robots);
    }
    // A short warm-up: subscriptions declared, the first samples through.
    phase(&link, "warm-up", 0.5, None, 2.0).await?;

    let anchor = phase(
        &link,
        "streaming alone (frame every 2 s)",
        0.5,
        None,
        a.seconds,
    )
    .await?;
    anchor.print(None);
    let table = phase(&link, "fleet table", a.fps, None, a.seconds).await?;
    table.print(Some(&anchor));
    let detail = phase(
        &link,
        "robot detail (charts)",
        a.fps,
        Some(ids[0].as_str()),
        a.seconds,
    )
    .await?;
    detail.print(Some(&anchor));
    println!(
        "peak VmHWM {:.1} MiB (budget 100 MiB); target ≥ 10 frames/s using less than one core",
        status_mib("VmHWM:")
    );
    link.close().await;
    drop(fleet);
    drop(router);
    Ok(())
}

fn main() -> Result<()> {
    let a = Args::parse();
    // The console binary's own runtime shape: two worker threads.
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("tokio")?;
    println!(
        "bench_console: {} robots × 50 Hz over Zenoh, target {} frames/s, {WIDTH}×{HEIGHT} TestBackend, {} s per phase",
        a.robots, a.fps, a.seconds
    );
    rt.block_on(bench(&a))
}
