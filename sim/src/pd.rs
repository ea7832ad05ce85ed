//! The joint actuator: a PD position servo whose torque is clipped to the motor's torque–speed envelope.
//!
//! Torques are explicit (computed here, applied as generalised forces), so the applied torque is exactly
//! `clip(kp·(q_des − q) − kd·q̇)` and readable every physics step; rapier's implicit motors would hide it.
//!
//! Two models of where the clip happens ([`ActuatorModel`]): `ideal` clips every joint's torque to that joint's
//! limit, as Isaac Gym does; `motor` clips in the motors' space, for drives whose motors do not map one to one onto
//! the joints (a knee driven from a motor on the hip, so the hip motor gives τ_hip − τ_knee): the joint torques are
//! mapped to motor torques by the robot's torque map T, each motor's torque is clipped to its own limit and
//! torque–speed envelope at its own speed (ω = T⁻ᵀ q̇, the same power through both), and the result is mapped back
//! (τ = T⁻¹ τ_motor). On such a drive a demand over the hip motor's limit is lost torque, not only an event.

use crate::error::InvalidConfig;
use crate::robot::{NUM_JOINTS, NUM_LEGS};
use serde::{Deserialize, Serialize};

/// A per-joint value in the robot's TOML: one number for every joint, three for every leg (scap, hip, knee), or
/// twelve in joint order.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(try_from = "RawPerJoint", into = "RawPerJoint")]
pub struct PerJoint(pub [f32; NUM_JOINTS]);

#[derive(Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum RawPerJoint {
    One(f32),
    Many(Vec<f32>),
}

impl TryFrom<RawPerJoint> for PerJoint {
    type Error = InvalidConfig;
    fn try_from(raw: RawPerJoint) -> Result<Self, InvalidConfig> {
        match raw {
            RawPerJoint::One(v) => Ok(PerJoint([v; NUM_JOINTS])),
            RawPerJoint::Many(v) if v.len() == 3 => {
                Ok(PerJoint(std::array::from_fn(|j| v[j % 3])))
            }
            RawPerJoint::Many(v) if v.len() == NUM_JOINTS => {
                Ok(PerJoint(std::array::from_fn(|j| v[j])))
            }
            RawPerJoint::Many(v) => Err(InvalidConfig(format!(
                "expected one number, 3 (scap, hip, knee of every leg) or {NUM_JOINTS}, got {} numbers",
                v.len()
            ))),
        }
    }
}

impl From<PerJoint> for RawPerJoint {
    fn from(p: PerJoint) -> Self {
        if p.0.iter().all(|&v| v == p.0[0]) {
            RawPerJoint::One(p.0[0])
        } else {
            RawPerJoint::Many(p.0.to_vec())
        }
    }
}

/// Where the servo's torque is clipped: see the module documentation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActuatorModel {
    /// Every joint is clipped to its own limit.
    Ideal,
    /// Torques are clipped per motor through the torque map.
    Motor,
}

impl ActuatorModel {
    /// The name the TOML and the command lines use.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ideal => "ideal",
            Self::Motor => "motor",
        }
    }
}

impl std::str::FromStr for ActuatorModel {
    type Err = InvalidConfig;
    fn from_str(s: &str) -> Result<Self, InvalidConfig> {
        match s {
            "ideal" => Ok(Self::Ideal),
            "motor" => Ok(Self::Motor),
            other => Err(InvalidConfig(format!(
                "actuator model must be `ideal` or `motor`, got {other:?}"
            ))),
        }
    }
}

