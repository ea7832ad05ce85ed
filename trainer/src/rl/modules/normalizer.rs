//! Observation normalisation with running statistics, saved with the policy.
//!
//! rsl_rl's `EmpiricalNormalization` semantics: per-dimension running mean and population variance
//! over every observation seen in training, `x_n = (x - mean) / (sqrt(var) + 1e-2)`. Batches are
//! merged with Chan et al.'s parallel update (exact, order-independent up to rounding), in f64 so
//! that millions of samples do not drift.

use serde::{Deserialize, Serialize};

/// Added to the standard deviation so a constant observation does not divide by zero (rsl_rl's 1e-2).
pub const STD_EPS: f64 = 1e-2;

/// Running per-dimension mean and variance of observations.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ObsNormalizer {
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
    /// Per-batch accumulators, kept so that `update` does not allocate.
    #[serde(skip)]
    scratch: Vec<f64>,
}

impl ObsNormalizer {
    /// No data yet: identity-like statistics (mean 0, variance 1) until the first update.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 0.0,
            scratch: vec![0.0; 2 * dim],
        }
    }

    /// Rebuilds from saved statistics; errors if the lengths disagree or a value is not finite.
    pub fn from_parts(mean: Vec<f64>, var: Vec<f64>, count: f64) -> Result<Self, NormalizerError> {
        if mean.len() != var.len() {
            return Err(NormalizerError::LengthMismatch {
                mean: mean.len(),
                var: var.len(),
            });
        }
        if !count.is_finite()
            || count < 0.0
            || mean.iter().chain(&var).any(|v| !v.is_finite())
            || var.iter().any(|&v| v < 0.0)
        {
            return Err(NormalizerError::NotFinite);
        }
        let dim = mean.len();
        Ok(Self {
            mean,
            var,
            count,
            scratch: vec![0.0; 2 * dim],
        })
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Population variance.
    pub fn var(&self) -> &[f64] {
        &self.var
    }

    /// Number of observations merged so far.
    pub fn count(&self) -> f64 {
        self.count
    }

    /// Adds a batch (row-major, rows x dim) to the statistics.
    pub fn update(&mut self, batch: &[f32]) {
        let dim = self.dim();
        if dim == 0 || batch.is_empty() {
            return;
        }
        let rows = batch.len() / dim;
        self.scratch.resize(2 * dim, 0.0);
        let (b_mean, b_m2) = self.scratch.split_at_mut(dim);
        b_mean.fill(0.0);
        b_m2.fill(0.0);
        for row in batch.chunks_exact(dim) {
            for (m, &x) in b_mean.iter_mut().zip(row) {
                *m += x as f64;
            }
        }
        let n_b = rows as f64;
        b_mean.iter_mut().for_each(|m| *m /= n_b);
        for row in batch.chunks_exact(dim) {
            for ((s, &m), &x) in b_m2.iter_mut().zip(b_mean.iter()).zip(row) {
                let d = x as f64 - m;
                *s += d * d;
            }
        }
        let n_a = self.count;
        let n = n_a + n_b;
        for i in 0..dim {
            let delta = b_mean[i] - self.mean[i];
            let m2 = self.var[i] * n_a + b_m2[i] + delta * delta * n_a * n_b / n;
            self.mean[i] += delta * n_b / n;
            self.var[i] = m2 / n;
        }
        self.count = n;
    }

    /// The divisor used for each dimension: `sqrt(var) + STD_EPS`.
    pub fn std(&self) -> Vec<f32> {
        self.var
            .iter()
            .map(|&v| (v.sqrt() + STD_EPS) as f32)
            .collect()
    }

    /// `out = clamp((x - mean) / std, -clip, clip)`, row-major rows x dim.
    pub fn normalize(&self, x: &[f32], clip: f32, out: &mut [f32]) {
        let dim = self.dim();
        for (row_in, row_out) in x.chunks_exact(dim).zip(out.chunks_exact_mut(dim)) {
            for i in 0..dim {
                let v = (row_in[i] as f64 - self.mean[i]) / (self.var[i].sqrt() + STD_EPS);
                row_out[i] = (v as f32).clamp(-clip, clip);
            }
        }
    }
}

/// Saved statistics that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum NormalizerError {
    #[error("normaliser mean has {mean} entries but variance has {var}")]
    LengthMismatch { mean: usize, var: usize },
    #[error("normaliser statistics contain a negative variance or a non-finite value")]
    NotFinite,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_pass(data: &[f32], dim: usize) -> (Vec<f64>, Vec<f64>) {
        let n = (data.len() / dim) as f64;
        let mut mean = vec![0.0; dim];
        for row in data.chunks(dim) {
            for i in 0..dim {
                mean[i] += row[i] as f64 / n;
            }
        }
        let mut var = vec![0.0; dim];
        for row in data.chunks(dim) {
            for i in 0..dim {
                var[i] += (row[i] as f64 - mean[i]).powi(2) / n;
            }
        }
        (mean, var)
    }

    #[test]
    fn running_stats_match_two_pass_over_uneven_batches() {
        let dim = 3;
        // Deterministic data with different scales and offsets per dimension.
        let data: Vec<f32> = (0..600)
            .map(|k| {
                let (row, col) = (k / dim, k % dim);
                let t = row as f32;
                match col {
                    0 => (t * 0.37).sin() * 5.0 + 100.0,
                    1 => (t * 1.3).cos() * 0.01,
                    _ => t - 50.0,
                }
            })
            .collect();
        let mut norm = ObsNormalizer::new(dim);
        let mut start = 0;
        for rows in [1usize, 7, 50, 13, 129].iter().cycle() {
            let end = (start + rows * dim).min(data.len());
            norm.update(&data[start..end]);
            start = end;
            if start == data.len() {
                break;
            }
        }
        let (mean, var) = two_pass(&data, dim);
        assert_eq!(norm.count(), 200.0);
        for i in 0..dim {
            assert!(
                (norm.mean()[i] - mean[i]).abs() < 1e-9 * (1.0 + mean[i].abs()),
                "mean {i}"
            );
            assert!(
                (norm.var()[i] - var[i]).abs() < 1e-9 * (1.0 + var[i]),
                "var {i}: {} vs {}",
                norm.var()[i],
                var[i]
            );
        }
    }

    #[test]
    fn normalize_centres_scales_and_clips() {
        let mut norm = ObsNormalizer::new(2);
        norm.update(&[0.0, 10.0, 2.0, 10.0, 4.0, 10.0]);
        // dim 0: mean 2, var 8/3; dim 1: constant, std = eps.
        let mut out = [0.0; 2];
        norm.normalize(&[4.0, 11.0], 5.0, &mut out);
        let expected = 2.0 / ((8.0f64 / 3.0).sqrt() + STD_EPS);
        assert!((out[0] as f64 - expected).abs() < 1e-6);
        assert_eq!(out[1], 5.0, "1 / 0.01 = 100 is clipped to 5");
    }

    #[test]
    fn from_parts_rejects_bad_statistics() {
        assert!(matches!(
            ObsNormalizer::from_parts(vec![0.0], vec![1.0, 1.0], 1.0),
            Err(NormalizerError::LengthMismatch { .. })
        ));
        assert!(matches!(
            ObsNormalizer::from_parts(vec![0.0], vec![-1.0], 1.0),
            Err(NormalizerError::NotFinite)
        ));
        assert!(matches!(
            ObsNormalizer::from_parts(vec![f64::NAN], vec![1.0], 1.0),
            Err(NormalizerError::NotFinite)
        ));
        assert!(ObsNormalizer::from_parts(vec![0.5], vec![2.0], 10.0).is_ok());
    }
}
