//! The joint actuator: a PD position servo whose torque is clipped to the motor's torque–speed envelope.
//!
//! Torques are explicit (computed here, applied as generalised forces), so the applied torque is exactly
//! `clip(kp·(q_des − q) − kd·q̇)` and readable every physics step; rapier's implicit motors would hide it.

use serde::{Deserialize, Serialize};

/// Actuator parameters, shared by all joints of a robot (the robot's TOML `[actuators]` table).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Actuators {
    pub kp: f32,
    pub kd: f32,
    pub torque_limit: f32,
    pub velocity_limit: f32,
    /// Fraction of `velocity_limit` above which driving torque falls linearly to zero at the limit.
    pub torque_speed_knee: f32,
    pub armature: f32,
    pub damping: f32,
    /// Per-leg map from simulated (scap, hip, knee) torques to the real motors' torques.
    pub torque_map: [[f32; 3]; 3],
    pub hip_torque_limit: f32,
}

impl Actuators {
    /// Checks the ranges; returns a description of the first bad value.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("kp", self.kp),
            ("torque_limit", self.torque_limit),
            ("velocity_limit", self.velocity_limit),
            ("hip_torque_limit", self.hip_torque_limit),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("actuators.{name} must be finite and > 0, got {v}"));
            }
        }
        for (name, v) in [
            ("kd", self.kd),
            ("armature", self.armature),
            ("damping", self.damping),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("actuators.{name} must be finite and >= 0, got {v}"));
            }
        }
        if !(0.0..1.0).contains(&self.torque_speed_knee) {
            return Err(format!(
                "actuators.torque_speed_knee must be in [0, 1), got {}",
                self.torque_speed_knee
            ));
        }
        if self.torque_map.iter().flatten().any(|v| !v.is_finite()) {
            return Err("actuators.torque_map has a non-finite entry".into());
        }
        Ok(())
    }

    /// The largest torque magnitude the motor can give in the direction of `tau` at speed `qd`.
    #[inline]
    pub fn available_torque(&self, tau: f32, qd: f32) -> f32 {
        let knee = self.torque_speed_knee * self.velocity_limit;
        // Braking (torque against the motion) is never reduced: the motor can always resist.
        if tau * qd <= 0.0 || qd.abs() <= knee {
            return self.torque_limit;
        }
        let frac = (self.velocity_limit - qd.abs()) / (self.velocity_limit - knee);
        self.torque_limit * frac.clamp(0.0, 1.0)
    }

    /// The torque the servo applies for a position target.
    #[inline]
    pub fn torque(&self, q_des: f32, q: f32, qd: f32) -> f32 {
        let raw = self.kp * (q_des - q) - self.kd * qd;
        let lim = self.available_torque(raw, qd);
        raw.clamp(-lim, lim)
    }

    /// Real-motor torques of one leg given the simulated (scap, hip, knee) torques.
    pub fn real_torques(&self, leg: [f32; 3]) -> [f32; 3] {
        let t = &self.torque_map;
        [0, 1, 2].map(|r| t[r][0] * leg[0] + t[r][1] * leg[1] + t[r][2] * leg[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn act() -> Actuators {
        Actuators {
            kp: 200.0,
            kd: 3.0,
            torque_limit: 89.8,
            velocity_limit: 10.0,
            torque_speed_knee: 0.6,
            armature: 0.02,
            damping: 0.1,
            torque_map: [[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]],
            hip_torque_limit: 89.8,
        }
    }

    #[test]
    fn pd_law_inside_limits() {
        let a = act();
        assert!((a.torque(0.1, 0.0, 1.0) - (200.0 * 0.1 - 3.0)).abs() < 1e-5);
    }

    #[test]
    fn clipped_at_peak_torque() {
        let a = act();
        assert_eq!(a.torque(2.0, 0.0, 0.0), 89.8);
        assert_eq!(a.torque(-2.0, 0.0, 0.0), -89.8);
    }

    #[test]
    fn torque_speed_envelope() {
        let a = act();
        // Driving at 8 rad/s (half-way between knee 6 and limit 10): half the peak torque.
        assert!((a.torque(5.0, 0.0, 8.0) - 44.9).abs() < 1e-3);
        // At and above the speed limit no driving torque is left...
        assert_eq!(a.torque(5.0, 0.0, 10.0), 0.0);
        assert_eq!(a.torque(5.0, 0.0, 12.0), 0.0);
        // ...but braking still has the full peak.
        assert_eq!(a.torque(-5.0, 0.0, 12.0), -89.8);
    }

    #[test]
    fn parallel_hip_knee_map() {
        let a = act();
        assert_eq!(a.real_torques([1.0, 10.0, 4.0]), [1.0, 6.0, 4.0]);
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut a = act();
        a.kp = -1.0;
        assert!(a.validate().unwrap_err().contains("kp"));
        let mut a = act();
        a.torque_speed_knee = 1.5;
        assert!(a.validate().unwrap_err().contains("torque_speed_knee"));
    }
}
