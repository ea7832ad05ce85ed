//! Policies: the file format that is the contract between trainer and robot ([`PolicyFile`], byte layout in
//! [`mod@format`] and `agent/POLICY_FORMAT.md`) and allocation-free batch-1 inference ([`Controller::act`]).
//!
//! Usage on the robot: `PolicyFile::load(path, &spec)` off the control thread, then on it
//! `let mut scratch = controller.scratch();` once and `controller.act(&obs, &mut scratch, &mut action)` each tick.

pub mod bf16;
mod controller;
mod elu;
mod error;
mod file;
pub mod format;
mod header;
mod header_checks;
mod kernel;
#[cfg(target_arch = "x86_64")]
mod kernel_avx512;
mod meta;
mod mlp;
pub mod signature;
pub mod synth;

#[cfg(test)]
mod format_tests;
#[cfg(test)]
mod inference_tests;

pub use controller::{Choice, Controller, Kind, Scratch};
pub use error::PolicyError;
pub use file::{PolicyFile, RobotSpec};
pub use format::{FORMAT_VERSION, MAGIC, MAX_FILE_BYTES, MAX_HEADER_BYTES};
pub use kernel::Kernel;
pub use meta::TrainingMeta;
pub use mlp::{Activation, Layer, Mlp, Normaliser, MAX_WIDTH};
pub use signature::{PolicySignature, PublicKey, SecretKey, SignatureError, TrustedKeys};

/// The policies a clone ships for the default robot, relative to the workspace root, best first: the single-network
/// ARS controller, then the stand-up skill (recovers from nearly upright falls only).
pub const SHIPPED_POLICIES: [&str; 2] = ["policies/ars.arspol", "policies/standup.arspol"];

/// Where a clone's policies for the robot named `robot` may be, best first: its own folder
/// (`policies/<robot>/ars.arspol`, then `standup.arspol`), then [`SHIPPED_POLICIES`]. A file found here is still
/// checked against the robot when it is loaded.
pub fn shipped_policies(robot: &str) -> Vec<String> {
    let own = ["ars.arspol", "standup.arspol"].map(|f| format!("policies/{robot}/{f}"));
    own.into_iter()
        .chain(SHIPPED_POLICIES.iter().map(|p| p.to_string()))
        .collect()
}
