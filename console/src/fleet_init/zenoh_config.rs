//! The fleet's Zenoh configs, written as JSON (which zenoh's json5 reader takes) under a comment header: the router's
//! with the ACL for exactly the fleet's members, and one client config per member. Same keys, rules and roles as the
//! annotated originals in `zenoh/` (`router-tls.json5`, `agent-tls.json5`, `operator.json5`, `trainer.json5`), with
//! every path relative to the config's own folder so that the fleet directory can be copied.

use serde::Serialize;

use agent::protocol::keys::{ALIVE_ALL, ROOT};
use agent::protocol::RobotId;

use super::files::json_text;
use super::manifest::{Manifest, PORT};
use super::names::{self, Role};

#[derive(Serialize)]
struct Endpoints {
    endpoints: Vec<String>,
}

#[derive(Serialize)]
struct Enabled {
    enabled: bool,
}

#[derive(Serialize)]
struct Scouting {
    multicast: Enabled,
    gossip: Enabled,
}

const NO_SCOUTING: Scouting = Scouting {
    multicast: Enabled { enabled: false },
    gossip: Enabled { enabled: false },
};

#[derive(Serialize)]
struct Transport<T> {
    link: Link<T>,
    auth: Auth,
}

#[derive(Serialize)]
struct Link<T> {
    protocols: [&'static str; 1],
    tls: T,
}

#[derive(Serialize)]
struct RouterTls {
    root_ca_certificate: String,
    listen_certificate: String,
    listen_private_key: String,
    enable_mtls: bool,
    close_link_on_expiration: bool,
}

#[derive(Serialize)]
struct ClientTls {
    root_ca_certificate: String,
    connect_certificate: String,
    connect_private_key: String,
    enable_mtls: bool,
    verify_name_on_connect: bool,
}

#[derive(Serialize)]
struct Auth {
    usrpwd: UsrPwd,
}

#[derive(Serialize)]
struct UsrPwd {
    dictionary_file: String,
}

#[derive(Serialize)]
struct Rule {
    id: String,
    messages: &'static [&'static str],
    flows: [&'static str; 1],
    permission: &'static str,
    key_exprs: Vec<String>,
}

#[derive(Serialize)]
struct Subject {
    id: String,
    usernames: [String; 1],
    cert_common_names: [String; 1],
}

#[derive(Serialize)]
struct Policy {
    id: String,
    rules: Vec<String>,
    subjects: Vec<String>,
}

#[derive(Serialize)]
struct AccessControl {
    enabled: bool,
    default_permission: &'static str,
    rules: Vec<Rule>,
    subjects: Vec<Subject>,
    policies: Vec<Policy>,
}

#[derive(Serialize)]
struct RouterConfig {
    mode: &'static str,
    listen: Endpoints,
    connect: Endpoints,
    scouting: Scouting,
    transport: Transport<RouterTls>,
    access_control: AccessControl,
}

#[derive(Serialize)]
struct ClientConfig {
    mode: &'static str,
    connect: Endpoints,
    scouting: Scouting,
    transport: Transport<ClientTls>,
}

/// `certs/<stem>.pem`.
pub fn cert_file(stem: &str) -> String {
    format!("certs/{stem}.pem")
}

/// `certs/<stem>.key`.
pub fn key_file(stem: &str) -> String {
    format!("certs/{stem}.key")
}

/// `credentials/<stem>.txt`: a client's one `user:password` line, or (`router`) the router's dictionary.
pub fn credentials_file(stem: &str) -> String {
    format!("credentials/{stem}.txt")
}

/// A client's config: `<subject>.json5`.
pub fn client_config_file(subject: &str) -> String {
    format!("{subject}.json5")
}

/// The router's config.
pub const ROUTER_CONFIG: &str = "router-tls.json5";
/// The CA's files and the router's stem.
pub const CA: &str = "ca";
pub const ROUTER: &str = "router";

const INGRESS: [&str; 1] = ["ingress"];
const EGRESS: [&str; 1] = ["egress"];

fn rule(
    id: &str,
    messages: &'static [&'static str],
    flows: [&'static str; 1],
    keys: Vec<String>,
) -> Rule {
    Rule {
        id: id.to_string(),
        messages,
        flows,
        permission: "allow",
        key_exprs: keys,
    }
}

/// Every robot's `leaf` key: `ars/robot/*/<leaf>`.
fn any_robot(leaf: &str) -> String {
    format!("{ROOT}/robot/*/{leaf}")
}

/// A robot's four rules: its own state and events, its own queryables, the queries and subscriptions sent to it,
/// its own liveliness token.
fn robot_rules(id: &RobotId) -> Vec<Rule> {
    let s = names::robot_subject(id.as_str());
    vec![
        rule(
            &format!("{s}-publish"),
            &["put", "delete"],
            INGRESS,
            vec![id.state_key(), id.event_key()],
        ),
        rule(
            &format!("{s}-serve"),
            &["declare_queryable", "reply"],
            INGRESS,
            vec![id.cmd_key(), id.policy_key(), id.log_key()],
        ),
        rule(
            &format!("{s}-queries-in"),
            &["query", "declare_subscriber"],
            EGRESS,
            vec![format!("{ROOT}/robot/{id}/**")],
        ),
        rule(
            &format!("{s}-alive"),
            &["liveliness_token"],
            INGRESS,
            vec![id.alive_key()],
        ),
    ]
}

fn watched() -> Vec<String> {
    vec![
        any_robot("state"),
        any_robot("event"),
        ALIVE_ALL.to_string(),
    ]
}

/// The ACL: default deny; per robot its own four rules, subject and policy; operators and the trainer share the
/// watching rules, operators query `cmd` and `log`, the trainer `policy` and `cmd`. Each member is a subject of its
/// own (username and certificate name together: one member's password with another's certificate matches nobody).
fn access_control(m: &Manifest) -> AccessControl {
    let robots: Vec<RobotId> = m
        .robots
        .iter()
        .filter_map(|id| RobotId::new(id.as_str()).ok())
        .collect();
    let mut rules: Vec<Rule> = robots.iter().flat_map(robot_rules).collect();
    let watch = ["watch", "watch-out"];
    rules.push(rule(
        watch[0],
        &[
            "declare_subscriber",
            "declare_liveliness_subscriber",
            "liveliness_query",
        ],
        INGRESS,
        watched(),
    ));
    rules.push(rule(
        watch[1],
        &[
            "put",
            "delete",
            "liveliness_token",
            "declare_queryable",
            "reply",
        ],
        EGRESS,
        watched(),
    ));
    let roles = [
        (Role::Operator, "operator", ["cmd", "log"]),
        (Role::Trainer, "trainer", ["policy", "cmd"]),
    ];
    let members = m.members();
    let mut policies: Vec<Policy> = robots
        .iter()
        .map(|id| {
            let s = names::robot_subject(id.as_str());
            Policy {
                id: s.clone(),
                rules: ["publish", "serve", "queries-in", "alive"]
                    .iter()
                    .map(|r| format!("{s}-{r}"))
                    .collect(),
                subjects: vec![s],
            }
        })
        .collect();
    for (role, name, leaves) in roles {
        let subjects: Vec<String> = members
            .iter()
            .filter(|(r, _)| *r == role)
            .map(|(_, s)| s.clone())
            .collect();
        // Zenoh refuses a policy without subjects.
        if subjects.is_empty() {
            continue;
        }
        let keys = || leaves.iter().map(|l| any_robot(l)).collect::<Vec<_>>();
        rules.push(rule(&format!("{name}-query"), &["query"], INGRESS, keys()));
        rules.push(rule(
            &format!("{name}-replies"),
            &["reply", "declare_queryable"],
            EGRESS,
            keys(),
        ));
        policies.push(Policy {
            id: name.to_string(),
            rules: vec![
                watch[0].into(),
                watch[1].into(),
                format!("{name}-query"),
                format!("{name}-replies"),
            ],
            subjects,
        });
    }
    let subjects = members
        .into_iter()
        .map(|(_, s)| Subject {
            id: s.clone(),
            usernames: [s.clone()],
            cert_common_names: [s],
        })
        .collect();
    AccessControl {
        enabled: true,
        default_permission: "deny",
        rules,
        subjects,
        policies,
    }
}

/// `// ` comment lines, wrapped at 120 columns; paragraphs apart by an empty comment line.
fn comment(paragraphs: &[String]) -> String {
    const WIDTH: usize = 120 - 3;
    let mut out = String::new();
    for (i, p) in paragraphs.iter().enumerate() {
        if i > 0 {
            out.push_str("//\n");
        }
        let mut line = String::new();
        for word in p.split_whitespace() {
            if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > WIDTH {
                out.push_str(&format!("// {line}\n"));
                line.clear();
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
        if !line.is_empty() {
            out.push_str(&format!("// {line}\n"));
        }
    }
    out
}

/// `router-tls.json5`.
pub fn router_config(m: &Manifest) -> String {
    let c = RouterConfig {
        mode: "router",
        listen: Endpoints {
            endpoints: vec![format!("tls/0.0.0.0:{PORT}")],
        },
        connect: Endpoints { endpoints: vec![] },
        scouting: NO_SCOUTING,
        transport: Transport {
            link: Link {
                protocols: ["tls"],
                tls: RouterTls {
                    root_ca_certificate: cert_file(CA),
                    listen_certificate: cert_file(ROUTER),
                    listen_private_key: key_file(ROUTER),
                    enable_mtls: true,
                    close_link_on_expiration: true,
                },
            },
            auth: Auth {
                usrpwd: UsrPwd {
                    dictionary_file: credentials_file(ROUTER),
                },
            },
        },
        access_control: access_control(m),
    };
    let robots = if m.robots.is_empty() {
        "none yet".to_string()
    } else {
        m.robots.join(", ")
    };
    let operators = if m.operators.is_empty() {
        "none".to_string()
    } else {
        m.operators.join(", ")
    };
    let header = comment(&[
        format!(
            "The fleet's Zenoh router, made by `console fleet`: mutual TLS (every client shows a certificate from \
             this fleet's CA), user/password authentication, and the access-control list for exactly the members of \
             fleet.json — robots {robots}; operators {operators}; trainer {}. The rules and roles are those of the \
             annotated zenoh/router-tls.json5: a robot serves only its own keys, an operator commands but cannot \
             deploy, the trainer deploys; everything else is denied.",
            m.trainer
        ),
        "Written again from fleet.json by every `console fleet init` / `console fleet add` in this folder: change \
         the fleet with those commands, not here."
            .to_string(),
        "Run: `zenohd -c router-tls.json5` (a zenohd of the workspace's zenoh version), or any router-mode session \
         opened with this config. Files (relative to this file's folder): certs/ca.pem, certs/router.pem, \
         certs/router.key, credentials/router.txt (one `user:password` line per client)."
            .to_string(),
    ]);
    format!("{header}{}", json_text(&c))
}

/// `<subject>.json5`: the member's client config, dialling the first router host.
pub fn client_config(m: &Manifest, role: Role, subject: &str) -> String {
    let host = m
        .router_hosts
        .first()
        .map(String::as_str)
        .unwrap_or("localhost");
    let c = ClientConfig {
        mode: "client",
        connect: Endpoints {
            endpoints: vec![names::endpoint(host, PORT)],
        },
        scouting: NO_SCOUTING,
        transport: Transport {
            link: Link {
                protocols: ["tls"],
                tls: ClientTls {
                    root_ca_certificate: cert_file(CA),
                    connect_certificate: cert_file(subject),
                    connect_private_key: key_file(subject),
                    enable_mtls: true,
                    verify_name_on_connect: true,
                },
            },
            auth: Auth {
                usrpwd: UsrPwd {
                    dictionary_file: credentials_file(subject),
                },
            },
        },
    };
    let file = client_config_file(subject);
    let (who, may, usage) = match role {
        Role::Robot => {
            let id = subject.strip_prefix(names::ROBOT_PREFIX).unwrap_or(subject);
            (
                format!("Robot {id}"),
                format!(
                    "publish ars/robot/{id}/{{state,event}}, serve ars/robot/{id}/{{cmd,policy,log}} and hold \
                     ars/alive/{id} — nothing else"
                ),
                format!("agent --robot-id {id} --zenoh-config {file} [--connect tls/<router>:{PORT}]"),
            )
        }
        Role::Operator => (
            format!("Operator {subject} (the console)"),
            "watch every robot and query ars/robot/*/cmd and ars/robot/*/log — not ars/robot/*/policy (deploys are \
             the trainer's)"
                .to_string(),
            format!("console --zenoh-config {file} [--connect tls/<router>:{PORT}] fleet"),
        ),
        Role::Trainer => (
            format!("The trainer {subject} (`trainer push`)"),
            "watch every robot and query ars/robot/*/policy (deploys) and ars/robot/*/cmd (the lease a deploy needs)"
                .to_string(),
            format!("trainer push <policy> --to all --zenoh-config {file} [--connect tls/<router>:{PORT}]"),
        ),
    };
    let header = comment(&[
        format!(
            "{who} on the secured fleet network, made by `console fleet`: a client of the router in \
             router-tls.json5, over mutual TLS, with user/password authentication. The router lets `{subject}` \
             {may}."
        ),
        format!(
            "Use: `{usage}`. Files (relative to this file's folder): certs/ca.pem, {}, {} (never share the key), {} \
             (the one line `{subject}:<password>`). Written again by every `console fleet init` / `console fleet \
             add` in this folder.",
            cert_file(subject),
            key_file(subject),
            credentials_file(subject)
        ),
    ]);
    format!("{header}{}", json_text(&c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_are_comments_within_120_columns_and_the_acl_has_every_member() {
        let mut m = Manifest::new();
        m.robots = (1..=40).map(|i| format!("robot-{i:03}")).collect();
        m.operators = vec!["ann".into(), "bob".into()];
        let router = router_config(&m);
        let header: Vec<&str> = router.lines().take_while(|l| l.starts_with("//")).collect();
        assert!(header.len() > 5);
        for line in &header {
            assert!(line.chars().count() <= 120, "{line}");
        }
        let body = &router[router.find("\n{").expect("json after the header") + 1..];
        let v: serde_json::Value = serde_json::from_str(body).expect("plain JSON");
        let acl = &v["access_control"];
        assert_eq!(acl["subjects"].as_array().map(Vec::len), Some(40 + 2 + 1));
        assert_eq!(
            acl["rules"].as_array().map(Vec::len),
            Some(40 * 4 + 2 + 2 + 2)
        );
        assert_eq!(acl["policies"].as_array().map(Vec::len), Some(40 + 2));
        assert_eq!(
            acl["policies"][40]["subjects"],
            serde_json::json!(["ann", "bob"])
        );
        // Without operators there is no operator policy (zenoh refuses one without subjects).
        m.operators.clear();
        let router = router_config(&m);
        assert!(!router.contains("operator-query"));
        let client = client_config(&m, Role::Robot, "agent-robot-001");
        assert!(client.contains("\"tls/localhost:7447\""));
        assert!(client.lines().all(|l| l.chars().count() <= 120));
    }
}
