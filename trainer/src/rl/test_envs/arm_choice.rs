//! A test task for the categorical policy: pick the arm whose index the observation encodes.
//!
//! Observation: one-hot of the correct arm (K numbers), redrawn every step. Action: one index.
//! Reward 1 for the right arm, 0 otherwise. Episodes last `EPISODE_STEPS`. The right choice is
//! known, so accuracy is the measure.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::rl::vec_env::VecEnv;

pub const EPISODE_STEPS: u32 = 8;

/// `num_envs` K-armed choice problems.
#[derive(Debug, Clone)]
pub struct ArmChoiceEnv {
    arms: usize,
    correct: Vec<usize>,
    steps: Vec<u32>,
    rng: ChaCha8Rng,
    hits: u64,
    trials: u64,
}

impl ArmChoiceEnv {
    pub fn new(num_envs: usize, arms: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let correct = (0..num_envs)
            .map(|_| rng.random_range(0..arms.max(1)))
            .collect();
        let steps = (0..num_envs)
            .map(|_| rng.random_range(0..EPISODE_STEPS))
            .collect();
        Self {
            arms,
            correct,
            steps,
            rng,
            hits: 0,
            trials: 0,
        }
    }

    fn write_obs(&self, i: usize, out: &mut [f32]) {
        out.fill(0.0);
        out[self.correct[i]] = 1.0;
    }
}

impl VecEnv for ArmChoiceEnv {
    fn num_envs(&self) -> usize {
        self.correct.len()
    }
    fn obs_dim(&self) -> usize {
        self.arms
    }
    fn act_dim(&self) -> usize {
        1
    }

    fn observations(&self, out: &mut [f32]) {
        for (i, o) in out.chunks_exact_mut(self.arms).enumerate() {
            self.write_obs(i, o);
        }
    }

    fn step(
        &mut self,
        actions: &[f32],
        rewards: &mut [f32],
        time_outs: &mut [bool],
        terminal_obs: &mut [f32],
    ) {
        for i in 0..self.correct.len() {
            // An out-of-range or non-integer action is simply wrong.
            let hit = actions[i] == self.correct[i] as f32;
            rewards[i] = if hit { 1.0 } else { 0.0 };
            self.hits += hit as u64;
            self.trials += 1;
            self.steps[i] += 1;
            self.correct[i] = self.rng.random_range(0..self.arms);
            time_outs[i] = self.steps[i] >= EPISODE_STEPS;
            if time_outs[i] {
                // The old episode's next observation, then a fresh draw for the new episode.
                let k = self.arms;
                self.write_obs(i, &mut terminal_obs[i * k..(i + 1) * k]);
                self.steps[i] = 0;
                self.correct[i] = self.rng.random_range(0..self.arms);
            }
        }
    }

    fn drain_stats(&mut self) -> Vec<(String, f64)> {
        let acc = self.hits as f64 / self.trials.max(1) as f64;
        self.hits = 0;
        self.trials = 0;
        vec![("accuracy".to_string(), acc)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DistributionKind, Ppo, PpoConfig};

    #[test]
    fn reward_is_one_exactly_for_the_encoded_arm() {
        let mut env = ArmChoiceEnv::new(2, 3, 0);
        let mut obs = [0.0; 6];
        env.observations(&mut obs);
        let correct: Vec<f32> = obs
            .chunks(3)
            .map(|o| o.iter().position(|&v| v == 1.0).unwrap_or(9) as f32)
            .collect();
        let (mut r, mut t, mut term) = ([0.0; 2], [false; 2], [0.0; 6]);
        env.step(&[correct[0], correct[1] + 1.0], &mut r, &mut t, &mut term);
        assert_eq!(r, [1.0, 0.0]);
        assert_eq!(env.drain_stats()[0].1, 0.5);
    }

    #[test]
    fn categorical_ppo_learns_the_encoded_choice() {
        let arms = 4;
        let config = PpoConfig {
            actor_hidden: vec![32],
            critic_hidden: vec![32],
            distribution: DistributionKind::Categorical { choices: arms },
            horizon: 16,
            gamma: 0.5,
            ..PpoConfig::default()
        };
        let mut env = ArmChoiceEnv::new(64, arms, 2);
        let mut ppo = Ppo::new(config, arms, 1, 0).expect("valid config");
        ppo.collect(&mut env).expect("collect");
        let mut accuracy = 0.0;
        for _ in 0..40 {
            ppo.update().expect("update");
            let stats = ppo.collect(&mut env).expect("collect");
            accuracy = stats
                .env_stats
                .iter()
                .find(|(k, _)| k == "accuracy")
                .map_or(0.0, |s| s.1);
        }
        eprintln!("arm choice: stochastic accuracy after 40 iterations {accuracy:.3}");
        // The sampling policy itself (not only its arg-max) picks the right arm > 90 % of the time.
        assert!(accuracy > 0.9, "stochastic accuracy {accuracy:.3}");
        let onehots: Vec<f32> = (0..arms * arms)
            .map(|k| if k / arms == k % arms { 1.0 } else { 0.0 })
            .collect();
        let choices = ppo.act_deterministic(&onehots).expect("act");
        assert_eq!(choices, vec![0.0, 1.0, 2.0, 3.0]);
    }
}
