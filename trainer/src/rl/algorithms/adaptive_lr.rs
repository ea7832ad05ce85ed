//! rsl_rl's KL-adaptive learning rate.
//!
//! After each mini-batch's forward pass, the mean KL(old || new) moves the learning rate:
//! above twice the target it is divided by 1.5, below half the target it is multiplied by 1.5,
//! always kept within bounds.

use serde::{Deserialize, Serialize};

/// The schedule's constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveLr {
    pub desired_kl: f64,
    pub min_lr: f64,
    pub max_lr: f64,
}

impl Default for AdaptiveLr {
    /// The paper's (rsl_rl's) values: target 0.01, bounds 1e-5..1e-2.
    fn default() -> Self {
        Self {
            desired_kl: 0.01,
            min_lr: 1e-5,
            max_lr: 1e-2,
        }
    }
}

impl AdaptiveLr {
    /// The learning rate after observing `kl` at learning rate `lr`. A non-finite KL leaves `lr`
    /// unchanged (the update it came from is suspect; do not steer on it).
    pub fn next(&self, lr: f64, kl: f64) -> f64 {
        if !kl.is_finite() {
            return lr;
        }
        let lr = if kl > 2.0 * self.desired_kl {
            lr / 1.5
        } else if kl < 0.5 * self.desired_kl && kl > 0.0 {
            lr * 1.5
        } else {
            lr
        };
        lr.clamp(self.min_lr, self.max_lr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_branch_and_the_bounds() {
        let s = AdaptiveLr::default();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        assert!(
            close(s.next(1e-3, 0.03), 1e-3 / 1.5),
            "KL above 2x target shrinks"
        );
        assert!(
            close(s.next(1e-3, 0.001), 1.5e-3),
            "KL below half target grows"
        );
        assert!(
            close(s.next(1e-3, 0.01), 1e-3),
            "KL inside the band keeps lr"
        );
        assert!(
            close(s.next(1e-3, 0.02), 1e-3),
            "2x target itself is inside the band"
        );
        assert!(
            close(s.next(1e-3, 0.005), 1e-3),
            "half target itself is inside the band"
        );
        assert!(
            close(s.next(1.2e-5, 0.5), 1e-5),
            "clamped at the lower bound"
        );
        assert!(
            close(s.next(9e-3, 1e-6), 1e-2),
            "clamped at the upper bound"
        );
        assert!(close(s.next(1e-3, f64::NAN), 1e-3), "NaN KL is ignored");
    }
}
