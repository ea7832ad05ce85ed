//! Rollout storage: one iteration's transitions, `[t][env]` row-major, allocated once.

/// Everything PPO keeps per transition.
#[derive(Debug, Clone)]
pub struct RolloutStorage {
    pub horizon: usize,
    pub num_envs: usize,
    pub obs_dim: usize,
    pub action_width: usize,
    pub param_width: usize,
    /// Observations as the networks saw them (normalised and clipped).
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    /// Step rewards, time-outs already bootstrapped.
    pub rewards: Vec<f32>,
    pub dones: Vec<bool>,
    pub values: Vec<f32>,
    pub log_probs: Vec<f32>,
    /// Distribution parameters of the policy that acted (for KL).
    pub dist_params: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    /// The teacher's actions for the same states (zeros without a teacher).
    pub teacher_actions: Vec<f32>,
    /// Steps written in this iteration.
    pub step: usize,
}

impl RolloutStorage {
    pub fn new(
        horizon: usize,
        num_envs: usize,
        obs_dim: usize,
        action_width: usize,
        param_width: usize,
    ) -> Self {
        let n = horizon * num_envs;
        Self {
            horizon,
            num_envs,
            obs_dim,
            action_width,
            param_width,
            obs: vec![0.0; n * obs_dim],
            actions: vec![0.0; n * action_width],
            rewards: vec![0.0; n],
            dones: vec![false; n],
            values: vec![0.0; n],
            log_probs: vec![0.0; n],
            dist_params: vec![0.0; n * param_width],
            advantages: vec![0.0; n],
            returns: vec![0.0; n],
            teacher_actions: vec![0.0; n * action_width],
            step: 0,
        }
    }

    /// Transitions held when full.
    pub fn len(&self) -> usize {
        self.horizon * self.num_envs
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Copies the transitions `indices` into `batch` (resized as needed, reused across calls).
    pub fn gather(&self, indices: &[usize], batch: &mut Minibatch) {
        let (od, aw, pw) = (self.obs_dim, self.action_width, self.param_width);
        batch.resize(indices.len(), od, aw, pw);
        for (row, &i) in indices.iter().enumerate() {
            batch.obs[row * od..(row + 1) * od].copy_from_slice(&self.obs[i * od..(i + 1) * od]);
            batch.actions[row * aw..(row + 1) * aw]
                .copy_from_slice(&self.actions[i * aw..(i + 1) * aw]);
            batch.teacher_actions[row * aw..(row + 1) * aw]
                .copy_from_slice(&self.teacher_actions[i * aw..(i + 1) * aw]);
            batch.dist_params[row * pw..(row + 1) * pw]
                .copy_from_slice(&self.dist_params[i * pw..(i + 1) * pw]);
            batch.log_probs[row] = self.log_probs[i];
            batch.values[row] = self.values[i];
            batch.returns[row] = self.returns[i];
            batch.advantages[row] = self.advantages[i];
        }
    }
}

/// One mini-batch in flat host buffers, ready to become tensors.
#[derive(Debug, Clone, Default)]
pub struct Minibatch {
    pub size: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub teacher_actions: Vec<f32>,
    pub dist_params: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
    pub returns: Vec<f32>,
    pub advantages: Vec<f32>,
}

impl Minibatch {
    fn resize(&mut self, size: usize, obs_dim: usize, action_width: usize, param_width: usize) {
        self.size = size;
        self.obs.resize(size * obs_dim, 0.0);
        self.actions.resize(size * action_width, 0.0);
        self.teacher_actions.resize(size * action_width, 0.0);
        self.dist_params.resize(size * param_width, 0.0);
        for v in [
            &mut self.log_probs,
            &mut self.values,
            &mut self.returns,
            &mut self.advantages,
        ] {
            v.resize(size, 0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_copies_whole_rows_of_every_field() {
        let mut s = RolloutStorage::new(2, 3, 2, 1, 2);
        for i in 0..s.len() {
            s.obs[2 * i] = i as f32;
            s.obs[2 * i + 1] = -(i as f32);
            s.actions[i] = 10.0 + i as f32;
            s.dist_params[2 * i + 1] = 20.0 + i as f32;
            s.log_probs[i] = 30.0 + i as f32;
            s.returns[i] = 40.0 + i as f32;
        }
        let mut b = Minibatch::default();
        s.gather(&[5, 0], &mut b);
        assert_eq!(b.size, 2);
        assert_eq!(b.obs, vec![5.0, -5.0, 0.0, 0.0]);
        assert_eq!(b.actions, vec![15.0, 10.0]);
        assert_eq!(b.dist_params, vec![0.0, 25.0, 0.0, 20.0]);
        assert_eq!((b.log_probs[0], b.returns[1]), (35.0, 40.0));
    }
}
