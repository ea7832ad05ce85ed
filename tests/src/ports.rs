//! Free loopback ports for the processes a test starts: the agent crate's picker (outside the ephemeral range, handed
//! out in turn), with the harness's error type.

use crate::HarnessError;

pub use agent::loopback::tcp;

/// A port free on 127.0.0.1 right now, outside the ephemeral range.
pub fn free_port() -> Result<u16, HarnessError> {
    Ok(agent::loopback::free_port()?)
}

/// A Zenoh TCP endpoint on a free loopback port.
pub fn free_endpoint() -> Result<String, HarnessError> {
    Ok(agent::loopback::free_endpoint()?)
}
