//! The second physics engine as judge: the shipped ARS policy run in MuJoCo on the same URDF, with the same PD law,
//! observation, action mapping and success rule (`trainer/judge/mujoco_judge.py`), and `trainer push`'s gate on it.
//! Needs `python3` with the PyPI packages of `trainer::ars::judge::PACKAGES` (`.ci/run` installs them).

use std::path::{Path, PathBuf};

use agent::policy::{Controller, PolicyFile, TrainingMeta};
use trainer::ars::judge::{judge, JudgeConfig, JudgeError};
use trainer::deploy::push::{check_second_engine, PushError, SecondEngine};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the workspace root")
        .to_path_buf()
}

fn aidin8() -> PathBuf {
    root().join("sim/robots/aidin8.toml")
}

fn ars() -> PathBuf {
    root().join("policies/ars.arspol")
}

fn episodes(n: usize) -> JudgeConfig {
    JudgeConfig {
        episodes: n,
        ..JudgeConfig::default()
    }
}

#[test]
fn the_shipped_ars_policy_gets_up_in_mujoco() {
    let r = judge(&aidin8(), &ars(), &episodes(50)).expect("the judge runs");
    assert_eq!((r.engine.as_str(), r.robot.as_str()), ("mujoco", "aidin8"));
    assert_eq!((r.episodes, r.recovered_at.len()), (50, 50));
    assert_eq!(
        r.successes,
        r.recovered_at.iter().filter(|t| t.is_some()).count()
    );
    // The same PD stance as in the project's simulator (0.607 m).
    assert!(
        (r.standing_height_pd - 0.607).abs() < 0.01,
        "{}",
        r.standing_height_pd
    );
    assert!(
        r.success_rate >= 0.85,
        "ARS recovered from {} of 50 drops in MuJoCo",
        r.success_rate
    );
    // Trained with every joint clipped on its own, its TOML keeps that model; the real parallel drive clips the hip
    // motor at τ_hip − τ_knee, and on the same drops it gets up less often (200 drops: 95 % → 79.5 %).
    assert_eq!(r.actuators, "ideal");
    let motor = judge(
        &aidin8(),
        &ars(),
        &JudgeConfig {
            actuators: Some(sim::pd::ActuatorModel::Motor),
            ..episodes(50)
        },
    )
    .expect("the judge runs");
    assert_eq!(motor.actuators, "motor");
    assert!(
        motor.successes < r.successes,
        "motor {} vs ideal {} of 50",
        motor.successes,
        r.successes
    );
}

#[test]
fn the_judge_refuses_a_policy_for_another_robot_and_a_file_that_is_not_one() {
    let refused = |robot: &Path, policy: &Path| match judge(robot, policy, &episodes(1)) {
        Err(JudgeError::Refused(msg)) => msg,
        other => panic!("expected a refusal, got {other:?}"),
    };
    let msg = refused(&root().join("sim/robots/a1.toml"), &ars());
    assert!(msg.contains("for robot 'aidin8', not 'a1'"), "{msg}");
    let msg = refused(&aidin8(), &aidin8());
    assert!(msg.contains("not a policy file"), "{msg}");
    let missing = root().join("policies/no-such-policy.arspol");
    let msg = refused(&aidin8(), &missing);
    assert!(msg.contains("no-such-policy.arspol"), "{msg}");
    assert!(matches!(
        judge(&aidin8(), &ars(), &episodes(0)),
        Err(JudgeError::BadConfig)
    ));
}

/// A policy whose every output is zero (the robot goes limp), claiming 99 % in its metadata.
fn limp_claiming_success(dir: &Path) -> PathBuf {
    let robot = sim::Robot::aidin8().expect("shipped robot");
    let actor =
        agent::policy::synth::zero_mlp("actor", &[sim::OBS_DIM, 16, sim::ACTION_DIM]).expect("net");
    let file = PolicyFile::new(
        "aidin8",
        robot.config.joints.clone(),
        sim::action::ACTION_SCALE,
        Controller::single(actor),
        TrainingMeta {
            eval_success: Some(0.99),
            ..TrainingMeta::default()
        },
    )
    .expect("valid policy");
    let path = dir.join("limp.arspol");
    file.save(&path).expect("saved");
    path
}

#[test]
fn the_push_gate_on_the_second_engine_passes_ars_and_stops_a_policy_that_cannot_get_up() {
    let engine = |n| SecondEngine {
        robot_toml: aidin8(),
        judge: episodes(n),
    };
    let e = check_second_engine(&ars(), &engine(10), 0.5).expect("ARS passes");
    assert!(
        e.source.starts_with("MuJoCo") && e.success_rate >= 0.5,
        "{e:?}"
    );
    assert_eq!(e.episodes, Some(10));

    let dir = tempfile::tempdir().expect("tempdir");
    let limp = limp_claiming_success(dir.path());
    match check_second_engine(&limp, &engine(5), 0.5) {
        Err(PushError::BelowThreshold {
            source_name, rate, ..
        }) => assert!(
            source_name.contains("MuJoCo") && rate < 50.0,
            "{source_name} {rate}"
        ),
        other => panic!("a limp policy passed the second engine: {other:?}"),
    }
}
