//! Scripted reference controllers written as policy networks, so that they run through the same evaluation and
//! runtime as a trained policy: what a learned skill must beat.

use crate::reference::InvalidReference;
use agent::policy::{Activation, Controller, Layer, Mlp};
use sim::observation::layout;
use sim::{ACTION_DIM, NUM_JOINTS, NUM_LEGS, OBS_DIM};

/// A linear policy that drives every joint straight to `posture`: a = gain·(q* − q), so that with the action scale
/// 0.1 and gain 10 the PD target is the posture itself (until the action clip bounds each step's move).
pub fn pose_tracker(name: &str, posture: &[f32; NUM_JOINTS], gain: f32) -> Controller {
    // No levelling and no crouch: the knees' sense plays no part.
    balance_tracker(name, posture, gain, Balance::default(), &[1.0; NUM_LEGS])
}

/// How far the legs swing with the base's tilt: the leg angle that keeps a leg vertical in the world is −roll at the
/// scapula and −pitch at the hip, i.e. `g_y` and `−g_x` of the projected gravity (unit vector, body frame) for
/// small tilts; a gain above 1 steps the feet out beyond the vertical, toward the fall.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Balance {
    pub k_roll: f32,
    pub k_pitch: f32,
    /// Rate terms: the scapulae move by −d_roll·ω_x and the hips by −d_pitch·ω_y (rad per rad/s, body frame).
    pub d_roll: f32,
    pub d_pitch: f32,
    /// Levelling: each leg extends by `level`·(s·g_y + f·g_x) rad of knee (the hip follows by half, keeping the
    /// foot under it), s = +1 left / −1 right, f = +1 front / −1 hind: the low side pushes, the high side gives.
    pub level: f32,
    /// Hip and knee offsets (rad) added to the posture of the front legs: a crouched stance lowers the centre of mass
    /// and leaves the knees room to extend when levelling. In the leg's bend sense: as written for a knee bent to
    /// negative angles, mirrored for one bent to positive angles (a negative knee offset folds either).
    pub crouch_front: [f32; 2],
    /// The same for the hind legs.
    pub crouch_hind: [f32; 2],
}

impl Balance {
    /// The largest gain accepted: beyond it every tilt saturates the joints.
    pub const MAX_GAIN: f32 = 10.0;

    /// The largest crouch offset accepted (rad): beyond it the stance is another posture, not the task's.
    pub const MAX_CROUCH: f32 = 0.5;

    /// The posture offset of joint `j` (scapulae: none).
    fn crouch(&self, j: usize) -> f32 {
        let pair = if j / 3 < 2 {
            self.crouch_front
        } else {
            self.crouch_hind
        };
        match j % 3 {
            0 => 0.0,
            k => pair[k - 1],
        }
    }

    /// Checks every gain is finite and within ±[`Self::MAX_GAIN`] and every crouch offset within
    /// ±[`Self::MAX_CROUCH`]; the message names them all.
    pub fn validate(&self) -> Result<(), InvalidReference> {
        let gains = [
            self.k_roll,
            self.k_pitch,
            self.d_roll,
            self.d_pitch,
            self.level,
        ];
        if !gains
            .iter()
            .all(|k| k.is_finite() && k.abs() <= Self::MAX_GAIN)
        {
            return Err(InvalidReference(format!(
                "balance gains must be finite and within ±{}, got {self:?}",
                Self::MAX_GAIN
            )));
        }
        let mut crouch = self.crouch_front.iter().chain(&self.crouch_hind);
        if crouch.all(|x| x.is_finite() && x.abs() <= Self::MAX_CROUCH) {
            Ok(())
        } else {
            Err(InvalidReference(format!(
                "balance crouch_front and crouch_hind must be finite and within ±{} rad, got {:?} and {:?}",
                Self::MAX_CROUCH,
                self.crouch_front,
                self.crouch_hind
            )))
        }
    }
}

