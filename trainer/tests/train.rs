//! The training loop end to end on the `tiny` preset: train, stop, resume, export, evaluate.

mod common;

use sim::Robot;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use trainer::ars::train::{train, TrainArgs, TrainError};

fn args(out: &std::path::Path, resume: bool, iterations: u64) -> TrainArgs {
    TrainArgs {
        task: "standup".into(),
        preset: "tiny".into(),
        seed: 3,
        out: out.to_path_buf(),
        resume,
        iterations: Some(iterations),
        robot: Arc::new(Robot::aidin8().unwrap()),
        eval_episodes: 2,
    }
}

#[test]
fn train_resume_export_and_evaluate() {
    let out = std::env::temp_dir().join(format!("ars-train-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let stop = AtomicBool::new(false);
    let mut seen = Vec::new();
    let s = train(&args(&out, false, 2), &stop, |p| seen.push(p.iteration)).unwrap();
    assert_eq!(seen, vec![1, 2]);
    assert_eq!(s.iterations, 2);
    assert!(out.join("checkpoint").exists() && out.join("policy.arspol").exists());
    assert_eq!(s.eval.as_ref().map(|e| e.config.episodes), Some(2));

    // A second run into the same directory without --resume is refused; with it, training continues.
    assert!(matches!(
        train(&args(&out, false, 3), &stop, |_| {}),
        Err(TrainError::Exists(_))
    ));
    let s = train(&args(&out, true, 3), &stop, |p| seen.push(p.iteration)).unwrap();
    assert_eq!(s.iterations, 3);
    assert_eq!(seen, vec![1, 2, 3]);
    let lines = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 3);
    let first: serde_json::Value = serde_json::from_str(lines.lines().next().unwrap()).unwrap();
    assert!(
        first["env"]["term/orientation"].is_number(),
        "every reward term is logged"
    );

    // A stop request ends the run after a checkpoint.
    let stop = AtomicBool::new(true);
    let s = train(&args(&out, true, 10), &stop, |_| {}).unwrap();
    assert!(s.stopped_early);
    assert_eq!(s.iterations, 4);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_tilt_rule_warm_start_outside_a_selector_stage_is_refused() {
    let out = std::env::temp_dir().join(format!("ars-train-tilt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    // `trainer train --task selector` has no skills to choose between, so the rule's labels would fit nothing.
    let preset = out.join("preset.toml");
    let tiny = include_str!("../presets/tiny.toml");
    std::fs::write(
        &preset,
        format!("{tiny}\n[warm_start]\nbeta = 1.0\niterations = 1\n"),
    )
    .unwrap();
    let mut a = args(&out.join("run"), false, 1);
    a.task = "selector".into();
    a.preset = preset.display().to_string();
    let stop = AtomicBool::new(false);
    match train(&a, &stop, |_| {}) {
        Err(TrainError::Config(why)) => assert!(why.contains("tilt rule"), "{why}"),
        other => panic!("expected a config error, got {other:?}"),
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_warm_start_imitates_a_policy_file_and_a_missing_one_is_named() {
    let out = std::env::temp_dir().join(format!("ars-train-wsp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let stop = AtomicBool::new(false);
    // A teacher: the policy a first tiny run exports.
    train(&args(&out.join("teacher"), false, 1), &stop, |_| {}).unwrap();
    let teacher = out.join("teacher").join("policy.arspol");
    let tiny = include_str!("../presets/tiny.toml");
    let preset_with = |file: &std::path::Path| {
        let p = out.join("preset.toml");
        let line = format!("policy = {:?}", file.display().to_string());
        std::fs::write(
            &p,
            format!("{tiny}\n[warm_start]\nbeta = 1.0\niterations = 2\n{line}\n"),
        )
        .unwrap();
        p.display().to_string()
    };

    let mut a = args(&out.join("student"), false, 2);
    a.preset = preset_with(&teacher);
    train(&a, &stop, |_| {}).unwrap();
    let losses = common::metric(&out.join("student"), "imitation_loss");
    assert!(
        losses.len() == 2 && losses.iter().all(|l| *l > 0.0),
        "{losses:?}"
    );

    let mut a = args(&out.join("orphan"), false, 1);
    a.preset = preset_with(&out.join("nope.arspol"));
    match train(&a, &stop, |_| {}) {
        Err(TrainError::Config(why)) => assert!(
            why.contains("warm_start.policy") && why.contains("nope.arspol"),
            "{why}"
        ),
        other => panic!("expected a config error, got {other:?}"),
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// A robot whose physics faults on every step (a NaN gain stands in for a body without mass) must not train on
/// endless resets: the run stops after the first iteration and says why.
#[test]
fn a_run_whose_physics_faults_stops_with_the_reason() {
    let out = std::env::temp_dir().join(format!("ars-train-faults-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut robot = Robot::aidin8().unwrap();
    robot.actuators.kp = f32::NAN;
    let mut a = args(&out, false, 3);
    a.robot = Arc::new(robot);
    let e = train(&a, &AtomicBool::new(false), |_| {}).unwrap_err();
    assert!(
        matches!(e, TrainError::Faults { iteration: 1, rate } if rate > 0.9),
        "{e}"
    );
    assert!(e.to_string().contains("faulted in the physics"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}
