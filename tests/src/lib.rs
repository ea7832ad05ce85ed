//! The workspace's cross-process integration and fault tests: the `agent`, `console` and `trainer` binaries (built in
//! this package from their own main files as `ars-agent`, `ars-console` and `ars-trainer`) and a small router of our
//! own, `ars-router`, talking over Zenoh on loopback. Unit tests live next to the code in each crate; this
//! crate holds what spans processes, plus the fleet and console benchmarks (`bench_fleet`, `bench_console`).
//!
//! The harness: [`bins`] finds the binaries; [`process`] runs a child with its output
//! captured and kills it on drop; [`ports`] picks free loopback ports; [`topology`] says how processes join (through a
//! router or as peers); [`agents`] and [`router`] start them; [`console_cli`] runs console subcommands and
//! [`trainer_cli`] `trainer push`; [`observer`] is an in-process client for what the CLI does not show; [`policies`] writes test policy files; [`mcap_read`] reads a
//! (possibly unfinished) MCAP log; [`netns`] makes a network partition where the
//! machine allows it; [`cpu`] and [`percentiles`] serve the benchmark.

pub mod agents;
pub mod bins;
pub mod console_cli;
pub mod cpu;
pub mod error;
pub mod mcap_read;
pub mod netns;
pub mod observer;
pub mod percentiles;
pub mod policies;
pub mod ports;
pub mod process;
pub mod router;
pub mod topology;
pub mod trainer_cli;

pub use error::HarnessError;
