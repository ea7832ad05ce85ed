//! The imitation term of ARS (paper eq. 9): L = L_PPO + β·‖π_teacher(s) − π(s)‖², on the states the learner itself
//! visits (DAgger: the teacher labels every state of the learner's rollout; its own actions never reach the env).

use crate::act::Act;
use crate::distribution::{ActionDist, ActionDistribution};
use burn::tensor::Tensor;

/// Labels states with the action a teacher would take.
pub trait Teacher: Send {
    /// `raw_obs` holds `n` un-normalised observations (the robot's own units, as the teacher was trained on);
    /// `out` receives `n` actions.
    fn label(&mut self, raw_obs: &[f32], out: &mut [f32]);
}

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

/// The imitation term for `dist`: the squared distance of mean actions for a Gaussian (eq. 9); for a categorical
/// policy, whose "mean" is not an action, the cross-entropy −log π(a* | s) of the teacher's choice. Shape `[1]`.
pub fn imitation_term(dist: &ActionDist, params: Tensor<2>, teacher: Tensor<2>) -> Tensor<1> {
    match dist {
        ActionDist::Gaussian(_) => {
            imitation_loss(params.narrow(1, 0, dist.action_width()), teacher)
        }
        ActionDist::Categorical(_) => dist.log_prob(params, teacher).mean().neg(),
    }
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

    #[test]
    fn categorical_term_is_the_cross_entropy_of_the_teachers_choice_and_raises_it() {
        let dev = Device::flex().autodiff();
        let dist = ActionDist::new(crate::DistributionKind::Categorical { choices: 2 }, 1).unwrap();
        // Logits (0, ln 3): p = (1/4, 3/4). The teacher picks 1 in row one and 0 in row two.
        let logits = Tensor::<2>::from_data(
            TensorData::new(vec![0.0f32, 3f32.ln(), 0.0, 3f32.ln()], [2, 2]),
            &dev,
        )
        .require_grad();
        let params = dist.params(logits.clone(), None);
        let teacher = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, 0.0], [2, 1]), &dev);
        let loss = imitation_term(&dist, params, teacher);
        let want = -(0.75f32.ln() + 0.25f32.ln()) / 2.0;
        assert!((loss.clone().into_scalar::<f32>() - want).abs() < 1e-5);
        // d/dlogit = (p − onehot)/B: a descent step raises the logit of the teacher's choice in each row.
        let g = logits
            .grad(&loss.backward())
            .and_then(|g| g.into_data().try_into_vec::<f32>().ok())
            .unwrap();
        let want = [0.125, -0.125, -0.375, 0.375];
        assert!(
            g.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-5),
            "{g:?}"
        );
        // Zero only in the limit; with the choice certain the loss is ~0.
        let sure = Tensor::<2>::from_data(TensorData::new(vec![-30.0f32, 30.0], [1, 2]), &dev);
        let one = Tensor::<2>::from_data(TensorData::new(vec![1.0f32], [1, 1]), &dev);
        let l = imitation_term(&dist, dist.params(sure, None), one).into_scalar::<f32>();
        assert!(l.abs() < 1e-6, "{l}");
    }
}
