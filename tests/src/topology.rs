//! How the processes of a test join one Zenoh network: all as clients of one router (`ars-router`), or as peers, each
//! agent listening on its own loopback port and connecting to the agents started before it.

use std::path::PathBuf;

use agent::net_config::NetConfig;

/// The Zenoh config for clients of the router (`tests/zenoh/client-via-router.json5`).
pub fn client_config() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/zenoh/client-via-router.json5"
    ))
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Topology {
    /// Every process is a Zenoh client of the router listening at this endpoint.
    ViaRouter { router: String },
    /// Every process is a peer; clients connect to every agent's endpoint.
    Peers,
}

impl Topology {
    /// The agent binary's network arguments: it listens on `listen`, and (peers) connects to `earlier` agents.
    pub fn agent_args(&self, listen: &str, earlier: &[String]) -> Vec<String> {
        let mut args = vec!["--listen".to_string(), listen.to_string()];
        args.extend(self.join_args(earlier));
        args
    }

    /// The console binary's network arguments, given the agents' listen endpoints.
    pub fn console_args(&self, agents: &[String]) -> Vec<String> {
        self.join_args(agents)
    }

    /// How a process reaches the others: through the router (the client config and the router's endpoint), or
    /// (peers) by connecting to each of `peers`.
    fn join_args(&self, peers: &[String]) -> Vec<String> {
        let mut args = Vec::new();
        match self {
            Topology::ViaRouter { router } => {
                args.push("--zenoh-config".into());
                args.push(client_config().display().to_string());
                args.push("--connect".into());
                args.push(router.clone());
            }
            Topology::Peers => {
                for ep in peers {
                    args.push("--connect".into());
                    args.push(ep.clone());
                }
            }
        }
        args
    }

    /// The same, for a client in this process.
    pub fn net_config(&self, agents: &[String]) -> NetConfig {
        match self {
            Topology::ViaRouter { router } => NetConfig {
                file: Some(client_config()),
                connect: vec![router.clone()],
                ..NetConfig::default()
            },
            Topology::Peers => NetConfig {
                connect: agents.to_vec(),
                ..NetConfig::default()
            },
        }
    }
}
