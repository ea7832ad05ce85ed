//! `trainer pipeline`: the whole ARS recipe in order, one stage per run directory, resumable stage by stage.
//!
//! Phase 1: the stand-up and self-right skills, then the behaviour selector over them (categorical PPO, w_q = 0,
//! lr 3e-4) — together π_base. Phase 2, for every seed: ARS (PPO + β = 0.05 imitation of π_base on the learner's own
//! states), ImitationNet (the imitation term alone), SingleNet (staged reward, no imitation); then the two ablations,
//! ARS without imitation and ARS without the hip-torque-limit term. A stage whose `summary.json` exists is done and
//! skipped; one with a checkpoint resumes from it.

use crate::ars::extension::{skill_score, Block, Decision, ExtensionRecord, SkillExtension};
use crate::ars::preset::{InvalidWarmStart, Preset};
use crate::ars::task::TaskConfig;
use crate::ars::train::{run_stage, Progress, Stage, TrainError, TrainSummary};
use crate::envs::selector_env::SKILLS;
use crate::rl::algorithms::config::{DistributionKind, LrSchedule};
use agent::policy::Controller;
use serde::{Deserialize, Serialize};
use sim::Robot;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The paper's β for ARS (eq. 9).
pub const ARS_BETA: f32 = 0.05;
/// ImitationNet has no PPO term, so β only sets the scale of the actor's loss.
pub const IMITATION_BETA: f32 = 1.0;
/// The selector's learning rate (paper §2.2).
pub const SELECTOR_LR: f64 = 3e-4;

/// Stage sizes of the pipeline, from the preset's `[pipeline]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineSizes {
    /// The two phase-1 skills: their references and rewards learn at different speeds (docs/training.md).
    pub standup_iterations: u64,
    pub selfright_iterations: u64,
    pub selector_iterations: u64,
    /// ARS, ImitationNet, SingleNet and the ablations.
    pub student_iterations: u64,
    /// Training seeds of ARS, ImitationNet and SingleNet (the report's mean ± std); the skills and selector train once.
    pub seeds: Vec<u64>,
    /// Evaluation episodes at the end of each stage.
    pub eval_episodes: usize,
    /// The selector's warm start: β·cross-entropy of the tilt rule's choice (`tilt_switch::TiltChoiceTeacher`) on
    /// the selector's own states. None: PPO alone, as the paper trains it.
    #[serde(default)]
    pub selector_warm_start: Option<crate::ars::preset::WarmStart>,
    /// A fixed learning rate for every student (ARS, ImitationNet, SingleNet, the ablations) instead of the preset's
    /// KL-adaptive one. None: the preset's schedule, as the paper trains them.
    #[serde(default)]
    pub student_learning_rate: Option<f64>,
    /// With it, the students' lr falls linearly from `student_learning_rate` (or the preset's) to this value over
    /// their iterations ([`LrSchedule::Linear`]).
    #[serde(default)]
    pub student_final_learning_rate: Option<f64>,
    /// Tune the stand-up reference's balance gains to the robot before the stand-up stage ([`crate::reference::tune`]),
    /// starting from the preset's `warm_start.balance`. None: the preset's gains as they are.
    #[serde(default)]
    pub tune_reference: Option<crate::reference::tune::TuneConfig>,
    /// Train a skill on past its planned iterations while it is under target and still gaining
    /// ([`crate::ars::extension`]). None: the planned iterations, as they are.
    #[serde(default)]
    pub skill_extension: Option<SkillExtension>,
}

