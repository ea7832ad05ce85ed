//! `trainer`: train a skill with PPO, evaluate a policy in the agent's runtime, export a checkpoint as a policy file;
//! make signing keys and sign policies; push a policy to robots behind an eval gate and a canary (feature `net`).

use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use sim::{InitKind, Robot, TerrainConfig};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use trainer::eval::{evaluate, EvalConfig};
use trainer::policy_io::robot_spec;
use trainer::roll_over::{RollOver, RollOverConfig};
use trainer::scripted::{balance_tracker, limp, Balance};
use trainer::tilt_switch::{TiltSwitch, TiltSwitchConfig};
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
    /// Within the task's `inverted_max_tilt` of upside down (default 1 rad).
    Inverted,
}

/// Scripted references: drive every joint to a posture, or go limp.
#[derive(Clone, Copy, ValueEnum)]
enum Scripted {
    Standing,
    Sitting,
    Limp,
    /// The scripted self-right (`trainer::roll_over`), at its default angles.
    RollOver,
    /// π_base with a hand rule for the selector (`trainer::tilt_switch`): `--selfright` while tilted, `--standup`
    /// once nearly upright.
    TiltSwitch,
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
        /// cpu, paper, tiny, or a preset TOML with a `[pipeline]` table.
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
        /// `mujoco`: also judge every policy in MuJoCo (success and σ in both engines).
        #[arg(long, value_enum, default_value_t = Engine::Rapier)]
        engine: Engine,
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
        /// Lean the scripted tracker's legs against the base's roll (scapulae) by this gain; 1: vertical in the world.
        #[arg(
            long,
            default_value_t = 0.0,
            requires = "scripted",
            allow_negative_numbers = true
        )]
        k_roll: f32,
        /// Lean the scripted tracker's legs against the base's pitch (hips) by this gain.
        #[arg(
            long,
            default_value_t = 0.0,
            requires = "scripted",
            allow_negative_numbers = true
        )]
        k_pitch: f32,
        /// Level the scripted tracker's base: the low side's legs extend by this gain (knee rad per unit of tilt).
        #[arg(
            long,
            default_value_t = 0.0,
            requires = "scripted",
            allow_negative_numbers = true
        )]
        level: f32,
        /// Damp the scripted tracker's roll: the scapulae move by −gain·ω_x (rad per rad/s).
        #[arg(
            long,
            default_value_t = 0.0,
            requires = "scripted",
            allow_negative_numbers = true
        )]
        d_roll: f32,
        /// Damp the scripted tracker's pitch: the hips move by −gain·ω_y (rad per rad/s).
        #[arg(
            long,
            default_value_t = 0.0,
            requires = "scripted",
            allow_negative_numbers = true
        )]
        d_pitch: f32,
        /// Crouch the scripted tracker's front legs: HIP,KNEE offsets (rad) added to the posture.
        #[arg(
            long,
            value_delimiter = ',',
            default_values_t = [0.0, 0.0],
            requires = "scripted",
            allow_negative_numbers = true
        )]
        crouch_front: Vec<f32>,
        /// Crouch the scripted tracker's hind legs: HIP,KNEE offsets (rad).
        #[arg(
            long,
            value_delimiter = ',',
            default_values_t = [0.0, 0.0],
            requires = "scripted",
            allow_negative_numbers = true
        )]
        crouch_hind: Vec<f32>,
        /// Angles of `--scripted roll-over` from this TOML (fields of `trainer::roll_over::RollOverConfig`; those
        /// left out keep their defaults).
        #[arg(long, requires = "scripted")]
        roll_over: Option<PathBuf>,
        /// The self-right skill of `--scripted tilt-switch`.
        #[arg(
            long,
            default_value = "policies/selfright.arspol",
            requires = "scripted"
        )]
        selfright: PathBuf,
        /// The stand-up skill of `--scripted tilt-switch`.
        #[arg(long, default_value = "policies/standup.arspol", requires = "scripted")]
        standup: PathBuf,
        /// `--scripted tilt-switch` hands over to the stand-up skill below this tilt (degrees)…
        #[arg(long, default_value_t = TiltSwitchConfig::default().enter_deg, requires = "scripted")]
        enter_deg: f32,
        /// … and back to the self-right skill above this one.
        #[arg(long, default_value_t = TiltSwitchConfig::default().leave_deg, requires = "scripted")]
        leave_deg: f32,
        #[arg(long, default_value_t = 200)]
        episodes: usize,
        /// Episode i starts from seed SEED + i: the same seed gives the same drops (and the same report).
        #[arg(long, default_value_t = EvalConfig::default().seed)]
        seed: u64,
        #[arg(long, value_enum, default_value_t = Init::Drop)]
        init: Init,
        /// Take drop heights and tilt bound of the starts from this task (name or TOML).
        #[arg(long)]
        task: Option<String>,
        /// Stairs rise (m); 0 is flat ground.
        #[arg(long, default_value_t = 0.0)]
        stairs: f32,
        /// Ground friction coefficient (training randomises it over 0.5–1.25).
        #[arg(long, default_value_t = EvalConfig::default().friction)]
        friction: f32,
        /// The physics engine: `mujoco` judges a policy file in a second engine (docs/mujoco.md).
        #[arg(long, value_enum, default_value_t = Engine::Rapier)]
        engine: Engine,
        /// Also write the report as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
        robot: PathBuf,
    },
    /// Make an ed25519 key pair: OUT.key (secret, mode 0600; never commit it) and OUT.pub (give it to agents'
    /// --trusted-keys).
    Keygen {
        /// Path prefix, e.g. keys/ops.
        #[arg(long)]
        out: PathBuf,
    },
    /// Sign a policy file: writes POLICY.sig beside it (a detached signature over the whole file).
    Sign {
        policy: PathBuf,
        /// The secret key (from `trainer keygen`).
        #[arg(long)]
        key: PathBuf,
        #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
        robot: PathBuf,
    },
    /// Push a policy to robots over Zenoh: refused without an evaluation at --min-success; with --canary, the
    /// canary must recover from --falls falls first (rolled back if not). Prints one line per robot; exits non-zero
    /// on any failure. Sends POLICY.sig along when it exists.
    #[cfg(feature = "net")]
    Push(PushCli),
}

