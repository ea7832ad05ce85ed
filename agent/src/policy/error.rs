//! Every reason a policy file or a network can be refused. Each message names what was expected and what was found,
//! so an operator can tell a truncated upload from a policy trained for another robot.

use std::path::PathBuf;

/// Why a policy file (or a network handed to a constructor) was refused.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("cannot {action} policy file {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("policy file too large: limit is {limit} bytes, found {found} bytes")]
    FileTooLarge { limit: u64, found: u64 },

    #[error(
        "policy header too large: limit is {limit} bytes, header length field says {found} bytes"
    )]
    HeaderTooLarge { limit: u64, found: u64 },

    #[error("policy file truncated: {what} needs {expected} bytes, file has {found} bytes")]
    Truncated {
        what: &'static str,
        expected: u64,
        found: u64,
    },

    #[error(
        "policy file has trailing bytes: expected exactly {expected} bytes, found {found} bytes"
    )]
    TrailingBytes { expected: u64, found: u64 },

    #[error("not a policy file: magic should be {expected:?}, found {found:?}")]
    BadMagic { expected: String, found: String },

    #[error("unsupported policy format version: this agent reads version {supported}, file is version {found}")]
    UnsupportedVersion { supported: u32, found: u32 },

    #[error("policy header is not UTF-8 (invalid byte at header offset {valid_up_to})")]
    HeaderNotUtf8 { valid_up_to: usize },

    #[error("policy header is not valid JSON for format version {version}: {reason}")]
    HeaderJson { version: u32, reason: String },

    #[error("policy checksum mismatch: file says SHA-256 {stored}, contents hash to {computed}")]
    ChecksumMismatch { stored: String, computed: String },

    #[error("policy is for robot {found:?}, this robot is {expected:?}")]
    RobotMismatch { expected: String, found: String },

    #[error(
        "policy observation size mismatch: robot expects obs_dim {expected}, policy has {found}"
    )]
    ObsDimMismatch { expected: usize, found: usize },

    #[error("policy action size mismatch: robot expects act_dim {expected}, policy has {found}")]
    ActDimMismatch { expected: usize, found: usize },

    #[error("invalid robot description in policy: {reason}")]
    InvalidRobot { reason: String },

    #[error("invalid controller: {reason}")]
    InvalidController { reason: String },

    #[error("invalid network {network:?}: {reason}")]
    InvalidNetwork { network: String, reason: String },

    #[error("tensor layout of network {network:?} does not match its widths: {reason}")]
    BlobLayout { network: String, reason: String },

    #[error("blob length does not match the networks' widths: header says {declared} bytes, networks need {needed} bytes")]
    BlobLength { declared: u64, needed: u64 },

    #[error("non-finite value in network {network:?}, tensor {tensor}, index {index}: found {value}, expected a finite f32")]
    NonFinite {
        network: String,
        tensor: String,
        index: usize,
        value: f32,
    },
}
