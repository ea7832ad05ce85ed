//! The imitation term of ARS (paper eq. 9): L = L_PPO + β·‖π_teacher(s) − π(s)‖², on the states the learner itself
//! visits (DAgger: the teacher labels every state of the learner's rollout; its own actions never reach the env).

use crate::rl::modules::distribution::{ActionDist, ActionDistribution};
use burn::tensor::Tensor;

/// Labels states with the action a teacher would take.
pub trait Teacher: Send {
    /// `raw_obs` holds `n` un-normalised observations (the robot's own units, as the teacher was trained on);
    /// `out` receives `n` actions.
    fn label(&mut self, raw_obs: &[f32], out: &mut [f32]);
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
