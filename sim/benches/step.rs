//! Physics benchmark: µs per step for one environment (standing, lying), policy steps/s for N environments, the
//! effect of the solver levers, memory per environment — beside MuJoCo stepping the same URDF in the same run.
//!
//! `cargo bench -p sim --bench step` (needs `python3 -m pip install mujoco` for the anchor);
//! `cargo bench -p sim --bench step -- --only standing|lying [STEPS]` runs just that single-environment loop (for
//! `perf record`), `-- --only vec [N] [THREADS]` the training workload on N environments.

use anyhow::{Context, Result};
use clap::builder::RangedU64ValueParser;
use clap::{CommandFactory, FromArgMatches, Parser, ValueEnum};
use sim::{
    BodyParams, Buffers, EnvBatch, EnvConfig, PhysicsParams, Pose, Robot, Rotation, Terrain,
    Vector, World, ACTION_DIM,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::process::Command;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// The system allocator, counting allocations: the bench reports how many one physics step makes.
struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards every call to `System` unchanged; the counter has no effect on the memory handed out.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// µs per physics step, final base height, and heap allocations per step.
fn step_us(
    robot: &Arc<Robot>,
    terrain: &Terrain,
    physics: &PhysicsParams,
    inverted: bool,
    steps: usize,
) -> (f64, f32, f64) {
    let q = *robot.standing();
    let (z, rot) = if inverted {
        (0.7, Rotation::from_rotation_x(std::f32::consts::PI))
    } else {
        (robot.standing_height() + 0.005, Rotation::IDENTITY)
    };
    let mut w = World::new(
        robot.clone(),
        terrain.clone(),
        physics,
        BodyParams::default(),
        Pose::from_parts(Vector::new(0.0, 0.0, z), rot),
        &q,
    );
    for _ in 0..400 {
        let _ = w.step();
    }
    let allocs = ALLOCS.load(Ordering::Relaxed);
    let t = Instant::now();
    for _ in 0..steps {
        let _ = w.step();
    }
    let us = t.elapsed().as_secs_f64() * 1e6 / steps as f64;
    let allocs = (ALLOCS.load(Ordering::Relaxed) - allocs) as f64 / steps as f64;
    (us, w.state().height, allocs)
}

/// `threads` 0: all cores.
fn policy_steps_per_s(robot: &Arc<Robot>, n: usize, iters: usize, threads: usize) -> Result<f64> {
    let mut v = EnvBatch::new(robot.clone(), EnvConfig::default(), n, 7, threads)?;
    let mut b = Buffers::new(n, 0);
    let actions: Vec<f32> = (0..n * ACTION_DIM)
        .map(|i| ((i * 37) % 11) as f32 * 0.4 - 2.0)
        .collect();
    let mut run = |k: usize| {
        for _ in 0..k {
            v.step(&actions, b.step_buffers(), |e, _, _| e.state().height);
        }
    };
    run(5);
    let t = Instant::now();
    run(iters);
    Ok((n * iters) as f64 / t.elapsed().as_secs_f64())
}

fn rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .nth(1)
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map_or(0, |pages| pages * 4096)
}

/// MuJoCo's µs per step for (upright, inverted) over `steps` steps each, from the anchor script.
fn mujoco_anchor(steps: usize) -> Result<(f64, f64)> {
    let urdf = Robot::shipped_dir().join("aidin8.urdf");
    // `../shared` beside the checkout; a worktree may sit deeper, so look upward from the crate.
    let rel = std::path::Path::new("shared/anchors/mujoco_step.py");
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .skip(2)
        .map(|d| d.join(rel))
        .find(|p| p.is_file())
        .with_context(|| format!("no {} above the checkout", rel.display()))?;
    let out = Command::new("python3")
        .arg(&script)
        .arg(&urdf)
        .args(["--kp", "200", "--kd", "3", "--tau", "89.8", "--hz", "400"])
        .args(["--steps", &steps.to_string()])
        .output()
        .with_context(|| format!("running {}", script.display()))?;
    if !out.status.success() {
        anyhow::bail!("anchor failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let mut us = (f64::NAN, f64::NAN);
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: serde_json::Value = serde_json::from_str(line)?;
        let t = v["us_per_step"].as_f64().unwrap_or(f64::NAN);
        match v["posture"].as_str() {
            Some("upright") => us.0 = t,
            Some("inverted") => us.1 = t,
            _ => {}
        }
    }
    Ok(us)
}

/// What `--only` runs instead of the whole benchmark.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Only {
    /// One environment standing: µs per step, allocations per step.
    Standing,
    /// One environment lying upside down.
    Lying,
    /// The training workload (random drops, random targets) on N environments.
    Vec,
}

