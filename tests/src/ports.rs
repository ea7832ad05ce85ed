//! Free loopback ports. The OS picks one (bind to port 0) and the listener is dropped before the child binds it: a race
//! in principle, harmless in practice on a test machine (the kernel does not hand the same ephemeral port out at once).

use std::net::TcpListener;

use crate::HarnessError;

/// A port free on 127.0.0.1 right now.
pub fn free_port() -> Result<u16, HarnessError> {
    Ok(TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

/// `tcp/127.0.0.1:<port>`.
pub fn tcp(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// A Zenoh TCP endpoint on a free loopback port.
pub fn free_endpoint() -> Result<String, HarnessError> {
    free_port().map(tcp)
}
