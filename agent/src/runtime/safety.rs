//! Safety checks on every PD period: joint soft limits on the targets (position and PD torque), a joint speed
//! limit (while the drive pushes a joint over it, sustained), finiteness of policy outputs, and fall / recovery detection from projected gravity and base height.

use sim::{RobotState, NUM_JOINTS};

use super::config::{FallDetection, SoftLimits};
use crate::robot::RobotInfo;

/// What the fall detector saw at this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FallUpdate {
    None,
    /// Just fell (once per fall).
    Fell,
    /// Back up after a fall, `duration_s` (robot time) after it was detected.
    Recovered {
        duration_s: f32,
    },
}

pub struct Safety {
    lower: [f32; NUM_JOINTS],
    upper: [f32; NUM_JOINTS],
    velocity: [f32; NUM_JOINTS],
    velocity_hold_s: f64,
    /// Robot time since which some joint has been driven over `velocity` without a break.
    over_since: Option<f64>,
    torque: [f32; NUM_JOINTS],
    kp: f32,
    kd: f32,
    /// −g_z thresholds: cos of the tilts.
    fallen_below: f32,
    upright_above: f32,
    min_height: f32,
    success_height: f32,
    hold_s: f64,
    fallen_at: Option<f64>,
    upright_since: Option<f64>,
}

impl Safety {
    pub fn new(info: &RobotInfo, limits: &SoftLimits, fall: &FallDetection) -> Safety {
        let m = limits.position_margin;
        Safety {
            lower: info.lower.map(|l| l + m),
            upper: info.upper.map(|u| u - m),
            velocity: limits
                .velocity
                .map_or(info.velocity_limit.map(|v| 1.5 * v), |v| [v; NUM_JOINTS]),
            velocity_hold_s: limits.velocity_hold_s as f64,
            over_since: None,
            torque: limits.torque.map_or(info.torque_limit, |t| [t; NUM_JOINTS]),
            kp: info.kp,
            kd: info.kd,
            fallen_below: fall.max_tilt_deg.to_radians().cos(),
            upright_above: fall.recovered_tilt_deg.to_radians().cos(),
            min_height: fall
                .min_height
                .unwrap_or(super::config::FALLEN_HEIGHT_FRACTION * info.success_height),
            success_height: info.success_height,
            hold_s: fall.hold_s as f64,
            fallen_at: None,
            upright_since: None,
        }
    }

    /// Keeps targets inside the soft position limits and caps the PD torque they ask for at the torque limit.
    pub fn limit_targets(&self, q_des: &mut [f32; NUM_JOINTS], s: &RobotState) {
        for (j, target) in q_des.iter_mut().enumerate() {
            let mut t = target.clamp(self.lower[j], self.upper[j]);
            let tau = self.kp * (t - s.q[j]) - self.kd * s.qd[j];
            let lim = self.torque[j];
            if tau.abs() > lim {
                t = s.q[j] + (tau.clamp(-lim, lim) + self.kd * s.qd[j]) / self.kp;
            }
            *target = t;
        }
    }

    /// The joint that trips the speed limit, with its speed: a NaN at once; else a joint over the limit while its
    /// drive pushes it faster (τ·q̇ > 0), once some joint has done so for the hold time. A fall or a landing whips
    /// the legs past the limit while the servos brake; that is not a fault of the controller. Feed every period.
    pub fn velocity_violation(&mut self, s: &RobotState) -> Option<(usize, f32)> {
        if let Some(j) = s.qd.iter().position(|v| v.is_nan()) {
            return Some((j, s.qd[j]));
        }
        let driven = |j: usize| s.qd[j].abs() > self.velocity[j] && s.tau[j] * s.qd[j] > 0.0;
        let Some(j) = (0..NUM_JOINTS)
            .filter(|&j| driven(j))
            .max_by(|&a, &b| s.qd[a].abs().total_cmp(&s.qd[b].abs()))
        else {
            self.over_since = None;
            return None;
        };
        let since = *self.over_since.get_or_insert(s.time);
        (s.time - since >= self.velocity_hold_s).then_some((j, s.qd[j]))
    }

    pub fn is_fallen(&self) -> bool {
        self.fallen_at.is_some()
    }

    /// Feeds one state; reports a fall once, and a recovery once the robot has stood upright for the hold time.
    pub fn update_fall(&mut self, s: &RobotState) -> FallUpdate {
        let up = -s.projected_gravity[2];
        match self.fallen_at {
            None => {
                if up < self.fallen_below || s.height < self.min_height {
                    self.fallen_at = Some(s.time);
                    self.upright_since = None;
                    return FallUpdate::Fell;
                }
            }
            Some(t_fall) => {
                if up >= self.upright_above && s.height >= self.success_height {
                    let since = *self.upright_since.get_or_insert(s.time);
                    if s.time - since >= self.hold_s {
                        self.fallen_at = None;
                        self.upright_since = None;
                        return FallUpdate::Recovered {
                            duration_s: (s.time - t_fall) as f32,
                        };
                    }
                } else {
                    self.upright_since = None;
                }
            }
        }
        FallUpdate::None
    }
}

