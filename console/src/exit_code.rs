//! Exit codes of the scriptable subcommands, in one place so scripts can rely on them.
//!
//! | code | meaning |
//! |------|---------|
//! | 0 | done; every robot acked |
//! | 1 | internal error (a bug, a protocol mismatch, or the local machine failed: disk, terminal) |
//! | 2 | usage: bad arguments, out-of-range disturbance values (nothing was sent) |
//! | 3 | refused: the robot answered with a refusal (reason on stderr); for deploys, any robot refused |
//! | 4 | unreachable: unknown robot, timeout, link closed, no network client |
//! | 5 | bad data: a policy file the loader rejects, a pulled log whose checksum does not match, a fleet folder whose files do not fit together |

use std::process::ExitCode;

use crate::link::source::LinkError;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Exit {
    Ok = 0,
    Internal = 1,
    Usage = 2,
    Refused = 3,
    Unreachable = 4,
    BadData = 5,
}

impl Exit {
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The exit code a link error maps to.
    pub fn of(e: &LinkError) -> Exit {
        match e {
            LinkError::UnknownRobot(_)
            | LinkError::Timeout { .. }
            | LinkError::Closed
            | LinkError::Network(_) => Exit::Unreachable,
            LinkError::Refused { .. } => Exit::Refused,
            LinkError::Corrupt { .. } => Exit::BadData,
            LinkError::Protocol { .. } => Exit::Internal,
            LinkError::NoSuchLog { .. } => Exit::Usage,
            LinkError::Checksum { .. } | LinkError::BadPolicy { .. } => Exit::BadData,
            LinkError::Io { .. } => Exit::Internal,
        }
    }
}

impl From<Exit> for ExitCode {
    fn from(e: Exit) -> ExitCode {
        ExitCode::from(e.code())
    }
}
