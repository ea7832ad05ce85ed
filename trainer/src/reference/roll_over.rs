//! A scripted self-righting reference: roll the body over its side, chosen by which side is already lower, then
//! fold into the sitting posture. It is a function of the observation alone (roll from the projected gravity, the
//! joint angles), so a learner can be taught it state by state (DAgger), and it is piecewise — not a network.
//!
//! Bands of the roll angle a = |atan2(g_y, −g_z)| (0 upright, 180° on the back); the low side is the one gravity
//! points to (g_y > 0: left), the left side when the body is level within `level_band`:
//! - a ≥ `tip_above` (on the back, the default): the legs take the fixed asymmetric posture `tip` — the front left
//!   hip pointing at the ground, the hind right swung forward, the scapulae turned diagonally — on which the body has
//!   no stable rest on its back and tips onto its right side, where the bands below take over. The trained
//!   self-right skill rocks off its back through the same diagonal; the angles are a hill climb from that posture
//!   (40 steps on 100 random drops). On 200 fresh drops within 1 rad of upside down the lift-and-sweep below
//!   ends 2 % feet-down, the tip 30.5 %; on uniformly random drops 44 % and 62.5 %;
//! - a ≥ `push_above` (on the back, with `tip_above` = 180): every leg swings its hip to `push_hip` with the knee
//!   folded, pointing at the ground, the scapulae inward: the body rises onto its knees. Once the high side's hips
//!   are there, the low side's legs fold out of the way (scapula neutral, hip 0, knee as sitting) and the high
//!   side's scapulae sweep outward, rolling the body over the low side's edge;
//! - `extend_above` ≤ a < `push_above` (on the side): the high side reaches for the ground beyond the body
//!   (standing posture) while the low side levers the body up on its back edge (hip at `push_hip`, scapula outward);
//! - `sit_above` ≤ a < `extend_above` (tilted, feet toward the ground): the low side extends (standing, scapula
//!   outward by `extend_scap`), the high side folds (sitting): the low side pushes the body level;
//! - a < `sit_above`: the sitting posture, the self-right skill's target.

use crate::act::Act;
use crate::reference::InvalidReference;
use serde::{Deserialize, Serialize};
use sim::observation::layout;
use sim::{ACTION_DIM, NUM_JOINTS, NUM_LEGS, OBS_DIM};

/// The angles of the reference (rad, except the bands in degrees of roll).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RollOverConfig {
    pub sit_above: f32,
    pub extend_above: f32,
    pub push_above: f32,
    /// |g_y| below which the body counts as level and rolls over its left side.
    pub level_band: f32,
    /// Hip angle of a leg pointing at the ground when on the back (in the leg's bend sense, as `tip`).
    pub push_hip: f32,
    /// Knee fold of a pushing leg: folded, the knee reaches the ground first and the hip lifts the body around it.
    pub push_knee: f32,
    /// Scapula of a pushing leg before and after the lift (+: outward).
    pub push_scap: f32,
    pub sweep_scap: f32,
    /// How close to `push_hip` the hips must be before the low side folds and the sweep starts: the high side's
    /// always, the low side's too while the roll is above `rolling_below` (the body is up on all four legs
    /// before it is tipped; a roll that stalls up there brings the low side back to push and tries again).
    pub lift_tolerance: f32,
    pub rolling_below: f32,
    /// Hip of the low side's legs once folded out of the way on the back (in the leg's bend sense).
    pub fold_hip: f32,
    /// The low side on its side: scapula outward and knee while it levers the body up.
    pub lever_scap: f32,
    pub lever_knee: f32,
    /// Scapula outward of the low side's extended legs in the tilted band.
    pub extend_scap: f32,
    /// a = gain·(q* − q); 10 puts the PD target on q* (within the action clip).
    pub gain: f32,
    /// Roll (degrees) above which the legs hold `tip` instead of the lift-and-sweep; 180 turns the tip off.
    pub tip_above: f32,
    /// Joint angles of the tip posture, in joint order (FL, FR, HL, HR × scapula, hip, knee); hips and knees in the
    /// leg's bend sense, as for a knee bent to negative angles (mirrored on a leg whose knee bends the other way).
    pub tip: [f32; NUM_JOINTS],
}

/// The tip posture: see the module doc.
const TIP: [f32; NUM_JOINTS] = [
    0.45, 2.6, -2.8, // FL
    -0.12, 2.51, -2.7, // FR
    -0.31, 1.86, -2.8, // HL
    -0.7, -1.8, -1.42, // HR
];