#[cfg(feature = "net")]
#[derive(clap::Args)]
struct PushCli {
    policy: PathBuf,
    /// A robot id, or `all` (every robot alive).
    #[arg(long)]
    to: String,
    /// Deploy here first and prove it with simulated falls (or real ones on hardware).
    #[arg(long)]
    canary: Option<String>,
    /// Falls the canary must recover from.
    #[arg(long, default_value_t = 3)]
    falls: u32,
    /// Longest one recovery may take (s).
    #[arg(long, default_value_t = 15.0)]
    recover_timeout: f64,
    /// Lowest evaluation success rate (0..=1) a policy needs to be pushed.
    #[arg(long, default_value_t = trainer::push::DEFAULT_MIN_SUCCESS)]
    min_success: f64,
    /// `mujoco`: the policy must also reach --min-success in MuJoCo, judged before anything is sent.
    #[arg(long, value_enum, default_value_t = Engine::Rapier)]
    engine: Engine,
    /// Random drops the second engine judges (`--engine mujoco`).
    #[arg(long, default_value_t = 100, requires = "engine")]
    engine_episodes: usize,
    /// Zenoh endpoint of an agent or router (repeatable); without it and without --zenoh-config: the agent
    /// binary's default listen endpoint, tcp/127.0.0.1:7447.
    #[arg(long)]
    connect: Vec<String>,
    /// Zenoh json5 config (mode, endpoints, TLS, credentials); --connect overrides its connect endpoints.
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
    /// Operator name on the robots' leases.
    #[arg(long, default_value = "trainer")]
    operator: String,
    /// How long to look for robots (s).
    #[arg(long, default_value_t = 3.0)]
    discovery: f64,
    /// Reply timeout per request (s).
    #[arg(long, default_value_t = 5.0)]
    timeout: f64,
    #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
    robot: PathBuf,
}

