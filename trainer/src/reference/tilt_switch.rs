//! π_base with a hand rule in place of the learnt selector: the self-right skill acts while the base is tilted, the
//! stand-up skill once it is nearly upright, with hysteresis so that a robot rocking at the threshold does not hand
//! the legs back and forth every step. The yardstick for the learnt selector (and a label it can imitate): on 200
//! random drops it stands the robot up where the selector that PPO found alone sends every step to self-right.

use crate::reference::InvalidReference;
use agent::policy::{Controller, Scratch};
use serde::{Deserialize, Serialize};
use sim::observation::layout;
use sim::{ACTION_DIM, OBS_DIM};

use crate::act::Act;
use crate::envs::selector_env::SKILLS;
use crate::rl::algorithms::imitation::Teacher;

/// Projected gravity's z in the observation: −1 upright.
const GRAVITY_Z: usize = layout::GRAVITY + 2;

/// The two tilts of the rule (degrees from upright).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TiltSwitchConfig {
    /// Hand over to the stand-up skill once the tilt is below this.
    pub enter_deg: f32,
    /// Hand back to the self-right skill once the tilt is above this.
    pub leave_deg: f32,
}

impl Default for TiltSwitchConfig {
    /// The best of a small search on 200 random drops (15/45: 91.5 % success; 20/45: 91.5 %, 30/60: 90.5 %;
    /// without hysteresis, 30/30: 79 % — the skills take turns and the robot falls again).
    fn default() -> Self {
        Self {
            enter_deg: 15.0,
            leave_deg: 45.0,
        }
    }
}

impl TiltSwitchConfig {
    pub fn validate(&self) -> Result<(), InvalidReference> {
        let ok = self.enter_deg.is_finite()
            && self.leave_deg.is_finite()
            && self.enter_deg > 0.0
            && self.enter_deg <= self.leave_deg
            && self.leave_deg <= 180.0;
        if ok {
            Ok(())
        } else {
            Err(InvalidReference(format!(
                "tilt switch needs 0 < enter_deg <= leave_deg <= 180, got {} and {}",
                self.enter_deg, self.leave_deg
            )))
        }
    }
}

/// The rule and the two frozen skills.
pub struct TiltSwitch {
    selfright: Controller,
    standup: Controller,
    rule: TiltRule,
}

/// Per-episode memory: each skill's scratch and which one acts.
pub struct TiltSwitchScratch {
    selfright: Scratch,
    standup: Scratch,
    standing_up: bool,
}

impl TiltSwitch {
    pub fn new(
        selfright: Controller,
        standup: Controller,
        config: TiltSwitchConfig,
    ) -> Result<Self, InvalidReference> {
        Ok(Self {
            selfright,
            standup,
            rule: TiltRule::new(config)?,
        })
    }

    /// Whether the stand-up skill acts for this observation, given whether it acted last step.
    pub fn stand_up(&self, obs: &[f32; OBS_DIM], was_standing_up: bool) -> bool {
        self.rule.stand_up(obs, was_standing_up)
    }
}

impl Act for TiltSwitch {
    type Scratch = TiltSwitchScratch;

    fn scratch(&self) -> TiltSwitchScratch {
        TiltSwitchScratch {
            selfright: self.selfright.scratch(),
            standup: self.standup.scratch(),
            standing_up: false,
        }
    }

    fn act(&self, obs: &[f32; OBS_DIM], s: &mut TiltSwitchScratch, out: &mut [f32; ACTION_DIM]) {
        s.standing_up = self.stand_up(obs, s.standing_up);
        if s.standing_up {
            self.standup.act(obs, &mut s.standup, out);
        } else {
            self.selfright.act(obs, &mut s.selfright, out);
        }
    }
}

/// The rule's choice as a label for the learnt selector (its warm start): for every environment the index into
/// [`SKILLS`] that the rule picks, with the hysteresis kept per environment. An environment's memory carries over a
/// reset (the teacher does not see them); a fresh drop is tilted or in the air, where the rule soon picks self-right
/// again.
pub struct TiltChoiceTeacher {
    rule: TiltRule,
    standing_up: Vec<bool>,
}

/// The two thresholds as cosines of the tilt.
#[derive(Clone, Copy, Debug)]
struct TiltRule {
    cos_enter: f32,
    cos_leave: f32,
}

impl TiltRule {
    fn new(config: TiltSwitchConfig) -> Result<Self, InvalidReference> {
        config.validate()?;
        Ok(Self {
            cos_enter: config.enter_deg.to_radians().cos(),
            cos_leave: config.leave_deg.to_radians().cos(),
        })
    }

    fn stand_up(&self, obs: &[f32], was_standing_up: bool) -> bool {
        let up = -obs[GRAVITY_Z];
        if was_standing_up {
            up >= self.cos_leave
        } else {
            up >= self.cos_enter
        }
    }
}

impl TiltChoiceTeacher {
    pub fn new(config: TiltSwitchConfig) -> Result<Self, InvalidReference> {
        Ok(Self {
            rule: TiltRule::new(config)?,
            standing_up: Vec::new(),
        })
    }
}

impl Teacher for TiltChoiceTeacher {
    fn label(&mut self, raw_obs: &[f32], out: &mut [f32]) {
        let n = raw_obs.len() / OBS_DIM;
        self.standing_up.resize(n, false);
        let (selfright, standup) = (skill_index("selfright"), skill_index("standup"));
        for ((obs, was), choice) in raw_obs
            .chunks_exact(OBS_DIM)
            .zip(self.standing_up.iter_mut())
            .zip(out.iter_mut())
        {
            *was = self.rule.stand_up(obs, *was);
            *choice = if *was { standup } else { selfright };
        }
    }
}