#[derive(Parser)]
#[command(
    about = "Physics benchmark: µs per step against MuJoCo, solver levers, reset cost, policy steps/s",
    after_help = "Examples: `--only standing 2000`, `--only lying`, `--only vec 64 1`."
)]
struct Args {
    /// Run only this loop, no anchor (for `perf record`).
    #[arg(long, value_enum, value_name = "standing|lying|vec")]
    only: Option<Only>,
    /// With `--only standing|lying`: steps to time (default 200000); with `--only vec`: environments (default 64).
    #[arg(requires = "only", value_name = "STEPS|N", value_parser = RangedU64ValueParser::<usize>::new().range(1..))]
    count: Option<usize>,
    /// With `--only vec`: rayon threads, 0 for all cores (default 1).
    #[arg(requires = "only")]
    threads: Option<usize>,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn main() -> Result<()> {
    let mut cli = Args::command();
    let args = Args::from_arg_matches(&cli.get_matches_mut()).unwrap_or_else(|e| e.exit());
    if args.threads.is_some() && args.only != Some(Only::Vec) {
        cli.error(
            clap::error::ErrorKind::ArgumentConflict,
            "THREADS is only taken by `--only vec`",
        )
        .exit();
    }
    let robot = Arc::new(Robot::aidin8()?);
    let steps = 20_000;
    let defaults = PhysicsParams::default();
    if let Some(only) = args.only {
        if only == Only::Vec {
            // `--only vec [N] [THREADS]`: the training workload (random drops, random targets) on N environments.
            let (n, threads) = (args.count.unwrap_or(64), args.threads.unwrap_or(1));
            let sps = policy_steps_per_s(&robot, n, 2000 / n.max(1) + 20, threads)?;
            println!(
                "N = {n}, {threads} thread(s): {sps:.0} policy steps/s ≈ {:.1} µs/physics step/thread",
                threads as f64 * 1e6 / (4.0 * sps)
            );
            return Ok(());
        }
        // `--only standing|lying [STEPS]`: just that single-environment loop, no anchor (for `perf record`).
        let inverted = only == Only::Lying;
        let n = args.count.unwrap_or(200_000);
        let flat = Terrain::Flat;
        let (us, h, allocs) = step_us(&robot, &flat, &defaults, inverted, n);
        // On a shared machine the fastest of several short runs is the steadier figure to compare builds by.
        let best = (0..10)
            .map(|_| step_us(&robot, &flat, &defaults, inverted, 2000).0)
            .fold(f64::INFINITY, f64::min);
        println!(
            "{us:.2} µs/step (best of 10 × 2000: {best:.2}), {allocs:.2} allocations/step (height {h:.3} m)"
        );
        return Ok(());
    }
    // Rounds of (anchor, rapier standing, rapier lying) back to back, so that each ratio is from the same minute; on
    // a shared machine the fastest round of each is the steadier figure, the per-round ratios show the spread.
    const ROUNDS: usize = 5;
    let flat = Terrain::Flat;
    let (mut up, mut inv, mut mj_up, mut mj_inv) =
        (f64::INFINITY, f64::INFINITY, f64::NAN, f64::NAN);
    let (mut h_up, mut h_inv, mut a_up, mut a_inv) = (0.0, 0.0, 0.0, 0.0);
    let mut ratios = Vec::new();
    for _ in 0..ROUNDS {
        let (m_up, m_inv) = match mujoco_anchor(steps) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("MuJoCo anchor unavailable ({e:#}); ratios will be NaN");
                (f64::NAN, f64::NAN)
            }
        };
        let (u, h, a) = step_us(&robot, &flat, &defaults, false, steps);
        (h_up, a_up) = (h, a);
        let (i, h, a) = step_us(&robot, &flat, &defaults, true, steps);
        (h_inv, a_inv) = (h, a);
        ratios.push((u / m_up, i / m_inv));
        up = up.min(u);
        inv = inv.min(i);
        mj_up = mj_up.min(m_up);
        mj_inv = mj_inv.min(m_inv);
    }
    // The same-round ratios: median and range.
    let spread = |f: fn(&(f64, f64)) -> f64| {
        let mut v: Vec<f64> = ratios.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        format!("{:.2} ({:.2}–{:.2})", v[v.len() / 2], v[0], v[v.len() - 1])
    };
    println!(
        "one environment, dt = 1/400 s, {} solver iteration(s); {ROUNDS} rounds of {steps} steps (anchor, \
         standing, lying), fastest of each; same-round ratio median (range):",
        defaults.solver_iterations
    );
    println!(
        "  standing: {up:7.2} µs/step   MuJoCo {mj_up:6.2}   ratio {:.2}   same-round {}   (height {h_up:.3} m)",
        up / mj_up,
        spread(|r| r.0)
    );
    println!(
        "  lying:    {inv:7.2} µs/step   MuJoCo {mj_inv:6.2}   ratio {:.2}   same-round {}   (height {h_inv:.3} m)",
        inv / mj_inv,
        spread(|r| r.1)
    );
    println!("  heap allocations per step: {a_up:.2} standing, {a_inv:.2} lying");

    println!("levers (standing / lying µs per step, ratio to MuJoCo standing):");
    for (name, p, terrain) in [
        (
            "solver_iterations=2",
            PhysicsParams {
                solver_iterations: 2,
                ..defaults.clone()
            },
        ),
        (
            "solver_iterations=4 (rapier default)",
            PhysicsParams {
                solver_iterations: 4,
                ..defaults.clone()
            },
        ),
        (
            "prediction_distance=0.02 (rapier default)",
            PhysicsParams {
                prediction_distance: 0.02,
                ..defaults.clone()
            },
        ),
        (
            "prediction_distance=0.001",
            PhysicsParams {
                prediction_distance: 0.001,
                ..defaults.clone()
            },
        ),
        (
            "pgs_iterations=2",
            PhysicsParams {
                pgs_iterations: 2,
                ..defaults.clone()
            },
        ),
        (
            "implicit_coriolis=true (rapier default)",
            PhysicsParams {
                implicit_coriolis: true,
                ..defaults.clone()
            },
        ),
    ]
    .into_iter()
    .map(|(name, p)| (name, p, Terrain::Flat))
    .chain([(
        "terrain=plane (rapier half-space ground)",
        defaults.clone(),
        Terrain::Plane,
    )]) {
        let (a, _, _) = step_us(&robot, &terrain, &p, false, steps / 2);
        let (b, _, _) = step_us(&robot, &terrain, &p, true, steps / 2);
        println!(
            "  {name:42} {a:7.2} / {b:7.2}   ratio {:.2} / {:.2}",
            a / mj_up,
            b / mj_inv
        );
    }

    // Resets rebuild the world from the robot template; worth it only while that stays small against an episode.
    let cfg = EnvConfig::default();
    let mut env = sim::Env::new(robot.clone(), Arc::new(cfg.clone()), 3);
    let resets = 200;
    let t = Instant::now();
    for _ in 0..resets {
        env.reset();
    }
    let reset_us = t.elapsed().as_secs_f64() * 1e6 / resets as f64;
    let episode_us = up * (cfg.episode_steps() * cfg.decimation) as f64;
    println!(
        "reset (full rebuild, incl. self-penetration check): {reset_us:.0} µs = {:.2} % of a {} s episode",
        100.0 * reset_us / episode_us,
        cfg.episode_length
    );

    println!("policy steps/s (decimation 4, random drops, all cores):");
    for n in [64usize, 256, 1024] {
        let before = rss_bytes();
        let sps = policy_steps_per_s(&robot, n, (20_000 / n).max(10), 0)?;
        let per_env = rss_bytes().saturating_sub(before) as f64 / n as f64 / (1024.0 * 1024.0);
        println!("  N = {n:5}: {sps:9.0} policy steps/s   ≈ {:.0} µs/physics step/core   RSS/env ≈ {per_env:.2} MiB",
            1e6 / (sps * 4.0) * rayon::current_num_threads() as f64);
    }
    Ok(())
}
