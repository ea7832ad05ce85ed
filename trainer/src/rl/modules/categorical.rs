//! Categorical (softmax) policy over K choices, for the behaviour selector.
//!
//! Parameter row: the K logits. The env receives the chosen index as one f32.

use burn::tensor::activation::log_softmax;
use burn::tensor::Tensor;
use rand::Rng;

use crate::rl::modules::distribution::ActionDistribution;

/// Softmax over `choices` logits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Categorical {
    pub choices: usize,
}

/// `ln(sum(exp(l)))` of one row, stable.
fn log_sum_exp(logits: &[f32]) -> f32 {
    let m = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    m + logits.iter().map(|l| (l - m).exp()).sum::<f32>().ln()
}

impl ActionDistribution for Categorical {
    fn head_width(&self) -> usize {
        self.choices
    }
    fn action_width(&self) -> usize {
        1
    }
    fn param_width(&self) -> usize {
        self.choices
    }

    fn params(&self, head: Tensor<2>, _log_std: Option<Tensor<1>>) -> Tensor<2> {
        head
    }

    fn log_prob(&self, params: Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
        // Indices come from `sample`, so they are exact small integers stored as f32.
        let index = actions.int().clamp(0, self.choices as i64 - 1);
        log_softmax(params, 1).gather(1, index).squeeze_dim(1)
    }

    fn entropy(&self, params: Tensor<2>) -> Tensor<1> {
        let logp = log_softmax(params, 1);
        (logp.clone().exp() * logp)
            .sum_dim(1)
            .squeeze_dim::<1>(1)
            .neg()
    }

    fn kl(&self, old: Tensor<2>, new: Tensor<2>) -> Tensor<1> {
        let logp_old = log_softmax(old, 1);
        let logp_new = log_softmax(new, 1);
        (logp_old.clone().exp() * (logp_old - logp_new))
            .sum_dim(1)
            .squeeze_dim(1)
    }

    fn sample<R: Rng + ?Sized>(&self, params: &[f32], rng: &mut R, action: &mut [f32]) -> f32 {
        let logits = &params[..self.choices];
        let lse = log_sum_exp(logits);
        let u: f32 = rng.random();
        let mut acc = 0.0f32;
        // Falls back to the last choice if rounding leaves the cumulative sum just under u.
        let mut chosen = self.choices - 1;
        for (k, &l) in logits.iter().enumerate() {
            acc += (l - lse).exp();
            if u < acc {
                chosen = k;
                break;
            }
        }
        action[0] = chosen as f32;
        logits[chosen] - lse
    }

    fn mode(&self, params: &[f32], action: &mut [f32]) {
        let best = params[..self.choices]
            .iter()
            .enumerate()
            .fold((0, f32::NEG_INFINITY), |(bi, bv), (i, &v)| {
                if v > bv {
                    (i, v)
                } else {
                    (bi, bv)
                }
            })
            .0;
        action[0] = best as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};
    use rand::SeedableRng;

    fn t2(rows: &[&[f32]]) -> Tensor<2> {
        let (r, c) = (rows.len(), rows[0].len());
        Tensor::from_data(TensorData::new(rows.concat(), [r, c]), &Device::flex())
    }

    fn vec1(t: Tensor<1>) -> Vec<f32> {
        t.into_data().try_into_vec::<f32>().unwrap_or_default()
    }

    fn probs(l: &[f64]) -> Vec<f64> {
        let z: f64 = l.iter().map(|v| v.exp()).sum();
        l.iter().map(|v| v.exp() / z).collect()
    }

    #[test]
    fn log_prob_entropy_kl_match_closed_forms() {
        let d = Categorical { choices: 3 };
        let lo = [1.0f64, 0.0, -1.0];
        let ln = [0.0f64, 0.5, 0.2];
        let (po, pn) = (probs(&lo), probs(&ln));
        let old = t2(&[&[1.0, 0.0, -1.0], &[1.0, 0.0, -1.0]]);
        let new = t2(&[&[0.0, 0.5, 0.2], &[0.0, 0.5, 0.2]]);

        let lp = vec1(d.log_prob(old.clone(), t2(&[&[0.0], &[2.0]])));
        assert!(
            (lp[0] as f64 - po[0].ln()).abs() < 1e-6 && (lp[1] as f64 - po[2].ln()).abs() < 1e-6,
            "{lp:?}"
        );

        let h = vec1(d.entropy(old.clone()));
        let want: f64 = -po.iter().map(|p| p * p.ln()).sum::<f64>();
        assert!((h[0] as f64 - want).abs() < 1e-6);
        let uniform = vec1(d.entropy(t2(&[&[0.3, 0.3, 0.3]])));
        assert!(
            (uniform[0] as f64 - 3f64.ln()).abs() < 1e-6,
            "uniform entropy is ln K"
        );

        let kl = vec1(d.kl(old.clone(), new));
        let want: f64 = (0..3).map(|k| po[k] * (po[k] / pn[k]).ln()).sum();
        assert!((kl[0] as f64 - want).abs() < 1e-6, "{} vs {want}", kl[0]);
        assert!(vec1(d.kl(old.clone(), old))[0].abs() < 1e-7);
    }

    #[test]
    fn sampling_follows_the_softmax_and_mode_is_argmax() {
        let d = Categorical { choices: 3 };
        let logits = [1.0f32, 0.0, -1.0];
        let p = probs(&[1.0, 0.0, -1.0]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut counts = [0usize; 3];
        let mut a = [0.0f32];
        let n = 100_000;
        for _ in 0..n {
            let lp = d.sample(&logits, &mut rng, &mut a);
            let k = a[0] as usize;
            assert!((lp as f64 - p[k].ln()).abs() < 1e-5);
            counts[k] += 1;
        }
        for k in 0..3 {
            assert!(
                (counts[k] as f64 / n as f64 - p[k]).abs() < 0.01,
                "{counts:?}"
            );
        }
        d.mode(&[0.1, 2.0, -3.0], &mut a);
        assert_eq!(a[0], 1.0);
    }
}
