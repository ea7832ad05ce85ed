//! Collecting a rollout: `horizon` steps of every env under the current policy, stored with the
//! values, log-probabilities and distribution parameters the update needs, then GAE with
//! time-out bootstrapping and per-batch advantage normalisation.
//!
//! Actions are sampled on the CPU with the learner's own RNG (restored by checkpoints); the only
//! per-step allocations are the buffers burn needs to build and read back tensors.

use std::time::Instant;

use burn::module::Module;
use burn::tensor::Device;

use crate::rl::algorithms::gae::{bootstrap_time_outs, compute_gae, normalize_advantages};
use crate::rl::algorithms::ppo::{read, Ppo, PpoError};
use crate::rl::modules::actor_critic::ActorCritic;
use crate::rl::modules::distribution::ActionDistribution;
use crate::rl::storage::RolloutStorage;
use crate::rl::vec_env::VecEnv;

/// What one `collect` saw.
#[derive(Debug, Clone, PartialEq)]
pub struct CollectStats {
    /// Mean raw reward per env step (before time-out bootstrapping).
    pub mean_reward: f64,
    /// Episodes that ended (timed out) during this rollout.
    pub episodes: usize,
    /// Mean undiscounted return of those episodes.
    pub mean_episode_return: Option<f64>,
    pub env_stats: Vec<(String, f64)>,
    pub seconds: f64,
    /// Of `seconds`, the time inside the env's `step` (the physics and rewards); the rest is inference, sampling,
    /// the teacher's labels and bookkeeping.
    pub env_seconds: f64,
}

/// Host-side buffers reused by every rollout step.
#[derive(Debug, Clone, Default)]
pub(crate) struct StepBuffers {
    raw_obs: Vec<f32>,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    time_outs: Vec<bool>,
    terminal_obs: Vec<f32>,
    terminal_rows: Vec<usize>,
    terminal_norm: Vec<f32>,
    terminal_values: Vec<f32>,
    episode_return: Vec<f64>,
}

impl Ppo {
    /// Fresh env observations into `buffers.obs`, updating the normaliser when `learn`.
    fn observe<E: VecEnv + ?Sized>(&mut self, env: &E, learn: bool) {
        let mut b = std::mem::take(&mut self.buffers);
        env.observations(&mut b.raw_obs);
        if learn {
            if let Some(n) = self.normalizer.as_mut() {
                n.update(&b.raw_obs);
            }
        }
        self.normalize_into(&b.raw_obs, &mut b.obs);
        self.buffers = b;
    }

