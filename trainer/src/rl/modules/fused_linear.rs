//! A dense layer `act(x W + b)` as one differentiable burn operation (act: ELU or identity).
//!
//! Why: with burn's `Linear` + `elu` on flex, a 512-256-128 PPO update spent ~40 % in ELU (five
//! recorded ops, scalar `expf`, branchy masking) and ~12 % in flex's matmul output handling
//! (zeroed buffer, realigning copy), beside the bias pass. This op is a burn backend extension:
//! on flex the forward is one `gemm` accumulating onto the broadcast bias, then ELU in place; the
//! backward is one pass for `dz = dy * ELU'(y)` (from the output alone: `min(y + 1, 1)`), a column
//! sum for the bias, and two `gemm`s. Other backends (the GPU features, ndarray) get the same
//! forward and backward composed from standard burn ops in the trait's default bodies.

// burn-ndarray is deprecated; it is compiled in only to be measured against flex.
#![cfg_attr(feature = "ndarray", allow(deprecated))]

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::{FlexTensor, Layout};
use burn::backend::ops::FloatTensorOps;
use burn::backend::tensor::FloatTensor;
use burn::backend::TensorMetadata;
use burn::backend::{backend_extension, Autodiff, Backend, Dispatch, Flex};
use burn::tensor::{Bytes, DType, Shape, Tensor};

use crate::rl::modules::elu_kernels as kernels;
use crate::rl::modules::flex_gemm;

/// The layer's forward and the pieces of its backward, per backend.
#[backend_extension(
    Flex,
    Autodiff,
    NdArray: cfg(feature = "ndarray"),
    Cube: cfg(any(feature = "cuda", feature = "wgpu"))
)]
pub trait FusedLinear: Backend {
    /// `x [batch, in] @ w [in, out] + b [out]`, then ELU when `elu`.
    fn linear_act(
        x: FloatTensor<Self>,
        w: FloatTensor<Self>,
        b: FloatTensor<Self>,
        elu: bool,
    ) -> FloatTensor<Self> {
        composed_linear_act::<Self>(x, w, b, elu)
    }

    /// `grad * ELU'(x)` from the ELU output `y`: `grad * min(y + 1, 1)`.
    fn elu_grad(y: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self> {
        composed_elu_grad::<Self>(y, grad)
    }

    /// `a @ b^T`.
    fn matmul_nt(a: FloatTensor<Self>, b: FloatTensor<Self>) -> FloatTensor<Self> {
        Self::float_matmul(a, Self::float_swap_dims(b, 0, 1))
    }

    /// `a^T @ b`.
    fn matmul_tn(a: FloatTensor<Self>, b: FloatTensor<Self>) -> FloatTensor<Self> {
        Self::float_matmul(Self::float_swap_dims(a, 0, 1), b)
    }
}

fn composed_linear_act<B: Backend>(
    x: FloatTensor<B>,
    w: FloatTensor<B>,
    b: FloatTensor<B>,
    elu: bool,
) -> FloatTensor<B> {
    let n = b.shape().num_elements();
    let z = B::float_add(
        B::float_matmul(x, w),
        B::float_reshape(b, Shape::new([1, n])),
    );
    if !elu {
        return z;
    }
    // max(z, 0) + exp(min(z, 0)) - 1 with min(z, 0) = z - relu(z): no masks, no branches.
    let pos = B::relu(z.clone());
    let neg = B::float_sub(z, pos.clone());
    B::float_add(pos, B::float_sub_scalar(B::float_exp(neg), 1.0f32.into()))
}

fn composed_elu_grad<B: Backend>(y: FloatTensor<B>, grad: FloatTensor<B>) -> FloatTensor<B> {
    let slope = B::float_clamp_max(B::float_add_scalar(y, 1.0f32.into()), 1.0f32.into());
    B::float_mul(grad, slope)
}

/// The tensor's elements as a mutable slice, if it owns a dense contiguous buffer (no copy).
fn owned_slice(x: &mut FlexTensor) -> Option<&mut [f32]> {
    if x.dtype() != DType::F32 || !x.layout().is_dense_unique_storage() {
        return None;
    }
    let (start, end) = x.layout().contiguous_offsets()?;
    x.try_storage_mut::<f32>()?.get_mut(start..end)
}

/// A contiguous version (a view when already contiguous) of `x` and its element range.
fn contiguous_f32(x: &FlexTensor) -> (FlexTensor, std::ops::Range<usize>) {
    let x = x.to_contiguous();
    let range = x.layout().contiguous_offsets().map_or(0..0, |(s, e)| s..e);
    (x, range)
}

impl FusedLinear for Flex {
    fn linear_act(x: FlexTensor, w: FlexTensor, b: FlexTensor, elu: bool) -> FlexTensor {
        let epilogue: Option<fn(&mut [f32])> = if elu {
            Some(kernels::forward_serial)
        } else {
            None
        };
        flex_gemm::matmul(&x, false, &w, false, Some(&b), epilogue)
            .unwrap_or_else(|| composed_linear_act::<Flex>(x, w, b, elu))
    }

