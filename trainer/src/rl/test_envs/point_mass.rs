//! A test task for PPO: N point masses in 2-D pushed towards a random target.
//!
//! Observation (6): position, velocity, target. Action (2): force, clipped to +-`MAX_FORCE`.
//! Reward: `-|target - position| - 0.01 |a|^2` (clipped action). Episodes last `EPISODE_STEPS`; the
//! first episode of each env has a random length so time-outs are spread over the rollout.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::rl::vec_env::VecEnv;

pub const OBS_DIM: usize = 6;
pub const ACT_DIM: usize = 2;
pub const EPISODE_STEPS: u32 = 100;
pub const MAX_FORCE: f32 = 2.0;
const DT: f32 = 0.1;
/// Velocity decay per second, so a constant force gives a bounded speed.
const DAMPING: f32 = 1.0;
const ACTION_PENALTY: f32 = 0.01;

/// `num_envs` independent point masses.
#[derive(Debug, Clone)]
pub struct PointMassEnv {
    /// Per env: x, y, vx, vy, target x, target y.
    state: Vec<[f32; 6]>,
    steps: Vec<u32>,
    rng: ChaCha8Rng,
    distance_sum: f64,
    distance_count: u64,
}

impl PointMassEnv {
    pub fn new(num_envs: usize, seed: u64) -> Self {
        let mut env = Self {
            state: vec![[0.0; 6]; num_envs],
            steps: vec![0; num_envs],
            rng: ChaCha8Rng::seed_from_u64(seed),
            distance_sum: 0.0,
            distance_count: 0,
        };
        for i in 0..num_envs {
            env.reset(i);
            env.steps[i] = env.rng.random_range(0..EPISODE_STEPS);
        }
        env
    }

    fn reset(&mut self, i: usize) {
        let mut u = || self.rng.random_range(-1.0f32..1.0);
        self.state[i] = [u(), u(), 0.0, 0.0, u(), u()];
        self.steps[i] = 0;
    }
}

impl VecEnv for PointMassEnv {
    fn num_envs(&self) -> usize {
        self.state.len()
    }
    fn obs_dim(&self) -> usize {
        OBS_DIM
    }
    fn act_dim(&self) -> usize {
        ACT_DIM
    }

    fn observations(&self, out: &mut [f32]) {
        for (s, o) in self.state.iter().zip(out.chunks_exact_mut(OBS_DIM)) {
            o.copy_from_slice(s);
        }
    }

    fn step(
        &mut self,
        actions: &[f32],
        rewards: &mut [f32],
        time_outs: &mut [bool],
        terminal_obs: &mut [f32],
    ) {
        for i in 0..self.state.len() {
            let fx = actions[2 * i].clamp(-MAX_FORCE, MAX_FORCE);
            let fy = actions[2 * i + 1].clamp(-MAX_FORCE, MAX_FORCE);
            let s = &mut self.state[i];
            s[2] += (fx - DAMPING * s[2]) * DT;
            s[3] += (fy - DAMPING * s[3]) * DT;
            s[0] += s[2] * DT;
            s[1] += s[3] * DT;
            let dist = ((s[4] - s[0]).powi(2) + (s[5] - s[1]).powi(2)).sqrt();
            rewards[i] = -dist - ACTION_PENALTY * (fx * fx + fy * fy);
            self.distance_sum += dist as f64;
            self.distance_count += 1;
            self.steps[i] += 1;
            time_outs[i] = self.steps[i] >= EPISODE_STEPS;
            if time_outs[i] {
                terminal_obs[i * OBS_DIM..(i + 1) * OBS_DIM].copy_from_slice(&self.state[i]);
                self.reset(i);
            }
        }
    }

