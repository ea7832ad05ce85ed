//! Network fixtures of the loopback, signed-deploy and security tests: the robot spec nodes check policies against,
//! small valid policy files, free loopback endpoints, and the one way these tests start a node.

use std::sync::Arc;

use agent::link::RobotLink;
use agent::net_config::NetConfig;
use agent::node::{Node, NodeConfig};
use agent::policy::RobotSpec;
use agent::protocol::RobotId;

/// The shipped robot's sizes (12 joints, 45 observations).
pub fn spec() -> RobotSpec {
    RobotSpec {
        name: "aidin8".into(),
        obs_dim: 45,
        act_dim: 12,
    }
}

/// A valid policy file for [`spec`]: a random network of `widths` (45 in, 12 out) from `seed`.
pub fn policy_bytes(widths: &[usize], seed: u64) -> Vec<u8> {
    agent::policy::synth::policy_file_bytes(widths, seed).expect("valid policy")
}

/// A free loopback endpoint: `tcp/127.0.0.1:<port>`, or with another link `scheme` (`tls`).
pub fn endpoint(scheme: &str) -> String {
    let port = agent::loopback::free_port().expect("a free port");
    format!("{scheme}/127.0.0.1:{port}")
}

pub fn rid(s: &str) -> RobotId {
    RobotId::new(s).expect("valid id")
}

/// Starts robot `robot`'s node on `net` in front of `link`; `tweak` sets what a test needs beyond the defaults
/// (log folder, trusted keys).
pub async fn start_node(
    robot: &str,
    net: NetConfig,
    link: Arc<dyn RobotLink>,
    tweak: impl FnOnce(&mut NodeConfig),
) -> Node {
    let mut cfg = NodeConfig::new(rid(robot), spec(), net);
    tweak(&mut cfg);
    Node::start(cfg, link)
        .await
        .unwrap_or_else(|e| panic!("node {robot} starts: {e}"))
}
