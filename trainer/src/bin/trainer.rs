//! `trainer`: train a skill with PPO, evaluate a policy in the agent's runtime, export a checkpoint as a policy file.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use sim::{InitKind, Robot, TerrainConfig};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use trainer::eval::{evaluate, EvalConfig};
use trainer::policy_io::robot_spec;
use trainer::scripted::{limp, pose_tracker};
use trainer::train::{export, train, TrainArgs};

#[derive(Parser)]
#[command(about = "PPO training, evaluation and export for the ARS fall-recovery controller")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Init {
    Drop,
    Upright,
    Standing,
}

/// Scripted references: drive every joint to a posture, or go limp.
#[derive(Clone, Copy, ValueEnum)]
enum Scripted {
    Standing,
    Sitting,
    Limp,
}

#[derive(Subcommand)]
enum Command {
    /// Train a skill; resumable, Ctrl-C writes a checkpoint and exits.
    Train {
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
        #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
        robot: PathBuf,
    },
    /// Run the whole ARS pipeline (skills, selector, ARS, baselines, ablations), resumable stage by stage.
    Pipeline {
        /// cpu, paper, tiny, or a preset TOML with a [pipeline] table.
        #[arg(long, default_value = "cpu")]
        preset: String,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
        robot: PathBuf,
    },
    /// Evaluate a finished pipeline: Table 4 beside the paper's, kick, stairs, ablations, figures and a GIF.
    Report {
        /// The pipeline's output directory.
        run: PathBuf,
        /// Default: RUN/report.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Random drops per policy and seed.
        #[arg(long, default_value_t = 200)]
        episodes: usize,
        #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
        robot: PathBuf,
    },
    /// Write the policy file of a run's checkpoint.
    Export {
        /// The run directory (holding `checkpoint/`).
        run: PathBuf,
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
        robot: PathBuf,
    },
    /// Draw the learning curves of one or more runs into a PNG.
    Plot {
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Default: curves.png in the first run.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Moving-average window in iterations.
        #[arg(long, default_value_t = 25)]
        window: usize,
    },
    /// Evaluate a policy file: success rate, time to recover, smoothness.
    Eval {
        #[arg(
            long,
            required_unless_present = "scripted",
            conflicts_with = "scripted"
        )]
        policy: Option<PathBuf>,
        /// Evaluate a scripted reference instead of a policy file.
        #[arg(long, value_enum)]
        scripted: Option<Scripted>,
        /// Gain of the scripted tracker: a = gain·(q* − q); 10 puts the PD target on the posture.
        #[arg(long, default_value_t = 10.0, requires = "scripted")]
        gain: f32,
        #[arg(long, default_value_t = 200)]
        episodes: usize,
        #[arg(long, value_enum, default_value_t = Init::Drop)]
        init: Init,
        /// Take drop heights and tilt bound of the starts from this task (name or TOML).
        #[arg(long)]
        task: Option<String>,
        /// Stairs rise (m); 0 is flat ground.
        #[arg(long, default_value_t = 0.0)]
        stairs: f32,
        /// Also write the report as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
        robot: PathBuf,
    },
}

