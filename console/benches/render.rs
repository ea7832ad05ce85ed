//! Render benchmark: N fixture robots streaming at R Hz into the real UI loop, drawn to a ratatui TestBackend.
//! Prints frames/s, CPU time per wall second (getrusage; 1.0 = one core) and resident memory (VmRSS), for an
//! anchor phase (streaming into the app, no drawing) and for the fleet and detail views at the target frame
//! rate, plus the cost of one draw measured back to back.
//!
//! `cargo bench -p console --bench render -- --robots 50 --rate 50 --fps 20 --seconds 10`

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::builder::RangedU64ValueParser;
use clap::Parser;
use console::app::App;
use console::keymap::Action;
use console::link::fixture::FixtureFleet;
use console::link::fixture_link::FixtureLink;
use console::policy_info::default_spec;
use console::runtime::{self, RunOptions, RunStats};
use console::views;
use ratatui::backend::TestBackend;
use ratatui::Terminal;

#[derive(Parser)]
#[command(
    about = "Render benchmark: fixture robots streaming into the real UI loop, drawn to a TestBackend"
)]
struct Args {
    /// Fixture robots.
    #[arg(long, default_value_t = 50, value_parser = RangedU64ValueParser::<usize>::new().range(1..))]
    robots: usize,
    /// State samples per robot per second.
    #[arg(long, default_value_t = 50.0, value_parser = positive)]
    rate: f64,
    /// Target frames per second.
    #[arg(long, default_value_t = 20.0, value_parser = positive)]
    fps: f64,
    /// Seconds per phase.
    #[arg(long, default_value_t = 10.0, value_parser = positive)]
    seconds: f64,
    /// TestBackend columns.
    #[arg(long, default_value_t = 160, value_parser = clap::value_parser!(u16).range(1..))]
    width: u16,
    /// TestBackend rows.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u16).range(1..))]
    height: u16,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

/// A finite number above zero.
fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a number above 0, got {v}"))
    }
}

/// User + system CPU time of the whole process.
fn cpu_time() -> Duration {
    // SAFETY: getrusage only writes into the struct we pass; a zeroed rusage is a valid value.
    let mut r: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: RUSAGE_SELF with a valid pointer to an owned rusage.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut r) };
    if rc != 0 {
        return Duration::ZERO;
    }
    let tv = |t: libc::timeval| {
        Duration::from_secs(t.tv_sec as u64) + Duration::from_micros(t.tv_usec as u64)
    };
    tv(r.ru_utime) + tv(r.ru_stime)
}

/// `VmRSS` or `VmHWM` from /proc/self/status, in MiB.
fn proc_status_mib(key: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

struct Phase {
    name: &'static str,
    stats: RunStats,
    wall: Duration,
    cpu: Duration,
}

impl Phase {
    fn cpu_per_wall(&self) -> f64 {
        self.cpu.as_secs_f64() / self.wall.as_secs_f64()
    }

    fn print(&self, anchor: Option<&Phase>) {
        let ratio = anchor.map_or(String::new(), |a| {
            format!(
                "  ({:.2}× anchor CPU)",
                self.cpu_per_wall() / a.cpu_per_wall()
            )
        });
        println!(
            "{:<28} {:>7.1} frames/s  {:>9.0} updates/s  CPU {:.3} s per wall s{ratio}",
            self.name,
            self.stats.frames as f64 / self.wall.as_secs_f64(),
            self.stats.updates as f64 / self.wall.as_secs_f64(),
            self.cpu_per_wall(),
        );
    }
}

async fn phase(args: &Args, name: &'static str, fps: f64, detail: bool) -> anyhow::Result<Phase> {
    let mut terminal =
        Terminal::new(TestBackend::new(args.width, args.height)).context("test backend")?;
    let mut app = App::new(default_spec(), PathBuf::from("pulled-logs"));
    if detail {
        // Select the first robot once it exists, then open its detail view.
        app.on_update(
            &console::link::messages::Update::Appeared {
                robot: "r01".into(),
            },
            Duration::ZERO,
        );
        app.handle(Action::Enter);
    }
    let link = Arc::new(FixtureLink::new(args.robots, args.rate));
    let opts = RunOptions {
        fps,
        keys: false,
        stop_after: Some(Duration::from_secs_f64(args.seconds)),
    };
    let (w0, c0) = (Instant::now(), cpu_time());
    let stats = runtime::run(&mut terminal, link, &mut app, opts).await?;
    Ok(Phase {
        name,
        stats,
        wall: w0.elapsed(),
        cpu: cpu_time() - c0,
    })
}

/// Back-to-back draws of a populated app: what one frame costs with nothing else running.
fn draw_cost(args: &Args, detail: bool) -> anyhow::Result<Duration> {
    let mut fleet = FixtureFleet::new(args.robots);
    let mut app = App::new(default_spec(), PathBuf::from("pulled-logs"));
    let mut out = Vec::new();
    // 10 s of history so the charts are full.
    for k in 0..(10.0 * args.rate) as u64 {
        let t = k as f64 / args.rate;
        fleet.tick(t, &mut out);
        for u in out.drain(..) {
            app.on_update(&u, Duration::from_secs_f64(t));
        }
    }
    if detail {
        app.handle(Action::Enter);
    }
    let mut terminal =
        Terminal::new(TestBackend::new(args.width, args.height)).context("test backend")?;
    let n = 200;
    let t0 = Instant::now();
    for _ in 0..n {
        terminal.draw(|f| views::draw(f, &app)).context("draw")?;
    }
    Ok(t0.elapsed() / n)
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    println!(
        "bench_render: {} robots × {} Hz, target {} frames/s, {}×{} TestBackend, {} s per phase",
        args.robots, args.rate, args.fps, args.width, args.height, args.seconds
    );
    let anchor = rt.block_on(phase(&args, "anchor: stream, no drawing", 0.5, false))?;
    anchor.print(None);
    let fleet = rt.block_on(phase(&args, "fleet table", args.fps, false))?;
    fleet.print(Some(&anchor));
    let detail = rt.block_on(phase(&args, "robot detail (charts)", args.fps, true))?;
    detail.print(Some(&anchor));
    let (df, dd) = (draw_cost(&args, false)?, draw_cost(&args, true)?);
    println!(
        "one draw, back to back: fleet {:.0} µs ({:.0} frames/s max), detail {:.0} µs ({:.0} frames/s max)",
        df.as_secs_f64() * 1e6,
        1.0 / df.as_secs_f64(),
        dd.as_secs_f64() * 1e6,
        1.0 / dd.as_secs_f64()
    );
    println!(
        "resident memory: VmRSS {:.1} MiB, peak VmHWM {:.1} MiB (budget 100 MiB)",
        proc_status_mib("VmRSS:").unwrap_or(f64::NAN),
        proc_status_mib("VmHWM:").unwrap_or(f64::NAN)
    );
    Ok(())
}