/// A `[pipeline]` table with a value out of range; the message names the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InvalidPipeline {
    #[error("pipeline iterations must be at least 1")]
    NoIterations,
    #[error("pipeline.seeds must name at least one seed")]
    NoSeeds,
    #[error("pipeline.seeds repeats a seed: {0:?}")]
    RepeatedSeed(Vec<u64>),
    #[error(transparent)]
    WarmStart(#[from] InvalidWarmStart),
    /// The tuner's own message starts with its table (`tune_reference.episodes …`).
    #[error("pipeline.{0}")]
    TuneReference(String),
    #[error("pipeline.{name} must be in (0, 1], got {lr}")]
    LearningRate { name: &'static str, lr: f64 },
    #[error("pipeline.{0}")]
    SkillExtension(String),
}

impl PipelineSizes {
    pub fn validate(&self) -> Result<(), InvalidPipeline> {
        if self.standup_iterations == 0
            || self.selfright_iterations == 0
            || self.selector_iterations == 0
            || self.student_iterations == 0
        {
            return Err(InvalidPipeline::NoIterations);
        }
        if self.seeds.is_empty() {
            return Err(InvalidPipeline::NoSeeds);
        }
        let mut seen = self.seeds.clone();
        seen.sort_unstable();
        seen.dedup();
        if seen.len() != self.seeds.len() {
            return Err(InvalidPipeline::RepeatedSeed(self.seeds.clone()));
        }
        if let Some(w) = &self.selector_warm_start {
            w.validate("pipeline.selector_warm_start")?;
        }
        if let Some(t) = &self.tune_reference {
            t.validate()
                .map_err(|e| InvalidPipeline::TuneReference(e.to_string()))?;
        }
        if let Some(x) = &self.skill_extension {
            x.validate(&[
                ("standup", self.standup_iterations),
                ("selfright", self.selfright_iterations),
            ])
            .map_err(InvalidPipeline::SkillExtension)?;
        }
        for (name, lr) in [
            ("student_learning_rate", self.student_learning_rate),
            (
                "student_final_learning_rate",
                self.student_final_learning_rate,
            ),
        ] {
            if let Some(lr) = lr.filter(|lr| !(lr.is_finite() && *lr > 0.0 && *lr <= 1.0)) {
                return Err(InvalidPipeline::LearningRate { name, lr });
            }
        }
        Ok(())
    }
}

/// What a stage trains: everything else comes from the preset.
#[derive(Clone, Debug, PartialEq)]
pub enum StageKind {
    Skill { task: &'static str },
    Selector,
    Ars,
    ImitationNet,
    SingleNet,
    ArsNoImitation,
    ArsNoHipLimit,
}

/// One planned stage: its directory name under the pipeline's output and what it trains.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedStage {
    pub name: String,
    pub kind: StageKind,
    pub seed: u64,
    pub iterations: u64,
}

/// Every stage in the order it runs.
pub fn plan(sizes: &PipelineSizes) -> Vec<PlannedStage> {
    let first = sizes.seeds[0];
    let stage = |name: String, kind, seed, iterations| PlannedStage {
        name,
        kind,
        seed,
        iterations,
    };
    let mut out = vec![
        stage(
            "standup".into(),
            StageKind::Skill { task: "standup" },
            first,
            sizes.standup_iterations,
        ),
        stage(
            "selfright".into(),
            StageKind::Skill { task: "selfright" },
            first,
            sizes.selfright_iterations,
        ),
        stage(
            "selector".into(),
            StageKind::Selector,
            first,
            sizes.selector_iterations,
        ),
    ];
    for &seed in &sizes.seeds {
        for (name, kind) in [
            ("ars", StageKind::Ars),
            ("imitationnet", StageKind::ImitationNet),
            ("singlenet", StageKind::SingleNet),
        ] {
            out.push(stage(
                format!("{name}-s{seed}"),
                kind,
                seed,
                sizes.student_iterations,
            ));
        }
    }
    out.push(stage(
        "ablation-noimit".into(),
        StageKind::ArsNoImitation,
        first,
        sizes.student_iterations,
    ));
    out.push(stage(
        "ablation-nohip".into(),
        StageKind::ArsNoHipLimit,
        first,
        sizes.student_iterations,
    ));
    out
}

/// What the bin shows while the pipeline runs.
pub trait Observer {
    fn stage_started(&mut self, index: usize, count: usize, stage: &PlannedStage, resumed: bool);
    /// `differs` says how the finished stage departs from the plan (see [`reuse_note`]); none when it matches.
    fn stage_skipped(
        &mut self,
        index: usize,
        count: usize,
        stage: &PlannedStage,
        differs: Option<&str>,
    );
    fn iteration(&mut self, progress: &Progress);
    /// A skill's extension after a decision: its last block and what comes next (see [`ExtensionRecord`]).
    fn extension(&mut self, _stage: &PlannedStage, _record: &ExtensionRecord) {}
    /// A candidate of the reference search (step `index` of `steps`) and the best so far.
    fn tuning(
        &mut self,
        _index: usize,
        _steps: usize,
        _candidate: &crate::reference::tune::Candidate,
        _best: &crate::reference::tune::Candidate,
    ) {
    }
}

/// The record of a pipeline run, `pipeline.json` in its output directory.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PipelineRecord {
    pub preset: String,
    pub stages: Vec<StageRecord>,
    /// True when every stage finished (false after a stop).
    pub complete: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StageRecord {
    pub name: String,
    pub kind: String,
    pub seed: u64,
    pub summary: Option<TrainSummary>,
    /// A skill's training past its planned iterations, block by block.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extension: Option<ExtensionRecord>,
}

/// The policy file a finished stage wrote.
pub fn stage_policy(out: &Path, stage: &str) -> PathBuf {
    out.join(stage).join("policy.arspol")
}

fn load_controller(path: &Path, robot: &Robot) -> Result<Controller, TrainError> {
    Ok(crate::ars::policy_io::load_controller(path, robot)?)
}

fn read_summary(dir: &Path) -> Option<TrainSummary> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str::<TrainSummary>(&text)
        .ok()
        .filter(|s| !s.stopped_early)
}

