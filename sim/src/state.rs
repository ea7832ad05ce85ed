//! The robot's state as a controller or a reward sees it, in SI units.

use crate::robot::{NUM_JOINTS, NUM_LEGS};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// Simulated time since the world was built (s).
    pub time: f64,
    /// Base position in the world (m), z up.
    pub base_pos: [f32; 3],
    /// Base orientation as a unit quaternion (w, x, y, z), body to world.
    pub base_quat: [f32; 4],
    /// Base linear velocity in the body frame (m/s).
    pub lin_vel: [f32; 3],
    /// Base angular velocity in the body frame (rad/s).
    pub ang_vel: [f32; 3],
    /// Gravity direction in the body frame, unit length: (0, 0, −1) when upright.
    pub projected_gravity: [f32; 3],
    /// Joint positions (rad), joint velocities (rad/s), finite-difference accelerations (rad/s²) over the last
    /// physics step, and the torques applied in that step (N·m).
    pub q: [f32; NUM_JOINTS],
    pub qd: [f32; NUM_JOINTS],
    pub qdd: [f32; NUM_JOINTS],
    pub tau: [f32; NUM_JOINTS],
    /// Legs whose hip motor was asked for more than its peak torque in that step (the paper's hip-torque-limit
    /// event; always 0 on a robot whose every joint is its own motor). See [`crate::pd::Actuators::leg_torques`].
    #[serde(default)]
    pub hip_overloads: u32,
    /// Base height above the terrain directly under the base (m).
    pub height: f32,
    /// Per-foot contact with the terrain, legs FL, FR, HL, HR.
    pub foot_contact: [bool; NUM_LEGS],
    /// Collider pairs in contact: robot–terrain, and robot–robot (self-collisions).
    pub terrain_contacts: u32,
    pub self_contacts: u32,
}

impl RobotState {
    /// Roll and pitch (rad) from the projected gravity: zero when upright.
    pub fn roll_pitch(&self) -> (f32, f32) {
        let g = self.projected_gravity;
        (
            (-g[1]).atan2(-g[2]),
            g[0].atan2((g[1] * g[1] + g[2] * g[2]).sqrt()),
        )
    }

    /// True when the base is upright within `max_tilt` radians.
    pub fn is_upright(&self, max_tilt: f32) -> bool {
        -self.projected_gravity[2] >= max_tilt.cos()
    }
}
