//! Any policy as an imitation teacher: the bridge from [`Act`] (a trained network in the agent's runtime, π_base, or a
//! scripted reference) to the PPO library's [`Teacher`].

use crate::act::Act;
use crate::rl::algorithms::imitation::Teacher;

/// A policy as a teacher: one in the agent's runtime (a single network or π_base's selector + skills), or a
/// scripted reference. Every environment has its own scratch, so a teacher with memory (the tilt switch's
/// hysteresis) remembers each environment's past, not a mix of all of them.
pub struct PolicyTeacher<A: Act> {
    controller: A,
    scratch: Vec<A::Scratch>,
}

impl<A: Act> PolicyTeacher<A> {
    pub fn new(controller: A) -> Self {
        Self {
            controller,
            scratch: Vec::new(),
        }
    }
}

impl<A: Act + Send> Teacher for PolicyTeacher<A> {
    /// The teacher's actions clipped as the env clips them (±[`sim::action::ACTION_CLIP`]): beyond the clip an
    /// action has no further effect, and an unclipped label there (a tracker far from its posture asks for ±30)
    /// would dominate the squared loss with a difference the robot never feels.
    fn label(&mut self, raw_obs: &[f32], out: &mut [f32]) {
        let clip = sim::action::ACTION_CLIP;
        let n = raw_obs.len() / sim::OBS_DIM;
        while self.scratch.len() < n {
            self.scratch.push(self.controller.scratch());
        }
        for ((o, a), scratch) in raw_obs
            .chunks_exact(sim::OBS_DIM)
            .zip(out.chunks_exact_mut(sim::ACTION_DIM))
            .zip(self.scratch.iter_mut())
        {
            let (Ok(o), Ok(a)) = (
                <&[f32; sim::OBS_DIM]>::try_from(o),
                <&mut [f32; sim::ACTION_DIM]>::try_from(a),
            ) else {
                continue; // chunks_exact yields only full chunks
            };
            self.controller.act(o, scratch, &mut *a);
            for v in a.iter_mut() {
                *v = if v.is_finite() {
                    v.clamp(-clip, clip)
                } else {
                    0.0
                };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_clipped_as_the_env_clips_actions() {
        let robot = sim::Robot::aidin8().unwrap();
        // Gain 10 far from the posture: the tracker asks for up to 10·2.4 = 24 at a folded knee.
        let mut t = PolicyTeacher::new(crate::reference::scripted::pose_tracker(
            "t",
            robot.standing(),
            10.0,
        ));
        let mut obs = vec![0.0; sim::OBS_DIM];
        obs[sim::observation::layout::Q..][..sim::NUM_JOINTS].copy_from_slice(robot.sitting());
        let mut a = vec![0.0; sim::ACTION_DIM];
        t.label(&obs, &mut a);
        let clip = sim::action::ACTION_CLIP;
        assert!(a.iter().all(|v| v.abs() <= clip), "{a:?}");
        assert!(
            a.iter().any(|v| v.abs() == clip),
            "some joint is beyond the clip: {a:?}"
        );
        // Within the clip a label is the teacher's own action: the scapulae are at their posture.
        assert_eq!(a[0], 0.0);
    }
}
