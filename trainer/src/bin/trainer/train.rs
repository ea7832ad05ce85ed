//! `trainer train`: one skill with PPO, with a progress bar; resumable, Ctrl-C writes a checkpoint and exits.

use crate::{progress_line, stop_on_ctrl_c};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use sim::Robot;
use std::path::PathBuf;
use std::sync::Arc;
use trainer::ars::train::{train, TrainArgs};

#[derive(clap::Args)]
pub struct TrainCmd {
    /// standup, selfright, or a task TOML.
    #[arg(long)]
    task: String,
    /// cpu, paper, tiny, or a preset TOML.
    #[arg(long, default_value = "cpu")]
    preset: String,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long)]
    out: PathBuf,
    /// Continue the run in OUT from its checkpoint.
    #[arg(long)]
    resume: bool,
    /// Override the preset's iteration count.
    #[arg(long)]
    iterations: Option<u64>,
    /// Episodes of the evaluation at the end (0: none).
    #[arg(long, default_value_t = 200)]
    eval_episodes: usize,
    #[arg(long, default_value_os_t = Robot::default_toml())]
    robot: PathBuf,
}

impl TrainCmd {
    pub fn run(self) -> Result<()> {
        let stop = stop_on_ctrl_c()?;
        let args = TrainArgs {
            robot: Arc::new(Robot::load(&self.robot)?),
            task: self.task,
            preset: self.preset,
            seed: self.seed,
            out: self.out,
            resume: self.resume,
            iterations: self.iterations,
            eval_episodes: self.eval_episodes,
        };
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} it  {msg}  ETA {eta}")
                .context("progress template")?,
        );
        let summary = train(&args, &stop, |p| {
            bar.set_length(p.total);
            bar.set_position(p.iteration);
            bar.set_message(progress_line(p));
        })?;
        bar.finish();
        if summary.stopped_early {
            println!(
                "stopped at iteration {}; checkpoint in {}",
                summary.iterations,
                args.out.join("checkpoint").display()
            );
        } else if let Some(e) = &summary.eval {
            print!("{}", e.table());
        }
        Ok(())
    }
}
