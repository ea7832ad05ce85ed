//! The robot-free PPO library (rsl_rl's layout): it imports neither `sim` nor `agent`, and learns on anything that
//! implements [`vec_env::VecEnv`].
//!
//! Start at [`algorithms::ppo::Ppo`]: [`rollout`] collects a batch into [`storage`], [`algorithms::update`] runs the
//! gradient epochs, [`checkpoint`] saves and resumes, [`export`] hands the actor over as plain data.
//! [`modules`] holds the networks and action distributions; [`test_envs`] two tasks with a known answer that the
//! library's tests learn.

pub mod algorithms;
pub mod allocator;
pub mod backend;
pub mod checkpoint;
pub mod export;
pub mod modules;
pub mod rollout;
pub mod storage;
pub mod test_envs;
pub mod vec_env;
