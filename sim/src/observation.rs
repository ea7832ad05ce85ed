//! The policy's 45-dim observation (paper §2): base linear and angular velocity (body frame), projected gravity,
//! joint positions, joint velocities and the previous action — written once, used by training and by the robot.

use crate::error::InvalidConfig;
use crate::robot::NUM_JOINTS;
use crate::state::RobotState;
use rand::Rng;
use serde::{Deserialize, Serialize};

pub const OBS_DIM: usize = 9 + 3 * NUM_JOINTS;

/// Where each part sits in the observation vector.
pub mod layout {
    use super::NUM_JOINTS;
    pub const LIN_VEL: usize = 0;
    pub const ANG_VEL: usize = 3;
    pub const GRAVITY: usize = 6;
    pub const Q: usize = 9;
    pub const QD: usize = Q + NUM_JOINTS;
    pub const PREV_ACTION: usize = QD + NUM_JOINTS;
}

/// Uniform observation noise half-widths (paper Table 2), SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObsNoise {
    pub joint_pos: f32,
    pub joint_vel: f32,
    pub lin_vel: f32,
    pub ang_vel: f32,
    pub gravity: f32,
}

impl Default for ObsNoise {
    fn default() -> Self {
        Self {
            joint_pos: 0.01,
            joint_vel: 1.5,
            lin_vel: 0.1,
            ang_vel: 0.2,
            gravity: 0.0,
        }
    }
}

impl ObsNoise {
    pub fn none() -> Self {
        Self {
            joint_pos: 0.0,
            joint_vel: 0.0,
            lin_vel: 0.0,
            ang_vel: 0.0,
            gravity: 0.0,
        }
    }

    pub fn validate(&self) -> Result<(), InvalidConfig> {
        let all = [
            self.joint_pos,
            self.joint_vel,
            self.lin_vel,
            self.ang_vel,
            self.gravity,
        ];
        if all.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(InvalidConfig(format!(
                "observation noise must be finite and >= 0, got {self:?}"
            )));
        }
        Ok(())
    }

    /// Adds uniform noise in place.
    pub fn apply(&self, obs: &mut [f32; OBS_DIM], rng: &mut impl Rng) {
        use layout::*;
        let mut add = |range: std::ops::Range<usize>, half: f32| {
            if half > 0.0 {
                for v in &mut obs[range] {
                    *v += rng.random_range(-half..=half);
                }
            }
        };
        add(LIN_VEL..LIN_VEL + 3, self.lin_vel);
        add(ANG_VEL..ANG_VEL + 3, self.ang_vel);
        add(GRAVITY..GRAVITY + 3, self.gravity);
        add(Q..Q + NUM_JOINTS, self.joint_pos);
        add(QD..QD + NUM_JOINTS, self.joint_vel);
    }
}

/// Writes the noiseless observation of `state` with the previous action.
pub fn build_observation(
    state: &RobotState,
    prev_action: &[f32; NUM_JOINTS],
    out: &mut [f32; OBS_DIM],
) {
    use layout::*;
    out[LIN_VEL..LIN_VEL + 3].copy_from_slice(&state.lin_vel);
    out[ANG_VEL..ANG_VEL + 3].copy_from_slice(&state.ang_vel);
    out[GRAVITY..GRAVITY + 3].copy_from_slice(&state.projected_gravity);
    out[Q..Q + NUM_JOINTS].copy_from_slice(&state.q);
    out[QD..QD + NUM_JOINTS].copy_from_slice(&state.qd);
    out[PREV_ACTION..PREV_ACTION + NUM_JOINTS].copy_from_slice(prev_action);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn layout_is_the_papers() {
        let mut s = RobotState {
            lin_vel: [1.0, 2.0, 3.0],
            ang_vel: [4.0, 5.0, 6.0],
            projected_gravity: [0.0, 0.0, -1.0],
            ..Default::default()
        };
        s.q[0] = 0.5;
        s.qd[11] = -7.0;
        let mut a = [0.0; NUM_JOINTS];
        a[3] = 0.25;
        let mut o = [0.0; OBS_DIM];
        build_observation(&s, &a, &mut o);
        assert_eq!(OBS_DIM, 45);
        assert_eq!(&o[0..9], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 0.0, 0.0, -1.0]);
        assert_eq!(o[9], 0.5);
        assert_eq!(o[9 + 12 + 11], -7.0);
        assert_eq!(o[9 + 24 + 3], 0.25);
    }

    #[test]
    fn noise_stays_in_its_ranges() {
        let n = ObsNoise::default();
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let (mut max_q, mut max_qd, mut max_v, mut max_w) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
        for _ in 0..2000 {
            let mut o = [0.0; OBS_DIM];
            n.apply(&mut o, &mut rng);
            max_v = o[0..3].iter().fold(max_v, |m, v| m.max(v.abs()));
            max_w = o[3..6].iter().fold(max_w, |m, v| m.max(v.abs()));
            assert_eq!(&o[6..9], &[0.0; 3]);
            max_q = o[9..21].iter().fold(max_q, |m, v| m.max(v.abs()));
            max_qd = o[21..33].iter().fold(max_qd, |m, v| m.max(v.abs()));
            assert_eq!(
                &o[33..45],
                &[0.0; 12],
                "the previous action is known exactly"
            );
        }
        // Bounded by the half-widths and actually reaching near them.
        for (m, h) in [(max_v, 0.1), (max_w, 0.2), (max_q, 0.01), (max_qd, 1.5)] {
            assert!(m <= h && m > 0.9 * h, "{m} vs {h}");
        }
    }
}
