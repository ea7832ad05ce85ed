//! The operators' terminal: a ratatui app that shows the fleet, triggers recovery, kicks simulated robots, pulls
//! logs and deploys policies, plus scriptable subcommands. Everything talks to the robots through the
//! [`source::FleetLink`] seam: [`fixture_link::FixtureLink`] for tests and `--fixture`,
//! [`zenoh_link::ZenohLink`] (the agent's Zenoh client library) for real robots.
//!
//! Layout: `messages` (what crosses the seam), `model`/`history`/`fleet` (the console's view of the fleet),
//! `keys` → `app` + `panel_keys` (state machine over `panels`) → `views` (drawing), `runtime` (the tokio
//! loop), `cli`/`commands` (scriptable subcommands, exit codes in `exit_code`). The network side:
//! `zenoh_link` (leases, subscriptions, transfers) over `wire_map` (wire messages ↔ seam types); `demo` runs
//! N simulated agents (the agent's Runtime + Node) in-process for `console demo`.

pub mod app;
pub mod cli;
pub mod commands;
pub mod demo;
pub mod disturb_form;
pub mod exit_code;
pub mod fixture;
pub mod fixture_link;
pub mod fleet;
pub mod history;
pub mod keys;
pub mod log_pull;
pub mod messages;
pub mod model;
pub mod panel_keys;
pub mod panels;
pub mod policy_info;
pub mod runtime;
pub mod source;
pub mod terminal;
pub mod views;
pub mod wire_map;
pub mod zenoh_link;

#[cfg(test)]
mod app_tests;