/// [`pose_tracker`] whose target posture, crouched by `balance`'s offsets, leans the legs against the tilt:
/// q* + crouch + (k_roll·g_y at each scapula, −k_pitch·g_x at each hip). A posture held with the legs fixed in the
/// body frame topples once the centre of mass leaves the stance (≈ 20° of roll for the 60 kg robot); legs kept
/// under the body in the world do not. `bend` is each leg's knee sense ([`sim::Robot::knee_bend`]): the levelling
/// and the crouch move hips and knees in it, so that one set of numbers serves knees pointing either way.
pub fn balance_tracker(
    name: &str,
    posture: &[f32; NUM_JOINTS],
    gain: f32,
    balance: Balance,
    bend: &[f32; NUM_LEGS],
) -> Controller {
    let mut weights = vec![0.0; ACTION_DIM * OBS_DIM];
    let mut bias = vec![0.0; ACTION_DIM];
    for j in 0..ACTION_DIM {
        let leg = j / 3;
        // The leg's extension sense: + for a knee bent to negative angles.
        let out = -bend[leg];
        weights[j * OBS_DIM + layout::Q + j] = -gain;
        bias[j] = gain * (posture[j] + out * balance.crouch(j));
        let side = if leg % 2 == 0 { 1.0 } else { -1.0 };
        let front = if leg < 2 { 1.0 } else { -1.0 };
        // Extending a leg opens its knee toward 0 and turns its hip back by half, keeping the foot under the hip.
        let extend = match j % 3 {
            1 => -0.5 * out,
            2 => out,
            _ => 0.0,
        };
        weights[j * OBS_DIM + layout::GRAVITY + 1] += gain * balance.level * extend * side;
        weights[j * OBS_DIM + layout::GRAVITY] += gain * balance.level * extend * front;
        match j % 3 {
            0 => {
                weights[j * OBS_DIM + layout::GRAVITY + 1] += gain * balance.k_roll;
                weights[j * OBS_DIM + layout::ANG_VEL] = -gain * balance.d_roll;
            }
            1 => {
                weights[j * OBS_DIM + layout::GRAVITY] += -gain * balance.k_pitch;
                weights[j * OBS_DIM + layout::ANG_VEL + 1] = -gain * balance.d_pitch;
            }
            _ => {}
        }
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

    #[test]
    fn the_balance_terms_lean_and_level_the_legs() {
        let robot = sim::Robot::aidin8().unwrap();
        let b = Balance {
            k_roll: 1.0,
            k_pitch: 0.5,
            level: 3.0,
            ..Balance::default()
        };
        let c = balance_tracker("b", robot.standing(), 10.0, b, &robot.knee_bend());
        // Standing on the posture, the base rolled left side up (g_y < 0) and pitched nose down (g_x > 0).
        let (gx, gy) = (0.1f32, -0.2f32);
        let mut obs = [0.0; OBS_DIM];
        obs[layout::Q..layout::Q + NUM_JOINTS].copy_from_slice(robot.standing());
        obs[layout::GRAVITY..layout::GRAVITY + 3].copy_from_slice(&[gx, gy, -0.97]);
        let mut a = [0.0; ACTION_DIM];
        c.act(&obs, &mut c.scratch(), &mut a);
        let offset: Vec<f32> = a.iter().map(|v| v * sim::action::ACTION_SCALE).collect();
        for leg in 0..4 {
            let side = if leg % 2 == 0 { 1.0 } else { -1.0 };
            let front = if leg < 2 { 1.0 } else { -1.0 };
            let extend = 3.0 * (side * gy + front * gx);
            let near = |x: f32, y: f32| (x - y).abs() < 1e-5;
            assert!(
                near(offset[3 * leg], gy),
                "scapula of leg {leg} leans with the roll"
            );
            assert!(
                near(offset[3 * leg + 1], -0.5 * gx - 0.5 * front * extend),
                "hip {leg}"
            );
            assert!(near(offset[3 * leg + 2], front * extend), "knee {leg}");
        }
        // The high (left) front leg gives, the low (right) hind leg pushes.
        assert!(offset[2] < 0.0 && offset[11] < 0.0, "{offset:?}");
    }

    #[test]
    fn the_crouch_moves_the_hips_and_knees_of_each_pair() {
        let robot = sim::Robot::aidin8().unwrap();
        let b = Balance {
            crouch_front: [-0.1, -0.2],
            crouch_hind: [0.3, 0.15],
            ..Balance::default()
        };
        // Level and on the posture: the target is the posture plus the offsets, the scapulae untouched; the hind
        // knees bend the other way (positive angles), so their offsets are mirrored.
        let offsets = |robot: &sim::Robot| {
            let c = balance_tracker("c", robot.standing(), 10.0, b, &robot.knee_bend());
            let mut obs = [0.0; OBS_DIM];
            obs[layout::Q..layout::Q + NUM_JOINTS].copy_from_slice(robot.standing());
            obs[layout::GRAVITY + 2] = -1.0;
            let mut a = [0.0; ACTION_DIM];
            c.act(&obs, &mut c.scratch(), &mut a);
            a.map(|v| v * sim::action::ACTION_SCALE)
        };
        let check = |got: [f32; NUM_JOINTS], want: [f32; NUM_JOINTS]| {
            for j in 0..NUM_JOINTS {
                assert!(
                    (got[j] - want[j]).abs() < 1e-5,
                    "joint {j}: {got:?} vs {want:?}"
                );
            }
        };
        check(
            offsets(&robot),
            [
                0.0, -0.1, -0.2, 0.0, -0.1, -0.2, 0.0, -0.3, -0.15, 0.0, -0.3, -0.15,
            ],
        );
        // All four of the A1's knees bend to negative angles: every leg takes the offsets as written.
        let a1 = sim::Robot::load(sim::Robot::shipped_dir().join("a1.toml")).unwrap();
        assert_eq!(a1.knee_bend(), [-1.0; 4]);
        check(
            offsets(&a1),
            [
                0.0, -0.1, -0.2, 0.0, -0.1, -0.2, 0.0, 0.3, 0.15, 0.0, 0.3, 0.15,
            ],
        );
    }

    #[test]
    fn the_levelling_extends_the_low_legs_whichever_way_the_knees_point() {
        // Rolled left side down (g_y > 0, gravity toward the left): the left legs extend (knees toward 0), the right
        // legs give.
        let b = Balance {
            level: 3.0,
            ..Balance::default()
        };
        for name in ["aidin8.toml", "a1.toml", "anymal_b.toml"] {
            let robot = sim::Robot::load(sim::Robot::shipped_dir().join(name)).unwrap();
            let c = balance_tracker("l", robot.standing(), 10.0, b, &robot.knee_bend());
            let mut obs = [0.0; OBS_DIM];
            obs[layout::Q..layout::Q + NUM_JOINTS].copy_from_slice(robot.standing());
            obs[layout::GRAVITY..layout::GRAVITY + 3].copy_from_slice(&[0.0, 0.2, -0.98]);
            let mut a = [0.0; ACTION_DIM];
            c.act(&obs, &mut c.scratch(), &mut a);
            for leg in 0..4 {
                let knee = robot.standing()[3 * leg + 2];
                let moved = knee + a[3 * leg + 2] * sim::action::ACTION_SCALE;
                let left = leg % 2 == 0;
                assert_eq!(
                    moved.abs() < knee.abs(),
                    left,
                    "{name} leg {leg}: knee {knee} -> {moved}"
                );
            }
        }
    }

    #[test]
    fn balance_refuses_a_crouch_beyond_its_bound() {
        let ok = Balance {
            crouch_hind: [0.5, -0.5],
            ..Balance::default()
        };
        assert!(ok.validate().is_ok());
        for bad in [[0.51, 0.0], [0.0, f32::NAN]] {
            let e = Balance {
                crouch_front: bad,
                ..Balance::default()
            }
            .validate()
            .unwrap_err();
            assert!(e.0.contains("crouch_front"), "{e}");
        }
    }
}