#[cfg(feature = "net")]
fn push(a: PushCli) -> Result<()> {
    use std::time::Duration;
    use trainer::push::{push, PushArgs, Targets};
    let secs = |what: &str, s: f64| {
        if s.is_finite() && s > 0.0 {
            Ok(Duration::from_secs_f64(s))
        } else {
            Err(anyhow::anyhow!(
                "--{what} must be a positive number of seconds"
            ))
        }
    };
    let robot = Robot::load(&a.robot)?;
    let canary = match &a.canary {
        Some(id) => Some((
            agent::protocol::RobotId::new(id.clone()).context("--canary")?,
            agent::client::CanaryPlan {
                falls: a.falls,
                recover_timeout: secs("recover-timeout", a.recover_timeout)?,
                ..agent::client::CanaryPlan::for_robot(&robot)
            },
        )),
        None => None,
    };
    let args = PushArgs {
        policy: a.policy,
        to: Targets::parse(&a.to).context("--to")?,
        canary,
        min_success: a.min_success,
        second_engine: (a.engine == Engine::Mujoco).then(|| trainer::push::SecondEngine {
            robot_toml: a.robot.clone(),
            judge: trainer::judge::JudgeConfig {
                episodes: a.engine_episodes,
                ..Default::default()
            },
        }),
        spec: robot_spec(&robot),
        net: agent::net_config::NetConfig {
            file: a.zenoh_config.clone(),
            mode: None,
            listen: Vec::new(),
            // A config file's own endpoints stand unless --connect is given.
            connect: if a.connect.is_empty() && a.zenoh_config.is_none() {
                vec!["tcp/127.0.0.1:7447".to_string()]
            } else {
                a.connect
            },
        },
        operator: a.operator,
        discovery: secs("discovery", a.discovery)?,
        timeout: secs("timeout", a.timeout)?,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting tokio")?;
    let report = rt.block_on(push(&args))?;
    let e = &report.evidence;
    eprintln!(
        "policy {} ({}), eval {:.1} % from {}{}",
        report.policy_id,
        report
            .signed_by
            .as_deref()
            .map_or("unsigned".to_string(), |k| format!("signed by {k}")),
        100.0 * e.success_rate,
        e.source,
        e.episodes
            .map_or(String::new(), |n| format!(" ({n} episodes)"))
    );
    if let Some(m) = &report.second_engine {
        eprintln!(
            "second engine: {:.1} % in {}",
            100.0 * m.success_rate,
            m.source
        );
    }
    for line in report.lines() {
        println!("{line}");
    }
    if !report.ok() {
        bail!("push failed on at least one robot");
    }
    Ok(())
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
            engine,
            robot: robot_toml,
        } => {
            if episodes == 0 {
                bail!("--episodes must be at least 1");
            }
            let robot = Arc::new(Robot::load(&robot_toml)?);
            let dest = out.unwrap_or_else(|| run.join("report"));
            let second = (engine == Engine::Mujoco).then(|| trainer::judge::SecondEngine {
                robot_toml,
                judge: Default::default(),
            });
            let report = trainer::report::report(&run, &dest, robot, episodes, second.as_ref())?;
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
            k_roll,
            k_pitch,
            level,
            d_roll,
            d_pitch,
            crouch_front,
            crouch_hind,
            roll_over,
            selfright,
            standup,
            enter_deg,
            leave_deg,
            episodes,
            seed,
            init,
            task,
            stairs,
            friction,
            engine,
            json,
            robot,
        } => {
            if episodes == 0 {
                bail!("--episodes must be at least 1");
            }
            if engine == Engine::Mujoco {
                let Some(policy) = policy else {
                    bail!("--engine mujoco judges a policy file: give --policy");
                };
                if !matches!(init, Init::Drop) || stairs != 0.0 || task.is_some() {
                    bail!("--engine mujoco runs random drops on flat ground: leave out --init, --stairs and --task");
                }
                let cfg = trainer::judge::JudgeConfig {
                    episodes,
                    seed,
                    friction,
                    ..Default::default()
                };
                let report = trainer::judge::judge(&robot, &policy, &cfg)?;
                println!("{}", report.line());
                return match json {
                    Some(path) => write_json(&path, serde_json::to_string_pretty(&report)?),
                    None => Ok(()),
                };
            }
            if !(gain.is_finite() && gain >= 0.0) {
                bail!("--gain must be a finite number >= 0, got {gain}");
            }
            let pair = |v: &[f32], flag: &str| -> Result<[f32; 2]> {
                <[f32; 2]>::try_from(v)
                    .map_err(|_| anyhow!("--{flag} takes HIP,KNEE (two numbers), got {v:?}"))
            };
            let balance = Balance {
                k_roll,
                k_pitch,
                d_roll,
                d_pitch,
                level,
                crouch_front: pair(&crouch_front, "crouch-front")?,
                crouch_hind: pair(&crouch_hind, "crouch-hind")?,
            };
            balance.validate().map_err(|e| {
                anyhow!("--k-roll, --k-pitch, --d-roll, --d-pitch, --level, --crouch-*: {e}")
            })?;
            let robot = Arc::new(Robot::load(&robot)?);
            let cfg = EvalConfig {
                episodes,
                seed,
                init: match init {
                    Init::Drop => InitKind::RandomDrop,
                    Init::Upright => InitKind::UprightDrop,
                    Init::Standing => InitKind::Standing,
                    Init::Inverted => InitKind::InvertedDrop,
                },
                terrain: if stairs > 0.0 {
                    TerrainConfig::Stairs {
                        rise: stairs,
                        tread: 0.3,
                    }
                } else {
                    TerrainConfig::Flat
                },
                starts: match &task {
                    Some(t) => trainer::task::TaskConfig::resolve(t)?.init,
                    None => Default::default(),
                },
                friction,
                ..Default::default()
            };
            cfg.terrain.validate().map_err(anyhow::Error::msg)?;
            if !(friction.is_finite() && friction > 0.0) {
                bail!("--friction must be a positive number, got {friction}");
            }
            let controller = match (policy, scripted) {
                (Some(policy), _) => agent::policy::PolicyFile::load(&policy, &robot_spec(&robot))
                    .with_context(|| format!("loading {}", policy.display()))?
                    .controller()
                    .clone(),
                (None, Some(Scripted::Standing)) => balance_tracker(
                    "standing",
                    robot.standing(),
                    gain,
                    balance,
                    &robot.knee_bend(),
                ),
                (None, Some(Scripted::Sitting)) => balance_tracker(
                    "sitting",
                    robot.sitting(),
                    gain,
                    balance,
                    &robot.knee_bend(),
                ),
                (None, Some(Scripted::Limp)) => limp(),
                (None, Some(Scripted::RollOver)) => {
                    let config = match &roll_over {
                        Some(path) => RollOverConfig::load(path)?,
                        None => RollOverConfig::default(),
                    };
                    let r = RollOver::new(config, &robot).map_err(anyhow::Error::msg)?;
                    let report = evaluate(&r, robot, &cfg);
                    return finish_eval(&report, json.as_deref());
                }
                (None, Some(Scripted::TiltSwitch)) => {
                    let load = |path: &PathBuf| {
                        trainer::policy_io::load_controller(path, &robot)
                            .with_context(|| format!("loading {}", path.display()))
                    };
                    let config = TiltSwitchConfig {
                        enter_deg,
                        leave_deg,
                    };
                    let sw = TiltSwitch::new(load(&selfright)?, load(&standup)?, config)
                        .map_err(|e| anyhow!("--enter-deg, --leave-deg: {e}"))?;
                    let report = evaluate(&sw, robot, &cfg);
                    return finish_eval(&report, json.as_deref());
                }
                (None, None) => bail!("give --policy or --scripted"),
            };
            finish_eval(&evaluate(&controller, robot, &cfg), json.as_deref())
        }
        Command::Keygen { out } => {
            let pair = trainer::keys::keygen(&out)?;
            println!(
                "key {}: secret {} (mode 0600; keep it out of git), public {}",
                pair.key_id,
                pair.secret.display(),
                pair.public.display()
            );
            Ok(())
        }
        Command::Sign { policy, key, robot } => {
            let robot = Robot::load(&robot)?;
            let (sig, key_id) = trainer::keys::sign(&policy, &key, &robot_spec(&robot))?;
            println!("wrote {} (key {key_id})", sig.display());
            Ok(())
        }
        #[cfg(feature = "net")]
        Command::Push(a) => push(a),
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
        differs: Option<&str>,
    ) {
        self.finish();
        match differs {
            None => println!(
                "[{}/{count}] {}: done earlier, skipped",
                index + 1,
                stage.name
            ),
            Some(how) => println!(
                "[{}/{count}] {}: done earlier, reused as it is ({how})",
                index + 1,
                stage.name
            ),
        }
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

    fn tuning(
        &mut self,
        index: usize,
        steps: usize,
        candidate: &trainer::tune::Candidate,
        best: &trainer::tune::Candidate,
    ) {
        println!(
            "[reference] step {}/{steps}: {:.1} %{} (best {:.1} %)",
            index + 1,
            100.0 * candidate.success_rate,
            if candidate.accepted { ", kept" } else { "" },
            100.0 * best.success_rate
        );
    }
}

/// Prints an evaluation's table and writes its JSON when asked.
fn finish_eval(report: &trainer::eval::EvalReport, json: Option<&std::path::Path>) -> Result<()> {
    print!("{}", report.table());
    match json {
        Some(path) => write_json(path, serde_json::to_string_pretty(report)?),
        None => Ok(()),
    }
}

fn write_json(path: &std::path::Path, text: String) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}
