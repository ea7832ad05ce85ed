//! `console demo`: N simulated agents in this process — each the agent binary's pairing of a `Runtime` on a
//! wall-clock `SimBackend` with a Zenoh `Node` — and a `ZenohLink` connected to all of them, for the TUI or a
//! headless run that prints a fleet summary.
//!
//! Topology: every node is a peer listening on its own loopback port and the console connects to each one
//! directly. That is exactly how real agents run (the agent binary is a listening peer) and needs no router
//! process; with scouting off, nothing outside this process is found or disturbed.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use agent::net_config::NetConfig;
use agent::node::{Node, NodeConfig, NodeError};
use agent::policy::{PolicyError, PolicyFile, RobotSpec};
use agent::protocol::RobotId;
use agent::robot::{Clock, SimBackend, SimBackendConfig};
use agent::runtime::{LoopReport, Mode as RuntimeMode, Runtime, RuntimeConfig, RuntimeError};

use crate::fleet::{Fleet, Sort};
use crate::link::messages::Update;
use crate::link::source::{FleetLink, LinkError};
use crate::link::zenoh_link::{LinkOptions, ZenohLink};

/// Why the demo could not start or stop.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("loading the robot description: {0}")]
    Robot(#[from] sim::SimError),
    #[error("policy {path}: {source}")]
    Policy { path: PathBuf, source: PolicyError },
    #[error("simulated robot {robot}: {reason}")]
    Backend { robot: String, reason: String },
    #[error("control thread of {robot}: {source}")]
    Runtime { robot: String, source: RuntimeError },
    #[error("node {robot}: {source}")]
    Node { robot: String, source: NodeError },
    #[error("no free loopback port: {0}")]
    Port(std::io::Error),
    #[error("robot id {0:?}: {1}")]
    Id(String, String),
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error("writing the summary: {0}")]
    Output(#[from] std::io::Error),
}

/// How the demo fleet runs.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    pub robots: usize,
    /// The robot description every simulated agent runs (its TOML).
    pub robot: PathBuf,
    /// A policy file to run; `None` looks for the best available one ([`find_policy`]).
    pub policy: Option<PathBuf>,
    pub state_hz: f64,
    /// Where each agent records MCAP logs (one subdirectory per robot); `None` records nothing.
    pub log_dir: Option<PathBuf>,
    /// Agents start recovering by themselves when they fall.
    pub auto_recover: bool,
    pub operator: String,
    pub timeout: Duration,
}

impl Default for DemoOptions {
    fn default() -> DemoOptions {
        DemoOptions {
            robots: 3,
            robot: sim::Robot::default_toml(),
            policy: None,
            state_hz: 50.0,
            log_dir: None,
            auto_recover: false,
            operator: "demo".into(),
            timeout: Duration::from_secs(3),
        }
    }
}

/// Which policy the demo runs and how it was chosen.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FoundPolicy {
    pub path: PathBuf,
    /// "given", "shipped" or "newest training run".
    pub origin: &'static str,
}

/// The first shipped policy for the robot named `robot` (`agent::policy::shipped_policies`: its own ARS, its own
/// stand-up skill, then the default robot's) under one of `roots`, else the newest `runs/*/policy.arspol`, else none.
pub fn find_policy(roots: &[PathBuf], robot: &str) -> Option<FoundPolicy> {
    for file in agent::policy::shipped_policies(robot) {
        if let Some(path) = roots.iter().map(|r| r.join(&file)).find(|p| p.is_file()) {
            return Some(FoundPolicy {
                path,
                origin: "shipped",
            });
        }
    }
    let mut newest: Option<(std::time::SystemTime, PathBuf)> = None;
    for root in roots {
        let Ok(runs) = std::fs::read_dir(root.join("runs")) else {
            continue;
        };
        for run in runs.flatten() {
            let p = run.path().join("policy.arspol");
            let Ok(modified) = std::fs::metadata(&p).and_then(|m| m.modified()) else {
                continue;
            };
            if newest.as_ref().is_none_or(|(t, _)| modified > *t) {
                newest = Some((modified, p));
            }
        }
    }
    newest.map(|(_, path)| FoundPolicy {
        path,
        origin: "newest training run",
    })
}

/// Where `find_policy` looks by default: the working directory and the workspace this binary was built from.
pub fn default_roots() -> Vec<PathBuf> {
    let mut roots = vec![PathBuf::from(".")];
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    if workspace.is_dir() {
        roots.push(workspace);
    }
    roots
}

struct SimAgent {
    id: String,
    node: Node,
    runtime: Runtime,
}

/// N simulated agents on loopback.
pub struct DemoFleet {
    agents: Vec<SimAgent>,
    endpoints: Vec<String>,
    pub policy: Option<FoundPolicy>,
    pub spec: RobotSpec,
}

fn free_endpoint() -> Result<String, DemoError> {
    agent::loopback::free_endpoint().map_err(DemoError::Port)
}

