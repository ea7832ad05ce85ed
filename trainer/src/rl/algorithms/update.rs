//! The PPO update: `epochs` passes of `minibatches` shuffled mini-batches over the last rollout,
//! each a clipped-surrogate + clipped-value + entropy step with global gradient-norm clipping and
//! Adam. The learning rate is adapted per mini-batch from that mini-batch's KL before its step, as
//! rsl_rl does. Advantages were normalised once per batch in `collect` (rsl_rl's default), not per
//! mini-batch.

use std::time::Instant;

use burn::optim::GradientsParams;
use burn::tensor::{Tensor, TensorData};
use rand::seq::SliceRandom;

use crate::rl::algorithms::config::LrSchedule;
use crate::rl::algorithms::grad_clip::clip_global_norm;
use crate::rl::algorithms::imitation::imitation_term;
use crate::rl::algorithms::loss::{clipped_surrogate, value_loss};
use crate::rl::algorithms::ppo::{Ppo, PpoError};
use crate::rl::modules::distribution::ActionDistribution;
use crate::rl::storage::Minibatch;

/// What one `update` did, averaged over its mini-batches (lr: the value after the last one).
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateStats {
    pub surrogate_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub kl: f64,
    pub learning_rate: f64,
    /// Global gradient norm before clipping.
    pub grad_norm: f64,
    /// ‖π_teacher − π‖² before β (0 without a teacher).
    pub imitation_loss: f64,
    pub seconds: f64,
    /// Samples through forward+backward+Adam (transitions x epochs).
    pub samples: usize,
}

impl Ppo {
    /// `epochs` passes of `minibatches` shuffled mini-batches over the last rollout.
    pub fn update(&mut self) -> Result<UpdateStats, PpoError> {
        let start = Instant::now();
        let storage = match self.storage.take() {
            Some(s) if s.step == s.horizon => s,
            other => {
                self.storage = other;
                return Err(PpoError::NoRollout);
            }
        };
        let total = storage.len();
        let mbs = self.config.minibatches;
        let mb_size = total / mbs;
        if mb_size == 0 {
            self.storage = Some(storage);
            return Err(PpoError::TooFewTransitions {
                transitions: total,
                minibatches: mbs,
            });
        }
        let mut order: Vec<usize> = (0..total).collect();
        if let Some(lr) = self
            .config
            .lr_schedule
            .at(self.config.learning_rate, self.iteration)
        {
            self.lr = lr;
        }
        let mut sums = [0.0f64; 6];
        let mut count = 0usize;
        let mut result = Ok(());
        'epochs: for _ in 0..self.config.epochs {
            order.shuffle(&mut self.rng);
            for m in 0..mbs {
                let mut batch = std::mem::take(&mut self.minibatch);
                storage.gather(&order[m * mb_size..(m + 1) * mb_size], &mut batch);
                let step = self.minibatch_step(&batch);
                self.minibatch = batch;
                match step {
                    Ok(s) => {
                        for (acc, v) in sums.iter_mut().zip(s) {
                            *acc += v;
                        }
                        count += 1;
                    }
                    Err(e) => {
                        result = Err(e);
                        break 'epochs;
                    }
                }
            }
        }
        let mut storage = storage;
        storage.step = 0;
        self.storage = Some(storage);
        result?;
        self.iteration += 1;
        let c = count.max(1) as f64;
        Ok(UpdateStats {
            surrogate_loss: sums[0] / c,
            value_loss: sums[1] / c,
            entropy: sums[2] / c,
            kl: sums[3] / c,
            learning_rate: self.lr,
            grad_norm: sums[4] / c,
            imitation_loss: sums[5] / c,
            seconds: start.elapsed().as_secs_f64(),
            samples: mb_size * mbs * self.config.epochs,
        })
    }

    /// One gradient step; returns [surrogate, value loss, entropy, KL, grad norm, imitation loss].
    pub(crate) fn minibatch_step(&mut self, b: &Minibatch) -> Result<[f64; 6], PpoError> {
        let (s, od) = (b.size, self.obs_dim);
        let (aw, pw) = (self.dist.action_width(), self.dist.param_width());
        let d = self.device.clone();
        let obs = self.tensor2(b.obs.clone(), s, od, &d);
        let actions = self.tensor2(b.actions.clone(), s, aw, &d);
        let old_params = self.tensor2(b.dist_params.clone(), s, pw, &d);
        let vec1 = |v: &[f32]| Tensor::<1>::from_data(TensorData::new(v.to_vec(), [s]), &d);
        let (old_logp, old_values, returns, adv) = (
            vec1(&b.log_probs),
            vec1(&b.values),
            vec1(&b.returns),
            vec1(&b.advantages),
        );

        let params = self.model.dist_params(&self.dist, obs.clone());
        let values = self.model.value(obs).squeeze_dim::<1>(1);
        let kl = self
            .dist
            .kl(old_params, params.clone().detach())
            .mean()
            .into_scalar::<f32>() as f64;
        if let LrSchedule::Adaptive(rule) = &self.config.lr_schedule {
            self.lr = rule.next(self.lr, kl);
        }

        let clip = self.config.clip;
        let log_prob = self.dist.log_prob(params.clone(), actions);
        let surrogate = clipped_surrogate(log_prob, old_logp, adv, clip);
        let value_loss = value_loss(
            values,
            old_values,
            returns,
            clip,
            self.config.clipped_value_loss,
        );
        let entropy = self.dist.entropy(params.clone()).mean();
        let mut loss = surrogate.clone().mul_scalar(self.config.surrogate_coef)
            + value_loss.clone().mul_scalar(self.config.value_coef)
            - entropy.clone().mul_scalar(self.config.entropy_coef);
        let imitation = match &self.imitation {
            Some(im) => {
                let teacher = self.tensor2(b.teacher_actions.clone(), s, aw, &d);
                let l = imitation_term(&self.dist, params.clone(), teacher);
                loss = loss + l.clone().mul_scalar(im.beta);
                l.detach()
            }
            None => surrogate.zeros_like(),
        };

        let mut grads = GradientsParams::from_grads(loss.backward(), &self.model);
        let grad_norm = clip_global_norm(&mut grads, &self.param_ids, self.config.max_grad_norm);
        if !grad_norm.is_finite() {
            // Stepping would write NaN into every weight; stop with the model as it was.
            return Err(PpoError::NonFiniteGradient);
        }
        // burn's step takes the module by value; the clone shares the parameter buffers.
        self.model = self.optimizer.step(self.lr, self.model.clone(), grads);

        let scalars = Tensor::cat(
            vec![
                surrogate.detach(),
                value_loss.detach(),
                entropy.detach(),
                imitation,
            ],
            0,
        )
        .into_data()
        .try_into_vec::<f32>()
        .map_err(|e| PpoError::Tensor(format!("{e:?}")))?;
        Ok([
            scalars[0] as f64,
            scalars[1] as f64,
            scalars[2] as f64,
            kl,
            grad_norm as f64,
            scalars[3] as f64,
        ])
    }
}

