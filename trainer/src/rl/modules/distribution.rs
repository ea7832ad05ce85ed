//! The policy's action distribution: what PPO needs from a Gaussian or a Categorical head.
//!
//! Every distribution is described per sample by a flat row of parameters (`param_width` numbers):
//! the rollout stores that row so the update can compute KL(old || new), and the tensor functions
//! below take a `[batch, param_width]` tensor of them. Sampling happens on the CPU with the
//! trainer's own seeded RNG, so that a checkpoint restores it exactly.

use burn::tensor::Tensor;
use rand::Rng;

use crate::rl::algorithms::config::DistributionKind;
use crate::rl::modules::categorical::Categorical;
use crate::rl::modules::gaussian::DiagGaussian;

/// A family of action distributions parameterised by the actor.
pub trait ActionDistribution {
    /// Width of the actor network's output.
    fn head_width(&self) -> usize;
    /// Numbers per env in the action sent to `VecEnv::step`.
    fn action_width(&self) -> usize;
    /// Numbers per sample that determine the distribution.
    fn param_width(&self) -> usize;
    /// `[batch, param_width]` from the actor output and, for the Gaussian, its log-std parameter.
    fn params(&self, head: Tensor<2>, log_std: Option<Tensor<1>>) -> Tensor<2>;
    /// Log-density (or log-probability) of `actions` (`[batch, action_width]`), shape `[batch]`.
    fn log_prob(&self, params: Tensor<2>, actions: Tensor<2>) -> Tensor<1>;
    /// Entropy per sample, shape `[batch]`.
    fn entropy(&self, params: Tensor<2>) -> Tensor<1>;
    /// KL(old || new) per sample, shape `[batch]`.
    fn kl(&self, old: Tensor<2>, new: Tensor<2>) -> Tensor<1>;
    /// Draws one action from one parameter row; returns its log-probability.
    fn sample<R: Rng + ?Sized>(&self, params: &[f32], rng: &mut R, action: &mut [f32]) -> f32;
    /// The most likely action (mean or arg-max) of one parameter row.
    fn mode(&self, params: &[f32], action: &mut [f32]);
}

/// The distributions PPO can run with, dispatched statically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActionDist {
    Gaussian(DiagGaussian),
    Categorical(Categorical),
}

impl ActionDist {
    /// For an env whose action has `act_dim` numbers.
    pub fn new(kind: DistributionKind, act_dim: usize) -> Result<Self, DistributionError> {
        match kind {
            DistributionKind::Gaussian if act_dim > 0 => {
                Ok(Self::Gaussian(DiagGaussian { act_dim }))
            }
            DistributionKind::Gaussian => Err(DistributionError::ZeroActions),
            DistributionKind::Categorical { choices } if act_dim == 1 && choices >= 2 => {
                Ok(Self::Categorical(Categorical { choices }))
            }
            DistributionKind::Categorical { choices } => {
                Err(DistributionError::Categorical { act_dim, choices })
            }
        }
    }

    /// Whether the actor carries a learnable log-std.
    pub fn has_log_std(&self) -> bool {
        matches!(self, Self::Gaussian(_))
    }
}

macro_rules! dispatch {
    ($self:ident, $d:ident => $e:expr) => {
        match $self {
            ActionDist::Gaussian($d) => $e,
            ActionDist::Categorical($d) => $e,
        }
    };
}

impl ActionDistribution for ActionDist {
    fn head_width(&self) -> usize {
        dispatch!(self, d => d.head_width())
    }
    fn action_width(&self) -> usize {
        dispatch!(self, d => d.action_width())
    }
    fn param_width(&self) -> usize {
        dispatch!(self, d => d.param_width())
    }
    fn params(&self, head: Tensor<2>, log_std: Option<Tensor<1>>) -> Tensor<2> {
        dispatch!(self, d => d.params(head, log_std))
    }
    fn log_prob(&self, params: Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
        dispatch!(self, d => d.log_prob(params, actions))
    }
    fn entropy(&self, params: Tensor<2>) -> Tensor<1> {
        dispatch!(self, d => d.entropy(params))
    }
    fn kl(&self, old: Tensor<2>, new: Tensor<2>) -> Tensor<1> {
        dispatch!(self, d => d.kl(old, new))
    }
    fn sample<R: Rng + ?Sized>(&self, params: &[f32], rng: &mut R, action: &mut [f32]) -> f32 {
        dispatch!(self, d => d.sample(params, rng, action))
    }
    fn mode(&self, params: &[f32], action: &mut [f32]) {
        dispatch!(self, d => d.mode(params, action))
    }
}

/// A distribution that does not fit the env's action.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DistributionError {
    #[error("a Gaussian policy needs at least one action dimension")]
    ZeroActions,
    #[error("a categorical policy sends one index per env (act_dim 1) over >= 2 choices; got act_dim {act_dim}, {choices} choices")]
    Categorical { act_dim: usize, choices: usize },
}
