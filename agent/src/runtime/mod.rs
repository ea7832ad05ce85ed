//! The on-robot runtime: one real-time control thread driving a [`Backend`](crate::robot::Backend) backend, and a
//! [`RuntimeHandle`] through which network tasks command it.
//!
//! # Threads
//! - **Control thread** (`ars-control`, a plain `std::thread`, started by [`Runtime::spawn`]): owns the backend
//!   and the acting policy. Every PD period (400 Hz in sim, typically 1 kHz on hardware) it takes queued requests
//!   at the tick boundary, reads the state, checks safety, computes targets for the mode — in `recover`, every
//!   `pd_rate / policy_rate_hz` ticks (4 at 400 Hz: the paper's 100 Hz policy) it builds the observation with
//!   `sim::build_observation`, runs the policy and maps the action with `sim::action::joint_targets` — applies the
//!   soft limits, writes the targets, publishes a [`Snapshot`] and lets the backend run one PD period. After
//!   start-up it never allocates, never takes a lock, does no I/O (the zero-allocation test proves the first).
//! - **Any other thread** (tokio tasks, tests) uses a [`RuntimeHandle`]: commands and policy deploys go through
//!   bounded lock-free queues (`crossbeam_queue::ArrayQueue`) with a request id and wait for the reply of the
//!   tick that applied them; the snapshot comes through a wait-free triple buffer; events through a bounded queue
//!   with a dropped counter. A staged policy is validated and its buffers allocated on the caller's thread; the
//!   control thread swaps the box in and sends the displaced one back out, so it never frees.
//!
//! # Modes
//! See [`mode::transition`]: `damp` (targets = measured positions, so the PD gives `−kd·q̇`), `stand`
//! (interpolate to the standing posture), `recover` (the policy), `estop` (damping, latched until `rearm`).
//! A non-finite policy output or a joint over the speed limit → `damp` + event; a backend fault → `estop` + event;
//! a fall is reported (and starts `recover` with `auto_recover`).

mod channels;
mod command;
mod config;
mod control;
mod events;
mod handle;
pub mod mode;
mod runner;
mod safety;
mod snapshot;
mod stats;
mod swap;

pub use command::{Applied, Command, Refusal};
pub use config::{FallDetection, InvalidRuntimeConfig, RuntimeConfig, SoftLimits};
pub use control::LoopReport;
pub use events::{Event, LimitKind, ModeCause};
pub use handle::RuntimeHandle;
pub use mode::Mode;
pub use runner::{Runtime, RuntimeError};
pub use snapshot::Snapshot;
pub use stats::LoopStats;
pub use swap::{IncompatiblePolicy, LoadedPolicy};
