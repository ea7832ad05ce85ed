//! PPO hyper-parameters, loadable from TOML or JSON (every field has the paper's default).

use serde::{Deserialize, Serialize};

use crate::rl::algorithms::adaptive_lr::AdaptiveLr;

/// Hidden-layer nonlinearity of both networks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// The paper's choice; a fused burn op on flex (`elu_kernels.rs`).
    Elu,
    Relu,
    Tanh,
}

/// What the actor's output parameterises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum DistributionKind {
    /// Diagonal Gaussian over `act_dim` continuous actions, state-independent learnable log-std.
    Gaussian,
    /// Softmax over `choices`; the env's action is one number, the chosen index.
    Categorical { choices: usize },
}

/// The numbers the actor's weights are: every forward pass (acting, the update, export) uses them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WeightPrecision {
    /// Plain f32.
    #[default]
    F32,
    /// Rounded to bfloat16 in the forward pass, gradients passed straight through to f32 master weights
    /// ([`crate::rl::modules::bf16`]): the exported policy is the network trained, and the agent streams it at 16 bits (a
    /// 512-256-128 actor 1.67× faster on a Zen 2 core, whose L2 cannot hold its f32 weights).
    Bf16,
}

/// How the learning rate moves between mini-batches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum LrSchedule {
    Fixed,
    /// rsl_rl's KL rule ([`AdaptiveLr`]).
    Adaptive(AdaptiveLr),
    /// From `learning_rate` at iteration 0 straight down to `final_lr` at `iterations`, then held, so that the last
    /// iterations take small steps (for the ARS students it did not narrow the seed spread: docs/training.md).
    Linear {
        final_lr: f64,
        iterations: u64,
    },
}

impl LrSchedule {
    /// The learning rate of an iteration, for the schedules that depend on time only (`None` for the others).
    pub fn at(&self, start: f64, iteration: u64) -> Option<f64> {
        match *self {
            LrSchedule::Linear {
                final_lr,
                iterations,
            } => {
                let f = iteration.min(iterations) as f64 / iterations.max(1) as f64;
                Some(start + (final_lr - start) * f)
            }
            LrSchedule::Fixed | LrSchedule::Adaptive(_) => None,
        }
    }
}

/// Everything PPO needs besides the observation and action sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    pub actor_hidden: Vec<usize>,
    pub critic_hidden: Vec<usize>,
    pub activation: Activation,
    pub distribution: DistributionKind,
    /// `"f32"` or `"bf16"` ([`WeightPrecision`]); the critic is always f32.
    pub actor_weights: WeightPrecision,
    /// Initial standard deviation of the Gaussian policy.
    pub init_std: f32,
    /// Starting learning rate (Adam).
    pub learning_rate: f64,
    pub lr_schedule: LrSchedule,
    pub gamma: f32,
    pub lambda: f32,
    /// PPO ratio clip, also used for the clipped value loss.
    pub clip: f32,
    pub clipped_value_loss: bool,
    pub epochs: usize,
    pub minibatches: usize,
    pub entropy_coef: f32,
    pub value_coef: f32,
    /// Weight of the clipped surrogate; 0 leaves the imitation term alone to train the actor (ImitationNet).
    pub surrogate_coef: f32,
    /// Global L2 norm over all parameters' gradients.
    pub max_grad_norm: f32,
    /// Steps per env per iteration.
    pub horizon: usize,
    /// Running mean/std observation normalisation (saved with the policy).
    pub normalize_obs: bool,
    /// Observations (normalised or not) are clipped to +-this before the networks.
    pub obs_clip: f32,
}

impl Default for PpoConfig {
    /// Paper Table 3 / rsl_rl defaults.
    fn default() -> Self {
        Self {
            actor_hidden: vec![512, 256, 128],
            critic_hidden: vec![512, 256, 128],
            activation: Activation::Elu,
            distribution: DistributionKind::Gaussian,
            actor_weights: WeightPrecision::F32,
            init_std: 1.0,
            learning_rate: 1e-3,
            lr_schedule: LrSchedule::Adaptive(AdaptiveLr::default()),
            gamma: 0.995,
            lambda: 0.95,
            clip: 0.2,
            clipped_value_loss: true,
            epochs: 5,
            minibatches: 4,
            entropy_coef: 0.01,
            value_coef: 1.0,
            surrogate_coef: 1.0,
            max_grad_norm: 1.0,
            horizon: 24,
            normalize_obs: true,
            obs_clip: 100.0,
        }
    }
}