    fn elu_grad(y: FlexTensor, mut grad: FlexTensor) -> FlexTensor {
        if y.dtype() != DType::F32
            || grad.dtype() != DType::F32
            || y.layout().shape() != grad.layout().shape()
        {
            return composed_elu_grad::<Flex>(y, grad);
        }
        let (y, y_range) = contiguous_f32(&y);
        let y = &y.storage::<f32>()[y_range];
        if let Some(g) = owned_slice(&mut grad) {
            kernels::backward_inplace(g, y);
            return grad;
        }
        let (grad, range) = contiguous_f32(&grad);
        let mut out = vec![0.0f32; y.len()];
        kernels::backward(&grad.storage::<f32>()[range], y, &mut out);
        FlexTensor::new(
            Bytes::from_elems(out),
            Layout::contiguous(grad.layout().shape().clone()),
            DType::F32,
        )
    }

    fn matmul_nt(a: FlexTensor, b: FlexTensor) -> FlexTensor {
        flex_gemm::matmul(&a, false, &b, true, None, None)
            .unwrap_or_else(|| Flex::float_matmul(a, Flex::float_swap_dims(b, 0, 1)))
    }

    fn matmul_tn(a: FlexTensor, b: FlexTensor) -> FlexTensor {
        flex_gemm::matmul(&a, true, &b, false, None, None)
            .unwrap_or_else(|| Flex::float_matmul(Flex::float_swap_dims(a, 0, 1), b))
    }
}

#[cfg(feature = "ndarray")]
impl FusedLinear for burn::backend::NdArray {}

#[cfg(any(feature = "cuda", feature = "wgpu"))]
impl FusedLinear for burn::backend::Cube {}

#[derive(Debug)]
struct LinearActBackward;

impl<B: Backend + FusedLinear> Backward<B, 3> for LinearActBackward {
    /// Input, weight, and the ELU output (only when the layer has ELU).
    type State = (FloatTensor<B>, FloatTensor<B>, Option<FloatTensor<B>>);

    fn backward(
        self,
        ops: Ops<Self::State, 3>,
        grads: &mut Gradients,
        _checkpointer: &mut Checkpointer,
    ) {
        let [parent_x, parent_w, parent_b] = ops.parents;
        let (x, w, y) = ops.state;
        let mut dz = grads.consume::<B>(&ops.node);
        if let Some(y) = y {
            dz = B::elu_grad(y, dz);
        }
        if let Some(node) = parent_b {
            let n = dz.shape().num_elements() / dz.shape()[0].max(1);
            grads.register::<B>(
                node.id,
                B::float_reshape(B::float_sum_dim(dz.clone(), 0), Shape::new([n])),
            );
        }
        if let Some(node) = parent_w {
            grads.register::<B>(node.id, B::matmul_tn(x, dz.clone()));
        }
        // The observation input needs no gradient: the first layer skips this product.
        if let Some(node) = parent_x {
            grads.register::<B>(node.id, B::matmul_nt(dz, w));
        }
    }
}

impl<B: Backend + FusedLinear, C: CheckpointStrategy> FusedLinear for Autodiff<B, C> {
    fn linear_act(
        x: FloatTensor<Self>,
        w: FloatTensor<Self>,
        b: FloatTensor<Self>,
        elu: bool,
    ) -> FloatTensor<Self> {
        match LinearActBackward
            .prepare::<C>([x.node(), w.node(), b.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (x, w) = (x.into_primitive(), w.into_primitive());
                let y = B::linear_act(x.clone(), w.clone(), b.into_primitive(), elu);
                let state = (x, w, elu.then(|| y.clone()));
                prep.finish(state, y)
            }
            OpsKind::UnTracked(prep) => prep.finish(B::linear_act(
                x.into_primitive(),
                w.into_primitive(),
                b.into_primitive(),
                elu,
            )),
        }
    }

