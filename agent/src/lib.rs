//! What runs on the robot: the policy file format (the contract between trainer and robot) and allocation-free
//! policy inference for the ARS fall-recovery controller; the wire protocol; and (feature `net`, on by default) the
//! Zenoh node, its client library and the MCAP recorder.

pub mod fake_link;
pub mod lease;
pub mod link;
pub mod policy;
pub mod protocol;
pub mod replay;

#[cfg(feature = "net")]
pub mod client;
#[cfg(feature = "net")]
pub mod mcap_recorder;
#[cfg(feature = "net")]
pub mod net_config;
#[cfg(feature = "net")]
pub mod node;
