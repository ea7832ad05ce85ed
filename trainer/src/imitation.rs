//! The imitation term of ARS (paper eq. 9): L = L_PPO + β·‖π_teacher(s) − π(s)‖², on the states the learner itself
//! visits (DAgger: the teacher labels every state of the learner's rollout; its own actions never reach the env).

use crate::act::Act;
use burn::tensor::Tensor;

/// Labels states with the action a teacher would take.
pub trait Teacher: Send {
    /// `raw_obs` holds `n` un-normalised observations (the robot's own units, as the teacher was trained on);
    /// `out` receives `n` actions.
    fn label(&mut self, raw_obs: &[f32], out: &mut [f32]);
}

/// A policy as a teacher: one in the agent's runtime (a single network or π_base's selector + skills), or a
/// scripted reference.
pub struct PolicyTeacher<A: Act> {
    controller: A,
    scratch: A::Scratch,
}

impl<A: Act> PolicyTeacher<A> {
    pub fn new(controller: A) -> Self {
        let scratch = controller.scratch();
        Self {
            controller,
            scratch,
        }
    }
}

impl<A: Act + Send> Teacher for PolicyTeacher<A> {
    /// The teacher's actions clipped as the env clips them (±[`sim::action::ACTION_CLIP`]): beyond the clip an
    /// action has no further effect, and an unclipped label there (a tracker far from its posture asks for ±30)
    /// would dominate the squared loss with a difference the robot never feels.
    fn label(&mut self, raw_obs: &[f32], out: &mut [f32]) {
        let clip = sim::action::ACTION_CLIP;
        for (o, a) in raw_obs
            .chunks_exact(sim::OBS_DIM)
            .zip(out.chunks_exact_mut(sim::ACTION_DIM))
        {
            let (Ok(o), Ok(a)) = (
                <&[f32; sim::OBS_DIM]>::try_from(o),
                <&mut [f32; sim::ACTION_DIM]>::try_from(a),
            ) else {
                continue; // chunks_exact yields only full chunks
            };
            self.controller.act(o, &mut self.scratch, &mut *a);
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

/// The teacher and the weight of its term.
pub struct Imitation {
    pub teacher: Box<dyn Teacher>,
    pub beta: f32,
}

/// `mean over the batch of Σ_j (μ_j − a*_j)²`: the squared distance between the learner's mean action and the
/// teacher's, shape `[1]`.
pub fn imitation_loss(mean: Tensor<2>, teacher: Tensor<2>) -> Tensor<1> {
    (mean - teacher).square().sum_dim(1).mean()
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    #[test]
    fn labels_are_clipped_as_the_env_clips_actions() {
        let robot = sim::Robot::aidin8().unwrap();
        // Gain 10 far from the posture: the tracker asks for up to 10·2.4 = 24 at a folded knee.
        let mut t = PolicyTeacher::new(crate::scripted::pose_tracker("t", robot.standing(), 10.0));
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

    #[test]
    fn zero_when_the_student_equals_the_teacher_and_the_gradient_is_analytic() {
        let dev = Device::flex().autodiff();
        let t = |v: Vec<f32>| Tensor::<2>::from_data(TensorData::new(v, [2, 2]), &dev);
        let same = imitation_loss(t(vec![1.0, 2.0, 3.0, 4.0]), t(vec![1.0, 2.0, 3.0, 4.0]));
        assert_eq!(same.into_scalar::<f32>(), 0.0);
        let mean = t(vec![1.0, 2.0, 3.0, 4.0]).require_grad();
        let loss = imitation_loss(mean.clone(), t(vec![0.0, 2.0, 3.0, 2.0]));
        // Rows: 1² + 0 = 1 and 0 + 2² = 4 → mean 2.5; d/dμ = 2(μ − a*)/B.
        assert!((loss.clone().into_scalar::<f32>() - 2.5).abs() < 1e-6);
        let g = mean
            .grad(&loss.backward())
            .and_then(|g| g.into_data().try_into_vec::<f32>().ok())
            .unwrap();
        assert_eq!(g, vec![1.0, 0.0, 0.0, 2.0]);
    }
}
