//! The actor and critic MLPs (rsl_rl's `ActorCritic`): separate networks on the same observation,
//! a hidden nonlinearity between layers and none after the last.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::{relu, tanh};
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;

use crate::rl::algorithms::config::{Activation, PpoConfig, WeightPrecision};
use crate::rl::modules::bf16;
use crate::rl::modules::distribution::{ActionDist, ActionDistribution};
use crate::rl::modules::fused_linear::linear_act;

/// Fully connected layers with `activation` between them.
#[derive(Module, Debug)]
pub struct Mlp {
    pub layers: Vec<Linear>,
    #[module(skip)]
    pub activation: Activation,
    #[module(skip)]
    pub weights: WeightPrecision,
}

impl Mlp {
    /// `dims = [input, hidden..., output]`, PyTorch's default `nn.Linear` init (what rsl_rl uses):
    /// weights and biases uniform in +-1/sqrt(fan_in), drawn from `rng` so a seed fixes them.
    pub fn new<R: Rng + ?Sized>(
        dims: &[usize],
        activation: Activation,
        weights: WeightPrecision,
        rng: &mut R,
        device: &Device,
    ) -> Self {
        let layers = dims
            .windows(2)
            .map(|w| {
                let (fan_in, fan_out) = (w[0], w[1]);
                let bound = 1.0 / (fan_in as f32).sqrt();
                let mut draw = |n: usize| {
                    (0..n)
                        .map(|_| rng.random_range(-bound..=bound))
                        .collect::<Vec<f32>>()
                };
                let weight = Tensor::<2>::from_data(
                    TensorData::new(draw(fan_in * fan_out), [fan_in, fan_out]),
                    device,
                );
                let bias =
                    Tensor::<1>::from_data(TensorData::new(draw(fan_out), [fan_out]), device);
                Linear {
                    weight: Param::from_tensor(weight),
                    bias: Some(Param::from_tensor(bias)),
                }
            })
            .collect();
        Self {
            layers,
            activation,
            weights,
        }
    }

    /// Layer `i`'s weight `[in, out]` as the forward pass uses it (rounded to bf16 for a bf16 network).
    pub fn weight(&self, i: usize) -> Tensor<2> {
        let w = self.layers[i].weight.val();
        match self.weights {
            WeightPrecision::F32 => w,
            WeightPrecision::Bf16 => bf16::straight_through(w),
        }
    }

    /// Layer widths `[input, hidden..., output]`.
    pub fn dims(&self) -> Vec<usize> {
        let mut dims = Vec::with_capacity(self.layers.len() + 1);
        for (i, l) in self.layers.iter().enumerate() {
            let [fan_in, fan_out] = l.weight.shape().dims();
            if i == 0 {
                dims.push(fan_in);
            }
            dims.push(fan_out);
        }
        dims
    }

    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len().saturating_sub(1);
        for (i, layer) in self.layers.iter().enumerate() {
            let hidden = i < last;
            let elu = hidden && self.activation == Activation::Elu;
            x = match &layer.bias {
                Some(b) => linear_act(x, self.weight(i), b.val(), elu),
                None => x.matmul(self.weight(i)),
            };
            if hidden {
                x = match self.activation {
                    Activation::Elu if layer.bias.is_some() => x,
                    Activation::Elu => burn::tensor::activation::elu(x, 1.0),
                    Activation::Relu => relu(x),
                    Activation::Tanh => tanh(x),
                };
            }
        }
        x
    }
}

/// Policy network, value network and (Gaussian only) the state-independent log-std.
#[derive(Module, Debug)]
pub struct ActorCritic {
    pub actor: Mlp,
    pub critic: Mlp,
    pub log_std: Option<Param<Tensor<1>>>,
}

impl ActorCritic {
    pub fn new<R: Rng + ?Sized>(
        config: &PpoConfig,
        obs_dim: usize,
        dist: &ActionDist,
        rng: &mut R,
        device: &Device,
    ) -> Self {
        let dims = |hidden: &[usize], out: usize| [&[obs_dim][..], hidden, &[out]].concat();
        let actor = Mlp::new(
            &dims(&config.actor_hidden, dist.head_width()),
            config.activation,
            config.actor_weights,
            rng,
            device,
        );
        let critic = Mlp::new(
            &dims(&config.critic_hidden, 1),
            config.activation,
            WeightPrecision::F32,
            rng,
            device,
        );
        let log_std = dist.has_log_std().then(|| {
            let init = vec![config.init_std.ln(); dist.head_width()];
            Param::from_tensor(Tensor::<1>::from_data(
                TensorData::new(init, [dist.head_width()]),
                device,
            ))
        });
        Self {
            actor,
            critic,
            log_std,
        }
    }

    /// Distribution parameters `[batch, param_width]` for observations `[batch, obs_dim]`.
    pub fn dist_params(&self, dist: &ActionDist, obs: Tensor<2>) -> Tensor<2> {
        dist.params(
            self.actor.forward(obs),
            self.log_std.as_ref().map(|p| p.val()),
        )
    }

    /// State values `[batch, 1]`.
    pub fn value(&self, obs: Tensor<2>) -> Tensor<2> {
        self.critic.forward(obs)
    }
}
