//! N independent environments stepped in parallel with rayon, writing flat f32 buffers.
//!
//! Each environment owns its random stream, so results are bitwise identical for a seed whatever the thread count.
//! A faulted environment (non-finite state, joint blow-up, rapier quarantine) is reset and counted, never passed on.

use crate::action::ACTION_DIM;
use crate::env::{Env, EnvConfig};
use crate::error::{InvalidConfig, Result, SimError};
use crate::observation::OBS_DIM;
use crate::robot::Robot;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Output buffers of one batched step, row-major over environments.
pub struct StepBuffers<'a> {
    /// num_envs × OBS_DIM: observations after the step (after a reset where an episode ended).
    pub obs: &'a mut [f32],
    pub rewards: &'a mut [f32],
    /// True where the episode ended by time (or by a fault) and the environment was reset.
    pub dones: &'a mut [bool],
    /// num_envs × OBS_DIM: for rows with `dones`, the last observation before the reset.
    pub terminal_obs: &'a mut [f32],
    /// num_envs × E values the reward function writes for its own bookkeeping (reward terms, success flags); E may
    /// be 0. Zeroed for faulted rows.
    pub extras: &'a mut [f32],
}

/// Owned buffers for a batch of `n` environments, for callers that do not keep their own.
#[derive(Clone, Debug)]
pub struct Buffers {
    pub obs: Vec<f32>,
    pub rewards: Vec<f32>,
    pub dones: Vec<bool>,
    pub terminal_obs: Vec<f32>,
    pub extras: Vec<f32>,
}

impl Buffers {
    /// Buffers for `n` environments with `extras_per_env` bookkeeping values each.
    pub fn new(n: usize, extras_per_env: usize) -> Self {
        Self {
            obs: vec![0.0; n * OBS_DIM],
            rewards: vec![0.0; n],
            dones: vec![false; n],
            terminal_obs: vec![0.0; n * OBS_DIM],
            extras: vec![0.0; n * extras_per_env],
        }
    }

    pub fn step_buffers(&mut self) -> StepBuffers<'_> {
        StepBuffers {
            obs: &mut self.obs,
            rewards: &mut self.rewards,
            dones: &mut self.dones,
            terminal_obs: &mut self.terminal_obs,
            extras: &mut self.extras,
        }
    }
}

pub struct EnvBatch {
    envs: Vec<Env>,
    pool: rayon::ThreadPool,
    faults: AtomicU64,
}

impl EnvBatch {
    /// `n` environments seeded `seed, seed+1, …` (hashed inside), stepped on `threads` threads (0 = all cores).
    pub fn new(
        robot: Arc<Robot>,
        config: EnvConfig,
        n: usize,
        seed: u64,
        threads: usize,
    ) -> Result<Self> {
        config.validate()?;
        if n == 0 {
            return Err(SimError::Config(InvalidConfig(
                "the number of environments must be at least 1".into(),
            )));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| {
                SimError::Config(InvalidConfig(format!(
                    "cannot start {threads} threads: {e}"
                )))
            })?;
        let config = Arc::new(config);
        let envs = pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|i| Env::new(robot.clone(), config.clone(), seed.wrapping_add(i as u64)))
                .collect()
        });
        Ok(Self {
            envs,
            pool,
            faults: AtomicU64::new(0),
        })
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    pub fn envs_mut(&mut self) -> &mut [Env] {
        &mut self.envs
    }

    /// Spreads the environments' first time-outs evenly over one episode: without it every environment resets in
    /// the same step and each rollout sees only one phase of the episode.
    pub fn stagger_episodes(&mut self) {
        let n = self.envs.len() as u64;
        for (i, env) in self.envs.iter_mut().enumerate() {
            let steps = env.config().episode_steps() as u64;
            env.advance_episode_clock((i as u64 * steps / n.max(1)) as u32);
        }
    }

    /// Environments reset because their physics failed, since construction.
    pub fn faults(&self) -> u64 {
        self.faults.load(Ordering::Relaxed)
    }

    /// Current observations (num_envs × OBS_DIM), with fresh noise.
    pub fn observe(&mut self, obs: &mut [f32]) {
        assert_eq!(
            obs.len(),
            self.envs.len() * OBS_DIM,
            "observation buffer size"
        );
        self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .zip(obs.par_chunks_exact_mut(OBS_DIM))
                .for_each(|(env, o)| env.observe(o.try_into().expect("chunk of OBS_DIM")));
        });
    }

    /// Steps every environment with its action; `reward` scores each environment's new state (before any reset)
    /// from the action it took, in parallel, and may fill that environment's row of `extras`.
    pub fn step<R>(&mut self, actions: &[f32], out: StepBuffers<'_>, reward: R)
    where
        R: Fn(&Env, &[f32; ACTION_DIM], &mut [f32]) -> f32 + Sync,
    {
        let n = self.envs.len();
        assert_eq!(actions.len(), n * ACTION_DIM, "action buffer size");
        assert!(out.obs.len() == n * OBS_DIM && out.terminal_obs.len() == n * OBS_DIM);
        assert!(out.rewards.len() == n && out.dones.len() == n);
        assert_eq!(
            out.extras.len() % n,
            0,
            "extras must have the same width for every environment"
        );
        let e = out.extras.len() / n;
        // par_chunks_mut panics on a zero chunk size; a one-element scratch row stands in when E = 0.
        let mut no_extras = vec![0.0; n];
        let (extras, e) = if e == 0 {
            (&mut no_extras[..], 1)
        } else {
            (out.extras, e)
        };
        let faults = &self.faults;
        self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .zip(actions.par_chunks_exact(ACTION_DIM))
                .zip(out.obs.par_chunks_exact_mut(OBS_DIM))
                .zip(out.terminal_obs.par_chunks_exact_mut(OBS_DIM))
                .zip(out.rewards.par_iter_mut())
                .zip(out.dones.par_iter_mut())
                .zip(extras.par_chunks_mut(e))
                .for_each(|((((((env, a), o), t), r), d), x)| {
                    let a: &[f32; ACTION_DIM] = a.try_into().expect("chunk of ACTION_DIM");
                    let o: &mut [f32; OBS_DIM] = o.try_into().expect("chunk of OBS_DIM");
                    let outcome = env.step(a);
                    if outcome.fault.is_some() {
                        faults.fetch_add(1, Ordering::Relaxed);
                        // The last good observation stands in for the broken one.
                        env.observe(t.try_into().expect("chunk of OBS_DIM"));
                        env.reset();
                        *r = 0.0;
                        *d = true;
                        x.fill(0.0);
                    } else {
                        *r = reward(env, a, x);
                        *d = outcome.time_out;
                        if outcome.time_out {
                            env.observe(t.try_into().expect("chunk of OBS_DIM"));
                            env.reset();
                        }
                    }
                    env.observe(o);
                });
        });
    }
}