    fn drain_stats(&mut self) -> Vec<(String, f64)> {
        let mean = self.distance_sum / self.distance_count.max(1) as f64;
        self.distance_sum = 0.0;
        self.distance_count = 0;
        vec![("distance".to_string(), mean)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Ppo, PpoConfig};

    /// PPO iterations in the learning test (64 envs x 32 steps each).
    const ITERATIONS: usize = 60;

    #[test]
    fn time_out_resets_and_reports_the_terminal_observation() {
        let mut env = PointMassEnv::new(1, 3);
        let (mut r, mut t, mut term) = ([0.0], [false], [0.0; OBS_DIM]);
        let mut obs = [0.0; OBS_DIM];
        let mut seen_time_out = false;
        for _ in 0..EPISODE_STEPS {
            env.observations(&mut obs);
            env.step(&[1.0, 0.0], &mut r, &mut t, &mut term);
            if t[0] {
                seen_time_out = true;
                // The terminal observation continues the old episode: it moved right from `obs`.
                assert!(term[0] > obs[0] && term[4] == obs[4]);
                let mut fresh = [0.0; OBS_DIM];
                env.observations(&mut fresh);
                assert_eq!(
                    (fresh[2], fresh[3]),
                    (0.0, 0.0),
                    "new episode starts at rest"
                );
            }
        }
        assert!(
            seen_time_out,
            "within EPISODE_STEPS steps the first (shortened) episode ends"
        );
        assert!(r[0] < 0.0);
    }

    #[test]
    fn pushing_towards_the_target_beats_pushing_away() {
        let run = |sign: f32| {
            let mut env = PointMassEnv::new(64, 5);
            let (mut r, mut t, mut term) =
                (vec![0.0; 64], vec![false; 64], vec![0.0; 64 * OBS_DIM]);
            let mut obs = vec![0.0; 64 * OBS_DIM];
            let mut total = 0.0f32;
            for _ in 0..50 {
                env.observations(&mut obs);
                let a: Vec<f32> = obs
                    .chunks(OBS_DIM)
                    .flat_map(|o| {
                        [
                            sign * (o[4] - o[0]) * 4.0 - o[2],
                            sign * (o[5] - o[1]) * 4.0 - o[3],
                        ]
                    })
                    .collect();
                env.step(&a, &mut r, &mut t, &mut term);
                total += r.iter().sum::<f32>();
            }
            -total
        };
        let (toward, away) = (run(1.0), run(-1.0));
        assert!(
            toward < 0.5 * away,
            "penalty toward {toward} vs away {away}"
        );
    }

    /// Mean reward per step of the deterministic policy on a fresh env.
    fn evaluate(ppo: &Ppo, seed: u64) -> f64 {
        let n = 64;
        let mut env = PointMassEnv::new(n, seed);
        let (mut r, mut t, mut term) = (vec![0.0; n], vec![false; n], vec![0.0; n * OBS_DIM]);
        let mut obs = vec![0.0; n * OBS_DIM];
        let mut total = 0.0f64;
        for _ in 0..EPISODE_STEPS {
            env.observations(&mut obs);
            let a = ppo.act_deterministic(&obs).expect("policy runs");
            env.step(&a, &mut r, &mut t, &mut term);
            total += r.iter().map(|&v| v as f64).sum::<f64>();
        }
        total / (n as f64 * EPISODE_STEPS as f64)
    }

    /// A 64-64 network and a 32-step horizon: small enough for the dev profile.
    fn small_config(normalize_obs: bool) -> PpoConfig {
        PpoConfig {
            actor_hidden: vec![64, 64],
            critic_hidden: vec![64, 64],
            horizon: 32,
            normalize_obs,
            ..PpoConfig::default()
        }
    }

    /// Trains `config` for ITERATIONS and asserts the rollouts and the deterministic policy improved by 60 %.
    fn assert_learns(config: PpoConfig) {
        let mut env = PointMassEnv::new(64, 1);
        let mut ppo = Ppo::new(config, OBS_DIM, ACT_DIM, 0).expect("valid config");
        // Baseline: the untrained policy acting with unit Gaussian noise, i.e. a random policy.
        let random = ppo.collect(&mut env).expect("collect").mean_reward;
        let untrained_eval = evaluate(&ppo, 99);
        let mut last = Vec::new();
        for _ in 0..ITERATIONS {
            ppo.update().expect("update");
            last.push(ppo.collect(&mut env).expect("collect").mean_reward);
        }
        let trained = last[last.len() - 5..].iter().sum::<f64>() / 5.0;
        let trained_eval = evaluate(&ppo, 99);
        eprintln!("point mass reward/step: random {random:.3} -> trained {trained:.3}; deterministic {untrained_eval:.3} -> {trained_eval:.3}");
        // Rewards are negative distances: "60 % better" means 60 % less penalty.
        assert!(
            trained > 0.4 * random,
            "rollout reward {trained:.3} vs random {random:.3}"
        );
        assert!(
            trained_eval > 0.4 * untrained_eval,
            "deterministic {trained_eval:.3} vs untrained {untrained_eval:.3}"
        );
    }

    #[test]
    fn ppo_learns_to_reach_the_target() {
        assert_learns(small_config(true));
    }

    #[test]
    fn ppo_learns_with_bf16_actor_weights() {
        assert_learns(PpoConfig {
            actor_weights: crate::rl::algorithms::config::WeightPrecision::Bf16,
            ..small_config(true)
        });
    }
}
