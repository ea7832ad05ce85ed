//! The on-robot agent: joins the Zenoh network as `ars/robot/<id>/…`, publishes state and events, answers commands,
//! policy deploys and log pulls, and records MCAP logs.
//!
//! Until the real-time runtime is wired in, the only backend is `--backend fake` (a `FakeLink`: mode logic and policy
//! slots, no physics); `--backend sim` reports that it is not available yet.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};

use agent::fake_link::FakeLink;
use agent::net_config::NetConfig;
use agent::node::{Node, NodeConfig};
use agent::policy::{PolicyFile, RobotSpec};
use agent::protocol::RobotId;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Backend {
    /// The simulated robot (needs the runtime; not wired in yet).
    Sim,
    /// No robot: a fake runtime for exercising the network side.
    Fake,
}

#[derive(Parser, Debug)]
#[command(about = "ARS on-robot agent")]
struct Args {
    /// Robot id: 1..=64 of [A-Za-z0-9_-].
    #[arg(long)]
    robot_id: String,
    #[arg(long, value_enum, default_value = "sim")]
    backend: Backend,
    /// Policy file to start with (validated against the robot before anything starts).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Zenoh json5 config (mode, endpoints, TLS, ACL); --listen/--connect override its endpoints.
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
    /// Endpoint to listen on (repeatable), e.g. tcp/127.0.0.1:7447.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    listen: Vec<String>,
    /// Endpoint to connect to (repeatable).
    #[arg(long)]
    connect: Vec<String>,
    /// Directory for MCAP logs; none records nothing.
    #[arg(long)]
    log_dir: Option<PathBuf>,
    /// State publication rate (Hz).
    #[arg(long, default_value_t = 50.0)]
    state_hz: f64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let robot = RobotId::new(args.robot_id.clone()).context("--robot-id")?;
    let model = sim::Robot::aidin8().context("loading the robot model")?;
    let spec = RobotSpec {
        name: model.name().to_string(),
        obs_dim: sim::OBS_DIM,
        act_dim: sim::ACTION_DIM,
    };
    let policy_id = match &args.policy {
        Some(path) => {
            PolicyFile::load(path, &spec).with_context(|| format!("policy {}", path.display()))?;
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "policy".into())
        }
        None => "none".into(),
    };
    let link = match args.backend {
        Backend::Fake => Arc::new(FakeLink::new(policy_id)),
        Backend::Sim => {
            bail!("the sim backend arrives with the runtime; use --backend fake for now")
        }
    };
    let net = NetConfig {
        file: args.zenoh_config.clone(),
        mode: None,
        listen: args.listen.clone(),
        connect: args.connect.clone(),
    };
    let mut config = NodeConfig::new(robot.clone(), spec, net);
    config.state_hz = args.state_hz;
    config.log_dir = args.log_dir.clone();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting tokio")?;
    rt.block_on(async move {
        let node = Node::start(config, link)
            .await
            .context("starting the node")?;
        eprintln!("agent {robot}: up");
        // Runs until killed: peers see the liveliness token go with the session, and the MCAP file reads back up to
        // the last flush (≤ 1 s). A clean shutdown on SIGINT needs tokio's `signal` feature (left out to keep the
        // build as it is).
        std::future::pending::<()>().await;
        node.close().await.context("closing the node")?;
        Ok(())
    })
}
