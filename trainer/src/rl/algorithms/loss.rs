//! PPO's loss terms (rsl_rl): the clipped surrogate and the clipped value loss.

use burn::tensor::Tensor;

/// `mean(max(-A r, -A clamp(r, 1-c, 1+c)))` with `r = exp(logp - old_logp)`.
///
/// Once the ratio has moved past the clip in the advantage's favour, the clamped branch is the max
/// and has no gradient: the step cannot push the policy further that way.
pub fn clipped_surrogate(
    log_prob: Tensor<1>,
    old_log_prob: Tensor<1>,
    advantages: Tensor<1>,
    clip: f32,
) -> Tensor<1> {
    let ratio = (log_prob - old_log_prob).exp();
    let unclipped = ratio.clone() * advantages.clone().neg();
    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * advantages.neg();
    unclipped.max_pair(clipped).mean()
}

/// `mean(max((v - R)^2, (v_clip - R)^2))` with `v_clip = v_old + clamp(v - v_old, -c, c)`, or the
/// plain squared error when `clipped` is false.
pub fn value_loss(
    values: Tensor<1>,
    old_values: Tensor<1>,
    returns: Tensor<1>,
    clip: f32,
    clipped: bool,
) -> Tensor<1> {
    if clipped {
        let v_clip = old_values.clone() + (values.clone() - old_values).clamp(-clip, clip);
        (values - returns.clone())
            .square()
            .max_pair((v_clip - returns).square())
            .mean()
    } else {
        (values - returns).square().mean()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    /// d(surrogate)/d(log_prob) for one sample with ratio `ratio` and advantage `adv`.
    fn grad_at(ratio: f32, adv: f32) -> f32 {
        let dev = Device::flex().autodiff();
        let t = |v: f32| Tensor::<1>::from_data(TensorData::new(vec![v], [1]), &dev);
        let logp = t(ratio.ln()).require_grad();
        let loss = clipped_surrogate(logp.clone(), t(0.0), t(adv), 0.2);
        let grads = loss.backward();
        logp.grad(&grads)
            .and_then(|g| g.into_data().try_into_vec::<f32>().ok())
            .map_or(f32::NAN, |v| v[0])
    }

    #[test]
    fn ratio_past_the_clip_on_the_favourable_side_has_zero_gradient() {
        // Positive advantage: raising the ratio is favourable; above 1.2 the gradient vanishes.
        assert_eq!(grad_at(1.5, 2.0), 0.0);
        // Below 0.8 with a positive advantage the unclipped branch is the max: gradient -A r.
        assert!((grad_at(0.5, 2.0) - (-2.0 * 0.5)).abs() < 1e-6);
        // Negative advantage: lowering is favourable; below 0.8 the gradient vanishes.
        assert_eq!(grad_at(0.5, -2.0), 0.0);
        assert!((grad_at(1.5, -2.0) - (2.0 * 1.5)).abs() < 1e-5);
        // Inside the band the loss is -A r, gradient -A r.
        assert!((grad_at(1.1, 1.0) + 1.1).abs() < 1e-6);
    }

    #[test]
    fn clipped_value_loss_takes_the_larger_error() {
        let dev = Device::flex();
        let t = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v.clone(), [v.len()]), &dev);
        // v moved from 0 to 1 (clip 0.2 -> v_clip 0.2); return 1: errors 0 and 0.64 -> 0.64.
        let l =
            value_loss(t(vec![1.0]), t(vec![0.0]), t(vec![1.0]), 0.2, true).into_scalar::<f32>();
        assert!((l - 0.64).abs() < 1e-6);
        let l =
            value_loss(t(vec![1.0]), t(vec![0.0]), t(vec![1.0]), 0.2, false).into_scalar::<f32>();
        assert!(l.abs() < 1e-6);
    }
}
