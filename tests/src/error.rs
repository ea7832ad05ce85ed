//! What can go wrong in the harness (spawning, waiting, parsing a child's output).

use std::path::PathBuf;
use std::time::Duration;

#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    #[error("building the binaries: {0}")]
    Build(String),
    #[error("binary {0} not found (`cargo build -p tests --bins` builds it, with the same profile; or set ARS_BIN_DIR)")]
    MissingBinary(PathBuf),
    #[error("spawning {what}: {source}")]
    Spawn {
        what: String,
        source: std::io::Error,
    },
    #[error("{what} did not {until} within {within:?}\n{output}")]
    Timeout {
        what: String,
        until: String,
        within: Duration,
        output: String,
    },
    #[error("{what} exited early ({status})\n{output}")]
    Exited {
        what: String,
        status: String,
        output: String,
    },
    #[error("io: {0}")]
    Io(#[from] std::io::Error),
    #[error("{what}: {message}")]
    Parse { what: String, message: String },
    #[error("zenoh client: {0}")]
    Client(#[from] agent::client::ClientError),
    #[error("policy: {0}")]
    Policy(String),
}
