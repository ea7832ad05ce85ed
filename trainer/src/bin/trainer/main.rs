//! `trainer`: train a skill with PPO, run the ARS pipeline and its report, evaluate a policy in the agent's runtime or
//! in MuJoCo, export a checkpoint as a policy file; make signing keys and sign policies; push a policy to robots
//! behind an eval gate and a canary (feature `net`). One module per subcommand.

mod eval;
mod export;
mod keys;
mod pipeline;
mod plot;
#[cfg(feature = "net")]
mod push;
mod report;
mod train;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(about = "PPO training, evaluation and export for the ARS fall-recovery controller")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a skill; resumable, Ctrl-C writes a checkpoint and exits.
    Train(train::TrainCmd),
    /// Run the whole ARS pipeline (skills, selector, ARS, baselines, ablations), resumable stage by stage.
    Pipeline(pipeline::PipelineCmd),
    /// Evaluate a finished pipeline: Table 4 beside the paper's, kick, stairs, ablations, figures and a GIF.
    Report(report::ReportCmd),
    /// Write the policy file of a run's checkpoint.
    Export(export::ExportCmd),
    /// Draw the learning curves of one or more runs into a PNG.
    Plot(plot::PlotCmd),
    /// Evaluate a policy file: success rate, time to recover, smoothness.
    Eval(eval::EvalCmd),
    /// Make an ed25519 key pair: OUT.key (secret, mode 0600; never commit it) and OUT.pub (give it to agents'
    /// --trusted-keys).
    Keygen(keys::KeygenCmd),
    /// Sign a policy file: writes POLICY.sig beside it (a detached signature over the whole file).
    Sign(keys::SignCmd),
    /// Push a policy to robots over Zenoh: refused without an evaluation at --min-success; with --canary, the
    /// canary must recover from --falls falls first (rolled back if not). Prints one line per robot; exits non-zero
    /// on any failure. Sends POLICY.sig along when it exists.
    #[cfg(feature = "net")]
    Push(push::PushCmd),
}

/// The physics engine an evaluation runs in.
#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum Engine {
    /// The project's simulator (the agent's runtime on `sim`).
    Rapier,
    /// MuJoCo on the same URDF, through `trainer/judge/mujoco_judge.py` (random drops only; needs
    /// `python3 -m pip install mujoco==4.2.0 numpy==2.4.6`).
    Mujoco,
}

fn main() -> Result<()> {
    // Keep freed tensor memory in the process: page faults cost ~8 % of a PPO update otherwise.
    trainer::rl::allocator::retain_freed_memory();
    match Cli::parse().command {
        Command::Train(c) => c.run(),
        Command::Pipeline(c) => c.run(),
        Command::Report(c) => c.run(),
        Command::Export(c) => c.run(),
        Command::Plot(c) => c.run(),
        Command::Eval(c) => c.run(),
        Command::Keygen(c) => c.run(),
        Command::Sign(c) => c.run(),
        #[cfg(feature = "net")]
        Command::Push(c) => c.run(),
    }
}

/// A training iteration on a progress bar: throughput, reward and the share of episodes that ended up.
fn progress_line(p: &trainer::ars::train::Progress) -> String {
    let up = p
        .up_rate
        .map_or("-".into(), |u| format!("{:.0} %", 100.0 * u));
    format!(
        "{:.0} samples/s  reward/step {:.3}  up at episode end {up}",
        p.samples_per_s, p.mean_reward
    )
}

/// A flag that Ctrl-C raises: training stops at the end of its iteration and writes a checkpoint first.
fn stop_on_ctrl_c() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    Ok(stop)
}

fn write_json(path: &std::path::Path, text: String) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}
