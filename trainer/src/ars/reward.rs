//! The reward terms of the paper's Table 1, each its own function, and their weighted sum for a task.
//!
//! Base height: the paper prints r_h = 1 if h < h_des with a positive weight, which would pay the robot for staying
//! low. We read it as the reward for having reached the height: r_h = 1 if h ≥ h_des (h_des defaults to the robot's
//! success height, 0.55 m for aidin8).
//!
//! Weights are per second, as in legged_gym/rsl_rl: a step's reward is Δt·Σ wᵢ rᵢ with Δt the policy period (0.01 s).
//! A uniform scale leaves the optimal policy unchanged, but it keeps returns, and so the critic's targets, of order 1–10:
//! unscaled (≈ 2.5 per step, returns ≈ 500) the value loss was ≈ 300, its gradient swamped the actor's under the global
//! norm clip of 1.0, and the 0.2 value clip let the critic move 0.2 per update towards targets hundreds away.

use serde::{Deserialize, Serialize};
use sim::pd::Actuators;
use sim::{RobotState, NUM_JOINTS};

/// The joint-position kernel K(e, α) = 1 / (e^{αe} + 2 + e^{−αe}) ∈ (0, 0.25].
pub fn kernel(e: f32, alpha: f32) -> f32 {
    // Written with cosh so that large |e| underflows to 0 instead of overflowing to inf/inf.
    let x = (alpha * e).abs().min(80.0);
    1.0 / (2.0 * x.cosh() + 2.0)
}

/// r_q: Σ_j K(q_task,j − q_j, α).
pub fn joint_position(q_task: &[f32; NUM_JOINTS], q: &[f32; NUM_JOINTS], alpha: f32) -> f32 {
    q_task
        .iter()
        .zip(q)
        .map(|(t, q)| kernel(t - q, alpha))
        .sum()
}

/// r_ori: ‖[0, 0, −1] − g‖², 0 upright and 4 upside down.
pub fn orientation(projected_gravity: &[f32; 3]) -> f32 {
    let g = projected_gravity;
    g[0] * g[0] + g[1] * g[1] + (g[2] + 1.0) * (g[2] + 1.0)
}

/// r_h: 1 once the base is at or above `h_des` (see the module doc for why not below).
pub fn base_height(height: f32, h_des: f32) -> f32 {
    if height >= h_des {
        1.0
    } else {
        0.0
    }
}

/// r_τ: ‖τ‖².
pub fn torque(tau: &[f32; NUM_JOINTS]) -> f32 {
    tau.iter().map(|t| t * t).sum()
}

/// r_a: ‖a‖².
pub fn action(a: &[f32; NUM_JOINTS]) -> f32 {
    a.iter().map(|v| v * v).sum()
}

/// r_v: Σ_j (|q̇_j| − q̇_lim,j)² over the joints faster than their limit.
pub fn joint_speed(qd: &[f32; NUM_JOINTS], limit: &[f32; NUM_JOINTS]) -> f32 {
    qd.iter()
        .zip(limit)
        .map(|(v, l)| (v.abs() - l).max(0.0).powi(2))
        .sum()
}

/// r_acc: ‖q̈‖².
pub fn joint_acceleration(qdd: &[f32; NUM_JOINTS]) -> f32 {
    qdd.iter().map(|v| v * v).sum()
}

/// r_lim: number of legs whose hip motor (through the robot's torque map) is asked for more than its peak torque,
/// as the simulator's actuator model counts it ([`sim::RobotState::hip_overloads`]); always 0 on a robot whose
/// every joint is its own motor.
pub fn hip_torque_limit(s: &RobotState) -> f32 {
    s.hip_overloads as f32
}

/// Index of the orientation term in [`TERM_NAMES`].
const ORIENTATION: usize = 1;

/// Names of the terms, in the order of [`Terms::values`] and of the paper's weight list.
pub const TERM_NAMES: [&str; 8] = [
    "joint_position",
    "orientation",
    "base_height",
    "torque",
    "action",
    "joint_speed",
    "joint_acceleration",
    "hip_torque_limit",
];