/// Runs every stage not yet done; returns the record (also written to `out/pipeline.json`).
pub fn run_pipeline(
    preset: &Preset,
    preset_label: &str,
    out: &Path,
    robot: Arc<Robot>,
    stop: &AtomicBool,
    observer: &mut dyn Observer,
) -> Result<PipelineRecord, TrainError> {
    let sizes =
        preset
            .pipeline
            .clone()
            .ok_or_else(|| crate::ars::preset::PresetError::Invalid {
                path: preset_label.to_string(),
                message: "the preset has no [pipeline] table (stage sizes)".into(),
            })?;
    std::fs::create_dir_all(out).map_err(|source| TrainError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let stages = plan(&sizes);
    let tuned = match &sizes.tune_reference {
        Some(t) => Some(tuned_reference(preset, t, out, &robot, observer)?),
        None => None,
    };
    let mut record = PipelineRecord {
        preset: preset_label.to_string(),
        stages: Vec::new(),
        complete: false,
    };
    for (index, planned) in stages.iter().enumerate() {
        let dir = out.join(&planned.name);
        if let (StageKind::Skill { task }, Some(ext)) = (&planned.kind, &sizes.skill_extension) {
            let ctx = SkillRun {
                planned,
                task,
                ext,
                index,
                count: stages.len(),
                dir: &dir,
                tuned: tuned.as_ref(),
            };
            let (stage_record, stopped) = run_skill(
                &ctx,
                preset,
                preset_label,
                out,
                &robot,
                &sizes,
                stop,
                observer,
            )?;
            record.stages.push(stage_record);
            if stopped {
                write_record(out, &record)?;
                return Ok(record);
            }
            continue;
        }
        if let Some(summary) = read_summary(&dir) {
            let note = reuse_note(planned, &summary, preset_label);
            observer.stage_skipped(index, stages.len(), planned, note.as_deref());
            record.stages.push(stage_record(planned, Some(summary)));
            continue;
        }
        let mut stage = build_stage(planned, preset, preset_label, &dir, out, &robot, &sizes)?;
        use_tuned_reference(&mut stage, planned, tuned.as_ref());
        observer.stage_started(index, stages.len(), planned, stage.resume);
        let summary = run_stage(&stage, stop, |p| observer.iteration(p))?;
        let stopped = summary.stopped_early;
        record.stages.push(stage_record(planned, Some(summary)));
        if stopped {
            write_record(out, &record)?;
            return Ok(record);
        }
    }
    record.complete = true;
    write_record(out, &record)?;
    Ok(record)
}

/// The stand-up stage imitates the reference with the gains the search found.
fn use_tuned_reference(
    stage: &mut Stage,
    planned: &PlannedStage,
    tuned: Option<&crate::reference::tune::TuneRecord>,
) {
    if let (StageKind::Skill { task: "standup" }, Some(t), Some(w)) =
        (&planned.kind, tuned, stage.preset.warm_start.as_mut())
    {
        w.balance = t.best.balance;
    }
}

/// The file in a skill's stage directory that logs its extension.
pub const EXTENSION: &str = "extension.json";
/// Where an extended skill keeps the files of its best-scoring state.
const BEST: &str = "best";

/// One skill stage under [`SkillExtension`].
struct SkillRun<'a> {
    planned: &'a PlannedStage,
    task: &'a str,
    ext: &'a SkillExtension,
    index: usize,
    count: usize,
    dir: &'a Path,
    tuned: Option<&'a crate::reference::tune::TuneRecord>,
}

