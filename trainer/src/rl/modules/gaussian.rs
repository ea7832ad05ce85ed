//! Diagonal Gaussian policy with a state-independent learnable log-std (rsl_rl's `ActorCritic`).
//!
//! Parameter row: `[mean (act_dim) | log_std (act_dim)]`. burn has no distributions; log-density,
//! entropy and KL are written out here and tested against closed forms and Monte Carlo.

use burn::tensor::Tensor;
use rand::Rng;
use rand_distr::StandardNormal;

use crate::rl::modules::distribution::ActionDistribution;

const HALF_LN_2PI: f32 = 0.918_938_5;

/// `N(mean, diag(exp(log_std))^2)` over `act_dim` actions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagGaussian {
    pub act_dim: usize,
}

impl DiagGaussian {
    fn split(&self, params: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let a = self.act_dim;
        (params.clone().narrow(1, 0, a), params.narrow(1, a, a))
    }
}

impl ActionDistribution for DiagGaussian {
    fn head_width(&self) -> usize {
        self.act_dim
    }
    fn action_width(&self) -> usize {
        self.act_dim
    }
    fn param_width(&self) -> usize {
        2 * self.act_dim
    }

    fn params(&self, head: Tensor<2>, log_std: Option<Tensor<1>>) -> Tensor<2> {
        let [batch, _] = head.dims();
        let log_std = match log_std {
            Some(l) => l.unsqueeze_dim::<2>(0).expand([batch, self.act_dim]),
            // A Gaussian without its parameter is a programming error upstream; unit std keeps it defined.
            None => head.zeros_like(),
        };
        Tensor::cat(vec![head, log_std], 1)
    }

    fn log_prob(&self, params: Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
        let (mean, log_std) = self.split(params);
        let z = (actions - mean) * log_std.clone().neg().exp();
        let per_dim = z.square().mul_scalar(-0.5) - log_std - HALF_LN_2PI;
        per_dim.sum_dim(1).squeeze_dim(1)
    }

    fn entropy(&self, params: Tensor<2>) -> Tensor<1> {
        let (_, log_std) = self.split(params);
        log_std
            .add_scalar(0.5 + HALF_LN_2PI)
            .sum_dim(1)
            .squeeze_dim(1)
    }

    fn kl(&self, old: Tensor<2>, new: Tensor<2>) -> Tensor<1> {
        let (mu_o, ls_o) = self.split(old);
        let (mu_n, ls_n) = self.split(new);
        let var_o = ls_o.clone().mul_scalar(2.0).exp();
        let inv_2var_n = ls_n.clone().mul_scalar(-2.0).exp().mul_scalar(0.5);
        let per_dim = ls_n - ls_o + (var_o + (mu_o - mu_n).square()) * inv_2var_n - 0.5;
        per_dim.sum_dim(1).squeeze_dim(1)
    }

    fn sample<R: Rng + ?Sized>(&self, params: &[f32], rng: &mut R, action: &mut [f32]) -> f32 {
        let a = self.act_dim;
        let mut log_prob = 0.0f32;
        for i in 0..a {
            let eps: f32 = rng.sample(StandardNormal);
            let log_std = params[a + i];
            action[i] = params[i] + log_std.exp() * eps;
            log_prob += -0.5 * eps * eps - log_std - HALF_LN_2PI;
        }
        log_prob
    }