impl Default for RollOverConfig {
    fn default() -> Self {
        Self {
            sit_above: 30.0,
            extend_above: 53.0,
            push_above: 119.0,
            level_band: 0.1,
            push_hip: 2.6,
            push_knee: 2.6,
            push_scap: -0.7,
            sweep_scap: 0.7,
            lift_tolerance: 0.4,
            rolling_below: 180.0,
            fold_hip: 0.0,
            lever_scap: 0.583,
            lever_knee: 0.5,
            extend_scap: 0.317,
            gain: 10.0,
            tip_above: 119.0,
            tip: TIP,
        }
    }
}

/// A roll-over TOML that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RollOverError {
    #[error("cannot read roll-over angles {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("invalid roll-over angles {path}: {message}")]
    Invalid { path: String, message: String },
}

impl RollOverConfig {
    /// Reads and validates a TOML file of angles; fields left out keep their defaults.
    pub fn load(path: &std::path::Path) -> Result<Self, RollOverError> {
        let text = std::fs::read_to_string(path).map_err(|source| RollOverError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let invalid = |message: String| RollOverError::Invalid {
            path: path.display().to_string(),
            message,
        };
        let config: Self = toml::from_str(&text).map_err(|e| invalid(e.to_string()))?;
        config.validate().map_err(|e| invalid(e.0))?;
        Ok(config)
    }

    /// Bands ordered within 0–180°, angles finite and within ±π, gain positive; the message names the field.
    pub fn validate(&self) -> Result<(), InvalidReference> {
        let bands = [
            self.sit_above,
            self.extend_above,
            self.push_above,
            self.rolling_below,
        ];
        if !bands
            .iter()
            .all(|b| b.is_finite() && (0.0..=180.0).contains(b))
            || !bands.windows(2).all(|w| w[0] <= w[1])
        {
            return Err(InvalidReference(format!(
                "roll-over bands must satisfy 0 ≤ sit_above ≤ extend_above ≤ push_above ≤ rolling_below ≤ 180, \
                 got {bands:?}"
            )));
        }
        let angles = [
            ("level_band", self.level_band),
            ("push_hip", self.push_hip),
            ("push_knee", self.push_knee),
            ("push_scap", self.push_scap),
            ("sweep_scap", self.sweep_scap),
            ("lift_tolerance", self.lift_tolerance),
            ("fold_hip", self.fold_hip),
            ("lever_scap", self.lever_scap),
            ("lever_knee", self.lever_knee),
            ("extend_scap", self.extend_scap),
        ];
        for (name, v) in angles {
            if !v.is_finite() || v.abs() > std::f32::consts::PI {
                return Err(InvalidReference(format!(
                    "roll-over {name} must be finite and within ±π, got {v}"
                )));
            }
        }
        if !(self.tip_above.is_finite() && (0.0..=180.0).contains(&self.tip_above)) {
            return Err(InvalidReference(format!(
                "roll-over tip_above must be within 0–180°, got {}",
                self.tip_above
            )));
        }
        if let Some((j, v)) = self
            .tip
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite() || v.abs() > std::f32::consts::PI)
        {
            return Err(InvalidReference(format!(
                "roll-over tip[{j}] must be finite and within ±π, got {v}"
            )));
        }
        if !(self.gain.is_finite() && self.gain > 0.0 && self.gain <= 100.0) {
            return Err(InvalidReference(format!(
                "roll-over gain must be in (0, 100], got {}",
                self.gain
            )));
        }
        Ok(())
    }
}

/// The reference, with the robot's postures it folds into and extends to, its knees' bend sense and its joint
/// limits (every target is clamped into them).
#[derive(Clone, Debug)]
pub struct RollOver {
    config: RollOverConfig,
    sitting: [f32; NUM_JOINTS],
    standing: [f32; NUM_JOINTS],
    /// Per leg, +1 where the knee bends to negative angles (the sense the angles are written in), −1 elsewhere.
    out: [f32; NUM_LEGS],
    lower: [f32; NUM_JOINTS],
    upper: [f32; NUM_JOINTS],
}

/// +1 for a left leg, −1 for a right one; +1 front, −1 hind (joint order FL, FR, HL, HR).
#[cfg(test)]
fn side_front(leg: usize) -> (f32, f32) {
    (side(leg), if leg < 2 { 1.0 } else { -1.0 })
}

