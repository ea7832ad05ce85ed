//! The on-robot agent: joins the Zenoh network as `ars/robot/<id>/…`, publishes state and events, answers commands,
//! policy deploys and log pulls, and records MCAP logs.
//!
//! `--backend sim` runs the control thread on the simulated robot paced to wall-clock time (the default);
//! `--backend fake` is a `FakeLink` (mode logic and policy slots, no physics) for exercising the network side.
//! Ctrl-C closes the node cleanly: the liveliness token goes and the MCAP file is finished.
//!
//! `--trusted-keys` (a `.pub` file or a directory of them) makes the agent run only signed policies: a `--policy`
//! needs a valid `<policy>.sig` beside it (an unsigned shipped default is skipped) and every upload must carry a
//! signature by one of the keys. Without
//! it, unsigned policies are accepted and signatures are not checked.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};

use agent::fake_link::FakeLink;
use agent::link::RobotLink;
use agent::net_config::NetArgs;
use agent::node::{Node, NodeConfig};
use agent::policy::{PolicyFile, RobotSpec, TrustedKeys};
use agent::protocol::RobotId;
use agent::robot::{Clock, SimBackend, SimBackendConfig};
use agent::runtime::{Runtime, RuntimeConfig};

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Backend {
    /// The simulated robot: the real control thread on `sim`, paced to wall-clock time.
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
    /// Policy file to start with (validated against the robot before anything starts); default: the shipped
    /// policy under policies/ when there is one.
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Robot description (TOML beside its URDF).
    #[arg(long, default_value_os_t = sim::Robot::default_toml())]
    robot: PathBuf,
    /// Start recovering by itself when a fall is detected.
    #[arg(long)]
    auto_recover: bool,
    #[command(flatten)]
    net: NetArgs,
    /// Directory for MCAP logs; none records nothing.
    #[arg(long)]
    log_dir: Option<PathBuf>,
    /// State publication rate (Hz).
    #[arg(long, default_value_t = 50.0)]
    state_hz: f64,
    /// Only run policies signed by these ed25519 keys: a `.pub` file or a directory of `*.pub` (see `trainer keygen`).
    #[arg(long)]
    trusted_keys: Option<PathBuf>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let robot = RobotId::new(args.robot_id.clone()).context("--robot-id")?;
    let model = Arc::new(
        sim::Robot::load(&args.robot)
            .with_context(|| format!("loading the robot {}", args.robot.display()))?,
    );
    let spec = RobotSpec {
        name: model.name().to_string(),
        obs_dim: sim::OBS_DIM,
        act_dim: sim::ACTION_DIM,
    };
    let trusted = match &args.trusted_keys {
        Some(path) => {
            Some(Arc::new(TrustedKeys::load(path).with_context(|| {
                format!("--trusted-keys {}", path.display())
            })?))
        }
        None => None,
    };
    // An explicit --policy must pass the trust check or the agent does not start; the shipped default is unsigned,
    // so with trusted keys it is skipped (and said so) rather than blocking every signed-only start.
    let startup = match (&args.policy, shipped_policy(&spec)) {
        (Some(path), _) => Some(path.clone()),
        (None, Some(path))
            if trusted
                .as_ref()
                .is_some_and(|k| k.verify_file(&path).is_err()) =>
        {
            eprintln!(
                "agent {robot}: the shipped policy {} is not signed by a trusted key: starting without a policy",
                path.display()
            );
            None
        }
        (None, shipped) => shipped,
    };
    let policy = match startup.as_ref() {
        Some(path) => {
            let file = match &trusted {
                // The very bytes that were verified are the ones parsed.
                Some(keys) => {
                    let bytes = keys.verify_file(path).with_context(|| {
                        format!("policy {} is not signed by a trusted key", path.display())
                    })?;
                    PolicyFile::from_bytes(&bytes, &spec)
                }
                None => PolicyFile::load(path, &spec),
            };
            let file = file.with_context(|| format!("policy {}", path.display()))?;
            let id = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "policy".into());
            Some((id, file))
        }
        None => None,
    };
    // The runtime must outlive the node: it is dropped (and its thread joined) after the node closes.
    let mut runtime = None;
    let link: Arc<dyn RobotLink> = match args.backend {
        Backend::Fake => Arc::new(FakeLink::new(
            policy.as_ref().map_or("none".into(), |(id, _)| id.clone()),
        )),
        Backend::Sim => {
            let backend = SimBackend::new(
                model.clone(),
                SimBackendConfig {
                    clock: Clock::Wall,
                    ..Default::default()
                },
            )
            .map_err(anyhow::Error::msg)
            .context("starting the simulated robot")?;
            let cfg = RuntimeConfig {
                auto_recover: args.auto_recover,
                ..Default::default()
            };
            let (rt, handle) = Runtime::spawn(Box::new(backend), policy, cfg)
                .context("starting the control thread")?;
            runtime = Some(rt);
            Arc::new(handle)
        }
    };
    let net = args.net.server();
    let mut config = NodeConfig::new(robot.clone(), spec, net);
    config.state_hz = args.state_hz;
    config.log_dir = args.log_dir.clone();
    config.description = Some(model.clone());
    config.trusted_keys = trusted;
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
        // Until Ctrl-C (or SIGTERM); a `kill -9` still leaves an MCAP file readable up to its last flush (≤ 1 s).
        let (tx, rx) = std::sync::mpsc::channel();
        ctrlc::set_handler(move || {
            let _ = tx.send(());
        })
        .context("installing the Ctrl-C handler")?;
        tokio::task::spawn_blocking(move || rx.recv())
            .await
            .context("waiting for Ctrl-C")?
            .ok();
        node.close().await.context("closing the node")?;
        eprintln!("agent {robot}: closed");
        Ok::<(), anyhow::Error>(())
    })?;
    if let Some(rt) = runtime {
        let report = rt.shutdown().context("stopping the control thread")?;
        eprintln!(
            "control loop: {} ticks, period p50 {:.0} µs p99 {:.0} µs max {:.0} µs, {} missed deadlines",
            report.ticks,
            report.stats.p50_us,
            report.stats.p99_us,
            report.stats.max_us,
            report.stats.missed_deadlines
        );
    }
    Ok(())
}

/// The policy a fresh clone runs: the first of `agent::policy::shipped_policies` in the workspace that is there
/// and is for this robot.
fn shipped_policy(spec: &RobotSpec) -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    agent::policy::shipped_policies(&spec.name)
        .iter()
        .map(|p| root.join(p))
        .find(|p| agent::policy::PolicyFile::load(p, spec).is_ok())
}
