//! The workspace's cross-process integration and fault tests (agents, console and trainer talking over Zenoh on
//! loopback). Unit tests live next to the code in each crate; this crate holds what spans processes.
