//! `trainer eval`: a policy file or a scripted reference evaluated in the agent's runtime, or a policy file in MuJoCo.

use crate::{write_json, Engine};
use anyhow::{anyhow, bail, Context, Result};
use clap::ValueEnum;
use sim::{InitKind, Robot, TerrainConfig};
use std::path::PathBuf;
use std::sync::Arc;
use trainer::ars::eval::{evaluate_recording, EvalConfig};
use trainer::ars::policy_io::robot_spec;
use trainer::reference::roll_over::{RollOver, RollOverConfig};
use trainer::reference::scripted::{balance_tracker, limp, Balance};
use trainer::reference::tilt_switch::{TiltSwitch, TiltSwitchConfig};

#[derive(clap::Args)]
pub struct EvalCmd {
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
    /// Angles of `--scripted roll-over` from this TOML (fields of `trainer::reference::roll_over::RollOverConfig`; those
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
    /// Where torques are clipped: `ideal` (each joint to its limit) or `motor` (each motor through the torque map,
    /// docs/simulation.md); default: the robot TOML's `actuators.model`, else `motor` where it has a torque map.
    #[arg(long)]
    actuators: Option<sim::pd::ActuatorModel>,
    /// Also write the report as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write every episode that did not recover as an MCAP log here (`episode-<i>-seed-<seed>.mcap`), for
    /// Foxglove's 3D panel; with `--record-all`, every episode.
    #[arg(long)]
    record: Option<PathBuf>,
    #[arg(long, requires = "record")]
    record_all: bool,
    #[arg(long, default_value_os_t = Robot::default_toml())]
    robot: PathBuf,
}

impl EvalCmd {
    pub fn run(self) -> Result<()> {
        let Self {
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
            actuators,
            json,
            record,
            record_all,
            robot,
        } = self;
        let recording = record.map(|dir| trainer::ars::eval::Recording {
            dir,
            all: record_all,
        });

        if episodes == 0 {
            bail!("--episodes must be at least 1");
        }
        if engine == Engine::Mujoco {
            if recording.is_some() {
                bail!("--record writes rapier's episodes: leave it out with --engine mujoco");
            }
            let Some(policy) = policy else {
                bail!("--engine mujoco judges a policy file: give --policy");
            };
            if !matches!(init, Init::Drop) || stairs != 0.0 || task.is_some() {
                bail!("--engine mujoco runs random drops on flat ground: leave out --init, --stairs and --task");
            }
            let cfg = trainer::ars::judge::JudgeConfig {
                episodes,
                seed,
                friction,
                actuators,
                ..Default::default()
            };
            let report = trainer::ars::judge::judge(&robot, &policy, &cfg)?;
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
        let mut robot = Robot::load(&robot)?;
        if let Some(model) = actuators {
            robot = robot.with_actuator_model(model)?;
        }
        let robot = Arc::new(robot);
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
                Some(t) => trainer::ars::task::TaskConfig::resolve(t)?.init,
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
                return finish_eval(&r, robot, &cfg, recording.as_ref(), json.as_deref());
            }
            (None, Some(Scripted::TiltSwitch)) => {
                let load = |path: &PathBuf| {
                    trainer::ars::policy_io::load_controller(path, &robot)
                        .with_context(|| format!("loading {}", path.display()))
                };
                let config = TiltSwitchConfig {
                    enter_deg,
                    leave_deg,
                };
                let sw = TiltSwitch::new(load(&selfright)?, load(&standup)?, config)
                    .map_err(|e| anyhow!("--enter-deg, --leave-deg: {e}"))?;
                return finish_eval(&sw, robot, &cfg, recording.as_ref(), json.as_deref());
            }
            (None, None) => bail!("give --policy or --scripted"),
        };
        finish_eval(
            &controller,
            robot,
            &cfg,
            recording.as_ref(),
            json.as_deref(),
        )
    }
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
    /// The scripted self-right (`trainer::reference::roll_over`), at its default angles.
    RollOver,
    /// π_base with a hand rule for the selector (`trainer::reference::tilt_switch`): `--selfright` while tilted, `--standup`
    /// once nearly upright.
    TiltSwitch,
}

/// Prints an evaluation's table and writes its JSON when asked.
/// Evaluates, prints the table, writes the JSON and the recorded episodes.
fn finish_eval(
    controller: &impl trainer::act::Act,
    robot: Arc<Robot>,
    cfg: &EvalConfig,
    recording: Option<&trainer::ars::eval::Recording>,
    json: Option<&std::path::Path>,
) -> Result<()> {
    let (report, files) = evaluate_recording(controller, robot, cfg, recording)?;
    let report = &report;
    print!("{}", report.table());
    if let Some(r) = recording {
        println!(
            "recorded {} episode(s) in {} (open in Foxglove: a 3D panel, frame `world`)",
            files.len(),
            r.dir.display()
        );
    }
    match json {
        Some(path) => write_json(path, serde_json::to_string_pretty(report)?),
        None => Ok(()),
    }
}
