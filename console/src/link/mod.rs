//! The console's side of the robots: the [`source::FleetLink`] seam and what crosses it ([`messages`]), its two
//! implementations — [`zenoh_link::ZenohLink`] over the agent's Zenoh client (real or demo robots, with
//! [`wire_map`] converting wire messages to seam types) and [`fixture_link::FixtureLink`] over a deterministic
//! fake fleet ([`fixture`]) — and chunked log pulls with resume and checksum ([`log_pull`]).

pub mod fixture;
pub mod fixture_link;
pub mod log_pull;
pub mod messages;
pub mod source;
pub mod wire_map;
pub mod zenoh_link;
