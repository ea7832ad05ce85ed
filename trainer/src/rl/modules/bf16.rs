//! bfloat16 weights in training (`actor_weights = "bf16"`): the forward pass uses each weight rounded to the nearest
//! bf16 number, the gradient reaches the f32 master weight unchanged (a straight-through estimator). Updates smaller
//! than half a bf16 step accumulate in the master weights instead of being lost, and the network that acts,
//! learns and is exported is the one whose weights are bf16 numbers — the one the agent runs, bit for bit in its
//! weights, at 16 bits per weight ([`agent::policy::bf16`]).

use burn::tensor::Tensor;

/// Veltkamp's splitter for keeping 24 − 16 = 8 significant bits: `2^16 + 1`.
const SPLIT: f32 = 65_537.0;

/// `w` rounded to 8 significant bits (bf16's precision) with tensor arithmetic: `t = C·w; t − (t − w)` (Veltkamp).
/// Each element becomes a nearest bf16 number (tested for |w| from 3e-30 to 1e30; `C·w` overflows beyond 2^111).
pub fn rounded(w: Tensor<2>) -> Tensor<2> {
    let t = w.clone().mul_scalar(SPLIT);
    t.clone() - (t - w)
}

/// The forward value of [`rounded`] with the gradient of the identity. `w + (r − w)` is `r` exactly: `r − w` is
/// exact (Sterbenz: `r` and `w` are within a factor 2), and so is the sum, which is a float.
pub fn straight_through(w: Tensor<2>) -> Tensor<2> {
    let r = rounded(w.clone().detach());
    let step = (r - w.clone().detach()).detach();
    w + step
}

#[cfg(test)]
mod tests {
    use super::*;
    use agent::policy::bf16::{is_bf16, round_bf16};
    use burn::tensor::{Device, TensorData};

    fn values(t: Tensor<2>) -> Vec<f32> {
        t.into_data().try_into_vec::<f32>().unwrap_or_default()
    }

    #[test]
    fn rounding_gives_the_nearest_bf16_numbers() {
        let mut v = Vec::new();
        let mut x = 3.1e-30_f32;
        while x < 1.0e30 {
            v.extend([x, -x, x * 1.000_9]);
            x *= 1.37;
        }
        v.resize(v.len() / 4 * 4, 1.0);
        let n = v.len();
        let r = values(rounded(Tensor::<2>::from_data(
            TensorData::new(v.clone(), [n / 4, 4]),
            &Device::flex(),
        )));
        for (&w, &got) in v.iter().zip(&r) {
            assert!(is_bf16(got), "{w} -> {got} is not a bf16 number");
            // Nearest: no farther than the agent's round-to-nearest-even (equal except at exact ties).
            assert!((got - w).abs() <= (round_bf16(w) - w).abs(), "{w} -> {got}");
        }
    }

    #[test]
    fn straight_through_rounds_forward_and_passes_the_gradient() {
        let dev = Device::flex().autodiff();
        let w = Tensor::<2>::from_data(
            TensorData::new(vec![0.123_456_f32, -1.0e-3, 7.77, 1.0], [2, 2]),
            &dev,
        )
        .require_grad();
        let y = straight_through(w.clone());
        let forward = values(y.clone());
        for (got, want) in forward.iter().zip([0.123_456_f32, -1.0e-3, 7.77, 1.0]) {
            assert_eq!(got.to_bits(), round_bf16(want).to_bits());
        }
        let weights =
            Tensor::<2>::from_data(TensorData::new(vec![1.0_f32, 2.0, 3.0, 4.0], [2, 2]), &dev);
        let loss = (y * weights).sum();
        let g = w
            .grad(&loss.backward())
            .and_then(|g| g.into_data().try_into_vec::<f32>().ok())
            .unwrap_or_default();
        assert_eq!(g, vec![1.0, 2.0, 3.0, 4.0]);
    }
}