impl DemoFleet {
    /// Starts robots `r1..rN`, each standing, with the chosen policy loaded (if any).
    pub async fn start(opts: &DemoOptions) -> Result<DemoFleet, DemoError> {
        let model = Arc::new(sim::Robot::load(&opts.robot)?);
        let spec = crate::policy_info::spec_of(&model);
        let policy = match &opts.policy {
            Some(path) => Some(FoundPolicy {
                path: path.clone(),
                origin: "given",
            }),
            // A policy found by itself must be for this robot (the shipped ones are for aidin8).
            None => find_policy(&default_roots(), &spec.name)
                .filter(|found| PolicyFile::load(&found.path, &spec).is_ok()),
        };
        let mut fleet = DemoFleet {
            agents: Vec::with_capacity(opts.robots),
            endpoints: Vec::with_capacity(opts.robots),
            policy,
            spec,
        };
        for i in 1..=opts.robots {
            let id = format!("r{i}");
            // Stop what already runs if one robot fails to start.
            if let Err(e) = fleet.start_one(&id, &model, opts).await {
                let _ = fleet.shutdown().await;
                return Err(e);
            }
        }
        Ok(fleet)
    }

    async fn start_one(
        &mut self,
        id: &str,
        model: &Arc<sim::Robot>,
        opts: &DemoOptions,
    ) -> Result<(), DemoError> {
        let policy = match &self.policy {
            None => None,
            Some(found) => {
                let file = PolicyFile::load(&found.path, &self.spec).map_err(|source| {
                    DemoError::Policy {
                        path: found.path.clone(),
                        source,
                    }
                })?;
                let stem = found
                    .path
                    .file_stem()
                    .map_or_else(|| "policy".into(), |s| s.to_string_lossy().into_owned());
                Some((stem, file))
            }
        };
        let backend = SimBackend::new(
            model.clone(),
            SimBackendConfig {
                clock: Clock::Wall,
                ..SimBackendConfig::default()
            },
        )
        .map_err(|reason| DemoError::Backend {
            robot: id.into(),
            reason: reason.0,
        })?;
        let cfg = RuntimeConfig {
            auto_recover: opts.auto_recover,
            initial_mode: RuntimeMode::Stand,
            ..RuntimeConfig::default()
        };
        let (runtime, handle) =
            Runtime::spawn(Box::new(backend), policy, cfg).map_err(|source| {
                DemoError::Runtime {
                    robot: id.into(),
                    source,
                }
            })?;
        let robot =
            RobotId::new(id.to_string()).map_err(|e| DemoError::Id(id.into(), e.to_string()))?;
        let handle = Arc::new(handle);
        let mut last = None;
        // A port picked free can be taken before the node binds it; another one is tried then.
        for _ in 0..3 {
            let endpoint = free_endpoint()?;
            let mut config = NodeConfig::new(
                robot.clone(),
                self.spec.clone(),
                NetConfig::loopback(&[endpoint.as_str()], &[]),
            );
            config.state_hz = opts.state_hz;
            config.log_dir = opts.log_dir.as_ref().map(|d| d.join(id));
            config.description = Some(model.clone());
            match Node::start(config, handle.clone()).await {
                Ok(node) => {
                    self.agents.push(SimAgent {
                        id: id.into(),
                        node,
                        runtime,
                    });
                    self.endpoints.push(endpoint);
                    return Ok(());
                }
                Err(e) => last = Some(e),
            }
        }
        let _ = runtime.shutdown();
        Err(DemoError::Node {
            robot: id.into(),
            source: last.unwrap_or(NodeError::BadRate(opts.state_hz)),
        })
    }

    /// The nodes' listen endpoints, in robot order.
    pub fn endpoints(&self) -> &[String] {
        &self.endpoints
    }

    /// Link options for a console connecting to every node.
    pub fn link_options(&self, operator: &str, timeout: Duration) -> LinkOptions {
        let endpoints: Vec<&str> = self.endpoints.iter().map(String::as_str).collect();
        let mut opts = LinkOptions::new(NetConfig::loopback(&[], &endpoints), operator);
        opts.timeout = timeout;
        opts.spec = self.spec.clone();
        opts
    }

    /// Closes every node (liveliness tokens go, MCAP files are finished), then stops the control threads.
    pub async fn shutdown(self) -> Vec<(String, Result<LoopReport, String>)> {
        let mut reports = Vec::with_capacity(self.agents.len());
        for a in self.agents {
            let closed = a.node.close().await.map_err(|e| e.to_string());
            let report = closed.and_then(|()| a.runtime.shutdown().map_err(|e| e.to_string()));
            reports.push((a.id, report));
        }
        reports
    }
}

/// What a headless demo saw.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoSummary {
    pub robots: usize,
    /// Robots whose liveliness token was present at the end and that sent state.
    pub online: usize,
    /// (robot, state samples received).
    pub samples: Vec<(String, u64)>,
    pub policy: Option<FoundPolicy>,
}

