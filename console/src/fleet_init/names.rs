//! Who is in a fleet and how each one is named. A robot `<id>` is the subject `agent-<id>`; an operator or the trainer
//! is the subject of its own name. A subject is at once a Zenoh username, a certificate common name and the stem of
//! its files (`certs/<subject>.{pem,key}`, `credentials/<subject>.txt`, `<subject>.json5`).

use std::fmt;
use std::net::IpAddr;

use agent::protocol::RobotId;

use super::FleetError;

/// What a robot's subject starts with (the shipped configs' `agent-r1`).
pub const ROBOT_PREFIX: &str = "agent-";
/// The longest subject: a certificate's common name, and the DNS name a client certificate carries as its
/// subject alternative name, are at most 63 characters.
pub const MAX_SUBJECT_LEN: usize = 63;
/// Stems the fleet's own files use (`certs/ca.*`, `certs/router.*`, `credentials/router.txt`, `router-tls.json5`).
const RESERVED: &[&str] = &["ca", "router", "router-tls"];

/// A member's role, which decides its ACL entries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Robot,
    Operator,
    Trainer,
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Role::Robot => "robot",
            Role::Operator => "operator",
            Role::Trainer => "trainer",
        })
    }
}

/// `agent-<id>`.
pub fn robot_subject(id: &str) -> String {
    format!("{ROBOT_PREFIX}{id}")
}

/// A robot id as the agent takes it (`RobotId::new`), short enough that `agent-<id>` is a certificate name.
pub fn check_robot(id: &str) -> Result<RobotId, FleetError> {
    let robot = RobotId::new(id).map_err(|source| FleetError::RobotId {
        id: id.to_string(),
        source,
    })?;
    let subject = robot_subject(id);
    if subject.len() > MAX_SUBJECT_LEN {
        return Err(FleetError::Name {
            role: Role::Robot,
            name: id.to_string(),
            why: format!(
                "its subject {subject:?} is {} characters, a certificate name at most {MAX_SUBJECT_LEN} (robot ids \
                 up to {} characters)",
                subject.len(),
                MAX_SUBJECT_LEN - ROBOT_PREFIX.len()
            ),
        });
    }
    Ok(robot)
}

/// An operator's or the trainer's name: the robot id alphabet (ASCII letters, digits, `-`, `_`: a username, a
/// certificate name and a file name alike), not a robot's `agent-…` and not one of the fleet's own file stems.
pub fn check_member(role: Role, name: &str) -> Result<(), FleetError> {
    let bad = |why: String| FleetError::Name {
        role,
        name: name.to_string(),
        why,
    };
    RobotId::new(name).map_err(|e| bad(e.to_string().replacen("robot id", "the name", 1)))?;
    if name.len() > MAX_SUBJECT_LEN {
        return Err(bad(format!(
            "a certificate name is at most {MAX_SUBJECT_LEN} characters"
        )));
    }
    if name.starts_with(ROBOT_PREFIX) {
        return Err(bad(format!(
            "names starting with {ROBOT_PREFIX:?} are the robots' subjects"
        )));
    }
    if RESERVED.contains(&name) {
        return Err(bad(format!(
            "{name:?} names the fleet's own files ({})",
            RESERVED.join(", ")
        )));
    }
    Ok(())
}

/// A name the router is reached by: an IP address or a DNS name. It goes into the router's certificate, and the
/// first one into the clients' endpoint.
pub fn check_host(host: &str) -> Result<(), FleetError> {
    let bad = |why: &str| FleetError::RouterHost {
        host: host.to_string(),
        why: why.to_string(),
    };
    if host.parse::<IpAddr>().is_ok() {
        return Ok(());
    }
    if host.is_empty() || host.len() > 253 {
        return Err(bad("a host name is 1 to 253 characters"));
    }
    for label in host.split('.') {
        let ok = (1..=63).contains(&label.len())
            && label.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
            && !label.starts_with('-')
            && !label.ends_with('-');
        if !ok {
            return Err(bad(
                "not an IP address, nor a DNS name (dot-separated labels of 1 to 63 ASCII letters, digits and \
                 inner '-')",
            ));
        }
    }
    Ok(())
}

/// The endpoint clients dial: `tls/<host>:<port>`, an IPv6 address in brackets.
pub fn endpoint(host: &str, port: u16) -> String {
    match host.parse::<IpAddr>() {
        Ok(IpAddr::V6(ip)) => format!("tls/[{ip}]:{port}"),
        _ => format!("tls/{host}:{port}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_ids_follow_the_agent_and_fit_a_certificate() {
        assert_eq!(
            check_robot("r1").map(|r| r.to_string()).ok(),
            Some("r1".into())
        );
        assert!(check_robot("r_2-b").is_ok());
        for bad in ["", "r 1", "r/1", "r*", "é"] {
            assert!(
                matches!(check_robot(bad), Err(FleetError::RobotId { .. })),
                "{bad:?}"
            );
        }
        assert!(check_robot(&"x".repeat(57)).is_ok());
        let long = check_robot(&"x".repeat(58)).expect_err("too long a subject");
        assert!(long.to_string().contains("up to 57"), "{long}");
    }

    #[test]
    fn member_names_keep_off_the_robots_and_the_fleets_files() {
        assert!(check_member(Role::Operator, "ops1").is_ok());
        for bad in [
            "",
            "ann smith",
            "a:b",
            "agent-r1",
            "router",
            "ca",
            "router-tls",
        ] {
            let e = check_member(Role::Operator, bad).expect_err(bad);
            assert!(e.to_string().starts_with("operator name"), "{e}");
        }
    }

    #[test]
    fn hosts_are_addresses_or_dns_names() {
        for good in [
            "localhost",
            "127.0.0.1",
            "::1",
            "router.fleet.lan",
            "r-1.example",
        ] {
            assert!(check_host(good).is_ok(), "{good}");
        }
        for bad in ["", "-x", "a..b", "a b", "tls/x", "x:7447", "a_b"] {
            assert!(check_host(bad).is_err(), "{bad}");
        }
        assert_eq!(endpoint("::1", 7447), "tls/[::1]:7447");
        assert_eq!(endpoint("10.0.0.1", 7447), "tls/10.0.0.1:7447");
        assert_eq!(endpoint("localhost", 7447), "tls/localhost:7447");
    }
}
