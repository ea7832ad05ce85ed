//! The robot as PPO environments: the simulation with a task's reward, and the behaviour selector's environment
//! over frozen skills.

pub mod robot_env;
pub mod selector_env;
