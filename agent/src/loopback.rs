//! Free loopback ports for the robots a local fleet listens on (the console demo, the integration tests). They come
//! from below the kernel's ephemeral range (Linux: 32768–60999), which outgoing connections draw their source ports
//! from: a port the OS picked from that range (bind to port 0, then drop the listener before the child binds it) can
//! be taken by another process's outgoing connection in between — fifty agents dialling a router while the next ones
//! start did exactly that. Within a process, ports are handed out in turn from an offset set by the process id, so
//! parallel tests and processes differ too.

use std::net::TcpListener;
use std::sync::atomic::{AtomicU32, Ordering};

const FIRST: u32 = 20_000;
const COUNT: u32 = 12_000;

static NEXT: AtomicU32 = AtomicU32::new(u32::MAX);

/// A port free on 127.0.0.1 right now, outside the ephemeral range.
pub fn free_port() -> std::io::Result<u16> {
    // The first caller sets the start; a race between first callers only shifts it.
    let _ = NEXT.compare_exchange(
        u32::MAX,
        std::process::id().wrapping_mul(7919) % COUNT,
        Ordering::Relaxed,
        Ordering::Relaxed,
    );
    for _ in 0..COUNT {
        let port = (FIRST + NEXT.fetch_add(1, Ordering::Relaxed) % COUNT) as u16;
        if TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return Ok(port);
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AddrInUse,
        format!("no free loopback port in {FIRST}..{}", FIRST + COUNT),
    ))
}

/// `tcp/127.0.0.1:<port>`.
pub fn tcp(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// A Zenoh TCP endpoint on a free loopback port.
pub fn free_endpoint() -> std::io::Result<String> {
    free_port().map(tcp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ports_are_distinct_bindable_and_outside_the_ephemeral_range() {
        let ports: Vec<u16> = (0..50).map(|_| free_port().unwrap()).collect();
        let mut unique = ports.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), ports.len(), "{ports:?}");
        for &p in &ports {
            assert!((FIRST..FIRST + COUNT).contains(&u32::from(p)), "{p}");
            assert!(TcpListener::bind(("127.0.0.1", p)).is_ok(), "{p} is free");
        }
    }
}