/// The robot's TOML `[actuators]` table: what the URDF cannot say about the drives.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// Position gain (N·m/rad); absent: [`default_kp`] of the legs' torque limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<f32>,
    /// Velocity gain (N·m·s/rad); absent: kp × [`DEFAULT_KD_PER_KP`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kd: Option<f32>,
    /// Peak torque (N·m); the URDF's `<limit effort>` of each joint when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_limit: Option<PerJoint>,
    /// Speed limit (rad/s); the URDF's `<limit velocity>` of each joint when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_limit: Option<PerJoint>,
    /// Fraction of the speed limit above which driving torque falls linearly to zero at the limit.
    pub torque_speed_knee: f32,
    pub armature: f32,
    pub damping: f32,
    /// Per-leg map from joint (scap, hip, knee) torques to the motors' torques, for drives that are not one motor
    /// per joint (e.g. a hip and knee driven in parallel). Absent: every joint is its own motor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_map: Option<[[f32; 3]; 3]>,
    /// Peak torque of the hip motor in motor space (N·m); the hip joint's torque limit when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hip_torque_limit: Option<f32>,
    /// `ideal` or `motor`; absent: `motor` when there is a torque map, `ideal` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ActuatorModel>,
}

/// The joint actuators of a robot, resolved from its TOML and URDF: gains shared by all joints, limits per joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuators {
    pub kp: f32,
    pub kd: f32,
    /// Peak torque per joint (N·m).
    pub torque_limit: [f32; NUM_JOINTS],
    /// Speed limit per joint (rad/s).
    pub velocity_limit: [f32; NUM_JOINTS],
    pub torque_speed_knee: f32,
    pub armature: f32,
    pub damping: f32,
    pub torque_map: Option<[[f32; 3]; 3]>,
    pub hip_torque_limit: f32,
    pub model: ActuatorModel,
    /// T⁻¹ and T⁻ᵀ of the torque map (motor torques to joint torques, joint speeds to motor speeds); present
    /// exactly when the map is invertible.
    motor_space: Option<MotorSpace>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct MotorSpace {
    inverse: [[f32; 3]; 3],
    inverse_transpose: [[f32; 3]; 3],
}

fn mul(m: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// The inverse of a 3×3 matrix by cofactors; none when it is (numerically) singular.
fn invert(m: &[[f32; 3]; 3]) -> Option<[[f32; 3]; 3]> {
    let c = |r: usize, k: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
        m[r1][k1] * m[r2][k2] - m[r1][k2] * m[r2][k1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let scale = m.iter().flatten().fold(0.0f32, |a, v| a.max(v.abs()));
    // The map is validated finite, so det is too.
    if det.abs() <= 1e-6 * scale.powi(3) {
        return None;
    }
    // inverse = adjugate / det, the adjugate being the transposed cofactor matrix.
    Some(std::array::from_fn(|r| {
        std::array::from_fn(|k| c(k, r) / det)
    }))
}

fn transpose(m: &[[f32; 3]; 3]) -> [[f32; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|k| m[k][r]))
}

/// kd / kp when the TOML gives no kd (s): legged_gym's ratio for the A1 and ANYmal (0.5 / 20, 2 / 80).
pub const DEFAULT_KD_PER_KP: f32 = 1.0 / 40.0;

/// The position gain that lets the policy ask for a leg's whole torque: the action moves a PD target at most
/// `ACTION_SCALE · ACTION_CLIP` (0.5 rad) from the joint angle, so kp · 0.5 rad is the most torque it can command;
/// kp = the largest hip or knee torque limit / 0.5 rad makes that the motor's limit.
pub fn default_kp(torque_limit: &[f32; NUM_JOINTS]) -> f32 {
    let reach = crate::action::ACTION_SCALE * crate::action::ACTION_CLIP;
    let leg = (0..NUM_JOINTS)
        .filter(|j| j % 3 != 0)
        .map(|j| torque_limit[j])
        .fold(0.0f32, f32::max);
    leg / reach
}

impl ActuatorConfig {
    /// Resolves the limits against the URDF's per-joint `effort` and `velocity`, and checks every range; the error
    /// names the bad value.
    pub fn resolve(
        &self,
        urdf_effort: &[f32; NUM_JOINTS],
        urdf_velocity: &[f32; NUM_JOINTS],
        joint_names: &[String],
    ) -> Result<Actuators, InvalidConfig> {
        let pick = |own: &Option<PerJoint>, urdf: &[f32; NUM_JOINTS], what: &str, attr: &str| {
            let v = own.as_ref().map_or(*urdf, |p| p.0);
            match v.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
                None => Ok(v),
                Some(j) if own.is_none() => Err(InvalidConfig(format!(
                    "joint {:?} has no usable <limit {attr}> in the URDF ({}): give actuators.{what} in the TOML",
                    joint_names.get(j).map_or("?", |s| s.as_str()),
                    v[j]
                ))),
                Some(j) => Err(InvalidConfig(format!(
                    "actuators.{what} of joint {:?} must be finite and > 0, got {}",
                    joint_names.get(j).map_or("?", |s| s.as_str()),
                    v[j]
                ))),
            }
        };
        let torque_limit = pick(&self.torque_limit, urdf_effort, "torque_limit", "effort")?;
        let velocity_limit = pick(
            &self.velocity_limit,
            urdf_velocity,
            "velocity_limit",
            "velocity",
        )?;
        let kp = self.kp.unwrap_or_else(|| default_kp(&torque_limit));
        let model = self.model.unwrap_or(if self.torque_map.is_some() {
            ActuatorModel::Motor
        } else {
            ActuatorModel::Ideal
        });
        let mut act = Actuators {
            kp,
            kd: self.kd.unwrap_or(kp * DEFAULT_KD_PER_KP),
            torque_limit,
            velocity_limit,
            torque_speed_knee: self.torque_speed_knee,
            armature: self.armature,
            damping: self.damping,
            torque_map: self.torque_map,
            hip_torque_limit: self.hip_torque_limit.unwrap_or(torque_limit[1]),
            model: ActuatorModel::Ideal,
            motor_space: self.torque_map.as_ref().and_then(|t| {
                invert(t).map(|inverse| MotorSpace {
                    inverse,
                    inverse_transpose: transpose(&inverse),
                })
            }),
        };
        act.validate()?;
        act.set_model(model)?;
        Ok(act)
    }
}

