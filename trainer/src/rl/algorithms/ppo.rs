//! The PPO learner (rsl_rl semantics): its state, construction, deterministic actions and the
//! actor export. Collecting a rollout is in [`crate::rl::rollout`], the gradient epochs in
//! [`crate::rl::algorithms::update`], saving and resuming in [`crate::rl::checkpoint`].

use burn::module::Module;
use burn::optim::AdamConfig;
use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::rl::algorithms::config::{ConfigError, PpoConfig};
use crate::rl::algorithms::grad_clip::ParamIds;
use crate::rl::backend::{BackendKind, DEFAULT_BACKEND};
use crate::rl::export::ExportedMlp;
use crate::rl::modules::actor_critic::ActorCritic;
use crate::rl::modules::distribution::{ActionDist, ActionDistribution, DistributionError};
use crate::rl::modules::normalizer::ObsNormalizer;
use crate::rl::storage::{Minibatch, RolloutStorage};

/// PPO failures: bad configuration, mismatched env, or a tensor read that failed.
#[derive(Debug, thiserror::Error)]
pub enum PpoError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Distribution(#[from] DistributionError),
    #[error("env has {got} {what}, the policy was built for {want}")]
    EnvMismatch {
        what: &'static str,
        got: usize,
        want: usize,
    },
    #[error("observation buffer of {len} floats is not a whole number of {obs_dim}-float rows")]
    ObsLength { len: usize, obs_dim: usize },
    #[error("update() needs a full rollout: call collect() first")]
    NoRollout,
    #[error(
        "a rollout of {transitions} transitions cannot be split into {minibatches} mini-batches"
    )]
    TooFewTransitions {
        transitions: usize,
        minibatches: usize,
    },
    #[error("the loss gradient is not finite; the update stopped before changing the weights")]
    NonFiniteGradient,
    #[error("imitation term: {0}")]
    Imitation(String),
    #[error("reading a tensor back failed: {0}")]
    Tensor(String),
}

/// The learner: actor-critic, Adam, normaliser, RNG and rollout storage.
pub struct Ppo {
    pub(crate) config: PpoConfig,
    pub(crate) obs_dim: usize,
    pub(crate) act_dim: usize,
    pub(crate) dist: ActionDist,
    pub(crate) backend: BackendKind,
    pub(crate) device: Device,
    pub(crate) model: ActorCritic,
    pub(crate) optimizer: burn::optim::ModuleOptimizer,
    pub(crate) param_ids: ParamIds,
    pub(crate) lr: f64,
    pub(crate) normalizer: Option<ObsNormalizer>,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) iteration: u64,
    pub(crate) storage: Option<RolloutStorage>,
    pub(crate) buffers: crate::rl::rollout::StepBuffers,
    pub(crate) minibatch: Minibatch,
    /// ARS's imitation term; not part of a checkpoint (whoever resumes sets it again).
    pub(crate) imitation: Option<crate::rl::algorithms::imitation::Imitation>,
}

/// Adam as rsl_rl configures torch's: eps 1e-8 (burn's default is 1e-5).
pub(crate) fn adam() -> burn::optim::ModuleOptimizer {
    AdamConfig::new().with_epsilon(1e-8).init()
}

pub(crate) fn read(t: Tensor<2>) -> Result<Vec<f32>, PpoError> {
    t.into_data()
        .try_into_vec::<f32>()
        .map_err(|e| PpoError::Tensor(format!("{e:?}")))
}

impl Ppo {
    /// A fresh learner on [`DEFAULT_BACKEND`]; `seed` fixes the initial weights, the action noise
    /// and the mini-batch shuffles.
    pub fn new(
        config: PpoConfig,
        obs_dim: usize,
        act_dim: usize,
        seed: u64,
    ) -> Result<Self, PpoError> {
        Self::with_backend(config, obs_dim, act_dim, seed, DEFAULT_BACKEND)
    }

    pub fn with_backend(
        config: PpoConfig,
        obs_dim: usize,
        act_dim: usize,
        seed: u64,
        backend: BackendKind,
    ) -> Result<Self, PpoError> {
        config.validate()?;
        let dist = ActionDist::new(config.distribution, act_dim)?;
        if obs_dim == 0 {
            return Err(PpoError::EnvMismatch {
                what: "observation dimensions",
                got: 0,
                want: 1,
            });
        }
        let device = backend.training_device();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model = ActorCritic::new(&config, obs_dim, &dist, &mut rng, &device);
        let param_ids = ParamIds::of(&model);
        let normalizer = config.normalize_obs.then(|| ObsNormalizer::new(obs_dim));
        Ok(Self {
            lr: config.learning_rate,
            config,
            obs_dim,
            act_dim,
            dist,
            backend,
            device,
            model,
            optimizer: adam(),
            param_ids,
            normalizer,
            rng,
            iteration: 0,
            storage: None,
            buffers: Default::default(),
            minibatch: Minibatch::default(),
            imitation: None,
        })
    }

    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    pub fn learning_rate(&self) -> f64 {
        self.lr
    }

