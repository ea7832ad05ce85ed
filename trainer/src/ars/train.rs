//! The training loop behind `trainer train`: PPO on the robot for a task and a preset, with JSONL metrics,
//! periodic checkpoints, resume, and a clean stop on request (Ctrl-C) that writes a checkpoint first.

use crate::ars::eval::{evaluate, EvalConfig, EvalReport};
use crate::ars::policy_io::{single_policy, to_mlp};
use crate::ars::preset::{Preset, PresetError};
use crate::ars::task::{Reference, TaskConfig, TaskError};
use crate::envs::robot_env::RobotEnv;
use crate::envs::selector_env::{SelectorEnv, SelectorEnvError};
use crate::reference::roll_over::RollOver;
use crate::reference::scripted::balance_tracker;
use crate::reference::teacher::PolicyTeacher;
use crate::rl::checkpoint::CheckpointError;
use crate::rl::vec_env::VecEnv;
use crate::{Ppo, PpoError};
use agent::policy::{Controller, Mlp, PolicyError, PolicyFile, TrainingMeta};
use serde::{Deserialize, Serialize};
use sim::{InitKind, Robot};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Task(#[from] TaskError),
    #[error(transparent)]
    Preset(#[from] PresetError),
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    #[error(transparent)]
    Ppo(#[from] PpoError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    Policy(#[from] PolicyError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{0} already holds a run: pass --resume to continue it or choose another --out")]
    Exists(PathBuf),
    #[error("--resume: {0} holds no checkpoint")]
    NothingToResume(PathBuf),
    #[error(transparent)]
    Selector(#[from] SelectorEnvError),
    #[error("a skill of the selector must be a single network")]
    SkillNotSingle,
    #[error("warm start: {0}")]
    Config(String),
    #[error(
        "iteration {iteration}: {:.1} % of the environment steps faulted in the physics (limit {:.1} %): the robot \
         description or the randomisation makes the simulation blow up (a body without mass, gains too stiff for \
         the time step?), and training on reset episodes teaches nothing",
        100.0 * rate,
        100.0 * MAX_FAULT_RATE
    )]
    Faults { iteration: u64, rate: f64 },
}

/// Fraction of environment steps that may end in a physics fault (and a reset) before training stops.
pub const MAX_FAULT_RATE: f64 = 0.01;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> TrainError + '_ {
    move |source| TrainError::Io {
        path: path.to_path_buf(),
        source,
    }
}

pub struct TrainArgs {
    pub task: String,
    pub preset: String,
    pub seed: u64,
    pub out: PathBuf,
    pub resume: bool,
    pub iterations: Option<u64>,
    pub robot: Arc<Robot>,
    /// Episodes of the final evaluation (0 skips it).
    pub eval_episodes: usize,
}

/// One PPO run, resolved: what `trainer train` builds from its arguments and what each pipeline stage is.
pub struct Stage {
    pub task: TaskConfig,
    pub preset: Preset,
    /// How the preset was named, for the summary.
    pub preset_label: String,
    pub seed: u64,
    pub out: PathBuf,
    pub resume: bool,
    pub iterations: Option<u64>,
    pub robot: Arc<Robot>,
    pub eval_episodes: usize,
    /// Imitate this controller with a fixed β for the whole run (ARS, ImitationNet: DAgger on the learner's states).
    pub teacher: Option<(Controller, f32)>,
    /// Train π_base's behaviour selector over these frozen skills (in [`crate::envs::selector_env::SKILLS`] order); the
    /// preset's PPO must then be categorical over as many choices.
    pub skills: Option<Vec<Controller>>,
}

impl Stage {
    pub fn from_args(args: &TrainArgs) -> Result<Self, TrainError> {
        Ok(Self {
            task: TaskConfig::resolve(&args.task)?,
            preset: Preset::resolve(&args.preset)?,
            preset_label: args.preset.clone(),
            seed: args.seed,
            out: args.out.clone(),
            resume: args.resume,
            iterations: args.iterations,
            robot: args.robot.clone(),
            eval_episodes: args.eval_episodes,
            teacher: None,
            skills: None,
        })
    }
}

/// One iteration as the progress display sees it.
pub struct Progress {
    pub iteration: u64,
    pub total: u64,
    pub samples_per_s: f64,
    pub mean_reward: f64,
    pub up_rate: Option<f64>,
}