/// Weights w_q, w_ori, w_h, w_τ, w_a, w_v, w_acc, w_lim.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    pub joint_position: f32,
    pub orientation: f32,
    pub base_height: f32,
    pub torque: f32,
    pub action: f32,
    pub joint_speed: f32,
    pub joint_acceleration: f32,
    pub hip_torque_limit: f32,
}

impl Weights {
    pub fn as_array(&self) -> [f32; 8] {
        [
            self.joint_position,
            self.orientation,
            self.base_height,
            self.torque,
            self.action,
            self.joint_speed,
            self.joint_acceleration,
            self.hip_torque_limit,
        ]
    }

    pub fn validate(&self) -> Result<(), NonFiniteWeights> {
        if self.as_array().iter().any(|w| !w.is_finite()) {
            return Err(NonFiniteWeights(self.clone()));
        }
        Ok(())
    }
}

/// Reward weights with a NaN or infinite entry; the message lists every weight by name.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("reward weights must be finite, got {0:?}")]
pub struct NonFiniteWeights(pub Weights);

/// The unweighted value of every term for one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Terms {
    pub values: [f32; 8],
    /// Base tilted less than [`UPRIGHT_TILT`]: opens the posture terms of an upright-gated reward.
    pub upright: bool,
}

/// Tilt below which the robot counts as upright, for gated rewards and success (30°).
pub const UPRIGHT_TILT: f32 = 30.0 * std::f32::consts::PI / 180.0;

/// What a reward needs besides the state: the task's target posture and thresholds.
#[derive(Clone, Debug)]
pub struct RewardSpec {
    pub weights: Weights,
    pub q_task: [f32; NUM_JOINTS],
    pub alpha: f32,
    pub h_des: f32,
    pub velocity_limit: [f32; NUM_JOINTS],
    /// The robot's actuators: the hip-torque event maps joint torques to motor torques through them.
    pub actuators: Actuators,
    /// The policy period Δt that turns per-second weights into a per-step reward.
    pub dt: f32,
    /// SingleNet's staged reward (Smith et al., the paper's §3: "only rewards orientation when the robot is not
    /// upright"): while tilted more than [`UPRIGHT_TILT`] the orientation term is the whole reward; once upright
    /// every term counts.
    pub upright_gate: bool,
}

impl RewardSpec {
    pub fn new(
        weights: Weights,
        q_task: [f32; NUM_JOINTS],
        alpha: f32,
        h_des: f32,
        act: &Actuators,
        dt: f32,
    ) -> Self {
        Self {
            weights,
            q_task,
            alpha,
            h_des,
            velocity_limit: act.velocity_limit,
            actuators: act.clone(),
            dt,
            upright_gate: false,
        }
    }

    pub fn terms(&self, s: &RobotState, a: &[f32; NUM_JOINTS]) -> Terms {
        Terms {
            values: [
                joint_position(&self.q_task, &s.q, self.alpha),
                orientation(&s.projected_gravity),
                base_height(s.height, self.h_des),
                torque(&s.tau),
                action(a),
                joint_speed(&s.qd, &self.velocity_limit),
                joint_acceleration(&s.qdd),
                hip_torque_limit(s),
            ],
            upright: s.is_upright(UPRIGHT_TILT),
        }
    }

