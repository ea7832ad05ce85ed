//! Gradient clipping by the global L2 norm over all parameters together (torch's `clip_grad_norm_`).
//!
//! burn's `GradientClipping::Norm` rescales each parameter tensor by its own norm, which changes the
//! direction of the update; PPO implementations clip the concatenation of all gradients instead.

use burn::module::{Module, ModuleVisitor, Param, ParamId};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;

/// The float parameters of a module, by rank (PPO networks only have vectors and matrices).
#[derive(Debug, Clone, Default)]
pub struct ParamIds {
    pub vectors: Vec<ParamId>,
    pub matrices: Vec<ParamId>,
}

impl ParamIds {
    pub fn of<M: Module>(module: &M) -> Self {
        let mut ids = Self::default();
        module.visit(&mut ids);
        ids
    }
}

impl ModuleVisitor for ParamIds {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        match D {
            1 => self.vectors.push(param.id),
            2 => self.matrices.push(param.id),
            // No other rank occurs in an MLP; a new layer type would have to be added here.
            _ => {}
        }
    }
}

/// Squared L2 norm of one gradient as a 1-element tensor.
fn sq_norm<const D: usize>(g: Tensor<D>) -> Tensor<1> {
    g.square().sum()
}

/// Scales all gradients so their joint L2 norm is at most `max_norm` (coefficient
/// `max_norm / (norm + 1e-6)` as in torch). Returns the norm before clipping.
pub fn clip_global_norm(grads: &mut GradientsParams, ids: &ParamIds, max_norm: f32) -> f32 {
    let mut total: Option<Tensor<1>> = None;
    let mut add = |t: Tensor<1>| {
        total = Some(match total.take() {
            Some(acc) => acc + t,
            None => t,
        })
    };
    for &id in &ids.matrices {
        if let Some(g) = grads.get::<2>(id) {
            add(sq_norm(g));
        }
    }
    for &id in &ids.vectors {
        if let Some(g) = grads.get::<1>(id) {
            add(sq_norm(g));
        }
    }
    let norm = total.map_or(0.0, |t| t.into_scalar::<f32>().sqrt());
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for &id in &ids.matrices {
            if let Some(g) = grads.remove::<2>(id) {
                grads.register(id, g.mul_scalar(coef));
            }
        }
        for &id in &ids.vectors {
            if let Some(g) = grads.remove::<1>(id) {
                grads.register(id, g.mul_scalar(coef));
            }
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};
    use burn::tensor::{Device, TensorData};

    /// A linear layer and gradients equal to `scale * (w = [[1, 2], [3, 4]] entries, b = [5, 6])`.
    fn layer_and_grads(scale: f32) -> (Linear, GradientsParams, ParamIds) {
        let device = Device::flex().autodiff();
        let layer = LinearConfig::new(2, 2).init(&device);
        let ids = ParamIds::of(&layer);
        let mut grads = GradientsParams::new();
        let w = Tensor::<2>::from_data(
            TensorData::new(vec![1.0f32, 2.0, 3.0, 4.0], [2, 2]),
            &Device::flex(),
        )
        .mul_scalar(scale);
        let b = Tensor::<1>::from_data(TensorData::new(vec![5.0f32, 6.0], [2]), &Device::flex())
            .mul_scalar(scale);
        grads.register(layer.weight.id, w);
        if let Some(bias) = &layer.bias {
            grads.register(bias.id, b);
        }
        (layer, grads, ids)
    }

    fn joint_norm(grads: &GradientsParams, ids: &ParamIds) -> f32 {
        let w: f32 = ids
            .matrices
            .iter()
            .filter_map(|&id| grads.get::<2>(id))
            .map(|g| g.square().sum().into_scalar::<f32>())
            .sum();
        let b: f32 = ids
            .vectors
            .iter()
            .filter_map(|&id| grads.get::<1>(id))
            .map(|g| g.square().sum().into_scalar::<f32>())
            .sum();
        (w + b).sqrt()
    }

    #[test]
    fn clips_the_joint_norm_to_one_and_keeps_direction() {
        let (_layer, mut grads, ids) = layer_and_grads(1.0);
        assert_eq!((ids.matrices.len(), ids.vectors.len()), (1, 1));
        let before = clip_global_norm(&mut grads, &ids, 1.0);
        assert!(
            (before - 91f32.sqrt()).abs() < 1e-4,
            "norm of 1..6 is sqrt(91), got {before}"
        );
        let after = joint_norm(&grads, &ids);
        assert!((after - 1.0).abs() < 1e-5, "joint norm after clip {after}");
        // Per-tensor clipping would make each tensor's norm 1; global clipping keeps their ratio.
        let w = grads
            .get::<2>(ids.matrices[0])
            .map(|g| g.into_data().try_into_vec::<f32>().unwrap_or_default())
            .unwrap_or_default();
        assert!((w[3] / w[0] - 4.0).abs() < 1e-5);
        let b = grads
            .get::<1>(ids.vectors[0])
            .map(|g| g.into_data().try_into_vec::<f32>().unwrap_or_default())
            .unwrap_or_default();
        assert!(
            (b[0] - 5.0 / 91f32.sqrt()).abs() < 1e-5,
            "bias scaled by the joint factor, not its own"
        );
    }

    #[test]
    fn leaves_small_gradients_unchanged() {
        let (_layer, mut grads, ids) = layer_and_grads(0.01);
        let before = clip_global_norm(&mut grads, &ids, 1.0);
        assert!((before - 0.01 * 91f32.sqrt()).abs() < 1e-6);
        assert!((joint_norm(&grads, &ids) - before).abs() < 1e-7);
    }
}
