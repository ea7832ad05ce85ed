//! Scripted reference controllers written as policy networks, so that they run through the same evaluation and
//! runtime as a trained policy: what a learned skill must beat.

use agent::policy::{Activation, Controller, Layer, Mlp};
use sim::observation::layout;
use sim::{ACTION_DIM, NUM_JOINTS, OBS_DIM};

/// A linear policy that drives every joint straight to `posture`: a = gain·(q* − q), so that with the action scale
/// 0.1 and gain 10 the PD target is the posture itself (until the action clip bounds each step's move).
pub fn pose_tracker(name: &str, posture: &[f32; NUM_JOINTS], gain: f32) -> Controller {
    let mut weights = vec![0.0; ACTION_DIM * OBS_DIM];
    let mut bias = vec![0.0; ACTION_DIM];
    for j in 0..ACTION_DIM {
        weights[j * OBS_DIM + layout::Q + j] = -gain;
        bias[j] = gain * posture[j];
    }
    let mlp = Mlp::new(
        name,
        vec![OBS_DIM, ACTION_DIM],
        Activation::Elu,
        None,
        vec![Layer { weights, bias }],
    )
    .expect("a 45→12 linear layer always has consistent shapes");
    Controller::single(mlp)
}

/// A policy whose action is always zero: the PD target follows the joints, so the robot goes limp.
pub fn limp() -> Controller {
    pose_tracker("limp", &[0.0; NUM_JOINTS], 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tracker_puts_the_target_on_the_posture() {
        // Within half a radian of the posture, where the action clip does not bind.
        let q: [f32; NUM_JOINTS] = std::array::from_fn(|j| 0.3 - 0.02 * j as f32);
        let posture: [f32; NUM_JOINTS] = std::array::from_fn(|j| q[j] + 0.04 * j as f32 - 0.2);
        let c = pose_tracker("t", &posture, 10.0);
        let mut obs = [0.0; OBS_DIM];
        obs[layout::Q..layout::Q + NUM_JOINTS].copy_from_slice(&q);
        let mut a = [0.0; ACTION_DIM];
        c.act(&obs, &mut c.scratch(), &mut a);
        let target = sim::action::joint_targets(&q, &a);
        for j in 0..NUM_JOINTS {
            assert!((target[j] - posture[j]).abs() < 1e-5, "joint {j}");
        }
    }
}
