//! The operators' terminal: a ratatui app that shows the fleet, triggers recovery, kicks simulated robots, pulls
//! logs and deploys policies, plus scriptable subcommands. Everything talks to the robots through the
//! [`link::source::FleetLink`] seam: [`link::fixture_link::FixtureLink`] for tests and `--fixture`,
//! [`link::zenoh_link::ZenohLink`] (the agent's Zenoh client library) for real robots.
//!
//! Layout: `link/` (the seam, what crosses it in `messages`, its Zenoh and fixture implementations, log pulls), `model`/`history`/`fleet` (the console's view of the fleet),
//! `keymap` → `app` + `panel_keys` (state machine over `panels`) → `views` (drawing), `runtime` (the tokio
//! loop), `cli`/`commands` (scriptable subcommands, exit codes in `exit_code`); `fleet_init` (`console fleet init|add`: a
//! secured fleet's certificates, passwords and Zenoh configs); `demo` runs
//! N simulated agents (the agent's Runtime + Node) in-process for `console demo`.

pub mod app;
pub mod cli;
pub mod commands;
pub mod demo;
pub mod disturb_form;
pub mod exit_code;
pub mod fleet;
pub mod fleet_init;
pub mod history;
pub mod keymap;
pub mod link;
pub mod model;
pub mod panel_keys;
pub mod panels;
pub mod policy_info;
pub mod runtime;
pub mod terminal;
pub mod views;

#[cfg(test)]
mod app_tests;