/// Trains a skill to its planned iterations, then block by block while [`ExtensionRecord::decide`] says so; every
/// decision is written to `extension.json` before it is acted on, so a stop resumes where it was. Returns the
/// stage's record and whether the run was stopped.
#[allow(clippy::too_many_arguments)]
fn run_skill(
    ctx: &SkillRun,
    preset: &Preset,
    preset_label: &str,
    out: &Path,
    robot: &Arc<Robot>,
    sizes: &PipelineSizes,
    stop: &AtomicBool,
    observer: &mut dyn Observer,
) -> Result<(StageRecord, bool), TrainError> {
    let dir = ctx.dir;
    let path = dir.join(EXTENSION);
    let mut rec = match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str::<ExtensionRecord>(&text).map_err(|e| TrainError::Io {
            path: path.clone(),
            source: std::io::Error::other(format!("not an extension record: {e}")),
        })?,
        Err(_) => ExtensionRecord::new(ctx.ext.clone()),
    };
    if &rec.config != ctx.ext {
        // Other settings: the blocks stand, the decision is taken again under the new ones.
        rec.config = ctx.ext.clone();
        rec.done = None;
    }
    let mut record = stage_record(ctx.planned, None);
    let mut announced = false;
    loop {
        let summary = match (read_summary(dir), rec.done.is_some()) {
            (Some(s), true) => {
                if !announced {
                    observer.stage_skipped(ctx.index, ctx.count, ctx.planned, None);
                }
                record.summary = Some(s);
                record.extension = Some(rec);
                return Ok((record, false));
            }
            (Some(s), false) if rec.training_to.is_none_or(|t| s.iterations >= t) => s,
            _ => {
                let mut stage =
                    build_stage(ctx.planned, preset, preset_label, dir, out, robot, sizes)?;
                use_tuned_reference(&mut stage, ctx.planned, ctx.tuned);
                stage.iterations = Some(rec.training_to.unwrap_or(ctx.planned.iterations));
                if !announced {
                    observer.stage_started(ctx.index, ctx.count, ctx.planned, stage.resume);
                    announced = true;
                }
                let s = run_stage(&stage, stop, |p| observer.iteration(p))?;
                if s.stopped_early {
                    record.summary = Some(s);
                    record.extension = Some(rec);
                    return Ok((record, true));
                }
                s
            }
        };
        if rec.blocks.last().map(|b| b.iterations) != Some(summary.iterations) {
            let Some(eval) = &summary.eval else {
                rec.done = Some("the stage has no evaluation to judge it by".into());
                rec.kept = Some(summary.iterations);
                write_json(&path, &rec)?;
                continue;
            };
            let best_before = rec.best().map(|b| b.score);
            rec.blocks.push(Block {
                iterations: summary.iterations,
                score: skill_score(ctx.task, eval),
                wall_s: summary.wall_s,
            });
            if best_before.is_none_or(|b| rec.blocks.last().is_some_and(|l| l.score >= b)) {
                keep_files(dir, &dir.join(BEST))?;
            }
        }
        match rec.decide() {
            Decision::Train(_)
                if !crate::rl::checkpoint::checkpoint_exists(
                    &crate::ars::train::checkpoint_dir(dir),
                ) =>
            {
                rec.done =
                    Some("no checkpoint to train on from (a skill placed as a stage)".into());
                rec.kept = Some(summary.iterations);
            }
            Decision::Train(to) => rec.training_to = Some(to),
            Decision::Done { kept, why } => {
                if kept != summary.iterations {
                    keep_files(&dir.join(BEST), dir)?;
                }
                rec.done = Some(why);
                rec.kept = Some(kept);
            }
        }
        write_json(&path, &rec)?;
        observer.extension(ctx.planned, &rec);
    }
}