/// The demo without a TUI: starts the fleet, listens for `seconds`, prints a summary to `out`, shuts down.
pub async fn headless(
    opts: &DemoOptions,
    seconds: f64,
    out: &mut impl Write,
) -> Result<DemoSummary, DemoError> {
    let fleet = DemoFleet::start(opts).await?;
    let result = observe(&fleet, opts, seconds, out).await;
    let reports = fleet.shutdown().await;
    let summary = result?;
    for (id, r) in reports {
        match r {
            Ok(r) => writeln!(
                out,
                "{id}: {} control ticks, p99 period {:.0} µs, {} missed deadlines",
                r.ticks, r.stats.p99_us, r.stats.missed_deadlines
            )?,
            Err(e) => writeln!(out, "{id}: did not shut down cleanly: {e}")?,
        }
    }
    Ok(summary)
}

async fn observe(
    fleet: &DemoFleet,
    opts: &DemoOptions,
    seconds: f64,
    out: &mut impl Write,
) -> Result<DemoSummary, DemoError> {
    let link = ZenohLink::connect(fleet.link_options(&opts.operator, opts.timeout)).await?;
    let mut rx = link.updates();
    let start = tokio::time::Instant::now();
    let end = start + Duration::from_secs_f64(seconds.max(0.0));
    let mut view = Fleet::new();
    let mut samples: std::collections::BTreeMap<String, u64> = Default::default();
    while let Ok(Some(u)) = tokio::time::timeout_at(end, rx.recv()).await {
        if let Update::State(s) = &u {
            *samples.entry(s.robot.clone()).or_default() += 1;
        }
        view.apply(&u, start.elapsed());
    }
    drop(rx);
    link.close().await;
    let policy = match &fleet.policy {
        Some(p) => format!("{} ({})", p.path.display(), p.origin),
        None => "none found: recover will be refused".into(),
    };
    writeln!(
        out,
        "demo: {} simulated robots, policy {policy}",
        fleet.agents.len()
    )?;
    writeln!(
        out,
        "{:<6} {:<8} {:<16} {:>7} {:<8} {:>7}",
        "robot", "mode", "policy", "height", "upright", "states"
    )?;
    let rows = view.rows("", Sort::default());
    let mut online = 0;
    for r in &rows {
        let n = samples.get(&r.id).copied().unwrap_or(0);
        if r.online && n > 0 {
            online += 1;
        }
        writeln!(
            out,
            "{:<6} {:<8} {:<16} {:>6.2}m {:<8} {:>7}",
            r.id,
            r.mode_label(),
            r.policy_id,
            r.base_height,
            if r.upright { "yes" } else { "no" },
            n
        )?;
    }
    writeln!(out, "online: {online} of {}", fleet.agents.len())?;
    Ok(DemoSummary {
        robots: fleet.agents.len(),
        online,
        samples: samples.into_iter().collect(),
        policy: fleet.policy.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_policy_wins_over_runs_and_newest_run_over_older() {
        let dir = std::env::temp_dir().join(format!("console-find-policy-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let roots = vec![dir.clone()];
        assert_eq!(find_policy(&roots, "aidin8"), None);
        for run in ["a", "b"] {
            assert!(std::fs::create_dir_all(dir.join("runs").join(run)).is_ok());
        }
        assert!(std::fs::write(dir.join("runs/a/policy.arspol"), b"x").is_ok());
        std::thread::sleep(Duration::from_millis(20));
        assert!(std::fs::write(dir.join("runs/b/policy.arspol"), b"y").is_ok());
        let found = find_policy(&roots, "aidin8");
        assert_eq!(
            found.map(|f| (f.path, f.origin)),
            Some((dir.join("runs/b/policy.arspol"), "newest training run"))
        );
        assert!(std::fs::create_dir_all(dir.join("policies")).is_ok());
        assert!(std::fs::write(dir.join("policies/standup.arspol"), b"s").is_ok());
        assert_eq!(
            find_policy(&roots, "aidin8").map(|f| (f.path, f.origin)),
            Some((dir.join("policies/standup.arspol"), "shipped"))
        );
        assert!(std::fs::write(dir.join("policies/ars.arspol"), b"z").is_ok());
        assert_eq!(
            find_policy(&roots, "aidin8").map(|f| (f.path, f.origin)),
            Some((dir.join("policies/ars.arspol"), "shipped")),
            "ARS before the stand-up skill"
        );
        // A robot's own folder comes first: its stand-up skill before the default robot's ARS.
        assert!(std::fs::create_dir_all(dir.join("policies/a1")).is_ok());
        assert!(std::fs::write(dir.join("policies/a1/standup.arspol"), b"a").is_ok());
        assert_eq!(
            find_policy(&roots, "a1").map(|f| f.path),
            Some(dir.join("policies/a1/standup.arspol"))
        );
        assert_eq!(
            find_policy(&roots, "aidin8").map(|f| f.path),
            Some(dir.join("policies/ars.arspol"))
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
