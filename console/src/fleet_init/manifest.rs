//! `fleet.json`: who is in the fleet and how the router is reached. It is what marks a directory as a fleet, what
//! `console fleet add` extends, and what the router's ACL is written from on every run.

use std::collections::BTreeSet;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::names::{self, Role};
use super::FleetError;

/// The manifest's file name in the fleet directory.
pub const FILE: &str = "fleet.json";
/// Its `format` line.
pub const FORMAT: &str = "ars-fleet v1";
/// The router's TLS port, in its listen endpoint and the clients' connect endpoint (the shipped configs' port).
pub const PORT: u16 = 7447;
/// Certificates' validity when none is asked for.
pub const DEFAULT_CERT_DAYS: u32 = 365;
/// The longest validity a node certificate may be given (the CA's own).
pub const MAX_CERT_DAYS: u32 = 3650;

/// The fleet as `fleet.json` holds it; members in the order they joined.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// `ars-fleet v1`: the layout this console reads and writes.
    pub format: String,
    /// The names the router's certificate carries; clients dial the first.
    pub router_hosts: Vec<String>,
    /// Validity of the node certificates made from now on, in days.
    pub cert_days: u32,
    /// Robot ids (subjects `agent-<id>`).
    pub robots: Vec<String>,
    /// Operators' names (the console).
    pub operators: Vec<String>,
    /// The trainer's name (`trainer push`).
    pub trainer: String,
}

impl Manifest {
    /// A fleet with nobody in it yet, and the shipped configs' defaults.
    pub fn new() -> Manifest {
        Manifest {
            format: FORMAT.to_string(),
            router_hosts: vec!["localhost".into(), "127.0.0.1".into()],
            cert_days: DEFAULT_CERT_DAYS,
            robots: Vec::new(),
            operators: Vec::new(),
            trainer: "trainer".into(),
        }
    }

    /// Every client subject with its role: robots, operators, the trainer.
    pub fn members(&self) -> Vec<(Role, String)> {
        let robots = self
            .robots
            .iter()
            .map(|id| (Role::Robot, names::robot_subject(id)));
        let operators = self.operators.iter().map(|n| (Role::Operator, n.clone()));
        robots
            .chain(operators)
            .chain(std::iter::once((Role::Trainer, self.trainer.clone())))
            .collect()
    }

    /// Every name valid, no subject twice, the hosts and validity usable.
    pub fn check(&self) -> Result<(), FleetError> {
        for id in &self.robots {
            names::check_robot(id)?;
        }
        for name in &self.operators {
            names::check_member(Role::Operator, name)?;
        }
        names::check_member(Role::Trainer, &self.trainer)?;
        let mut seen = BTreeSet::new();
        for (_, subject) in self.members() {
            if !seen.insert(subject.clone()) {
                return Err(FleetError::Duplicate(subject));
            }
        }
        if self.router_hosts.is_empty() {
            return Err(FleetError::RouterHost {
                host: String::new(),
                why: "the router needs at least one name".into(),
            });
        }
        let mut hosts = BTreeSet::new();
        for h in &self.router_hosts {
            names::check_host(h)?;
            if !hosts.insert(h) {
                return Err(FleetError::Duplicate(format!("router host {h}")));
            }
        }
        if !(1..=MAX_CERT_DAYS).contains(&self.cert_days) {
            return Err(FleetError::Conflict(format!(
                "certificate validity of {} days: need 1 to {MAX_CERT_DAYS}",
                self.cert_days
            )));
        }
        Ok(())
    }

    /// The manifest of `dir`, `None` when it has none; a manifest that does not parse or check is bad data.
    pub fn load(dir: &Path) -> Result<Option<Manifest>, FleetError> {
        let path = dir.join(FILE);
        let Some(bytes) = super::files::read(&path)? else {
            return Ok(None);
        };
        let bad = |why: String| FleetError::Inconsistent {
            path: path.clone(),
            why,
        };
        let m: Manifest = serde_json::from_slice(&bytes).map_err(|e| bad(e.to_string()))?;
        if m.format != FORMAT {
            return Err(bad(format!(
                "format {:?}, this console reads {FORMAT:?}",
                m.format
            )));
        }
        m.check().map_err(|e| bad(e.to_string()))?;
        Ok(Some(m))
    }

    /// The file's text: pretty JSON and a newline, so the same fleet always gives the same bytes.
    pub fn to_text(&self) -> String {
        super::files::json_text(self)
    }
}

impl Default for Manifest {
    fn default() -> Manifest {
        Manifest::new()
    }
}

/// Appends the names of `new` that `list` lacks, in order.
pub fn extend(list: &mut Vec<String>, new: &[String]) {
    for n in new {
        if !list.contains(n) {
            list.push(n.clone());
        }
    }
}