/// Copies a stage's policy file and summary from `from` into `to`.
fn keep_files(from: &Path, to: &Path) -> Result<(), TrainError> {
    std::fs::create_dir_all(to).map_err(|source| TrainError::Io {
        path: to.to_path_buf(),
        source,
    })?;
    for name in ["policy.arspol", "summary.json"] {
        let src = from.join(name);
        let bytes = std::fs::read(&src).map_err(|source| TrainError::Io { path: src, source })?;
        agent::atomic_file::write(&to.join(name), &bytes).map_err(|e| TrainError::Io {
            path: e.path,
            source: e.source,
        })?;
    }
    Ok(())
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<(), TrainError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| TrainError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    agent::atomic_file::write(path, text.as_bytes()).map_err(|e| TrainError::Io {
        path: e.path,
        source: e.source,
    })
}

/// The file the reference search writes into the pipeline's output.
pub const TUNED_REFERENCE: &str = "reference-tune.json";

/// The stand-up reference's search, run once and kept in `out/reference-tune.json` (a later run reuses it).
fn tuned_reference(
    preset: &Preset,
    cfg: &crate::reference::tune::TuneConfig,
    out: &Path,
    robot: &Arc<Robot>,
    observer: &mut dyn Observer,
) -> Result<crate::reference::tune::TuneRecord, TrainError> {
    let path = out.join(TUNED_REFERENCE);
    let io = |source| TrainError::Io {
        path: path.clone(),
        source,
    };
    if let Ok(text) = std::fs::read_to_string(&path) {
        let record: crate::reference::tune::TuneRecord =
            serde_json::from_str(&text).map_err(|e| {
                io(std::io::Error::other(format!(
                    "not a reference search: {e}"
                )))
            })?;
        if record.robot == robot.name() && &record.config == cfg {
            return Ok(record);
        }
    }
    let start = preset
        .warm_start
        .as_ref()
        .map(|w| w.balance)
        .unwrap_or_default();
    let task = TaskConfig::resolve("standup")?;
    let record = crate::reference::tune::tune_balance(robot, &task, start, cfg, |i, c, b| {
        observer.tuning(i, cfg.steps, c, b)
    })
    .map_err(|e| TrainError::Config(e.0))?;
    let text = serde_json::to_string_pretty(&record).map_err(|e| io(std::io::Error::other(e)))?;
    agent::atomic_file::write(&path, text.as_bytes()).map_err(|e| TrainError::Io {
        path: e.path,
        source: e.source,
    })?;
    Ok(record)
}

/// How a finished stage found in the output departs from the plan: other iterations, seed or preset. Such a stage is
/// still reused — placing trained skills as stages is how a pipeline starts from them (`policies/README.md`) — but
/// the operator is told, so that a directory left by another preset is not taken for this one's run.
pub fn reuse_note(
    planned: &PlannedStage,
    done: &TrainSummary,
    preset_label: &str,
) -> Option<String> {
    let mut differs = Vec::new();
    if done.iterations != planned.iterations {
        differs.push(format!(
            "{} iterations, not the plan's {}",
            done.iterations, planned.iterations
        ));
    }
    if done.seed != planned.seed {
        differs.push(format!("seed {}, not {}", done.seed, planned.seed));
    }
    if done.preset != preset_label {
        differs.push(format!("preset {:?}, not {preset_label:?}", done.preset));
    }
    (!differs.is_empty()).then(|| differs.join("; "))
}

fn stage_record(planned: &PlannedStage, summary: Option<TrainSummary>) -> StageRecord {
    StageRecord {
        name: planned.name.clone(),
        kind: format!("{:?}", planned.kind),
        seed: planned.seed,
        summary,
        extension: None,
    }
}

fn write_record(out: &Path, record: &PipelineRecord) -> Result<(), TrainError> {
    write_json(&out.join("pipeline.json"), record)
}

