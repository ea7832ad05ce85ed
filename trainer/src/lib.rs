//! PPO in burn, rewards, the two-phase ARS pipeline, evaluation and reports; exports policies to
//! the agent format.
//!
//! The robot side: [`task`] (paper tasks as TOML), [`reward`] (Table 1, one function per term), [`robot_env`]
//! (the sim as a PPO environment), [`preset`] (`cpu`, `paper`, `tiny`), [`train`] (the loop behind `trainer train`),
//! [`eval`] (success rate and smoothness in the agent's runtime), [`judge`] (the same evaluation in MuJoCo, a second
//! physics engine) and [`policy_io`] (export to the agent format).
//!
//! The learning core: [`ppo::Ppo`] (rsl_rl semantics, paper Table 3) over any
//! [`vec_env::VecEnv`], with Gaussian and categorical action heads, observation normalisation,
//! checkpoints that resume training, and an export of the actor as plain data.
//!
//! Fleet side: [`keys`] (`trainer keygen` / `sign`: ed25519 policy signatures) and, with the default feature `net`,
//! [`push`] (`trainer push`: eval gate, canary, rollout over Zenoh). `--no-default-features` builds without Zenoh.

pub mod act;
pub mod actor_critic;
pub mod adaptive_lr;
pub mod allocator;
pub mod animation;
pub mod arm_choice;
pub mod backend;
pub mod bf16;
pub mod categorical;
pub mod checkpoint;
pub mod config;
pub mod distribution;
mod elu_kernels;
pub mod eval;
pub mod export;
mod flex_gemm;
pub mod fused_linear;
pub mod gae;
pub mod gaussian;
pub mod grad_clip;
pub mod imitation;
pub mod judge;
pub mod keys;
pub mod loss;
pub mod normalizer;
pub mod pipeline;
pub mod plot;
pub mod point_mass;
pub mod policy_io;
pub mod ppo;
pub mod preset;
#[cfg(feature = "net")]
pub mod push;
pub mod report;
pub mod reward;
pub mod robot_env;
pub mod roll_over;
pub mod rollout;
pub mod scripted;
pub mod selector_env;
pub mod storage;
pub mod task;
pub mod tilt_switch;
pub mod train;
pub mod tune;
pub mod update;
pub mod vec_env;

pub use config::{Activation, DistributionKind, LrSchedule, PpoConfig};
pub use export::ExportedMlp;
pub use ppo::{Ppo, PpoError};
pub use rollout::CollectStats;
pub use update::UpdateStats;
pub use vec_env::VecEnv;
