//! PPO itself: the learner, its update and losses, GAE, the hyper-parameters, the learning-rate rule, gradient
//! clipping and the imitation term that ARS adds to the loss.

pub mod adaptive_lr;
pub mod config;
pub mod gae;
pub mod grad_clip;
pub mod imitation;
pub mod loss;
pub mod ppo;
pub mod update;