/// True when every value is finite: the gate between a policy's output and the joints.
#[inline]
pub fn all_finite(a: &[f32]) -> bool {
    a.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> RobotInfo {
        RobotInfo {
            name: "test".into(),
            standing: [0.0; NUM_JOINTS],
            lower: [-1.0; NUM_JOINTS],
            upper: [1.0; NUM_JOINTS],
            kp: 100.0,
            kd: 2.0,
            torque_limit: [50.0; NUM_JOINTS],
            velocity_limit: [10.0; NUM_JOINTS],
            success_height: 0.5,
        }
    }

    fn upright(time: f64, height: f32) -> RobotState {
        RobotState {
            time,
            height,
            projected_gravity: [0.0, 0.0, -1.0],
            ..Default::default()
        }
    }

    #[test]
    fn targets_stay_inside_position_and_torque_limits() {
        let s = Safety::new(&info(), &SoftLimits::default(), &FallDetection::default());
        let mut st = RobotState::default();
        st.qd[1] = 5.0;
        let mut q = [0.0; NUM_JOINTS];
        q[0] = 3.0; // beyond the position limit, and asks 98 N·m
        q[1] = 0.2; // 100·0.2 − 2·5 = 10 N·m: untouched
        q[2] = -0.9; // −90 N·m: capped
        s.limit_targets(&mut q, &st);
        assert!((q[0] - 0.5).abs() < 1e-6, "capped to 50 N·m: {}", q[0]);
        assert!((q[1] - 0.2).abs() < 1e-6);
        assert!((q[2] + 0.5).abs() < 1e-6);
        let mut q = [0.0; NUM_JOINTS];
        q[3] = 0.995;
        st.q[3] = 0.99;
        s.limit_targets(&mut q, &st);
        assert!(
            (q[3] - 0.98).abs() < 1e-6,
            "kept inside the margin: {}",
            q[3]
        );
    }

    #[test]
    fn speed_limit_trips_when_driven_and_sustained_or_on_nan() {
        // Soft limit 15 rad/s (1.5 × 10), held 20 ms.
        let mut s = Safety::new(&info(), &SoftLimits::default(), &FallDetection::default());
        let at = |time: f64, j: usize, qd: f32, tau: f32| {
            let mut st = RobotState {
                time,
                ..Default::default()
            };
            st.qd[j] = qd;
            st.tau[j] = tau;
            st
        };
        assert_eq!(s.velocity_violation(&at(0.0, 4, 0.0, 0.0)), None);
        // A fall whips the joint at 40 rad/s while the servo brakes: never a trip.
        for k in 0..40 {
            assert_eq!(
                s.velocity_violation(&at(k as f64 * 0.0025, 4, -40.0, 30.0)),
                None
            );
        }
        // Driven over the limit for 17.5 ms, then under: no trip, and the hold starts again.
        for k in 0..8 {
            let t = 0.1 + k as f64 * 0.0025;
            assert_eq!(s.velocity_violation(&at(t, 4, -16.0, -5.0)), None, "{k}");
        }
        assert_eq!(s.velocity_violation(&at(0.12, 4, 14.0, 5.0)), None);
        assert_eq!(
            s.velocity_violation(&at(0.1225, 4, -16.0, -5.0)),
            None,
            "restarted"
        );
        // Sustained: trips after 20 ms, naming the fastest driven joint.
        for k in 1..8 {
            let t = 0.1225 + k as f64 * 0.0025;
            assert_eq!(s.velocity_violation(&at(t, 4, -16.0, -5.0)), None);
        }
        let mut st = at(0.1425, 4, -16.0, -5.0);
        (st.qd[9], st.tau[9]) = (20.0, 1.0);
        (st.qd[2], st.tau[2]) = (30.0, -10.0);
        assert_eq!(s.velocity_violation(&st), Some((9, 20.0)));
        // A NaN trips at once.
        let mut s = Safety::new(&info(), &SoftLimits::default(), &FallDetection::default());
        assert_eq!(
            s.velocity_violation(&at(0.0, 7, f32::NAN, 0.0))
                .map(|v| v.0),
            Some(7)
        );
        // A zero hold trips at the first driven period over.
        let limits = SoftLimits {
            velocity_hold_s: 0.0,
            ..SoftLimits::default()
        };
        let mut s = Safety::new(&info(), &limits, &FallDetection::default());
        assert_eq!(
            s.velocity_violation(&at(0.0, 3, 15.5, 2.0)),
            Some((3, 15.5))
        );
        assert!(all_finite(&[1.0, 2.0]) && !all_finite(&[1.0, f32::INFINITY]));
    }

    #[test]
    fn fall_once_then_recovery_after_the_hold() {
        let mut s = Safety::new(&info(), &SoftLimits::default(), &FallDetection::default());
        assert_eq!(s.update_fall(&upright(0.0, 0.6)), FallUpdate::None);
        let mut on_back = upright(1.0, 0.2);
        on_back.projected_gravity = [0.0, 0.0, 1.0];
        assert_eq!(s.update_fall(&on_back), FallUpdate::Fell);
        on_back.time = 1.1;
        assert_eq!(s.update_fall(&on_back), FallUpdate::None, "reported once");
        assert_eq!(s.update_fall(&upright(2.0, 0.6)), FallUpdate::None);
        assert_eq!(
            s.update_fall(&upright(2.3, 0.4)),
            FallUpdate::None,
            "too low: hold restarts"
        );
        assert_eq!(s.update_fall(&upright(2.4, 0.6)), FallUpdate::None);
        assert_eq!(
            s.update_fall(&upright(2.9, 0.6)),
            FallUpdate::Recovered { duration_s: 1.9 }
        );
        assert!(!s.is_fallen());
    }
}