fn skill_index(name: &str) -> f32 {
    SKILLS.iter().position(|s| *s == name).unwrap_or(0) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::scripted::{balance_tracker, Balance};

    /// Two skills told apart by their output: trackers of two different postures.
    fn skill(posture: f32) -> Controller {
        balance_tracker(
            "t",
            &[posture; sim::NUM_JOINTS],
            1.0,
            Balance::default(),
            &[1.0; sim::NUM_LEGS],
        )
    }

    fn switch() -> TiltSwitch {
        TiltSwitch::new(skill(1.0), skill(2.0), TiltSwitchConfig::default()).unwrap()
    }

    /// An observation with the base rolled by `deg` (joints at zero, so a tracker's output is its posture).
    fn rolled(deg: f32) -> [f32; OBS_DIM] {
        let mut obs = [0.0; OBS_DIM];
        let r = deg.to_radians();
        obs[layout::GRAVITY + 1] = r.sin();
        obs[GRAVITY_Z] = -r.cos();
        obs
    }

    /// Which skill acted: 1.0 for the self-right one, 2.0 for the stand-up one (each skill's own action compared).
    fn acting(sw: &TiltSwitch, s: &mut TiltSwitchScratch, deg: f32) -> f32 {
        let obs = rolled(deg);
        let mut out = [0.0; ACTION_DIM];
        sw.act(&obs, s, &mut out);
        let alone = |c: &Controller| {
            let mut a = [0.0; ACTION_DIM];
            c.act(&obs, &mut c.scratch(), &mut a);
            a
        };
        let (a, b) = (alone(&skill(1.0)), alone(&skill(2.0)));
        assert_ne!(a, b, "the two skills act alike");
        match out {
            o if o == a => 1.0,
            o if o == b => 2.0,
            o => panic!("neither skill's action: {o:?}"),
        }
    }

    #[test]
    fn self_right_while_tilted_stand_up_once_upright_with_hysteresis() {
        let sw = switch();
        let mut s = sw.scratch();
        // Inverted, on the side, and tilted 30° from the start: self-right.
        for deg in [180.0, 90.0, 30.0] {
            assert_eq!(acting(&sw, &mut s, deg), 1.0, "{deg}°");
        }
        // Below 15°: stand up, and keep standing up while rocking back to 30° and 44°.
        for deg in [10.0, 30.0, 44.0] {
            assert_eq!(acting(&sw, &mut s, deg), 2.0, "{deg}°");
        }
        // Past 45°: back to self-right, and it stays there at 30° until the base is within 15° again.
        for (deg, want) in [(50.0, 1.0), (30.0, 1.0), (5.0, 2.0)] {
            assert_eq!(acting(&sw, &mut s, deg), want, "{deg}°");
        }
        // A fresh episode starts in self-right.
        let mut fresh = sw.scratch();
        assert_eq!(acting(&sw, &mut fresh, 30.0), 1.0);
    }

    #[test]
    fn the_choice_teacher_labels_each_environment_with_its_own_hysteresis() {
        let mut t = TiltChoiceTeacher::new(TiltSwitchConfig::default()).unwrap();
        let (sr, su) = (skill_index("selfright"), skill_index("standup"));
        assert_ne!(sr, su);
        let mut label = |degs: [f32; 2]| {
            let obs: Vec<f32> = degs.iter().flat_map(|d| rolled(*d)).collect();
            let mut out = [9.0; 2];
            t.label(&obs, &mut out);
            out
        };
        // Env 0 comes upright, then rocks to 30°: it keeps standing up; env 1 only ever reaches 30°: self-right.
        assert_eq!(label([170.0, 90.0]), [sr, sr]);
        assert_eq!(label([10.0, 30.0]), [su, sr]);
        assert_eq!(label([30.0, 30.0]), [su, sr]);
        assert_eq!(label([60.0, 10.0]), [sr, su]);
    }

    #[test]
    fn as_a_policy_teacher_the_switch_keeps_each_environments_hysteresis() {
        let mut t = crate::reference::teacher::PolicyTeacher::new(switch());
        let alone = |posture: f32| {
            let mut a = [0.0; ACTION_DIM];
            let c = skill(posture);
            c.act(&rolled(30.0), &mut c.scratch(), &mut a);
            a.map(|v| v.clamp(-sim::action::ACTION_CLIP, sim::action::ACTION_CLIP))
        };
        let (sr, su) = (alone(1.0), alone(2.0));
        assert_ne!(sr, su);
        let mut label = |degs: [f32; 2]| {
            let obs: Vec<f32> = degs.iter().flat_map(|d| rolled(*d)).collect();
            let mut out = vec![0.0; 2 * ACTION_DIM];
            t.label(&obs, &mut out);
            out
        };
        label([10.0, 30.0]);
        // At 30° env 0 (upright a step ago) still stands up, env 1 (never upright) self-rights.
        let got = label([30.0, 30.0]);
        assert_eq!(got[..ACTION_DIM], su, "env 0");
        assert_eq!(got[ACTION_DIM..], sr, "env 1");
    }

    #[test]
    fn bad_tilts_are_refused() {
        for (enter, leave) in [(0.0, 45.0), (50.0, 45.0), (15.0, 200.0), (f32::NAN, 45.0)] {
            let c = TiltSwitchConfig {
                enter_deg: enter,
                leave_deg: leave,
            };
            assert!(c.validate().is_err(), "{enter} {leave}");
        }
        assert!(TiltSwitchConfig::default().validate().is_ok());
    }
}
