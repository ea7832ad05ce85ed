//! The imitation term pulls the learner's mean action onto a teacher's on the states the learner visits.

use trainer::rl::algorithms::imitation::Teacher;
use trainer::rl::test_envs::point_mass::{PointMassEnv, ACT_DIM, OBS_DIM};
use trainer::{Ppo, PpoConfig, VecEnv};

/// A teacher that ignores the state and always asks for the same push.
struct Constant([f32; ACT_DIM]);

impl Teacher for Constant {
    fn label(&mut self, raw_obs: &[f32], out: &mut [f32]) {
        assert_eq!(
            raw_obs.len() / OBS_DIM,
            out.len() / ACT_DIM,
            "one label per state"
        );
        for a in out.chunks_exact_mut(ACT_DIM) {
            a.copy_from_slice(&self.0);
        }
    }
}

fn distance_to_teacher(with_teacher: bool) -> f32 {
    let target = [0.7, -0.3];
    let config = PpoConfig {
        actor_hidden: vec![32],
        critic_hidden: vec![32],
        horizon: 16,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(config, OBS_DIM, ACT_DIM, 3).unwrap();
    if with_teacher {
        ppo.set_teacher(Box::new(Constant(target)), 5.0).unwrap();
    }
    let mut env = PointMassEnv::new(16, 3);
    for _ in 0..40 {
        ppo.collect(&mut env).unwrap();
        ppo.update().unwrap();
    }
    // Mean distance over the states the learner is in now.
    let mut obs = vec![0.0; env.num_envs() * OBS_DIM];
    env.observations(&mut obs);
    let actions = ppo.act_deterministic(&obs).unwrap();
    let total: f32 = actions
        .chunks_exact(ACT_DIM)
        .map(|a| ((a[0] - target[0]).powi(2) + (a[1] - target[1]).powi(2)).sqrt())
        .sum();
    total / env.num_envs() as f32
}

#[test]
fn the_learner_converges_on_the_teacher_and_not_without_it() {
    let with = distance_to_teacher(true);
    let without = distance_to_teacher(false);
    assert!(with < 0.1, "with the teacher: {with}");
    assert!(without > 3.0 * with, "without: {without}, with: {with}");
}
