//! The seam between the console and the robots: `FleetLink`. The app and the scriptable subcommands talk only to
//! this trait; `FixtureLink` implements it for tests and `--fixture`, `ZenohLink` (the agent's Zenoh client) for real.

use std::future::Future;
use std::path::{Path, PathBuf};

use tokio::sync::mpsc;

use crate::link::messages::{
    DeployOutcome, DeployTargets, LogEntry, OperatorCommand, PullProgress, PulledLog, Reply, Update,
};

/// Why a request did not get an answer from the robot (a refusal is a `Reply`, not an error).
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("robot {0} is not on the network")]
    UnknownRobot(String),
    #[error("robot {robot} did not answer within {timeout_ms} ms")]
    Timeout { robot: String, timeout_ms: u64 },
    #[error("the link is closed")]
    Closed,
    #[error("no log {name:?} on robot {robot}")]
    NoSuchLog { robot: String, name: String },
    #[error("checksum mismatch for {path}: robot says {expected}, received {found}")]
    Checksum {
        path: PathBuf,
        expected: String,
        found: String,
    },
    #[error("{action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("policy {path}: {reason}")]
    BadPolicy { path: PathBuf, reason: String },
    /// A request the robot refused where the seam has no `Reply` (e.g. a log list on a robot that records none).
    #[error("robot {robot} refused: {reason}")]
    Refused { robot: String, reason: String },
    /// A pulled file that failed its checksum (the partial file is discarded).
    #[error("{path}: {reason}")]
    Corrupt { path: PathBuf, reason: String },
    /// The network session could not be opened or failed.
    #[error("network: {0}")]
    Network(String),
    /// The robot answered something this console does not understand (a version mismatch or a bug).
    #[error("robot {robot}: protocol error: {message}")]
    Protocol { robot: String, message: String },
}

/// Everything the console needs from the fleet. Requests are futures so that the UI runs each one as a task and
/// keeps drawing; updates come on a channel so a burst of state samples never blocks a request.
pub trait FleetLink: Send + Sync + 'static {
    /// The stream of state samples, events and liveliness changes. Each call opens a new subscription.
    fn updates(&self) -> mpsc::Receiver<Update>;

    /// Sends one command and waits for the robot's ack or refusal.
    fn send(
        &self,
        robot: &str,
        command: OperatorCommand,
    ) -> impl Future<Output = Result<Reply, LinkError>> + Send;

    /// The robot's recorded MCAP files.
    fn logs_list(
        &self,
        robot: &str,
    ) -> impl Future<Output = Result<Vec<LogEntry>, LinkError>> + Send;

    /// Pulls `name` into `dest_dir`, resuming a partial pull found there, reporting progress, and verifying the
    /// robot's checksum before the file takes its final name.
    fn logs_pull(
        &self,
        robot: &str,
        name: &str,
        dest_dir: &Path,
        progress: mpsc::Sender<PullProgress>,
    ) -> impl Future<Output = Result<PulledLog, LinkError>> + Send;

    /// Uploads the policy at `policy` to the targets. With a canary, it goes to the canary first and to the
    /// other targets only if the canary acks.
    fn deploy(
        &self,
        targets: DeployTargets,
        policy: &Path,
        canary: Option<&str>,
    ) -> impl Future<Output = Result<Vec<DeployOutcome>, LinkError>> + Send;

    /// Swaps back to the previous policy on the targets.
    fn rollback(
        &self,
        targets: DeployTargets,
    ) -> impl Future<Output = Result<Vec<DeployOutcome>, LinkError>> + Send;
}