    /// Adds β·‖π_teacher(s) − π(s)‖² (a categorical policy: β times the cross-entropy of the teacher's choice) to
    /// the loss from the next rollout on.
    pub fn set_teacher(
        &mut self,
        teacher: Box<dyn crate::rl::algorithms::imitation::Teacher>,
        beta: f32,
    ) -> Result<(), PpoError> {
        if !(beta.is_finite() && beta >= 0.0) {
            return Err(PpoError::Imitation(format!(
                "beta must be >= 0, got {beta}"
            )));
        }
        self.imitation = Some(crate::rl::algorithms::imitation::Imitation { teacher, beta });
        Ok(())
    }

    /// Changes β of the imitation term; false when there is no teacher.
    pub fn set_imitation_beta(&mut self, beta: f32) -> bool {
        match self.imitation.as_mut() {
            Some(im) if beta.is_finite() && beta >= 0.0 => {
                im.beta = beta;
                true
            }
            _ => false,
        }
    }

    /// β of the imitation term; None without a teacher.
    pub fn imitation_beta(&self) -> Option<f32> {
        self.imitation.as_ref().map(|im| im.beta)
    }

    /// Drops the teacher: pure PPO from the next update on.
    pub fn clear_teacher(&mut self) {
        self.imitation = None;
    }

    /// Completed `update` calls.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    pub fn backend(&self) -> BackendKind {
        self.backend
    }

    pub fn normalizer(&self) -> Option<&ObsNormalizer> {
        self.normalizer.as_ref()
    }

    /// The rollout of the last `collect` (advantages already computed and normalised).
    pub fn storage(&self) -> Option<&RolloutStorage> {
        self.storage.as_ref()
    }

    pub(crate) fn tensor2(
        &self,
        data: Vec<f32>,
        rows: usize,
        cols: usize,
        device: &Device,
    ) -> Tensor<2> {
        Tensor::from_data(TensorData::new(data, [rows, cols]), device)
    }

    pub(crate) fn normalize_into(&self, raw: &[f32], out: &mut [f32]) {
        match &self.normalizer {
            Some(n) => n.normalize(raw, self.config.obs_clip, out),
            None => {
                let c = self.config.obs_clip;
                out.iter_mut()
                    .zip(raw)
                    .for_each(|(o, &r)| *o = r.clamp(-c, c));
            }
        }
    }

    /// Deterministic actions (Gaussian mean, categorical arg-max) for raw observations
    /// (row-major rows x obs_dim); the normaliser is applied but not updated.
    pub fn act_deterministic(&self, obs: &[f32]) -> Result<Vec<f32>, PpoError> {
        let od = self.obs_dim;
        if !obs.len().is_multiple_of(od) {
            return Err(PpoError::ObsLength {
                len: obs.len(),
                obs_dim: od,
            });
        }
        let rows = obs.len() / od;
        let mut norm = vec![0.0; obs.len()];
        self.normalize_into(obs, &mut norm);
        let device = self.device.clone().inner();
        let params = read(
            self.model
                .valid()
                .dist_params(&self.dist, self.tensor2(norm, rows, od, &device)),
        )?;
        let (aw, pw) = (self.dist.action_width(), self.dist.param_width());
        let mut actions = vec![0.0; rows * aw];
        for i in 0..rows {
            self.dist.mode(
                &params[i * pw..(i + 1) * pw],
                &mut actions[i * aw..(i + 1) * aw],
            );
        }
        Ok(actions)
    }

    /// The actor, its input normalisation and log-std as plain data.
    pub fn export_actor(&self) -> Result<ExportedMlp, PpoError> {
        let mut layers = Vec::with_capacity(self.model.actor.layers.len());
        for (i, layer) in self.model.actor.layers.iter().enumerate() {
            // burn stores W as [in, out]; the export is [out][in]. The weight the forward pass uses (bf16-rounded
            // for a bf16 actor), so the file holds the network that was trained.
            let w = read(self.model.actor.weight(i).transpose())?;
            let b = match &layer.bias {
                Some(b) => b
                    .val()
                    .into_data()
                    .try_into_vec::<f32>()
                    .map_err(|e| PpoError::Tensor(format!("{e:?}")))?,
                None => vec![0.0; layer.weight.shape().dims::<2>()[1]],
            };
            layers.push((w, b));
        }
        let (obs_mean, obs_std) = match &self.normalizer {
            Some(n) => (n.mean().iter().map(|&m| m as f32).collect(), n.std()),
            None => (vec![0.0; self.obs_dim], vec![1.0; self.obs_dim]),
        };
        let log_std = match &self.model.log_std {
            Some(p) => p
                .val()
                .into_data()
                .try_into_vec::<f32>()
                .map_err(|e| PpoError::Tensor(format!("{e:?}")))?,
            None => Vec::new(),
        };
        Ok(ExportedMlp {
            widths: self.model.actor.dims(),
            layers,
            obs_mean,
            obs_std,
            clip: self.config.obs_clip,
            log_std,
            activation: self.config.activation,
            distribution: self.config.distribution,
        })
    }
}