impl PpoConfig {
    /// Rejects values PPO cannot run with, naming the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field: &'static str, why: &'static str| Err(ConfigError::Invalid { field, why });
        if self.actor_hidden.contains(&0) || self.critic_hidden.contains(&0) {
            return bad(
                "actor_hidden/critic_hidden",
                "layer widths must be positive",
            );
        }
        if !(self.init_std.is_finite() && self.init_std > 0.0) {
            return bad("init_std", "must be a positive finite number");
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad("learning_rate", "must be a positive finite number");
        }
        match self.lr_schedule {
            LrSchedule::Adaptive(a)
                if !(a.desired_kl > 0.0
                    && a.min_lr > 0.0
                    && a.min_lr <= a.max_lr
                    && a.max_lr.is_finite()) =>
            {
                return bad(
                    "lr_schedule",
                    "needs desired_kl > 0 and 0 < min_lr <= max_lr",
                );
            }
            LrSchedule::Linear {
                final_lr,
                iterations,
            } if !(final_lr.is_finite() && final_lr > 0.0 && iterations > 0) => {
                return bad(
                    "lr_schedule",
                    "linear needs final_lr > 0 (finite) and iterations >= 1",
                );
            }
            _ => {}
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", "must be in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.lambda) {
            return bad("lambda", "must be in [0, 1]");
        }
        if !(self.surrogate_coef >= 0.0 && self.surrogate_coef.is_finite()) {
            return bad("surrogate_coef", "must be a finite number >= 0");
        }
        if !(self.clip > 0.0 && self.clip.is_finite()) {
            return bad("clip", "must be positive");
        }
        if self.epochs == 0 {
            return bad("epochs", "must be at least 1");
        }
        if self.minibatches == 0 {
            return bad("minibatches", "must be at least 1");
        }
        if self.horizon == 0 {
            return bad("horizon", "must be at least 1");
        }
        if self.max_grad_norm.is_nan() || self.max_grad_norm <= 0.0 {
            return bad("max_grad_norm", "must be positive");
        }
        if self.obs_clip.is_nan() || self.obs_clip <= 0.0 {
            return bad("obs_clip", "must be positive");
        }
        if !(self.entropy_coef.is_finite() && self.value_coef.is_finite()) {
            return bad("entropy_coef/value_coef", "must be finite");
        }
        if let DistributionKind::Categorical { choices } = self.distribution {
            if choices < 2 {
                return bad(
                    "distribution.choices",
                    "a categorical policy needs at least 2 choices",
                );
            }
        }
        Ok(())
    }
}

/// A configuration PPO refuses.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConfigError {
    #[error("invalid PPO config `{field}`: {why}")]
    Invalid {
        field: &'static str,
        why: &'static str,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_paper_values_and_valid() {
        let c = PpoConfig::default();
        assert_eq!(c.actor_hidden, vec![512, 256, 128]);
        assert_eq!(
            (
                c.gamma,
                c.lambda,
                c.clip,
                c.epochs,
                c.minibatches,
                c.horizon
            ),
            (0.995, 0.95, 0.2, 5, 4, 24)
        );
        assert_eq!(c.entropy_coef, 0.01);
        assert!(c.validate().is_ok());
    }

    #[test]
    fn the_linear_schedule_falls_to_its_final_lr_and_stays() {
        let c: PpoConfig = toml::from_str(
            "learning_rate = 3e-4\nlr_schedule = { kind = \"linear\", final_lr = 3e-5, iterations = 100 }\n",
        )
        .expect("valid toml");
        assert!(c.validate().is_ok());
        let at = |i| c.lr_schedule.at(c.learning_rate, i).expect("time-only");
        assert_eq!(at(0), 3e-4);
        assert!((at(50) - 1.65e-4).abs() < 1e-12);
        assert!((at(100) - 3e-5).abs() < 1e-12);
        assert_eq!(at(100), at(1000));
        assert_eq!(LrSchedule::Fixed.at(1e-3, 5), None);
        for bad in [
            LrSchedule::Linear {
                final_lr: 0.0,
                iterations: 10,
            },
            LrSchedule::Linear {
                final_lr: 1e-4,
                iterations: 0,
            },
        ] {
            let c = PpoConfig {
                lr_schedule: bad,
                ..PpoConfig::default()
            };
            assert!(matches!(
                c.validate(),
                Err(ConfigError::Invalid {
                    field: "lr_schedule",
                    ..
                })
            ));
        }
    }

    #[test]
    fn loads_a_partial_toml_and_rejects_unknown_or_bad_fields() {
        let c: PpoConfig = toml::from_str(
            "actor_hidden = [64, 64]\nlearning_rate = 3e-4\nlr_schedule = { kind = \"adaptive\", desired_kl = 0.02, min_lr = 1e-5, max_lr = 1e-2 }\n\
             [distribution]\nkind = \"categorical\"\nchoices = 3\n",
        )
        .expect("valid toml");
        assert_eq!(c.actor_hidden, vec![64, 64]);
        assert_eq!(
            c.critic_hidden,
            vec![512, 256, 128],
            "unspecified fields keep defaults"
        );
        assert_eq!(c.distribution, DistributionKind::Categorical { choices: 3 });
        assert!(matches!(c.lr_schedule, LrSchedule::Adaptive(a) if a.desired_kl == 0.02));
        let fixed: PpoConfig =
            toml::from_str("lr_schedule = { kind = \"fixed\" }").expect("valid toml");
        assert_eq!(fixed.lr_schedule, LrSchedule::Fixed);
        assert!(
            toml::from_str::<PpoConfig>("gama = 0.9").is_err(),
            "typos are errors"
        );
        let bad = PpoConfig {
            minibatches: 0,
            ..PpoConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(ConfigError::Invalid {
                field: "minibatches",
                ..
            })
        ));
        let bad = PpoConfig {
            distribution: DistributionKind::Categorical { choices: 1 },
            ..PpoConfig::default()
        };
        assert!(bad.validate().is_err());
    }
}