#[cfg(test)]
mod tests {
    use crate::rl::test_envs::point_mass::{PointMassEnv, ACT_DIM, OBS_DIM};
    use crate::{Ppo, PpoConfig, PpoError, VecEnv};

    /// The point-mass task with one env's reward replaced by NaN.
    struct NanReward(PointMassEnv);

    impl VecEnv for NanReward {
        fn num_envs(&self) -> usize {
            self.0.num_envs()
        }
        fn obs_dim(&self) -> usize {
            OBS_DIM
        }
        fn act_dim(&self) -> usize {
            ACT_DIM
        }
        fn observations(&self, out: &mut [f32]) {
            self.0.observations(out)
        }
        fn step(&mut self, a: &[f32], r: &mut [f32], t: &mut [bool], term: &mut [f32]) {
            self.0.step(a, r, t, term);
            r[0] = f32::NAN;
        }
        fn drain_stats(&mut self) -> Vec<(String, f64)> {
            self.0.drain_stats()
        }
    }

    #[test]
    fn updates_follow_a_linear_lr_schedule() {
        let config = PpoConfig {
            actor_hidden: vec![8],
            critic_hidden: vec![8],
            horizon: 4,
            learning_rate: 1e-3,
            lr_schedule: crate::LrSchedule::Linear {
                final_lr: 1e-4,
                iterations: 2,
            },
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(config, OBS_DIM, ACT_DIM, 0).expect("valid config");
        let mut env = PointMassEnv::new(8, 0);
        let lrs: Vec<f64> = (0..3)
            .map(|_| {
                ppo.collect(&mut env).expect("collect");
                ppo.update().expect("update").learning_rate
            })
            .collect();
        assert_eq!(lrs[0], 1e-3);
        assert!((lrs[1] - 5.5e-4).abs() < 1e-12, "{lrs:?}");
        assert!((lrs[2] - 1e-4).abs() < 1e-12, "{lrs:?}");
    }

    #[test]
    fn a_nan_in_the_rollout_stops_the_update_without_touching_the_weights() {
        let config = PpoConfig {
            actor_hidden: vec![8],
            critic_hidden: vec![8],
            horizon: 4,
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(config, OBS_DIM, ACT_DIM, 0).expect("valid config");
        let mut env = NanReward(PointMassEnv::new(8, 0));
        let before = ppo.export_actor().expect("export").layers;
        ppo.collect(&mut env).expect("collect");
        assert!(matches!(ppo.update(), Err(PpoError::NonFiniteGradient)));
        assert_eq!(ppo.export_actor().expect("export").layers, before);
        assert_eq!(ppo.iteration(), 0);
        assert!(
            matches!(ppo.update(), Err(PpoError::NoRollout)),
            "the spoilt rollout is not reused"
        );
    }
}
