//! What runs on the robot: the policy file format (the contract between trainer and robot), allocation-free policy
//! inference for the ARS fall-recovery controller, the [`robot::Backend`] hardware seam with its simulated backend,
//! the real-time [`runtime`] (control thread, modes, safety, hot-swap, loop statistics), the wire [`protocol`], and
//! (feature `net`, on by default) the Zenoh node, its client library and the MCAP recorder.
//!
//! Layout: [`policy`] loads and runs networks; [`robot`] is what a backend implements (a hardware backend is one new
//! file, see its docs); [`runtime`] owns the control thread and the [`runtime::RuntimeHandle`] network tasks use;
//! [`link`] is what the node needs from a runtime ([`runtime_link`] adapts the real one, [`fake_link`] fakes it for
//! tests); [`node`] serves a robot over Zenoh and [`client`] talks to robots.

pub mod atomic_file;
pub mod fake_link;
pub mod lease;
pub mod link;
pub mod loopback;
pub mod policy;
pub mod protocol;
pub mod replay;
pub mod robot;
pub mod runtime;
pub mod runtime_link;

#[cfg(feature = "net")]
pub mod client;
#[cfg(feature = "net")]
pub mod mcap_recorder;
#[cfg(feature = "net")]
pub mod mcap_recover;
#[cfg(feature = "net")]
pub mod net_config;
#[cfg(feature = "net")]
pub mod node;
