//! The interface between PPO and a batch of environments stepped together.

/// A batch of `num_envs` environments stepped in lock-step. [`crate::envs::robot_env::RobotEnv`] implements it for the robot sim;
/// [`crate::rl::test_envs::point_mass::PointMassEnv`] is the in-crate test task.
pub trait VecEnv {
    fn num_envs(&self) -> usize;
    fn obs_dim(&self) -> usize;
    fn act_dim(&self) -> usize;
    /// Current observations, row-major num_envs x obs_dim.
    fn observations(&self, out: &mut [f32]);
    /// Applies one action per env (row-major num_envs x act_dim). Writes the reward of the step and `time_outs[i] = true`
    /// where env i hit its time limit; such an env has been reset, `observations()` now gives its new first observation and
    /// `terminal_obs` (num_envs x obs_dim) holds, for those rows only, the last observation before the reset (for
    /// bootstrapping). Time is the only termination.
    fn step(
        &mut self,
        actions: &[f32],
        rewards: &mut [f32],
        time_outs: &mut [bool],
        terminal_obs: &mut [f32],
    );
    /// Means of named quantities (reward terms, success rate...) accumulated since the last call, for logging.
    fn drain_stats(&mut self) -> Vec<(String, f64)>;
}