    /// r = Δt·Σ wᵢ rᵢ (only the orientation term while an upright-gated robot is not upright).
    pub fn total(&self, t: &Terms) -> f32 {
        let closed = self.upright_gate && !t.upright;
        let sum: f32 = self
            .weights
            .as_array()
            .iter()
            .zip(&t.values)
            .enumerate()
            .filter(|(i, _)| !closed || *i == ORIENTATION)
            .map(|(_, (w, r))| w * r)
            .sum();
        self.dt * sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_weights_are_named() {
        let mut w = Weights {
            joint_position: 1.0,
            orientation: -5.0,
            base_height: 1.0,
            torque: -1e-4,
            action: -1e-3,
            joint_speed: -1.0,
            joint_acceleration: -1e-7,
            hip_torque_limit: -1.0,
        };
        assert!(w.validate().is_ok());
        w.torque = f32::NAN;
        let e = w.validate().unwrap_err().to_string();
        assert!(e.contains("torque: NaN"), "{e}");
    }

    #[test]
    fn kernel_by_hand() {
        assert!((kernel(0.0, 2.0) - 0.25).abs() < 1e-7);
        // e = 0.5, α = 2: 1 / (e + 2 + 1/e) with e = exp(1).
        let e1 = std::f32::consts::E;
        assert!((kernel(0.5, 2.0) - 1.0 / (e1 + 2.0 + 1.0 / e1)).abs() < 1e-7);
        assert_eq!(kernel(-0.5, 2.0), kernel(0.5, 2.0));
        assert!(kernel(1e6, 2.0) >= 0.0 && kernel(1e6, 2.0) < 1e-30);
    }

    #[test]
    fn joint_position_sums_the_kernel() {
        let t = [0.0; NUM_JOINTS];
        let mut q = [0.0; NUM_JOINTS];
        assert!((joint_position(&t, &q, 2.0) - 3.0).abs() < 1e-6);
        q[0] = 0.5;
        let expect = 11.0 * 0.25 + kernel(0.5, 2.0);
        assert!((joint_position(&t, &q, 2.0) - expect).abs() < 1e-6);
    }

    #[test]
    fn orientation_by_hand() {
        assert_eq!(orientation(&[0.0, 0.0, -1.0]), 0.0);
        assert_eq!(orientation(&[0.0, 0.0, 1.0]), 4.0);
        assert!((orientation(&[0.0, 1.0, 0.0]) - 2.0).abs() < 1e-7);
    }

    #[test]
    fn base_height_rewards_reaching_the_height() {
        assert_eq!(base_height(0.60, 0.55), 1.0);
        assert_eq!(base_height(0.30, 0.55), 0.0);
    }

    #[test]
    fn torque_action_acceleration_by_hand() {
        let mut v = [0.0; NUM_JOINTS];
        v[0] = 3.0;
        v[5] = -4.0;
        assert_eq!(torque(&v), 25.0);
        assert_eq!(action(&v), 25.0);
        assert_eq!(joint_acceleration(&v), 25.0);
    }

    #[test]
    fn joint_speed_counts_only_the_excess() {
        let mut qd = [0.0; NUM_JOINTS];
        qd[0] = 12.0;
        qd[1] = -11.0;
        qd[2] = 9.0;
        assert_eq!(joint_speed(&qd, &[10.0; NUM_JOINTS]), 4.0 + 1.0);
    }

    #[test]
    fn hip_torque_limit_is_the_simulators_count() {
        let s = RobotState {
            hip_overloads: 2,
            ..Default::default()
        };
        assert_eq!(hip_torque_limit(&s), 2.0);
        assert_eq!(hip_torque_limit(&RobotState::default()), 0.0);
    }

    #[test]
    fn weighted_sum() {
        let w = Weights {
            joint_position: 1.0,
            orientation: -5.0,
            base_height: 1.0,
            torque: -1e-5,
            action: -0.025,
            joint_speed: -1.0,
            joint_acceleration: -1e-6,
            hip_torque_limit: -1.0,
        };
        let t = Terms {
            values: [3.0, 4.0, 0.0, 1e4, 4.0, 0.0, 1e6, 1.0],
            upright: true,
        };
        let spec = RewardSpec {
            weights: w,
            q_task: [0.0; NUM_JOINTS],
            alpha: 2.0,
            h_des: 0.55,
            velocity_limit: [10.0; NUM_JOINTS],
            actuators: sim::Robot::aidin8().unwrap().actuators().clone(),
            dt: 0.01,
            upright_gate: false,
        };
        assert!((spec.total(&t) - 0.01 * (3.0 - 20.0 - 0.1 - 0.1 - 1.0 - 1.0)).abs() < 1e-6);
        // Gated (SingleNet): while not upright only orientation counts.
        let gated = RewardSpec {
            upright_gate: true,
            ..spec.clone()
        };
        assert_eq!(gated.total(&t), spec.total(&t));
        let fallen = Terms {
            upright: false,
            values: [3.0, 4.0, 1.0, 1e4, 4.0, 0.0, 1e6, 1.0],
        };
        assert!((gated.total(&fallen) - 0.01 * -20.0).abs() < 1e-6);
        assert!((spec.total(&fallen) - gated.total(&fallen)).abs() > 1e-3);
    }
}