    fn mode(&self, params: &[f32], action: &mut [f32]) {
        action[..self.act_dim].copy_from_slice(&params[..self.act_dim]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};
    use rand::SeedableRng;

    fn t2(rows: Vec<Vec<f32>>) -> Tensor<2> {
        let (r, c) = (rows.len(), rows[0].len());
        Tensor::from_data(TensorData::new(rows.concat(), [r, c]), &Device::flex())
    }

    fn vec1(t: Tensor<1>) -> Vec<f32> {
        t.into_data().try_into_vec::<f32>().unwrap_or_default()
    }

    /// log N(x; mu, sigma) in f64, written independently of the tensor code.
    fn log_normal(x: f64, mu: f64, sigma: f64) -> f64 {
        -((x - mu) / sigma).powi(2) / 2.0 - sigma.ln() - (2.0 * std::f64::consts::PI).sqrt().ln()
    }

    #[test]
    fn log_prob_entropy_kl_match_closed_forms() {
        let d = DiagGaussian { act_dim: 2 };
        let (mu, sd) = ([0.3f64, -1.0], [0.5f64, 2.0]);
        let old = t2(vec![vec![
            mu[0] as f32,
            mu[1] as f32,
            sd[0].ln() as f32,
            sd[1].ln() as f32,
        ]]);
        let x = [0.1f64, 1.5];
        let lp = vec1(d.log_prob(old.clone(), t2(vec![vec![x[0] as f32, x[1] as f32]])));
        let want = log_normal(x[0], mu[0], sd[0]) + log_normal(x[1], mu[1], sd[1]);
        assert!((lp[0] as f64 - want).abs() < 1e-5, "{} vs {want}", lp[0]);

        // H = sum 0.5 ln(2 pi e sigma^2).
        let h = vec1(d.entropy(old.clone()));
        let want: f64 = sd
            .iter()
            .map(|s| 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E * s * s).ln())
            .sum();
        assert!((h[0] as f64 - want).abs() < 1e-5);

        // KL(N0 || N1) per dim = ln(s1/s0) + (s0^2 + (m0-m1)^2) / (2 s1^2) - 1/2.
        let (mu1, sd1) = ([0.0f64, -0.5], [1.0f64, 1.5]);
        let new = t2(vec![vec![
            mu1[0] as f32,
            mu1[1] as f32,
            sd1[0].ln() as f32,
            sd1[1].ln() as f32,
        ]]);
        let kl = vec1(d.kl(old.clone(), new.clone()));
        let want: f64 = (0..2)
            .map(|i| {
                (sd1[i] / sd[i]).ln()
                    + (sd[i].powi(2) + (mu[i] - mu1[i]).powi(2)) / (2.0 * sd1[i].powi(2))
                    - 0.5
            })
            .sum();
        assert!((kl[0] as f64 - want).abs() < 1e-5, "{} vs {want}", kl[0]);
        assert!(
            vec1(d.kl(old.clone(), old))[0].abs() < 1e-6,
            "KL(p || p) = 0"
        );

        // Monte Carlo: KL = E_old[log p_old - log p_new], entropy = -E_old[log p_old].
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let row = [
            mu[0] as f32,
            mu[1] as f32,
            sd[0].ln() as f32,
            sd[1].ln() as f32,
        ];
        let (n, mut kl_mc, mut h_mc) = (200_000, 0.0f64, 0.0f64);
        let mut a = [0.0f32; 2];
        for _ in 0..n {
            let lp = d.sample(&row, &mut rng, &mut a) as f64;
            let lp_check =
                log_normal(a[0] as f64, mu[0], sd[0]) + log_normal(a[1] as f64, mu[1], sd[1]);
            assert!(
                (lp - lp_check).abs() < 1e-3,
                "sample() returns the log-density of its draw"
            );
            kl_mc += lp_check
                - (log_normal(a[0] as f64, mu1[0], sd1[0])
                    + log_normal(a[1] as f64, mu1[1], sd1[1]));
            h_mc -= lp_check;
        }
        assert!(
            (kl_mc / n as f64 - want).abs() < 0.01,
            "MC KL {} vs {want}",
            kl_mc / n as f64
        );
        assert!((h_mc / n as f64 - h[0] as f64).abs() < 0.01);
    }

    #[test]
    fn params_broadcast_log_std_and_gradient_of_log_prob_is_analytic() {
        let d = DiagGaussian { act_dim: 1 };
        let dev = Device::flex().autodiff();
        let mean = Tensor::<2>::from_data(TensorData::new(vec![0.5f32, -0.2], [2, 1]), &dev)
            .require_grad();
        let log_std =
            Tensor::<1>::from_data(TensorData::new(vec![0.7f32.ln()], [1]), &dev).require_grad();
        let params = d.params(mean.clone(), Some(log_std.clone()));
        assert_eq!(params.dims(), [2, 2]);
        let actions = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, 0.0], [2, 1]), &dev);
        let grads = d.log_prob(params, actions).sum().backward();
        // d/dmu log N = (x - mu) / sigma^2; d/dlog_sigma = ((x - mu)/sigma)^2 - 1, summed over rows.
        let gm = mean
            .grad(&grads)
            .map(|g| g.into_data().try_into_vec::<f32>().unwrap_or_default())
            .unwrap_or_default();
        let s2 = 0.49f32;
        assert!(
            (gm[0] - 0.5 / s2).abs() < 1e-4 && (gm[1] - 0.2 / s2).abs() < 1e-4,
            "{gm:?}"
        );
        let gl = log_std
            .grad(&grads)
            .map(|g| g.into_data().try_into_vec::<f32>().unwrap_or_default())
            .unwrap_or_default();
        let want = (0.25 / s2 - 1.0) + (0.04 / s2 - 1.0);
        assert!((gl[0] - want).abs() < 1e-4, "{gl:?} vs {want}");
    }
}
