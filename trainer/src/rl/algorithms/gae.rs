//! Generalised advantage estimation with time-limit bootstrapping (rsl_rl semantics).
//!
//! Rollouts are laid out `[t][env]`. Time is the only termination, so a time-out is not a true end:
//! its reward gets `gamma * V(terminal_obs)` added (the value the episode would have continued
//! with), and the recursion is cut there because the next row of that env belongs to a new episode.

/// `rewards[i] += gamma * terminal_values[i]` wherever `time_outs[i]`.
pub fn bootstrap_time_outs(
    rewards: &mut [f32],
    time_outs: &[bool],
    terminal_values: &[f32],
    gamma: f32,
) {
    for ((r, &t), &v) in rewards.iter_mut().zip(time_outs).zip(terminal_values) {
        if t {
            *r += gamma * v;
        }
    }
}

/// Fills `advantages` and `returns` (= advantages + values) for a `[t][env]` rollout of
/// `rewards.len() / num_envs` steps. `dones[t][e]` cuts the recursion after step t; `last_values`
/// are the values of the observations after the final step.
#[allow(clippy::too_many_arguments)]
pub fn compute_gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[bool],
    last_values: &[f32],
    gamma: f32,
    lambda: f32,
    advantages: &mut [f32],
    returns: &mut [f32],
) {
    let num_envs = last_values.len();
    if num_envs == 0 {
        return;
    }
    let steps = rewards.len() / num_envs;
    for (e, &last) in last_values.iter().enumerate() {
        let mut next_adv = 0.0f32;
        let mut next_value = last;
        for t in (0..steps).rev() {
            let i = t * num_envs + e;
            let not_done = if dones[i] { 0.0 } else { 1.0 };
            let delta = rewards[i] + not_done * gamma * next_value - values[i];
            next_adv = delta + not_done * gamma * lambda * next_adv;
            advantages[i] = next_adv;
            returns[i] = next_adv + values[i];
            next_value = values[i];
        }
    }
}

/// `(a - mean) / (std + 1e-8)` in place, with the unbiased standard deviation (as torch's `std`).
pub fn normalize_advantages(advantages: &mut [f32]) {
    let n = advantages.len();
    if n < 2 {
        return;
    }
    let mean = advantages.iter().map(|&a| a as f64).sum::<f64>() / n as f64;
    let var = advantages
        .iter()
        .map(|&a| (a as f64 - mean).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    let inv = 1.0 / (var.sqrt() + 1e-8);
    for a in advantages.iter_mut() {
        *a = ((*a as f64 - mean) * inv) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_matches_hand_computation_with_a_time_out_in_the_middle() {
        // Two envs, three steps, gamma = lambda = 0.5. Env 0 times out after step 1 with
        // V(terminal_obs) = 10; env 1 never does.
        let (gamma, lambda) = (0.5, 0.5);
        let mut rewards = vec![1.0, 0.0, 1.0, 0.0, 1.0, 2.0];
        let values = vec![1.0, 1.0, 2.0, 1.0, 3.0, 1.0];
        let dones = vec![false, false, true, false, false, false];
        let terminal_values = vec![0.0, 0.0, 10.0, 99.0, 0.0, 0.0];
        bootstrap_time_outs(&mut rewards, &dones, &terminal_values, gamma);
        assert_eq!(
            rewards,
            vec![1.0, 0.0, 6.0, 0.0, 1.0, 2.0],
            "only the time-out row is bootstrapped"
        );

        let last_values = vec![4.0, 2.0];
        let mut adv = vec![0.0; 6];
        let mut ret = vec![0.0; 6];
        compute_gae(
            &rewards,
            &values,
            &dones,
            &last_values,
            gamma,
            lambda,
            &mut adv,
            &mut ret,
        );

        // Env 0: t2: d = 1 + .5*4 - 3 = 0, A = 0.  t1 (time-out): d = 6 - 2 = 4, A = 4 (cut).
        //        t0: d = 1 + .5*2 - 1 = 1, A = 1 + .25*4 = 2.
        // Env 1: t2: d = 2 + .5*2 - 1 = 2, A = 2.  t1: d = 0 + .5*1 - 1 = -.5, A = -.5 + .25*2 = 0.
        //        t0: d = 0 + .5*1 - 1 = -.5, A = -.5 + 0 = -.5.
        let expected_adv = [2.0, -0.5, 4.0, 0.0, 0.0, 2.0];
        let expected_ret = [3.0, 0.5, 6.0, 1.0, 3.0, 3.0];
        for i in 0..6 {
            assert!(
                (adv[i] - expected_adv[i]).abs() < 1e-6,
                "adv[{i}] = {} want {}",
                adv[i],
                expected_adv[i]
            );
            assert!(
                (ret[i] - expected_ret[i]).abs() < 1e-6,
                "ret[{i}] = {} want {}",
                ret[i],
                expected_ret[i]
            );
        }
    }

    #[test]
    fn normalized_advantages_have_zero_mean_unit_std() {
        let mut a = vec![1.0, 2.0, 3.0, 4.0, 10.0];
        normalize_advantages(&mut a);
        let mean: f32 = a.iter().sum::<f32>() / 5.0;
        let var: f32 = a.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / 4.0;
        assert!(mean.abs() < 1e-6);
        assert!((var.sqrt() - 1.0).abs() < 1e-5);
    }
}