    // Second derivatives are never taken in PPO; these compose differentiable ops if one is.
    fn elu_grad(y: FloatTensor<Self>, grad: FloatTensor<Self>) -> FloatTensor<Self> {
        composed_elu_grad::<Self>(y, grad)
    }

    fn matmul_nt(a: FloatTensor<Self>, b: FloatTensor<Self>) -> FloatTensor<Self> {
        Self::float_matmul(a, Self::float_swap_dims(b, 0, 1))
    }

    fn matmul_tn(a: FloatTensor<Self>, b: FloatTensor<Self>) -> FloatTensor<Self> {
        Self::float_matmul(Self::float_swap_dims(a, 0, 1), b)
    }
}

/// `act(x @ w + b)` for `x [batch, in]`, `w [in, out]`, `b [out]`; ELU when `elu`.
pub fn linear_act(x: Tensor<2>, w: Tensor<2>, b: Tensor<1>, elu: bool) -> Tensor<2> {
    Tensor::from_dispatch(<Dispatch as FusedLinear>::linear_act(
        x.into_dispatch(),
        w.into_dispatch(),
        b.into_dispatch(),
        elu,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{activation, Device, Distribution, TensorData};

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_into_vec::<f32>().unwrap_or_default()
    }

    fn close(a: &[f32], b: &[f32], tol: f32) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(p, q)| (p - q).abs() <= tol * (1.0 + q.abs()))
    }

    /// Forward and all three gradients against burn's own `matmul + bias` and `elu`.
    fn check(batch: usize, fan_in: usize, fan_out: usize, elu: bool, x_grad: bool) {
        let dev = Device::flex().autodiff();
        let mut x = Tensor::<2>::random([batch, fan_in], Distribution::Normal(0.0, 2.0), &dev);
        if x_grad {
            x = x.require_grad();
        }
        let w = Tensor::<2>::random([fan_in, fan_out], Distribution::Normal(0.0, 0.5), &dev)
            .require_grad();
        let b = Tensor::<1>::random([fan_out], Distribution::Normal(0.0, 1.0), &dev).require_grad();
        let probe = Tensor::<2>::random([batch, fan_out], Distribution::Normal(0.0, 1.0), &dev);

        let ours = linear_act(x.clone(), w.clone(), b.clone(), elu);
        let z = x.clone().matmul(w.clone()) + b.clone().unsqueeze_dim::<2>(0);
        let reference = if elu { activation::elu(z, 1.0) } else { z };
        assert!(
            close(&values(ours.clone()), &values(reference.clone()), 1e-5),
            "forward"
        );

        let g1 = (ours * probe.clone()).sum().backward();
        let g2 = (reference * probe).sum().backward();
        let grad = |t: &Tensor<2>, g| t.grad(g).map(values).unwrap_or_default();
        assert!(close(&grad(&w, &g1), &grad(&w, &g2), 1e-4), "dW");
        assert!(
            close(
                &b.grad(&g1).map(values).unwrap_or_default(),
                &b.grad(&g2).map(values).unwrap_or_default(),
                1e-4
            ),
            "db"
        );
        if x_grad {
            assert!(close(&grad(&x, &g1), &grad(&x, &g2), 1e-4), "dx");
        } else {
            assert!(
                x.grad(&g1).is_none(),
                "no gradient for an input that does not require one"
            );
        }
    }

    #[test]
    fn matches_burns_linear_and_elu_forward_and_backward() {
        check(7, 5, 3, true, true);
        check(7, 5, 3, false, true);
        // Large enough for gemm's threads and the parallel ELU kernels.
        check(600, 70, 130, true, true);
        check(600, 45, 64, true, false);
    }

    #[test]
    fn non_autodiff_tensors_run_the_plain_forward() {
        let dev = Device::flex();
        let x = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, -2.0], [1, 2]), &dev);
        let w = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, 0.0, 0.0, 1.0], [2, 2]), &dev);
        let b = Tensor::<1>::from_data(TensorData::new(vec![0.5f32, 0.0], [2]), &dev);
        let y = values(linear_act(x, w, b, true));
        assert!(close(&y, &[1.5, (-2.0f32).exp() - 1.0], 1e-6), "{y:?}");
    }
}