/// What a finished (or stopped) run leaves in `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainSummary {
    pub task: String,
    pub preset: String,
    pub seed: u64,
    pub iterations: u64,
    pub samples: u64,
    pub wall_s: f64,
    pub collect_s: f64,
    /// Of `collect_s`, the time in the simulator (`VecEnv::step`); the rest is mostly policy inference.
    #[serde(default)]
    pub sim_s: f64,
    pub update_s: f64,
    pub stopped_early: bool,
    pub policy: Option<PathBuf>,
    pub eval: Option<EvalReport>,
}

pub fn checkpoint_dir(out: &Path) -> PathBuf {
    out.join("checkpoint")
}

/// Writes the policy file of the checkpoint in `run`.
pub fn export(run: &Path, out: &Path, robot: &Robot, task: Option<&str>) -> Result<(), TrainError> {
    let ppo = Ppo::load_checkpoint(&checkpoint_dir(run))?;
    policy_file(&ppo, run, robot, task, None)?.save(out)?;
    Ok(())
}

/// The policy file of a trained actor: a single network, or with `skills` the hierarchical π_base (this actor is
/// the selector).
pub fn policy_file(
    ppo: &Ppo,
    run: &Path,
    robot: &Robot,
    task: Option<&str>,
    skills: Option<&[Controller]>,
) -> Result<PolicyFile, TrainError> {
    let actor = ppo.export_actor()?;
    let meta = TrainingMeta {
        run_name: run.file_name().map(|n| n.to_string_lossy().into_owned()),
        task: task.map(str::to_string),
        iterations: Some(ppo.iteration()),
        ..Default::default()
    };
    let Some(skills) = skills else {
        return Ok(single_policy(robot, &actor, meta)?);
    };
    if skills.len() != crate::envs::selector_env::SKILLS.len() {
        return Err(SelectorEnvError::SkillCount(skills.len()).into());
    }
    // Network names must be unique in a file: each skill is named for its place in π_base.
    let skills = skills
        .iter()
        .zip(crate::envs::selector_env::SKILLS)
        .map(|(c, name)| {
            let mlp = c.actor().ok_or(TrainError::SkillNotSingle)?;
            let layers = (0..mlp.depth()).filter_map(|l| mlp.layer(l)).collect();
            Ok(Mlp::new(
                name,
                mlp.widths().to_vec(),
                mlp.activation(),
                mlp.normaliser().cloned(),
                layers,
            )?)
        })
        .collect::<Result<Vec<_>, TrainError>>()?;
    let controller = Controller::hierarchical(to_mlp("selector", &actor)?, skills)?;
    Ok(PolicyFile::new(
        robot.name().to_string(),
        robot.config.joints.clone(),
        sim::action::ACTION_SCALE,
        controller,
        meta,
    )?)
}

/// Trains until the preset's iteration count (or `iterations`), or until `stop` is set.
pub fn train(
    args: &TrainArgs,
    stop: &AtomicBool,
    on_iteration: impl FnMut(&Progress),
) -> Result<TrainSummary, TrainError> {
    run_stage(&Stage::from_args(args)?, stop, on_iteration)
}

