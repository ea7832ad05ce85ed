//! Tasks whose answer is known, for testing and benchmarking the library without a robot: point masses pushed to a
//! target (Gaussian policy) and a bandit (categorical policy).

pub mod arm_choice;
pub mod point_mass;
