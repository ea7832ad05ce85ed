//! The behaviour selector's environment (paper §2.2): an environment (the robot's, or a test task) where the action is
//! the index of the frozen skill that acts this step. The skills run through the agent's runtime on the raw
//! observation, exactly as on the robot, so the selector learns on the hierarchical controller it is shipped in.

use crate::rl::vec_env::VecEnv;
use agent::policy::{Controller, Scratch};

/// π_base's skill order: the selector's output `k` runs `SKILLS[k]`.
pub const SKILLS: [&str; 2] = ["selfright", "standup"];

#[derive(Debug, thiserror::Error)]
pub enum SelectorEnvError {
    #[error("the selector needs at least 2 skills, got {0}")]
    SkillCount(usize),
    #[error("skill {index} maps {obs} observations to {act} actions; the environment needs {want_obs} → {want_act}")]
    SkillShape {
        index: usize,
        obs: usize,
        act: usize,
        want_obs: usize,
        want_act: usize,
    },
}

pub struct SelectorEnv<E: VecEnv> {
    env: E,
    skills: Vec<(Controller, Scratch)>,
    obs: Vec<f32>,
    actions: Vec<f32>,
    /// Steps each skill was chosen since the last `drain_stats`.
    chosen: Vec<u64>,
}

impl<E: VecEnv> SelectorEnv<E> {
    /// `skills[k]` acts when the selector outputs `k`; for the robot, in [`SKILLS`] order.
    pub fn new(env: E, skills: Vec<Controller>) -> Result<Self, SelectorEnvError> {
        if skills.len() < 2 {
            return Err(SelectorEnvError::SkillCount(skills.len()));
        }
        let (od, ad) = (env.obs_dim(), env.act_dim());
        for (index, s) in skills.iter().enumerate() {
            if s.obs_dim() != od || s.act_dim() != ad {
                return Err(SelectorEnvError::SkillShape {
                    index,
                    obs: s.obs_dim(),
                    act: s.act_dim(),
                    want_obs: od,
                    want_act: ad,
                });
            }
        }
        let n = env.num_envs();
        Ok(Self {
            env,
            chosen: vec![0; skills.len()],
            skills: skills
                .into_iter()
                .map(|c| {
                    let s = c.scratch();
                    (c, s)
                })
                .collect(),
            obs: vec![0.0; n * od],
            actions: vec![0.0; n * ad],
        })
    }
}

impl<E: VecEnv> VecEnv for SelectorEnv<E> {
    fn num_envs(&self) -> usize {
        self.env.num_envs()
    }

    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }

    fn act_dim(&self) -> usize {
        1
    }

    fn observations(&self, out: &mut [f32]) {
        self.env.observations(out);
    }

    fn step(
        &mut self,
        choices: &[f32],
        rewards: &mut [f32],
        time_outs: &mut [bool],
        terminal_obs: &mut [f32],
    ) {
        self.env.observations(&mut self.obs);
        let last = self.skills.len() - 1;
        let (od, ad) = (self.env.obs_dim(), self.env.act_dim());
        for (i, &c) in choices.iter().enumerate() {
            // The categorical policy sends an exact index; anything else is a bug upstream, kept in range anyway.
            let k = if c.is_finite() {
                (c.round().max(0.0) as usize).min(last)
            } else {
                0
            };
            self.chosen[k] += 1;
            let (skill, scratch) = &mut self.skills[k];
            skill.act(
                &self.obs[i * od..(i + 1) * od],
                scratch,
                &mut self.actions[i * ad..(i + 1) * ad],
            );
        }
        self.env
            .step(&self.actions, rewards, time_outs, terminal_obs);
    }

    fn drain_stats(&mut self) -> Vec<(String, f64)> {
        let mut out = self.env.drain_stats();
        let total = self.chosen.iter().sum::<u64>().max(1) as f64;
        // Index k is SKILLS[k] on the robot.
        for (k, n) in self.chosen.iter_mut().enumerate() {
            out.push((format!("selector/skill{k}"), *n as f64 / total));
            *n = 0;
        }
        out
    }
}