fn main() -> Result<()> {
    // Keep freed tensor memory in the process: page faults cost ~8 % of a PPO update otherwise.
    trainer::allocator::retain_freed_memory();
    match Cli::parse().command {
        Command::Train {
            task,
            preset,
            seed,
            out,
            resume,
            iterations,
            eval_episodes,
            robot,
        } => {
            let stop = Arc::new(AtomicBool::new(false));
            let flag = stop.clone();
            ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
                .context("installing the Ctrl-C handler")?;
            let args = TrainArgs {
                task,
                preset,
                seed,
                out,
                resume,
                iterations,
                robot: Arc::new(Robot::load(&robot)?),
                eval_episodes,
            };
            let bar = ProgressBar::new(0);
            bar.set_style(
                ProgressStyle::with_template("{bar:30} {pos}/{len} it  {msg}  ETA {eta}")
                    .context("progress template")?,
            );
            let summary = train(&args, &stop, |p| {
                bar.set_length(p.total);
                bar.set_position(p.iteration);
                let up = p
                    .up_rate
                    .map_or("-".into(), |u| format!("{:.0} %", 100.0 * u));
                bar.set_message(format!(
                    "{:.0} samples/s  reward/step {:.3}  up at episode end {up}",
                    p.samples_per_s, p.mean_reward
                ));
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
        Command::Pipeline { preset, out, robot } => {
            let stop = Arc::new(AtomicBool::new(false));
            let flag = stop.clone();
            ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
                .context("installing the Ctrl-C handler")?;
            let resolved = trainer::preset::Preset::resolve(&preset)?;
            let robot = Arc::new(Robot::load(&robot)?);
            let mut bars = StageBars::new()?;
            let record =
                trainer::pipeline::run_pipeline(&resolved, &preset, &out, robot, &stop, &mut bars)?;
            bars.finish();
            for s in &record.stages {
                let result = match s.summary.as_ref().and_then(|x| x.eval.as_ref()) {
                    Some(e) => format!("success {:.1} %", 100.0 * e.success_rate),
                    None => "no evaluation".into(),
                };
                println!("{:<18} {result}", s.name);
            }
            if record.complete {
                println!("pipeline complete: {}", out.join("pipeline.json").display());
            } else {
                println!("stopped; run the same command again to resume");
            }
            Ok(())
        }
        Command::Report {
            run,
            out,
            episodes,
            robot,
        } => {
            if episodes == 0 {
                bail!("--episodes must be at least 1");
            }
            let robot = Arc::new(Robot::load(&robot)?);
            let dest = out.unwrap_or_else(|| run.join("report"));
            let report = trainer::report::report(&run, &dest, robot, episodes)?;
            print!("{}", trainer::report::markdown(&report));
            println!("\nwrote {}", dest.join("report.md").display());
            Ok(())
        }
        Command::Export { run, out, robot } => {
            let robot = Robot::load(&robot)?;
            let out = out.unwrap_or_else(|| run.join("policy.arspol"));
            export(&run, &out, &robot, None)?;
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Plot { runs, out, window } => {
            let curves = runs
                .iter()
                .map(|r| trainer::plot::read_run(r))
                .collect::<Result<Vec<_>, _>>()?;
            let out = out.unwrap_or_else(|| runs[0].join("curves.png"));
            trainer::plot::plot(&curves, &out, window)?;
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Eval {
            policy,
            scripted,
            gain,
            episodes,
            init,
            task,
            stairs,
            json,
            robot,
        } => {
            if episodes == 0 {
                bail!("--episodes must be at least 1");
            }
            if !(gain.is_finite() && gain >= 0.0) {
                bail!("--gain must be a finite number >= 0, got {gain}");
            }
            let robot = Arc::new(Robot::load(&robot)?);
            let controller = match (policy, scripted) {
                (Some(policy), _) => agent::policy::PolicyFile::load(&policy, &robot_spec(&robot))
                    .with_context(|| format!("loading {}", policy.display()))?
                    .controller()
                    .clone(),
                (None, Some(Scripted::Standing)) => {
                    pose_tracker("standing", robot.standing(), gain)
                }
                (None, Some(Scripted::Sitting)) => pose_tracker("sitting", robot.sitting(), gain),
                (None, Some(Scripted::Limp)) => limp(),
                (None, None) => bail!("give --policy or --scripted"),
            };
            let terrain = if stairs > 0.0 {
                TerrainConfig::Stairs {
                    rise: stairs,
                    tread: 0.3,
                }
            } else {
                TerrainConfig::Flat
            };
            terrain.validate().map_err(anyhow::Error::msg)?;
            let cfg = EvalConfig {
                episodes,
                init: match init {
                    Init::Drop => InitKind::RandomDrop,
                    Init::Upright => InitKind::UprightDrop,
                    Init::Standing => InitKind::Standing,
                },
                terrain,
                starts: match &task {
                    Some(t) => trainer::task::TaskConfig::resolve(t)?.init,
                    None => Default::default(),
                },
                ..Default::default()
            };
            let report = evaluate(&controller, robot, &cfg);
            print!("{}", report.table());
            if let Some(path) = json {
                std::fs::write(&path, serde_json::to_string_pretty(&report)?)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        }
    }
}

/// One progress bar per pipeline stage: iteration, samples/s, reward, success at episode end, ETA.
struct StageBars {
    bar: Option<ProgressBar>,
    style: ProgressStyle,
}

impl StageBars {
    fn new() -> Result<Self> {
        Ok(Self {
            bar: None,
            style: ProgressStyle::with_template(
                "{prefix:>22} {bar:30} {pos}/{len} it  {msg}  ETA {eta}",
            )
            .context("progress template")?,
        })
    }

    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish();
        }
    }
}

impl trainer::pipeline::Observer for StageBars {
    fn stage_started(
        &mut self,
        index: usize,
        count: usize,
        stage: &trainer::pipeline::PlannedStage,
        resumed: bool,
    ) {
        self.finish();
        let bar = ProgressBar::new(stage.iterations).with_style(self.style.clone());
        let how = if resumed { " (resumed)" } else { "" };
        bar.set_prefix(format!("[{}/{count}] {}{how}", index + 1, stage.name));
        self.bar = Some(bar);
    }

    fn stage_skipped(
        &mut self,
        index: usize,
        count: usize,
        stage: &trainer::pipeline::PlannedStage,
    ) {
        println!(
            "[{}/{count}] {}: done earlier, skipped",
            index + 1,
            stage.name
        );
    }

    fn iteration(&mut self, p: &trainer::train::Progress) {
        if let Some(bar) = &self.bar {
            bar.set_position(p.iteration);
            let up = p
                .up_rate
                .map_or("-".into(), |u| format!("{:.0} %", 100.0 * u));
            bar.set_message(format!(
                "{:.0} samples/s  reward/step {:.3}  up {up}",
                p.samples_per_s, p.mean_reward
            ));
        }
    }
}
