//! The ARS pipeline end to end on the `tiny` preset: every stage runs in order and leaves its policy, π_base is the
//! hierarchical selector + two skills, the students imitate it, a second run skips what is done, and a stopped
//! pipeline resumes.

mod common;

use agent::policy::{Kind, PolicyFile};
use sim::Robot;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use trainer::ars::pipeline::{plan, run_pipeline, stage_policy, Observer, PlannedStage};
use trainer::ars::policy_io::robot_spec;
use trainer::ars::preset::Preset;
use trainer::ars::train::Progress;

#[derive(Default)]
struct Seen {
    started: Vec<(String, bool)>,
    skipped: Vec<String>,
    iterations: usize,
    /// Set `stop` once this many stages have started.
    stop_after: Option<(usize, Arc<AtomicBool>)>,
}

impl Observer for Seen {
    fn stage_started(&mut self, _: usize, _: usize, stage: &PlannedStage, resumed: bool) {
        self.started.push((stage.name.clone(), resumed));
        if let Some((n, stop)) = &self.stop_after {
            if self.started.len() >= *n {
                stop.store(true, Ordering::SeqCst);
            }
        }
    }
    fn stage_skipped(&mut self, _: usize, _: usize, stage: &PlannedStage, differs: Option<&str>) {
        assert_eq!(differs, None, "{} was made by this plan", stage.name);
        self.skipped.push(stage.name.clone());
    }
    fn iteration(&mut self, _: &Progress) {
        self.iterations += 1;
    }
}

fn imitation_losses(run: &std::path::Path) -> Vec<f64> {
    common::metric(run, "imitation_loss")
}

