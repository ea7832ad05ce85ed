//! The ARS recipe on the robot: tasks and their rewards (paper Table 1), presets, the training loop, evaluation in
//! the agent's runtime and in MuJoCo, the two-phase pipeline, the report, and export to the agent's policy format.
//!
//! Start at [`pipeline`] (the whole recipe, stage by stage) or [`train`] (one run).

pub mod animation;
pub mod eval;
pub mod extension;
pub mod judge;
pub mod pipeline;
pub mod plot;
pub mod policy_io;
pub mod preset;
pub mod report;
pub mod reward;
pub mod task;
pub mod train;
