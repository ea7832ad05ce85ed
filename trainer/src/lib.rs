//! PPO in burn, the two-phase ARS pipeline, evaluation, reports and deployment of policies to the agent.
//!
//! Where to start reading:
//! - [`rl`]: the robot-free PPO library (rsl_rl semantics, paper Table 3) over any [`VecEnv`]: [`Ppo`], Gaussian and
//!   categorical action heads, observation normalisation, checkpoints that resume training, export of the actor.
//! - [`envs`]: the robot simulation as PPO environments (a task's reward; the selector over frozen skills).
//! - [`reference`](mod@reference): scripted references, their automatic tuning to a robot, and imitation teachers.
//! - [`ars`]: tasks and rewards (Table 1), presets (`cpu`, `paper`, `tiny`), [`ars::train`] (`trainer train`),
//!   [`ars::eval`] (success and smoothness in the agent's runtime), [`ars::judge`] (the same in MuJoCo),
//!   [`ars::pipeline`] and [`ars::report`].
//! - [`deploy`]: `trainer keygen` / `sign` (ed25519 policy signatures) and, with the default feature `net`,
//!   `trainer push` (eval gate, canary, rollout over Zenoh). `--no-default-features` builds without Zenoh.
//!
//! [`act`] is the one interface all of them use for "a policy": an action for an observation.

pub mod act;
pub mod ars;
pub mod deploy;
pub mod envs;
pub mod reference;
pub mod rl;

pub use rl::algorithms::config::{Activation, DistributionKind, LrSchedule, PpoConfig};
pub use rl::algorithms::ppo::{Ppo, PpoError};
pub use rl::algorithms::update::UpdateStats;
pub use rl::export::ExportedMlp;
pub use rl::rollout::CollectStats;
pub use rl::vec_env::VecEnv;