#[test]
fn the_pipeline_runs_every_stage_skips_finished_ones_and_resumes_a_stopped_one() {
    let out = std::env::temp_dir().join(format!("ars-pipeline-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut preset = Preset::resolve("tiny").unwrap();
    // Skills judged after their 2 iterations and, under target (100 % of one episode), trained on in blocks of 1.
    preset.pipeline.as_mut().unwrap().skill_extension =
        Some(trainer::ars::extension::SkillExtension {
            target: 1.0,
            block: 1,
            min_gain: 0.0,
            max_iterations: 4,
        });
    let sizes = preset.pipeline.clone().unwrap();
    let robot = Arc::new(Robot::aidin8().unwrap());
    let stages = plan(&sizes);

    // Stop during the fifth stage: four finish, the fifth leaves a checkpoint.
    let stop = Arc::new(AtomicBool::new(false));
    let mut seen = Seen {
        stop_after: Some((5, stop.clone())),
        ..Default::default()
    };
    let record = run_pipeline(&preset, "tiny", &out, robot.clone(), &stop, &mut seen).unwrap();
    assert!(!record.complete);
    assert_eq!(record.stages.len(), 5);
    assert!(out.join(&stages[4].name).join("checkpoint").exists());

    let stop = AtomicBool::new(false);
    let mut seen = Seen::default();
    let record = run_pipeline(&preset, "tiny", &out, robot.clone(), &stop, &mut seen).unwrap();
    assert!(record.complete);
    assert_eq!(
        seen.skipped,
        stages[..4]
            .iter()
            .map(|s| s.name.clone())
            .collect::<Vec<_>>()
    );
    assert_eq!(
        seen.started[0],
        (stages[4].name.clone(), true),
        "the stopped stage resumes"
    );
    assert_eq!(seen.started.len(), stages.len() - 4);
    assert!(out.join("pipeline.json").exists());
    // The stand-up reference was searched once, before the first stage, and kept.
    let tuned: trainer::reference::tune::TuneRecord = serde_json::from_str(
        &std::fs::read_to_string(out.join(trainer::ars::pipeline::TUNED_REFERENCE)).unwrap(),
    )
    .unwrap();
    assert_eq!((tuned.robot.as_str(), tuned.steps.len()), ("aidin8", 1));

    // Each skill was judged after its planned iterations and, under target, trained on block by block (target
    // 100 % of one episode, blocks of 1, up to 4); the stage keeps the best of what it evaluated.
    for skill in ["standup", "selfright"] {
        let dir = out.join(skill);
        let ext: trainer::ars::extension::ExtensionRecord = serde_json::from_str(
            &std::fs::read_to_string(dir.join(trainer::ars::pipeline::EXTENSION)).unwrap(),
        )
        .unwrap();
        let its: Vec<u64> = ext.blocks.iter().map(|b| b.iterations).collect();
        assert_eq!(its[0], 2, "{skill}: {its:?}");
        assert!(
            its.windows(2).all(|w| w[1] == w[0] + 1) && its.len() <= 3,
            "{skill}: {its:?}"
        );
        assert!(ext.done.is_some(), "{skill}");
        let last = ext.blocks.last().unwrap();
        assert!(
            last.score >= 1.0 || last.iterations == 4,
            "{skill}: ended early: {ext:?}"
        );
        let summary: trainer::ars::train::TrainSummary =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(Some(summary.iterations), ext.kept, "{skill}");
        assert_eq!(ext.best().map(|b| b.iterations), ext.kept, "{skill}");
    }

    // Every stage left a loadable policy; π_base is the selector over the two skills.
    let spec = robot_spec(&robot);
    for s in &stages {
        let file = PolicyFile::load(stage_policy(&out, &s.name), &spec).unwrap();
        let want = if s.name == "selector" {
            Kind::Hierarchical
        } else {
            Kind::Single
        };
        assert_eq!(file.controller().kind(), want, "{}", s.name);
    }
    let base = PolicyFile::load(stage_policy(&out, "selector"), &spec).unwrap();
    assert_eq!(base.controller().skills().len(), 2);

    // ARS and ImitationNet imitate π_base on every iteration; SingleNet and the no-imitation ablation never do.
    for name in ["ars-s1", "imitationnet-s2", "ablation-nohip"] {
        let l = imitation_losses(&out.join(name));
        assert!(!l.is_empty() && l.iter().all(|v| *v > 0.0), "{name}: {l:?}");
    }
    // The selector imitates the tilt rule's choice for its warm start (one iteration in `tiny`), then PPO alone.
    let sel = imitation_losses(&out.join("selector"));
    assert!(
        sel.len() == 2 && sel[0] > 0.0 && sel[1] == 0.0,
        "selector: {sel:?}"
    );
    for name in ["singlenet-s1", "ablation-noimit"] {
        let l = imitation_losses(&out.join(name));
        assert!(l.iter().all(|v| *v == 0.0), "{name}: {l:?}");
    }

    // The report evaluates every family and writes its files.
    let dest = out.join("report");
    let mujoco = trainer::ars::judge::SecondEngine {
        robot_toml: sim::Robot::shipped_dir().join("aidin8.toml"),
        judge: Default::default(),
    };
    let report =
        trainer::ars::report::report(&out, &dest, robot.clone(), 2, Some(&mujoco)).unwrap();
    assert!(
        report
            .table
            .iter()
            .all(|r| r.mujoco.len() == r.runs.len() && r.mujoco.iter().all(|j| j.episodes == 2)),
        "every run judged in MuJoCo on the report's drops"
    );
    let names: Vec<&str> = report.table.iter().map(|r| r.policy.as_str()).collect();
    assert_eq!(names, ["Baseline", "ImitationNet", "ARS", "SingleNet"]);
    assert_eq!(
        report.table[2].evals.len(),
        3,
        "one evaluation per ARS seed"
    );
    assert!(report.table.iter().all(|r| r.us_per_inference > 0.0));
    assert_eq!(report.stairs.len(), 4);
    for f in [
        "report.md",
        "report.json",
        "fig2-smoothness.png",
        "fig8-imitation-ablation.png",
        "fig9-hip-torque.png",
        "ars-inverted.gif",
    ] {
        assert!(dest.join(f).exists(), "{f}");
    }
    let md = std::fs::read_to_string(dest.join("report.md")).unwrap();
    assert!(md.contains("| ARS |") && md.contains("90.0 ± 0.77"), "{md}");
    assert!(md.contains("## The same policies in MuJoCo"), "{md}");

    // A third run has nothing left to do.
    let mut seen = Seen::default();
    run_pipeline(&preset, "tiny", &out, robot, &stop, &mut seen).unwrap();
    assert!(seen.started.is_empty());
    assert_eq!(seen.skipped.len(), stages.len());
    let _ = std::fs::remove_dir_all(&out);
}