/// Runs one stage: PPO (plus its imitation term) with metrics, checkpoints, resume, export and evaluation.
pub fn run_stage(
    args: &Stage,
    stop: &AtomicBool,
    mut on_iteration: impl FnMut(&Progress),
) -> Result<TrainSummary, TrainError> {
    let (task, preset) = (&args.task, &args.preset);
    let total = args.iterations.unwrap_or(preset.iterations);
    let out = &args.out;
    std::fs::create_dir_all(out).map_err(io(out))?;
    let ckpt = checkpoint_dir(out);
    let mut ppo = if args.resume {
        if !crate::rl::checkpoint::checkpoint_exists(&ckpt) {
            return Err(TrainError::NothingToResume(out.clone()));
        }
        Ppo::load_checkpoint(&ckpt)?
    } else {
        if crate::rl::checkpoint::checkpoint_exists(&ckpt) {
            return Err(TrainError::Exists(out.clone()));
        }
        // The selector's action is one index, a skill's the 12 joint actions.
        let act_dim = if args.skills.is_some() {
            1
        } else {
            sim::ACTION_DIM
        };
        Ppo::new(preset.ppo.clone(), sim::OBS_DIM, act_dim, args.seed)?
    };
    // A resumed run restarts its environments from a seed advanced by the iteration: new episodes, same stream.
    let env_seed = args
        .seed
        .wrapping_mul(1_000_003)
        .wrapping_add(ppo.iteration());
    let robot_env = RobotEnv::new(
        args.robot.clone(),
        task,
        preset.env.clone(),
        preset.num_envs,
        env_seed,
        preset.threads,
    )?;
    let mut env: Box<dyn VecEnv> = match &args.skills {
        Some(skills) => Box::new(SelectorEnv::new(robot_env, skills.clone())?),
        None => Box::new(robot_env),
    };
    // The tilt rule labels a choice of skill, every other reference joint actions: each fits one kind of stage only.
    let labels_choices = |w: &crate::ars::preset::WarmStart| {
        task.reference == Reference::TiltSwitch && w.policy.is_none()
    };
    if preset
        .warm_start
        .as_ref()
        .is_some_and(|w| labels_choices(w) != args.skills.is_some())
    {
        return Err(TrainError::Config(format!(
            "task {}: a warm start from the tilt rule needs a selector stage over skills, and a selector stage needs it \
             (reference = \"tilt-switch\", no warm_start.policy)",
            task.name
        )));
    }
    // The teacher is not part of the checkpoint: a resumed stage gets it again here.
    if let Some((teacher, beta)) = &args.teacher {
        ppo.set_teacher(Box::new(PolicyTeacher::new(teacher.clone())), *beta)?;
    }
    let metrics = out.join("metrics.jsonl");
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&metrics)
        .map_err(io(&metrics))?;
    let warm_start = task_warm_start(preset.warm_start.as_ref(), task)?;
    let t0 = Instant::now();
    let per_iter = (preset.num_envs * preset.ppo.horizon) as u64;
    let (mut collect_s, mut sim_s, mut update_s) = (0.0, 0.0, 0.0);
    let mut stopped_early = false;
    while ppo.iteration() < total {
        let warm_start = warm_start.as_ref().filter(|_| args.teacher.is_none());
        match warm_start.and_then(|w| Some((w, w.beta_at(ppo.iteration())?))) {
            Some((w, beta)) if !ppo.set_imitation_beta(beta) => {
                ppo.set_teacher(warm_start_teacher(task, &args.robot, w)?, beta)?;
            }
            Some(_) => {}
            None if args.teacher.is_none() => ppo.clear_teacher(),
            None => {}
        }
        let c = ppo.collect(env.as_mut())?;
        let u = ppo.update()?;
        collect_s += c.seconds;
        sim_s += c.env_seconds;
        update_s += u.seconds;
        let it = ppo.iteration();
        let stats: serde_json::Map<String, serde_json::Value> = c
            .env_stats
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::json!(v)))
            .collect();
        if let Some(rate) = stats.get("sim_fault_rate").and_then(|v| v.as_f64()) {
            if rate > MAX_FAULT_RATE {
                return Err(TrainError::Faults {
                    iteration: it,
                    rate,
                });
            }
        }
        let sps = per_iter as f64 / (c.seconds + u.seconds);
        let up_rate = stats.get("episode_end_up_rate").and_then(|v| v.as_f64());
        let line = serde_json::json!({
            "iteration": it,
            "samples": it * per_iter,
            "wall_s": t0.elapsed().as_secs_f64(),
            "collect_s": c.seconds,
            "sim_s": c.env_seconds,
            "update_s": u.seconds,
            "samples_per_s": sps,
            "mean_reward": c.mean_reward,
            "mean_episode_return": c.mean_episode_return,
            "surrogate_loss": u.surrogate_loss,
            "value_loss": u.value_loss,
            "entropy": u.entropy,
            "kl": u.kl,
            "learning_rate": u.learning_rate,
            "grad_norm": u.grad_norm,
            "imitation_loss": u.imitation_loss,
            "imitation_beta": ppo.imitation_beta(),
            "env": stats,
        });
        writeln!(log, "{line}").map_err(io(&metrics))?;
        on_iteration(&Progress {
            iteration: it,
            total,
            samples_per_s: sps,
            mean_reward: c.mean_reward,
            up_rate,
        });
        let stopping = stop.load(Ordering::SeqCst);
        if it % preset.checkpoint_every == 0 || it == total || stopping {
            ppo.save_checkpoint(&ckpt)?;
        }
        if stopping {
            stopped_early = true;
            break;
        }
    }
    ppo.save_checkpoint(&ckpt)?;
    let (policy, eval) = if stopped_early {
        (None, None)
    } else {
        let path = out.join("policy.arspol");
        let file = policy_file(
            &ppo,
            out,
            &args.robot,
            Some(&task.name),
            args.skills.as_deref(),
        )?;
        file.save(&path)?;
        let eval = (args.eval_episodes > 0).then(|| {
            let file = PolicyFile::load(&path, &crate::ars::policy_io::robot_spec(&args.robot));
            file.map(|f| {
                // Random drops are the harder test whenever a task trains on them.
                let init = if task.init.p_random_drop > 0.0 {
                    InitKind::RandomDrop
                } else if task.init.p_upright_drop == 0.0 && task.init.p_inverted_drop > 0.0 {
                    InitKind::InvertedDrop
                } else {
                    InitKind::UprightDrop
                };
                let cfg = EvalConfig {
                    episodes: args.eval_episodes,
                    init,
                    starts: task.init.clone(),
                    ..Default::default()
                };
                evaluate(f.controller(), args.robot.clone(), &cfg)
            })
        });
        (Some(path), eval.transpose()?)
    };
    let summary = TrainSummary {
        task: task.name.clone(),
        preset: args.preset_label.clone(),
        seed: args.seed,
        iterations: ppo.iteration(),
        samples: ppo.iteration() * per_iter,
        wall_s: t0.elapsed().as_secs_f64(),
        collect_s,
        sim_s,
        update_s,
        stopped_early,
        policy,
        eval,
    };
    let path = out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).map_err(|e| TrainError::Io {
        path: path.clone(),
        source: std::io::Error::other(e),
    })?;
    // `summary.json` marks a stage done: a kill mid-write must leave no half file behind.
    agent::atomic_file::write(&path, text.as_bytes()).map_err(|e| TrainError::Io {
        path: e.path,
        source: e.source,
    })?;
    Ok(summary)
}

