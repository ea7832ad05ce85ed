//! The robot simulation as a PPO environment: `sim::EnvBatch` plus a task's reward, with every reward term
//! averaged for the logs.

use crate::ars::reward::{RewardSpec, TERM_NAMES};
use crate::ars::task::TaskConfig;
use crate::rl::vec_env::VecEnv;
use sim::{Buffers, EnvConfig, Robot, SimError, ACTION_DIM, OBS_DIM};
use std::sync::Arc;

/// Per-environment bookkeeping written by the reward: the 8 unweighted terms, then "up" (1 when the base is at
/// the success height and upright within 30°).
const EXTRAS: usize = TERM_NAMES.len() + 1;
const UP: usize = TERM_NAMES.len();

pub struct RobotEnv {
    inner: sim::EnvBatch,
    spec: RewardSpec,
    success_height: f32,
    buffers: Buffers,
    term_sums: [f64; 8],
    reward_sum: f64,
    steps: u64,
    episodes: u64,
    episodes_up: u64,
    /// `inner.faults()` at the last `drain_stats`.
    faults_drained: u64,
}

impl RobotEnv {
    /// `env` is the environment configuration; its initial-state mix is replaced by the task's.
    pub fn new(
        robot: Arc<Robot>,
        task: &TaskConfig,
        mut env: EnvConfig,
        num_envs: usize,
        seed: u64,
        threads: usize,
    ) -> Result<Self, SimError> {
        env.init = task.init.clone();
        let spec = task.reward_spec(&robot, env.policy_dt());
        let success_height = robot.success_height();
        let mut inner = sim::EnvBatch::new(robot, env, num_envs, seed, threads)?;
        inner.stagger_episodes();
        let mut buffers = Buffers::new(num_envs, EXTRAS);
        inner.observe(&mut buffers.obs);
        Ok(Self {
            inner,
            spec,
            success_height,
            buffers,
            term_sums: [0.0; 8],
            reward_sum: 0.0,
            steps: 0,
            episodes: 0,
            episodes_up: 0,
            faults_drained: 0,
        })
    }

    pub fn sim(&self) -> &sim::EnvBatch {
        &self.inner
    }
}

impl VecEnv for RobotEnv {
    fn num_envs(&self) -> usize {
        self.inner.len()
    }

    fn obs_dim(&self) -> usize {
        OBS_DIM
    }

    fn act_dim(&self) -> usize {
        ACTION_DIM
    }

    fn observations(&self, out: &mut [f32]) {
        out.copy_from_slice(&self.buffers.obs);
    }

    fn step(
        &mut self,
        actions: &[f32],
        rewards: &mut [f32],
        time_outs: &mut [bool],
        terminal_obs: &mut [f32],
    ) {
        let spec = &self.spec;
        let h_up = self.success_height;
        let max_tilt = crate::ars::reward::UPRIGHT_TILT;
        self.inner
            .step(actions, self.buffers.step_buffers(), |env, a, x| {
                let s = env.state();
                let terms = spec.terms(s, a);
                x[..UP].copy_from_slice(&terms.values);
                x[UP] = if s.height >= h_up && s.is_upright(max_tilt) {
                    1.0
                } else {
                    0.0
                };
                spec.total(&terms)
            });
        rewards.copy_from_slice(&self.buffers.rewards);
        time_outs.copy_from_slice(&self.buffers.dones);
        terminal_obs.copy_from_slice(&self.buffers.terminal_obs);
        for (i, x) in self.buffers.extras.chunks_exact(EXTRAS).enumerate() {
            for (sum, v) in self.term_sums.iter_mut().zip(&x[..UP]) {
                *sum += *v as f64;
            }
            if self.buffers.dones[i] {
                self.episodes += 1;
                self.episodes_up += (x[UP] > 0.5) as u64;
            }
        }
        self.reward_sum += self.buffers.rewards.iter().map(|r| *r as f64).sum::<f64>();
        self.steps += self.inner.len() as u64;
    }

    fn drain_stats(&mut self) -> Vec<(String, f64)> {
        let n = self.steps.max(1) as f64;
        let mut out: Vec<(String, f64)> = TERM_NAMES
            .iter()
            .zip(&self.term_sums)
            .map(|(name, s)| (format!("term/{name}"), s / n))
            .collect();
        out.push(("reward_per_step".into(), self.reward_sum / n));
        if self.episodes > 0 {
            out.push((
                "episode_end_up_rate".into(),
                self.episodes_up as f64 / self.episodes as f64,
            ));
        }
        out.push(("episodes".into(), self.episodes as f64));
        let faults = self.inner.faults();
        out.push(("sim_faults".into(), faults as f64));
        out.push((
            "sim_fault_rate".into(),
            (faults - self.faults_drained) as f64 / n,
        ));
        self.faults_drained = faults;
        self.term_sums = [0.0; 8];
        self.reward_sum = 0.0;
        self.steps = 0;
        self.episodes = 0;
        self.episodes_up = 0;
        out
    }
}
