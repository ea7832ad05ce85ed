//! The one key-expression tree of the fleet: every Zenoh key the agent and its clients use is built here.
//!
//! ```text
//! ars/robot/<id>/state    publication  StateMsg, at the node's state rate (default 50 Hz)
//! ars/robot/<id>/event    publication  EventMsg, one per event
//! ars/robot/<id>/cmd      queryable    CommandRequest -> CommandReply
//! ars/robot/<id>/policy   queryable    PolicyRequest  -> PolicyReply (chunked upload, commit, rollback, status)
//! ars/robot/<id>/log      queryable    LogRequest     -> LogReply    (list, stat, fetch a chunk)
//! ars/alive/<id>          liveliness   one token per running agent
//! ```

use std::fmt;

/// Root of every key.
pub const ROOT: &str = "ars";
/// Longest robot id accepted.
pub const MAX_ID_LEN: usize = 64;
/// Liveliness selector matching every robot.
pub const ALIVE_ALL: &str = "ars/alive/*";

/// A validated robot id: 1..=64 of `[A-Za-z0-9_-]`, so it is exactly one key chunk with no wildcard (`*`, `**`), no
/// verbatim marker (`$`), no selector syntax (`?`, `#`) and no separator (`/`).
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RobotId(String);

/// Why a string is not a robot id.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    #[error("robot id is empty")]
    Empty,
    #[error("robot id is {0} bytes long, the limit is {MAX_ID_LEN}")]
    TooLong(usize),
    #[error("robot id contains {0:?}; only ASCII letters, digits, '-' and '_' are allowed")]
    BadChar(char),
    #[error("key {0:?} is not under ars/alive/")]
    NotAlive(String),
}

impl RobotId {
    pub fn new(id: impl Into<String>) -> Result<RobotId, KeyError> {
        let id = id.into();
        if id.is_empty() {
            return Err(KeyError::Empty);
        }
        if id.len() > MAX_ID_LEN {
            return Err(KeyError::TooLong(id.len()));
        }
        if let Some(c) = id
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
        {
            return Err(KeyError::BadChar(c));
        }
        Ok(RobotId(id))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    fn key(&self, leaf: &str) -> String {
        format!("{ROOT}/robot/{}/{leaf}", self.0)
    }

    pub fn state_key(&self) -> String {
        self.key("state")
    }
    pub fn event_key(&self) -> String {
        self.key("event")
    }
    pub fn cmd_key(&self) -> String {
        self.key("cmd")
    }
    pub fn policy_key(&self) -> String {
        self.key("policy")
    }
    pub fn log_key(&self) -> String {
        self.key("log")
    }
    pub fn alive_key(&self) -> String {
        format!("{ROOT}/alive/{}", self.0)
    }

    /// The robot a liveliness key `ars/alive/<id>` announces.
    pub fn from_alive_key(key: &str) -> Result<RobotId, KeyError> {
        key.strip_prefix("ars/alive/")
            .ok_or_else(|| KeyError::NotAlive(key.to_string()))
            .and_then(RobotId::new)
    }
}

impl fmt::Display for RobotId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_that_would_break_the_key_tree_are_refused() {
        for bad in ["", "a/b", "*", "r**", "$*", "r?x", "r#1", "r 1", "ré"] {
            assert!(RobotId::new(bad).is_err(), "{bad:?} accepted");
        }
        assert_eq!(RobotId::new("x".repeat(65)), Err(KeyError::TooLong(65)));
        assert!(RobotId::new("x".repeat(64)).is_ok());
    }

    #[test]
    fn keys_follow_the_documented_tree() {
        let id = RobotId::new("r1-a_2").expect("valid id");
        assert_eq!(id.state_key(), "ars/robot/r1-a_2/state");
        assert_eq!(id.event_key(), "ars/robot/r1-a_2/event");
        assert_eq!(id.cmd_key(), "ars/robot/r1-a_2/cmd");
        assert_eq!(id.policy_key(), "ars/robot/r1-a_2/policy");
        assert_eq!(id.log_key(), "ars/robot/r1-a_2/log");
        assert_eq!(id.alive_key(), "ars/alive/r1-a_2");
        assert_eq!(RobotId::from_alive_key(&id.alive_key()), Ok(id));
        assert!(RobotId::from_alive_key("ars/robot/r1/state").is_err());
        assert!(RobotId::from_alive_key("ars/alive/a/b").is_err());
    }
}