impl Actuators {
    /// Joint-space actuators without a torque map (tests, scripted robots).
    pub fn joint_space(
        kp: f32,
        kd: f32,
        torque_limit: [f32; NUM_JOINTS],
        velocity_limit: [f32; NUM_JOINTS],
    ) -> Self {
        Self {
            kp,
            kd,
            torque_limit,
            velocity_limit,
            torque_speed_knee: 0.0,
            armature: 0.0,
            damping: 0.0,
            torque_map: None,
            hip_torque_limit: torque_limit[1],
            model: ActuatorModel::Ideal,
            motor_space: None,
        }
    }

    /// Switches where the torque is clipped; `motor` needs an invertible torque map.
    pub fn set_model(&mut self, model: ActuatorModel) -> Result<(), InvalidConfig> {
        if model == ActuatorModel::Motor && self.motor_space.is_none() {
            return Err(InvalidConfig(match self.torque_map {
                None => "actuators.model = \"motor\" needs an actuators.torque_map".to_string(),
                Some(_) => "actuators.torque_map is singular: it cannot be the motor model's map"
                    .to_string(),
            }));
        }
        self.model = model;
        Ok(())
    }

    /// Checks the ranges; returns a description of the first bad value.
    pub fn validate(&self) -> Result<(), InvalidConfig> {
        let positive = [("kp", self.kp), ("hip_torque_limit", self.hip_torque_limit)];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidConfig(format!(
                    "actuators.{name} must be finite and > 0, got {v}"
                )));
            }
        }
        for (name, v) in [
            ("kd", self.kd),
            ("armature", self.armature),
            ("damping", self.damping),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(InvalidConfig(format!(
                    "actuators.{name} must be finite and >= 0, got {v}"
                )));
            }
        }
        for (name, v) in [
            ("torque_limit", &self.torque_limit),
            ("velocity_limit", &self.velocity_limit),
        ] {
            if let Some(j) = v.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(InvalidConfig(format!(
                    "actuators.{name}[{j}] must be finite and > 0, got {}",
                    v[j]
                )));
            }
        }
        if !(0.0..1.0).contains(&self.torque_speed_knee) {
            return Err(InvalidConfig(format!(
                "actuators.torque_speed_knee must be in [0, 1), got {}",
                self.torque_speed_knee
            )));
        }
        if self
            .torque_map
            .iter()
            .flatten()
            .flatten()
            .any(|v| !v.is_finite())
        {
            return Err(InvalidConfig(
                "actuators.torque_map has a non-finite entry".to_string(),
            ));
        }
        Ok(())
    }

    /// The largest torque magnitude joint `j`'s motor can give in the direction of `tau` at speed `qd`.
    #[inline]
    pub fn available_torque(&self, j: usize, tau: f32, qd: f32) -> f32 {
        self.envelope(self.torque_limit[j], self.velocity_limit[j], tau, qd)
    }

    /// The torque–speed envelope of a motor with peak torque `peak` and speed limit `vmax`.
    #[inline]
    fn envelope(&self, peak: f32, vmax: f32, tau: f32, qd: f32) -> f32 {
        let knee = self.torque_speed_knee * vmax;
        // Braking (torque against the motion) is never reduced: the motor can always resist.
        if tau * qd <= 0.0 || qd.abs() <= knee {
            return peak;
        }
        let frac = (vmax - qd.abs()) / (vmax - knee);
        peak * frac.clamp(0.0, 1.0)
    }

    /// The torque joint `j`'s servo applies for a position target.
    #[inline]
    pub fn torque(&self, j: usize, q_des: f32, q: f32, qd: f32) -> f32 {
        let raw = self.kp * (q_des - q) - self.kd * qd;
        let lim = self.available_torque(j, raw, qd);
        raw.clamp(-lim, lim)
    }

    /// The torques of leg `leg`'s (scap, hip, knee) servos for position targets, under the actuator model, and
    /// whether the leg's hip motor was asked for more than its peak torque (the paper's hip-torque-limit event:
    /// in `ideal`, the joint-clipped torques through the map; in `motor`, the demand before the motor clips it).
    #[inline]
    pub fn leg_torques(
        &self,
        leg: usize,
        q_des: [f32; 3],
        q: [f32; 3],
        qd: [f32; 3],
    ) -> ([f32; 3], bool) {
        let j0 = 3 * leg;
        match (self.model, &self.motor_space, &self.torque_map) {
            (ActuatorModel::Motor, Some(space), Some(t)) => {
                let raw: [f32; 3] =
                    std::array::from_fn(|i| self.kp * (q_des[i] - q[i]) - self.kd * qd[i]);
                let demand = mul(t, raw);
                let speed = mul(&space.inverse_transpose, qd);
                let clipped: [f32; 3] = std::array::from_fn(|r| {
                    let peak = if r == 1 {
                        self.hip_torque_limit
                    } else {
                        self.torque_limit[j0 + r]
                    };
                    let lim = self.envelope(peak, self.velocity_limit[j0 + r], demand[r], speed[r]);
                    demand[r].clamp(-lim, lim)
                });
                (
                    mul(&space.inverse, clipped),
                    demand[1].abs() > self.hip_torque_limit,
                )
            }
            _ => {
                let tau: [f32; 3] =
                    std::array::from_fn(|i| self.torque(j0 + i, q_des[i], q[i], qd[i]));
                let over = self.torque_map.is_some()
                    && self.real_torques(tau)[1].abs() > self.hip_torque_limit;
                (tau, over)
            }
        }
    }

    /// What the model clips, per joint index: the joint torques in `ideal`, the motor torques of each leg (through
    /// the torque map) in `motor`; each stays within [`clip_limits`](Self::clip_limits).
    pub fn clipped_torques(&self, tau: &[f32; NUM_JOINTS]) -> [f32; NUM_JOINTS] {
        if self.model == ActuatorModel::Ideal {
            return *tau;
        }
        let mut out = *tau;
        for leg in 0..NUM_LEGS {
            let m = self.real_torques([tau[3 * leg], tau[3 * leg + 1], tau[3 * leg + 2]]);
            out[3 * leg..3 * leg + 3].copy_from_slice(&m);
        }
        out
    }

    /// The peak of each of [`clipped_torques`](Self::clipped_torques): the joint limits, with the hip motor's own in
    /// `motor`.
    pub fn clip_limits(&self) -> [f32; NUM_JOINTS] {
        std::array::from_fn(|j| match self.model {
            ActuatorModel::Motor if j % 3 == 1 => self.hip_torque_limit,
            _ => self.torque_limit[j],
        })
    }

    /// The largest peak torque of any joint (N·m): a scale for plots and penalties.
    pub fn max_torque_limit(&self) -> f32 {
        self.torque_limit.iter().fold(0.0, |m, &v| m.max(v))
    }

    /// Motor torques of one leg given its joint (scap, hip, knee) torques: the joint torques themselves when every
    /// joint is its own motor.
    #[inline]
    pub fn real_torques(&self, leg: [f32; 3]) -> [f32; 3] {
        match &self.torque_map {
            Some(t) => [0, 1, 2].map(|r| t[r][0] * leg[0] + t[r][1] * leg[1] + t[r][2] * leg[2]),
            None => leg,
        }
    }

    /// Legs whose hip motor is asked for more than its peak torque: the paper's hip-torque-limit event. Only a drive
    /// with a torque map can be overloaded this way (a joint's own motor is clipped by the servo).
    #[inline]
    pub fn hip_overloads(&self, tau: &[f32; NUM_JOINTS]) -> usize {
        if self.torque_map.is_none() {
            return 0;
        }
        (0..NUM_LEGS)
            .filter(|l| {
                let m = self.real_torques([tau[3 * l], tau[3 * l + 1], tau[3 * l + 2]]);
                m[1].abs() > self.hip_torque_limit
            })
            .count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn act() -> Actuators {
        Actuators {
            kp: 200.0,
            kd: 3.0,
            torque_limit: [89.8; NUM_JOINTS],
            velocity_limit: [10.0; NUM_JOINTS],
            torque_speed_knee: 0.6,
            armature: 0.02,
            damping: 0.1,
            torque_map: Some(PARALLEL),
            hip_torque_limit: 89.8,
            model: ActuatorModel::Ideal,
            motor_space: None,
        }
    }

    const PARALLEL: [[f32; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]];

    fn motor() -> Actuators {
        let inverse = invert(&PARALLEL).unwrap();
        let mut a = Actuators {
            motor_space: Some(MotorSpace {
                inverse,
                inverse_transpose: transpose(&inverse),
            }),
            ..act()
        };
        a.set_model(ActuatorModel::Motor).unwrap();
        a
    }

    #[test]
    fn inverse_of_the_parallel_map() {
        // τ_hip,motor = τ_hip − τ_knee, so τ_hip = τ_hip,motor + τ_knee.
        let inv = invert(&PARALLEL).unwrap();
        assert_eq!(inv, [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]]);
        assert!(invert(&[[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [0.0, 1.0, -1.0]]).is_none());
        let m = [[2.0, 1.0, 0.0], [0.5, 3.0, -1.0], [0.0, 1.0, 4.0]];
        let i = invert(&m).unwrap();
        for r in 0..3 {
            let row = mul(&m, [i[0][r], i[1][r], i[2][r]]);
            for (k, v) in row.iter().enumerate() {
                assert!(
                    (v - if k == r { 1.0 } else { 0.0 }).abs() < 1e-5,
                    "{m:?} · {i:?}"
                );
            }
        }
    }

    #[test]
    fn the_motor_model_clips_the_hip_motor_not_the_hip_joint() {
        let (ideal, motor) = (act(), motor());
        // Hip asked for 80 N·m, knee for −40: each joint is within its 89.8, but the hip motor must give 120.
        let q_des = [0.0, 0.4, -0.2];
        let (tau, over) = ideal.leg_torques(0, q_des, [0.0; 3], [0.0; 3]);
        assert_eq!(tau, [0.0, 80.0, -40.0]);
        assert!(over, "the ideal model only reports the overload");
        let (tau, over) = motor.leg_torques(0, q_des, [0.0; 3], [0.0; 3]);
        assert!(over);
        // The hip motor gives its 89.8; the knee motor its 40, so the hip joint gets 89.8 − 40 = 49.8.
        assert!((tau[1] - 49.8).abs() < 1e-4, "{tau:?}");
        assert!((tau[2] + 40.0).abs() < 1e-4, "{tau:?}");
        assert!((motor.real_torques(tau)[1] - 89.8).abs() < 1e-4);
        // Within every motor's limit the two models agree.
        let small = [0.05, 0.1, 0.1];
        let qd = [0.5, -1.0, 2.0];
        let (a, over_a) = ideal.leg_torques(1, small, [0.0; 3], qd);
        let (b, over_b) = motor.leg_torques(1, small, [0.0; 3], qd);
        assert!(!over_a && !over_b);
        for i in 0..3 {
            assert!((a[i] - b[i]).abs() < 1e-4, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn each_motor_has_its_envelope_at_its_own_speed() {
        let motor = motor();
        // Hip and knee joints turning at +4 and +4 rad/s: the knee motor turns at q̇_hip + q̇_knee = 8 rad/s,
        // half-way between the envelope's knee (6) and the limit (10), so it drives with half its peak.
        let (tau, _) = motor.leg_torques(0, [0.0, 0.0, 1.0], [0.0; 3], [0.0, 4.0, 4.0]);
        let knee_motor = motor.real_torques(tau)[2];
        assert!((knee_motor - 44.9).abs() < 1e-3, "{tau:?}");
    }

    #[test]
    fn the_motor_model_needs_an_invertible_map() {
        let mut direct = Actuators::joint_space(100.0, 1.0, [10.0; NUM_JOINTS], [10.0; NUM_JOINTS]);
        let e = direct.set_model(ActuatorModel::Motor).unwrap_err();
        assert!(e.0.contains("torque_map"), "{e}");
        assert_eq!(
            "motor".parse::<ActuatorModel>().unwrap(),
            ActuatorModel::Motor
        );
        assert!("servo"
            .parse::<ActuatorModel>()
            .unwrap_err()
            .0
            .contains("servo"));
    }

    #[test]
    fn pd_law_inside_limits() {
        let a = act();
        assert!((a.torque(0, 0.1, 0.0, 1.0) - (200.0 * 0.1 - 3.0)).abs() < 1e-5);
    }

    #[test]
    fn clipped_at_peak_torque() {
        let a = act();
        assert_eq!(a.torque(0, 2.0, 0.0, 0.0), 89.8);
        assert_eq!(a.torque(0, -2.0, 0.0, 0.0), -89.8);
    }

    #[test]
    fn torque_speed_envelope() {
        let a = act();
        // Driving at 8 rad/s (half-way between knee 6 and limit 10): half the peak torque.
        assert!((a.torque(0, 5.0, 0.0, 8.0) - 44.9).abs() < 1e-3);
        // At and above the speed limit no driving torque is left...
        assert_eq!(a.torque(0, 5.0, 0.0, 10.0), 0.0);
        assert_eq!(a.torque(0, 5.0, 0.0, 12.0), 0.0);
        // ...but braking still has the full peak.
        assert_eq!(a.torque(0, -5.0, 0.0, 12.0), -89.8);
    }

    #[test]
    fn parallel_hip_knee_map() {
        let a = act();
        assert_eq!(a.real_torques([1.0, 10.0, 4.0]), [1.0, 6.0, 4.0]);
        let mut tau = [0.0; NUM_JOINTS];
        // Leg 0: hip 100 against knee 5 is 95 on the hip motor (over); leg 2: 100 with the knee 20 is 80 (within).
        tau[1] = 100.0;
        tau[2] = 5.0;
        tau[7] = 100.0;
        tau[8] = 20.0;
        assert_eq!(a.hip_overloads(&tau), 1);
        let direct = Actuators {
            torque_map: None,
            ..act()
        };
        assert_eq!(direct.real_torques([1.0, 10.0, 4.0]), [1.0, 10.0, 4.0]);
        assert_eq!(direct.hip_overloads(&tau), 0);
    }

    #[test]
    fn limits_per_joint_from_the_urdf_or_the_toml() {
        let cfg: ActuatorConfig = toml::from_str(
            "kp = 20.0\nkd = 0.5\ntorque_speed_knee = 0.6\narmature = 0.0\ndamping = 0.0\n\
             torque_limit = [20.0, 55.0, 55.0]\n",
        )
        .unwrap();
        let names: Vec<String> = (0..NUM_JOINTS).map(|j| format!("j{j}")).collect();
        let effort = [33.0; NUM_JOINTS];
        let mut velocity = [21.0; NUM_JOINTS];
        velocity[3] = 52.4;
        let a = cfg.resolve(&effort, &velocity, &names).unwrap();
        assert_eq!(a.torque_limit[3], 20.0);
        assert_eq!(a.torque_limit[4], 55.0);
        assert_eq!(a.velocity_limit[3], 52.4);
        assert_eq!(a.velocity_limit[4], 21.0);
        assert_eq!(a.hip_torque_limit, 55.0);
        assert_eq!(a.torque(3, 10.0, 0.0, 0.0), 20.0);
        velocity[5] = 0.0;
        let e = cfg.resolve(&effort, &velocity, &names).unwrap_err();
        assert!(e.0.contains("\"j5\"") && e.0.contains("velocity"), "{e}");
        let e = toml::from_str::<ActuatorConfig>(
            "kp = 20.0\nkd = 0.5\ntorque_speed_knee = 0.6\narmature = 0.0\ndamping = 0.0\n\
             torque_limit = [20.0, 55.0]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("got 2 numbers"), "{e}");
        let e = PerJoint::try_from(RawPerJoint::Many(vec![1.0; 5])).unwrap_err();
        assert!(e.0.contains("got 5 numbers"), "{e}");
    }

    #[test]
    fn gains_default_to_the_legs_torque_within_the_policys_reach() {
        let cfg: ActuatorConfig =
            toml::from_str("torque_speed_knee = 0.6\narmature = 0.0\ndamping = 0.0\n").unwrap();
        let names: Vec<String> = (0..NUM_JOINTS).map(|j| format!("j{j}")).collect();
        // The A1's URDF: 20 N·m abduction, 55 thigh and calf (the abduction's limit does not count).
        let effort: [f32; NUM_JOINTS] =
            std::array::from_fn(|j| if j % 3 == 0 { 20.0 } else { 55.0 });
        let a = cfg.resolve(&effort, &[21.0; NUM_JOINTS], &names).unwrap();
        assert_eq!((a.kp, a.kd), (110.0, 2.75));
        // At the policy's reach (a target 0.5 rad away) the PD asks for exactly the knee's limit.
        assert_eq!(a.torque(2, 0.5, 0.0, 0.0), 55.0);
        // Given, they stand.
        let own: ActuatorConfig = toml::from_str(
            "kp = 20.0\nkd = 0.5\ntorque_speed_knee = 0.6\narmature = 0.0\ndamping = 0.0\n",
        )
        .unwrap();
        let a = own.resolve(&effort, &[21.0; NUM_JOINTS], &names).unwrap();
        assert_eq!((a.kp, a.kd), (20.0, 0.5));
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut a = act();
        a.kp = -1.0;
        assert!(a.validate().unwrap_err().0.contains("kp"));
        let mut a = act();
        a.torque_speed_knee = 1.5;
        assert!(a.validate().unwrap_err().0.contains("torque_speed_knee"));
    }
}