/// The preset's warm start with the task's `imitation_floor` under β (the higher floor wins).
fn task_warm_start(
    warm_start: Option<&crate::ars::preset::WarmStart>,
    task: &TaskConfig,
) -> Result<Option<crate::ars::preset::WarmStart>, TrainError> {
    match warm_start {
        Some(w) if task.imitation_floor > w.beta => Err(TrainError::Config(format!(
            "task {}: imitation_floor {} is above warm_start.beta {}",
            task.name, task.imitation_floor, w.beta
        ))),
        Some(w) => Ok(Some(crate::ars::preset::WarmStart {
            beta_floor: w.beta_floor.max(task.imitation_floor),
            ..w.clone()
        })),
        None => Ok(None),
    }
}

/// The scripted reference of `task`'s warm start, as a teacher.
fn warm_start_teacher(
    task: &TaskConfig,
    robot: &Robot,
    w: &crate::ars::preset::WarmStart,
) -> Result<Box<dyn crate::rl::algorithms::imitation::Teacher>, TrainError> {
    if let Some(path) = &w.policy {
        let teacher = crate::ars::policy_io::load_controller(path, robot).map_err(|e| {
            TrainError::Config(format!("warm_start.policy {}: {e}", path.display()))
        })?;
        return Ok(Box::new(PolicyTeacher::new(teacher)));
    }
    Ok(match task.reference {
        Reference::Tracker => Box::new(PolicyTeacher::new(balance_tracker(
            "warm-start",
            &task.q_task(robot),
            10.0,
            w.balance,
            &robot.knee_bend(),
        ))),
        Reference::RollOver => Box::new(PolicyTeacher::new(
            RollOver::new(w.roll_over, robot).map_err(|e| TrainError::Config(e.0))?,
        )),
        Reference::TiltSwitch => Box::new(
            crate::reference::tilt_switch::TiltChoiceTeacher::new(w.tilt_switch)
                .map_err(|e| TrainError::Config(e.0))?,
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_task_floor_holds_beta_up_unless_the_preset_holds_it_higher() {
        let preset = crate::ars::preset::Preset::resolve("cpu").unwrap();
        let w = preset.warm_start.as_ref().unwrap();
        let mut task = TaskConfig::resolve("selfright").unwrap();
        task.imitation_floor = 0.0;
        let free = task_warm_start(Some(w), &task).unwrap().unwrap();
        assert_eq!(free.beta_at(w.iterations + 1), None, "no floor: β ends");
        task.imitation_floor = 0.2;
        let held = task_warm_start(Some(w), &task).unwrap().unwrap();
        assert_eq!(held.beta_at(w.iterations + 1), Some(0.2));
        assert_eq!(
            held.beta_at(0),
            Some(w.beta),
            "the warm start itself is unchanged"
        );
        let higher = crate::ars::preset::WarmStart {
            beta_floor: 0.5,
            ..w.clone()
        };
        let kept = task_warm_start(Some(&higher), &task).unwrap().unwrap();
        assert_eq!(kept.beta_at(w.iterations + 1), Some(0.5));
        assert!(task_warm_start(None, &task).unwrap().is_none());
        task.imitation_floor = w.beta + 0.5;
        let e = task_warm_start(Some(w), &task).unwrap_err().to_string();
        assert!(e.contains("imitation_floor"), "{e}");
    }
}