fn side(leg: usize) -> f32 {
    if leg.is_multiple_of(2) {
        1.0
    } else {
        -1.0
    }
}

impl RollOver {
    pub fn new(config: RollOverConfig, robot: &sim::Robot) -> Result<Self, InvalidReference> {
        config.validate()?;
        Ok(Self {
            config,
            sitting: *robot.sitting(),
            standing: *robot.standing(),
            out: robot.knee_bend().map(|b| -b),
            lower: robot.lower,
            upper: robot.upper,
        })
    }

    /// Joint targets into the joints' limits.
    fn clamped(&self, mut q: [f32; NUM_JOINTS]) -> [f32; NUM_JOINTS] {
        for (j, v) in q.iter_mut().enumerate() {
            *v = v.clamp(self.lower[j], self.upper[j]);
        }
        q
    }

    pub fn config(&self) -> &RollOverConfig {
        &self.config
    }

    /// The joint targets q* for an observation.
    pub fn targets(&self, obs: &[f32; OBS_DIM]) -> [f32; NUM_JOINTS] {
        let c = &self.config;
        let g = &obs[layout::GRAVITY..layout::GRAVITY + 3];
        let q = &obs[layout::Q..layout::Q + NUM_JOINTS];
        let roll = g[1].atan2(-g[2]).abs().to_degrees();
        let low_side = if g[1].abs() < c.level_band {
            1.0
        } else {
            g[1].signum()
        };
        let mut out = self.sitting;
        if roll < c.sit_above {
            return self.clamped(out);
        }
        if roll >= c.tip_above {
            for (j, v) in out.iter_mut().enumerate() {
                let sense = if j % 3 == 0 { 1.0 } else { self.out[j / 3] };
                *v = sense * c.tip[j];
            }
            return self.clamped(out);
        }
        let lifted = (0..NUM_LEGS).all(|leg| {
            (side(leg) == low_side && roll < c.rolling_below)
                || self.out[leg] * q[3 * leg + 1] > c.push_hip - c.lift_tolerance
        });
        for leg in 0..NUM_LEGS {
            // `front` is the hip's and knee's sense: the angles are written for a knee bent to negative angles.
            let (side, front) = (side(leg), self.out[leg]);
            let high = side != low_side;
            let pose = |p: &[f32; NUM_JOINTS]| [p[3 * leg], p[3 * leg + 1], p[3 * leg + 2]];
            let (sit, stand) = (pose(&self.sitting), pose(&self.standing));
            let leg_q = if roll < c.extend_above {
                if high {
                    sit
                } else {
                    [side * c.extend_scap, stand[1], stand[2]]
                }
            } else if roll < c.push_above {
                if high {
                    stand
                } else {
                    [
                        -side * c.lever_scap,
                        front * c.push_hip,
                        -front * c.lever_knee,
                    ]
                }
            } else if high || !lifted {
                let scap = if lifted && high {
                    c.sweep_scap
                } else {
                    c.push_scap
                };
                [-side * scap, front * c.push_hip, -front * c.push_knee]
            } else {
                [0.0, front * c.fold_hip, sit[2]]
            };
            out[3 * leg..3 * leg + 3].copy_from_slice(&leg_q);
        }
        self.clamped(out)
    }
}

impl Act for RollOver {
    type Scratch = ();

    fn scratch(&self) {}

