//! The behaviour selector on a tiny two-skill task where the right choice is known: point masses on a line, skill 0
//! pushes left and skill 1 pushes right, so the right skill is the one towards the target. Categorical PPO over the
//! frozen skills (the same `SelectorEnv` the robot's selector trains in) must learn to pick it.

use agent::policy::{Activation, Controller, Layer, Mlp};
use trainer::envs::selector_env::{SelectorEnv, SelectorEnvError};
use trainer::rl::test_envs::point_mass::{PointMassEnv, ACT_DIM, MAX_FORCE, OBS_DIM};
use trainer::{DistributionKind, Ppo, PpoConfig, VecEnv};

/// A skill that always pushes along x with `fx`.
fn push(name: &str, fx: f32) -> Controller {
    let layer = Layer {
        weights: vec![0.0; ACT_DIM * OBS_DIM],
        bias: vec![fx, 0.0],
    };
    Controller::single(
        Mlp::new(
            name,
            vec![OBS_DIM, ACT_DIM],
            Activation::Elu,
            None,
            vec![layer],
        )
        .unwrap(),
    )
}

/// Share of observations where the arg-max choice pushes towards the target (x is obs[0], target x is obs[4]).
fn accuracy(ppo: &Ppo, obs: &[f32]) -> f64 {
    let choices = ppo.act_deterministic(obs).unwrap();
    let rows: Vec<&[f32]> = obs.chunks_exact(OBS_DIM).collect();
    let right = rows
        .iter()
        .zip(&choices)
        .filter(|(o, _)| (o[4] - o[0]).abs() > 0.2) // near the target either skill is as good
        .map(|(o, c)| ((o[4] > o[0]) == (*c == 1.0)) as u32)
        .collect::<Vec<_>>();
    right.iter().sum::<u32>() as f64 / right.len().max(1) as f64
}

#[test]
fn the_selector_learns_to_pick_the_skill_that_moves_towards_the_target() {
    let skills = vec![push("left", -MAX_FORCE), push("right", MAX_FORCE)];
    let mut env = SelectorEnv::new(PointMassEnv::new(64, 5), skills).unwrap();
    assert_eq!(env.act_dim(), 1);
    let config = PpoConfig {
        actor_hidden: vec![32, 32],
        critic_hidden: vec![32, 32],
        distribution: DistributionKind::Categorical { choices: 2 },
        horizon: 32,
        learning_rate: 3e-4,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(config, OBS_DIM, 1, 0).unwrap();
    let probe = PointMassEnv::new(512, 99);
    let mut obs = vec![0.0; 512 * OBS_DIM];
    probe.observations(&mut obs);
    let before = accuracy(&ppo, &obs);
    let mut shares = Vec::new();
    for _ in 0..60 {
        let stats = ppo.collect(&mut env).unwrap();
        shares = stats
            .env_stats
            .iter()
            .filter(|(k, _)| k.starts_with("selector/skill"))
            .map(|(_, v)| *v)
            .collect();
        ppo.update().unwrap();
    }
    let after = accuracy(&ppo, &obs);
    eprintln!("selector accuracy: {before:.2} → {after:.2}");
    assert!(
        after > 0.9,
        "accuracy after training {after:.2} (before {before:.2})"
    );
    assert_eq!(shares.len(), 2);
    assert!(
        shares.iter().all(|&s| s > 0.1),
        "both skills are used: {shares:?}"
    );
}

#[test]
fn skills_must_fit_the_environment() {
    let wrong = Controller::single(
        Mlp::new(
            "wide",
            vec![OBS_DIM + 1, ACT_DIM],
            Activation::Elu,
            None,
            vec![Layer {
                weights: vec![0.0; ACT_DIM * (OBS_DIM + 1)],
                bias: vec![0.0; ACT_DIM],
            }],
        )
        .unwrap(),
    );
    let e = SelectorEnv::new(PointMassEnv::new(2, 1), vec![push("l", -1.0), wrong])
        .err()
        .unwrap();
    assert!(
        matches!(e, SelectorEnvError::SkillShape { index: 1, .. }),
        "{e}"
    );
    let e = SelectorEnv::new(PointMassEnv::new(2, 1), vec![push("l", -1.0)])
        .err()
        .unwrap();
    assert!(matches!(e, SelectorEnvError::SkillCount(1)), "{e}");
}