/// The resolved run of one planned stage.
fn build_stage(
    planned: &PlannedStage,
    preset: &Preset,
    preset_label: &str,
    dir: &Path,
    out: &Path,
    robot: &Arc<Robot>,
    sizes: &PipelineSizes,
) -> Result<Stage, TrainError> {
    let mut preset = preset.clone();
    let mut teacher = None;
    let mut skills = None;
    let base = || load_controller(&stage_policy(out, "selector"), robot);
    let task = match &planned.kind {
        StageKind::Skill { task } => TaskConfig::resolve(task)?,
        StageKind::Selector => {
            preset.warm_start = sizes.selector_warm_start.clone();
            preset.ppo.distribution = DistributionKind::Categorical {
                choices: SKILLS.len(),
            };
            preset.ppo.learning_rate = SELECTOR_LR;
            preset.ppo.lr_schedule = LrSchedule::Fixed;
            skills = Some(
                SKILLS
                    .iter()
                    .map(|s| load_controller(&stage_policy(out, s), robot))
                    .collect::<Result<Vec<_>, _>>()?,
            );
            TaskConfig::resolve("selector")?
        }
        StageKind::Ars | StageKind::ArsNoHipLimit => {
            preset.warm_start = None;
            teacher = Some((base()?, ARS_BETA));
            let mut task = TaskConfig::resolve("ars")?;
            if planned.kind == StageKind::ArsNoHipLimit {
                task.name = "ars-nohip".into();
                task.weights.hip_torque_limit = 0.0;
            }
            task
        }
        StageKind::ImitationNet => {
            preset.warm_start = None;
            preset.ppo.surrogate_coef = 0.0;
            preset.ppo.entropy_coef = 0.0;
            teacher = Some((base()?, IMITATION_BETA));
            let mut task = TaskConfig::resolve("ars")?;
            task.name = "imitationnet".into();
            task
        }
        StageKind::SingleNet => {
            preset.warm_start = None;
            TaskConfig::resolve("singlenet")?
        }
        StageKind::ArsNoImitation => {
            preset.warm_start = None;
            let mut task = TaskConfig::resolve("ars")?;
            task.name = "ars-noimit".into();
            task
        }
    };
    let student = !matches!(planned.kind, StageKind::Skill { .. } | StageKind::Selector);
    if let (true, Some(lr)) = (student, sizes.student_learning_rate) {
        preset.ppo.learning_rate = lr;
        preset.ppo.lr_schedule = LrSchedule::Fixed;
    }
    if let (true, Some(final_lr)) = (student, sizes.student_final_learning_rate) {
        preset.ppo.lr_schedule = LrSchedule::Linear {
            final_lr,
            iterations: planned.iterations,
        };
    }
    Ok(Stage {
        task,
        preset,
        preset_label: preset_label.to_string(),
        seed: planned.seed,
        out: dir.to_path_buf(),
        resume: crate::rl::checkpoint::checkpoint_exists(&crate::ars::train::checkpoint_dir(dir)),
        iterations: Some(planned.iterations),
        robot: robot.clone(),
        eval_episodes: sizes.eval_episodes,
        teacher,
        skills,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sizes() -> PipelineSizes {
        PipelineSizes {
            standup_iterations: 3,
            selfright_iterations: 3,
            selector_iterations: 2,
            student_iterations: 4,
            seeds: vec![1, 2, 3],
            eval_episodes: 1,
            selector_warm_start: None,
            student_learning_rate: None,
            student_final_learning_rate: None,
            tune_reference: None,
            skill_extension: None,
        }
    }

    #[test]
    fn a_finished_stage_from_another_plan_is_named_with_how_it_differs() {
        let planned = &plan(&sizes())[1];
        let done = |iterations, seed, preset: &str| TrainSummary {
            task: "selfright".into(),
            preset: preset.into(),
            seed,
            iterations,
            samples: 0,
            wall_s: 0.0,
            collect_s: 0.0,
            sim_s: 0.0,
            update_s: 0.0,
            stopped_early: false,
            policy: None,
            eval: None,
        };
        assert_eq!(reuse_note(planned, &done(3, 1, "tiny"), "tiny"), None);
        let note = reuse_note(planned, &done(28500, 2, "cpu"), "tiny").unwrap();
        assert!(
            note.contains("28500 iterations, not the plan's 3"),
            "{note}"
        );
        assert!(note.contains("seed 2, not 1"), "{note}");
        assert!(note.contains(r#"preset "cpu", not "tiny""#), "{note}");
    }

    #[test]
    fn a_student_learning_rate_fixes_the_students_lr_and_leaves_phase_one_alone() {
        let robot = Arc::new(Robot::aidin8().unwrap());
        let preset = Preset::resolve("tiny").unwrap();
        let mut sizes = sizes();
        sizes.student_learning_rate = Some(2e-4);
        let p = plan(&sizes);
        let out = Path::new("unused");
        let build = |name: &str| {
            let planned = p.iter().find(|s| s.name == name).unwrap();
            build_stage(planned, &preset, "tiny", out, out, &robot, &sizes).unwrap()
        };
        for name in ["singlenet-s2", "ablation-noimit"] {
            let stage = build(name);
            assert_eq!(stage.preset.ppo.lr_schedule, LrSchedule::Fixed, "{name}");
            assert_eq!(stage.preset.ppo.learning_rate, 2e-4, "{name}");
        }
        let skill = build("standup");
        assert_eq!(skill.preset.ppo.lr_schedule, preset.ppo.lr_schedule);
        assert_eq!(skill.preset.ppo.learning_rate, preset.ppo.learning_rate);

        sizes.student_final_learning_rate = Some(2e-5);
        let build = |name: &str| {
            let planned = p.iter().find(|s| s.name == name).unwrap();
            build_stage(planned, &preset, "tiny", out, out, &robot, &sizes).unwrap()
        };
        let student = build("ablation-noimit");
        assert_eq!(
            student.preset.ppo.lr_schedule,
            LrSchedule::Linear {
                final_lr: 2e-5,
                iterations: 4
            }
        );
        assert_eq!(student.preset.ppo.learning_rate, 2e-4);
        assert_eq!(
            build("standup").preset.ppo.lr_schedule,
            preset.ppo.lr_schedule
        );
    }

    #[test]
    fn the_plan_runs_phase_one_first_then_every_seed_then_the_ablations() {
        let p = plan(&sizes());
        let names: Vec<&str> = p.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(&names[..3], ["standup", "selfright", "selector"]);
        assert_eq!(p.len(), 3 + 3 * 3 + 2);
        assert_eq!(names[3..6], ["ars-s1", "imitationnet-s1", "singlenet-s1"]);
        assert_eq!(
            names[names.len() - 2..],
            ["ablation-noimit", "ablation-nohip"]
        );
        assert!(p
            .iter()
            .filter(|s| s.kind == StageKind::Ars)
            .all(|s| s.iterations == 4));
        assert_eq!(p[2].iterations, 2);
    }

    #[test]
    fn bad_sizes_are_refused() {
        let mut s = sizes();
        assert!(s.validate().is_ok());
        s.seeds = vec![1, 1];
        let e = s.validate().unwrap_err();
        assert_eq!(e, InvalidPipeline::RepeatedSeed(vec![1, 1]));
        assert!(e.to_string().contains("repeats a seed: [1, 1]"), "{e}");
        s.seeds.clear();
        assert!(s.validate().is_err());
        let mut s = sizes();
        s.student_iterations = 0;
        assert!(s.validate().is_err());
        let mut s = sizes();
        s.selector_warm_start = Some(crate::ars::preset::WarmStart {
            beta: 0.5,
            iterations: 10,
            beta_floor: 0.6,
            balance: Default::default(),
            roll_over: Default::default(),
            tilt_switch: Default::default(),
            policy: None,
        });
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("pipeline.selector_warm_start.beta_floor"), "{e}");
        for lr in [0.0, -1e-4, f64::NAN, 2.0] {
            let mut s = sizes();
            s.student_learning_rate = Some(lr);
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains("pipeline.student_learning_rate"), "{e}");
            let mut s = sizes();
            s.student_final_learning_rate = Some(lr);
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains("pipeline.student_final_learning_rate"), "{e}");
        }
    }
}