    fn act(&self, obs: &[f32; OBS_DIM], _: &mut (), out: &mut [f32; ACTION_DIM]) {
        let target = self.targets(obs);
        for j in 0..ACTION_DIM {
            out[j] = self.config.gain * (target[j] - obs[layout::Q + j]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::Robot;
    use std::sync::Arc;

    fn reference(robot: &Robot) -> RollOver {
        RollOver::new(RollOverConfig::default(), robot).unwrap()
    }

    /// The reference with the lift-and-sweep on the back instead of the tip posture.
    fn sweeping(robot: &Robot) -> RollOver {
        let config = RollOverConfig {
            tip_above: 180.0,
            ..Default::default()
        };
        RollOver::new(config, robot).unwrap()
    }

    /// An observation with this projected gravity and these joint angles, everything else zero.
    fn obs(g: [f32; 3], q: &[f32; NUM_JOINTS]) -> [f32; OBS_DIM] {
        let mut o = [0.0; OBS_DIM];
        o[layout::GRAVITY..layout::GRAVITY + 3].copy_from_slice(&g);
        o[layout::Q..layout::Q + NUM_JOINTS].copy_from_slice(q);
        o
    }

    fn leg(q: &[f32; NUM_JOINTS], l: usize) -> [f32; 3] {
        [q[3 * l], q[3 * l + 1], q[3 * l + 2]]
    }

    #[test]
    fn upright_it_sits() {
        let robot = Robot::aidin8().unwrap();
        let r = reference(&robot);
        let t = r.targets(&obs([0.1, -0.2, -0.97], robot.standing()));
        assert_eq!(&t, robot.sitting());
    }

    #[test]
    fn on_the_back_it_lifts_on_all_legs_then_folds_the_low_side_and_sweeps_the_high_side() {
        let robot = Robot::aidin8().unwrap();
        let r = sweeping(&robot);
        let c = *r.config();
        // Rolled 175° with the left side lower (g_y > 0), legs sitting: every leg pushes, scapula inward.
        let (s, k) = (5f32.to_radians().sin(), 5f32.to_radians().cos());
        let t = r.targets(&obs([0.0, s, k], robot.sitting()));
        for l in 0..NUM_LEGS {
            let (side, front) = side_front(l);
            let want = [
                -side * c.push_scap,
                front * c.push_hip,
                -front * c.push_knee,
            ];
            assert_eq!(leg(&t, l), want, "leg {l} pushes");
            assert!(side * want[0] > 0.0, "the push is inward of the hip");
        }
        // The high (right) side's hips are up: the left folds away, the right sweeps outward.
        let mut q = *robot.sitting();
        for l in [1, 3] {
            q[3 * l + 1] = t[3 * l + 1];
        }
        let t = r.targets(&obs([0.0, s, k], &q));
        for l in [0, 2] {
            let (_, front) = side_front(l);
            assert_eq!(
                leg(&t, l),
                [0.0, front * c.fold_hip, robot.sitting()[3 * l + 2]]
            );
        }
        for l in [1, 3] {
            let (side, front) = side_front(l);
            assert_eq!(
                leg(&t, l),
                [
                    -side * c.sweep_scap,
                    front * c.push_hip,
                    -front * c.push_knee
                ]
            );
        }
    }

    #[test]
    fn on_the_back_it_holds_the_tip_posture_and_below_tip_above_the_bands_take_over() {
        let robot = Robot::aidin8().unwrap();
        let r = reference(&robot);
        let c = *r.config();
        // The tip is written for knees bent to negative angles: aidin8's hind knees bend the other way.
        let bend = robot.knee_bend();
        let mut tip = c.tip;
        for (j, v) in tip.iter_mut().enumerate() {
            if j % 3 != 0 {
                *v *= -bend[j / 3];
            }
        }
        assert_eq!(bend, [-1.0, -1.0, 1.0, 1.0]);
        assert_eq!(&tip[6..], &[-0.31, -1.86, 2.8, -0.7, 1.8, 1.42]);
        for deg in [c.tip_above, 150.0, 180.0] {
            let a = deg.to_radians();
            let t = r.targets(&obs([0.0, a.sin(), -a.cos()], robot.sitting()));
            assert_eq!(t, tip, "rolled {deg}°");
        }
        // Just below: on the side, as without the tip.
        let a = (c.tip_above - 1.0).to_radians();
        let o = obs([0.0, -a.sin(), -a.cos()], robot.sitting());
        assert_eq!(r.targets(&o), sweeping(&robot).targets(&o));
        assert_ne!(r.targets(&o), tip);
    }

    #[test]
    fn the_tip_rights_more_inverted_drops_than_the_lift_and_sweep() {
        // 20 drops within 1 rad of upside down: 6 against 0 when this was written.
        let robot = Arc::new(Robot::aidin8().unwrap());
        let cfg = crate::ars::eval::EvalConfig {
            episodes: 20,
            init: sim::InitKind::InvertedDrop,
            ..Default::default()
        };
        let tip =
            crate::ars::eval::evaluate(&reference(&robot), robot.clone(), &cfg).feet_down_rate;
        let sweep = crate::ars::eval::evaluate(&sweeping(&robot), robot, &cfg).feet_down_rate;
        assert!(
            tip >= 0.15 && tip > sweep,
            "tip {tip:.3} against the lift-and-sweep {sweep:.3}"
        );
    }

    #[test]
    fn the_low_side_is_the_side_gravity_points_to() {
        let robot = Robot::aidin8().unwrap();
        let r = reference(&robot);
        let c = *r.config();
        // 90° right side down (g_y = −1): the left (high) side reaches out standing, the right levers.
        let t = r.targets(&obs([0.0, -1.0, 0.0], robot.sitting()));
        for l in 0..NUM_LEGS {
            let (side, front) = side_front(l);
            let want = if side > 0.0 {
                leg(robot.standing(), l)
            } else {
                [
                    -side * c.lever_scap,
                    front * c.push_hip,
                    -front * c.lever_knee,
                ]
            };
            assert_eq!(leg(&t, l), want, "leg {l}");
        }
        // 45° left side down: the left legs extend with the scapula outward, the right ones sit.
        let a = 45f32.to_radians();
        let t = r.targets(&obs([0.0, a.sin(), -a.cos()], robot.sitting()));
        for l in 0..NUM_LEGS {
            let (side, _) = side_front(l);
            let st = leg(robot.standing(), l);
            let want = if side > 0.0 {
                [c.extend_scap, st[1], st[2]]
            } else {
                leg(robot.sitting(), l)
            };
            assert_eq!(leg(&t, l), want, "leg {l}");
        }
    }

    #[test]
    fn the_action_puts_the_pd_target_on_the_reference() {
        let robot = Robot::aidin8().unwrap();
        let r = reference(&robot);
        // Near the target, where the action clip does not bind.
        let q: [f32; NUM_JOINTS] = std::array::from_fn(|j| robot.sitting()[j] + 0.02);
        let o = obs([0.0, 0.0, -1.0], &q);
        let mut a = [0.0; ACTION_DIM];
        r.act(&o, &mut (), &mut a);
        let target = sim::action::joint_targets(&q, &a);
        for (j, (t, s)) in target.iter().zip(robot.sitting()).enumerate() {
            assert!((t - s).abs() < 1e-5, "joint {j}");
        }
    }

    #[test]
    fn more_random_drops_end_feet_down_than_with_the_sitting_tracker() {
        // The first 40 of the evaluation's drops (uniformly random orientation, random joints): 27 against 18 when
        // this was written (26 against 18 on the sim before rapier patches 6–10) — the bands that roll the body off its side and level it are where the gain is.
        let robot = Arc::new(Robot::aidin8().unwrap());
        let cfg = crate::ars::eval::EvalConfig {
            episodes: 40,
            ..Default::default()
        };
        let sitting = crate::reference::scripted::pose_tracker("sit", robot.sitting(), 10.0);
        let tracker = crate::ars::eval::evaluate(&sitting, robot.clone(), &cfg).feet_down_rate;
        let rolled = crate::ars::eval::evaluate(&reference(&robot), robot, &cfg).feet_down_rate;
        assert!(
            rolled >= tracker + 0.1,
            "roll-over {rolled:.3} against the sitting tracker {tracker:.3}"
        );
    }

    #[test]
    fn bad_angles_are_refused_with_the_field_named() {
        let unordered = RollOverConfig {
            extend_above: 130.0,
            ..Default::default()
        };
        assert!(unordered.validate().unwrap_err().0.contains("bands"));
        let nan = RollOverConfig {
            push_hip: f32::NAN,
            ..Default::default()
        };
        assert!(nan.validate().unwrap_err().0.contains("push_hip"));
        let gain = RollOverConfig {
            gain: 0.0,
            ..Default::default()
        };
        assert!(gain.validate().unwrap_err().0.contains("gain"));
        let mut tip = RollOverConfig::default();
        tip.tip[4] = 4.0;
        assert!(tip.validate().unwrap_err().0.contains("tip[4]"));
        let tip_above = RollOverConfig {
            tip_above: 200.0,
            ..Default::default()
        };
        assert!(tip_above.validate().unwrap_err().0.contains("tip_above"));
        let dir = std::env::temp_dir().join(format!("ars-roll-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.toml");
        std::fs::write(&path, "push_hip = 2.5\nwobble = 1\n").unwrap();
        assert!(RollOverConfig::load(&path)
            .unwrap_err()
            .to_string()
            .contains("wobble"));
        std::fs::write(&path, "push_hip = 2.5\n").unwrap();
        assert_eq!(RollOverConfig::load(&path).unwrap().push_hip, 2.5);
        std::fs::remove_dir_all(&dir).ok();
    }
}