    /// Runs the current policy for `horizon` steps of every env, storing the transitions and
    /// computing GAE advantages (time-outs bootstrapped with the critic).
    pub fn collect<E: VecEnv + ?Sized>(&mut self, env: &mut E) -> Result<CollectStats, PpoError> {
        let start = Instant::now();
        let (n, od) = (env.num_envs(), self.obs_dim);
        let (aw, pw) = (self.dist.action_width(), self.dist.param_width());
        if env.obs_dim() != od {
            return Err(PpoError::EnvMismatch {
                what: "observation dimensions",
                got: env.obs_dim(),
                want: od,
            });
        }
        if env.act_dim() != self.act_dim {
            return Err(PpoError::EnvMismatch {
                what: "action dimensions",
                got: env.act_dim(),
                want: self.act_dim,
            });
        }
        if n == 0 {
            return Err(PpoError::EnvMismatch {
                what: "envs",
                got: 0,
                want: 1,
            });
        }
        let horizon = self.config.horizon;
        let mut storage = match self.storage.take() {
            Some(s) if s.num_envs == n && s.horizon == horizon => s,
            _ => RolloutStorage::new(horizon, n, od, aw, pw),
        };
        {
            let b = &mut self.buffers;
            b.raw_obs.resize(n * od, 0.0);
            b.obs.resize(n * od, 0.0);
            b.actions.resize(n * aw, 0.0);
            b.rewards.resize(n, 0.0);
            b.time_outs.resize(n, false);
            b.terminal_obs.resize(n * od, 0.0);
            b.episode_return.resize(n, 0.0);
        }
        let device = self.device.clone().inner();
        let policy = self.model.valid();
        let gamma = self.config.gamma;
        let (mut reward_sum, mut episodes, mut return_sum) = (0.0f64, 0usize, 0.0f64);
        let mut env_seconds = 0.0;
        // The previous rollout already counted these observations (its last step's next obs).
        let first = self.normalizer.as_ref().is_some_and(|n| n.count() == 0.0);
        self.observe(env, first);
        for t in 0..horizon {
            let rows = t * n..(t + 1) * n;
            let obs_t = self.tensor2(self.buffers.obs.clone(), n, od, &device);
            let params = read(policy.dist_params(&self.dist, obs_t.clone()))?;
            let values = read(policy.value(obs_t))?;
            for i in 0..n {
                let p = &params[i * pw..(i + 1) * pw];
                let a = &mut self.buffers.actions[i * aw..(i + 1) * aw];
                storage.log_probs[rows.start + i] = self.dist.sample(p, &mut self.rng, a);
            }
            storage.obs[rows.start * od..rows.end * od].copy_from_slice(&self.buffers.obs);
            if let Some(im) = self.imitation.as_mut() {
                let out = &mut storage.teacher_actions[rows.start * aw..rows.end * aw];
                im.teacher.label(&self.buffers.raw_obs, out);
            }
            storage.actions[rows.start * aw..rows.end * aw].copy_from_slice(&self.buffers.actions);
            storage.dist_params[rows.start * pw..rows.end * pw].copy_from_slice(&params);
            storage.values[rows.clone()].copy_from_slice(&values);

            let b = &mut self.buffers;
            let stepping = Instant::now();
            env.step(
                &b.actions,
                &mut b.rewards,
                &mut b.time_outs,
                &mut b.terminal_obs,
            );
            env_seconds += stepping.elapsed().as_secs_f64();
            for i in 0..n {
                reward_sum += b.rewards[i] as f64;
                b.episode_return[i] += b.rewards[i] as f64;
                if b.time_outs[i] {
                    episodes += 1;
                    return_sum += b.episode_return[i];
                    b.episode_return[i] = 0.0;
                }
            }
            self.bootstrap(&policy, &device)?;
            storage.rewards[rows.clone()].copy_from_slice(&self.buffers.rewards);
            storage.dones[rows].copy_from_slice(&self.buffers.time_outs);
            self.observe(env, true);
        }
        let obs_last = self.tensor2(self.buffers.obs.clone(), n, od, &device);
        let last_values = read(policy.value(obs_last))?;
        compute_gae(
            &storage.rewards,
            &storage.values,
            &storage.dones,
            &last_values,
            gamma,
            self.config.lambda,
            &mut storage.advantages,
            &mut storage.returns,
        );
        normalize_advantages(&mut storage.advantages);
        storage.step = horizon;
        self.storage = Some(storage);
        Ok(CollectStats {
            mean_reward: reward_sum / (horizon * n) as f64,
            episodes,
            mean_episode_return: (episodes > 0).then(|| return_sum / episodes as f64),
            env_stats: env.drain_stats(),
            seconds: start.elapsed().as_secs_f64(),
            env_seconds,
        })
    }

    /// Adds `gamma * V(terminal_obs)` to the rewards of the envs that timed out this step.
    fn bootstrap(&mut self, policy: &ActorCritic, device: &Device) -> Result<(), PpoError> {
        let od = self.obs_dim;
        let mut b = std::mem::take(&mut self.buffers);
        b.terminal_rows.clear();
        b.terminal_rows.extend(
            b.time_outs
                .iter()
                .enumerate()
                .filter(|(_, &t)| t)
                .map(|(i, _)| i),
        );
        if !b.terminal_rows.is_empty() {
            let k = b.terminal_rows.len();
            b.terminal_norm.resize(k * od, 0.0);
            for (j, &i) in b.terminal_rows.iter().enumerate() {
                let (src, dst) = (
                    &b.terminal_obs[i * od..(i + 1) * od],
                    &mut b.terminal_norm[j * od..(j + 1) * od],
                );
                self.normalize_into(src, dst);
            }
            let values = read(policy.value(self.tensor2(b.terminal_norm.clone(), k, od, device)));
            let values = match values {
                Ok(v) => v,
                Err(e) => {
                    self.buffers = b;
                    return Err(e);
                }
            };
            b.terminal_values.clear();
            b.terminal_values.resize(b.rewards.len(), 0.0);
            for (j, &i) in b.terminal_rows.iter().enumerate() {
                b.terminal_values[i] = values[j];
            }
            bootstrap_time_outs(
                &mut b.rewards,
                &b.time_outs,
                &b.terminal_values,
                self.config.gamma,
            );
        }
        self.buffers = b;
        Ok(())
    }
}
