//! Agents as processes: the `agent` binary with `--backend sim` (the real control thread on the simulated robot, paced
//! to the wall clock) or `--backend fake` (no physics: for many agents at once), each with its own loopback endpoint and
//! MCAP log folder, and a [`Fleet`] of them on one [`Topology`].

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use agent::net_config::NetConfig;

use crate::bins::{binaries, trainer_binary};
use crate::console_cli::Console;
use crate::ports::free_endpoint;
use crate::process::Proc;
use crate::topology::Topology;
use crate::trainer_cli::Trainer;
use crate::HarnessError;

/// How long an agent may take to print `up` (robot load, control thread, Zenoh session, liveliness token).
pub const UP_WITHIN: Duration = Duration::from_secs(60);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    Sim,
    Fake,
}

/// What one agent runs.
#[derive(Clone, Debug)]
pub struct AgentSpec {
    pub id: String,
    pub backend: Backend,
    /// Policy file to start with (the id is its file stem).
    pub policy: Option<PathBuf>,
    /// Record MCAP logs (into the fleet's folder for this robot).
    pub record: bool,
    pub auto_recover: bool,
    pub state_hz: Option<f64>,
    /// A command prefix the agent runs under (e.g. `ip netns exec <ns>`).
    pub prefix: Vec<String>,
    /// `--trusted-keys`: run only policies signed by these keys (a `.pub` file or a folder of them).
    pub trusted_keys: Option<PathBuf>,
}

impl AgentSpec {
    pub fn sim(id: &str) -> AgentSpec {
        AgentSpec {
            id: id.to_string(),
            backend: Backend::Sim,
            policy: None,
            record: true,
            auto_recover: false,
            state_hz: None,
            prefix: Vec::new(),
            trusted_keys: None,
        }
    }

    pub fn fake(id: &str) -> AgentSpec {
        AgentSpec {
            backend: Backend::Fake,
            record: false,
            ..AgentSpec::sim(id)
        }
    }

    pub fn with_policy(mut self, policy: &Path) -> AgentSpec {
        self.policy = Some(policy.to_path_buf());
        self
    }

    pub fn with_trusted_keys(mut self, keys: &Path) -> AgentSpec {
        self.trusted_keys = Some(keys.to_path_buf());
        self
    }
}

/// One running agent.
pub struct Agent {
    pub spec: AgentSpec,
    /// Where it listens.
    pub endpoint: String,
    pub log_dir: Option<PathBuf>,
    pub proc: Proc,
}

impl Agent {
    /// Spawns the agent without waiting for it (see [`Agent::wait_up`]).
    pub fn spawn(
        spec: &AgentSpec,
        topology: &Topology,
        earlier: &[String],
        log_root: &Path,
    ) -> Result<Agent, HarnessError> {
        let bins = binaries()?;
        let endpoint = free_endpoint()?;
        let mut cmd = match spec.prefix.split_first() {
            None => Command::new(&bins.agent),
            Some((first, rest)) => {
                let mut c = Command::new(first);
                c.args(rest).arg(&bins.agent);
                c
            }
        };
        cmd.args(["--robot-id", &spec.id, "--backend"]);
        cmd.arg(match spec.backend {
            Backend::Sim => "sim",
            Backend::Fake => "fake",
        });
        cmd.args(topology.agent_args(&endpoint, earlier));
        if let Some(p) = &spec.policy {
            cmd.arg("--policy").arg(p);
        }
        let log_dir = spec.record.then(|| log_root.join(&spec.id));
        if let Some(d) = &log_dir {
            std::fs::create_dir_all(d)?;
            cmd.arg("--log-dir").arg(d);
        }
        if spec.auto_recover {
            cmd.arg("--auto-recover");
        }
        if let Some(hz) = spec.state_hz {
            cmd.args(["--state-hz", &hz.to_string()]);
        }
        if let Some(keys) = &spec.trusted_keys {
            cmd.arg("--trusted-keys").arg(keys);
        }
        let proc = Proc::spawn(&format!("agent {}", spec.id), cmd)?;
        Ok(Agent {
            spec: spec.clone(),
            endpoint,
            log_dir,
            proc,
        })
    }

    /// Waits for the agent's `agent <id>: up` (its node is serving and its liveliness token declared).
    pub fn wait_up(&mut self) -> Result<(), HarnessError> {
        let line = format!("agent {}: up", self.spec.id);
        self.proc.wait_for_output(&line, UP_WITHIN)
    }
}

/// Agents on one topology, with a scratch folder for their logs.
pub struct Fleet {
    pub topology: Topology,
    pub agents: Vec<Agent>,
    pub dir: tempfile::TempDir,
}

impl Fleet {
    /// Starts every agent (all spawned first, then waited for) and returns once each says it is up.
    pub fn start(topology: Topology, specs: &[AgentSpec]) -> Result<Fleet, HarnessError> {
        let dir = tempfile::Builder::new().prefix("ars-fleet-").tempdir()?;
        let mut agents: Vec<Agent> = Vec::with_capacity(specs.len());
        for spec in specs {
            let earlier: Vec<String> = agents.iter().map(|a| a.endpoint.clone()).collect();
            agents.push(Agent::spawn(spec, &topology, &earlier, dir.path())?);
        }
        for a in &mut agents {
            a.wait_up()?;
        }
        Ok(Fleet {
            topology,
            agents,
            dir,
        })
    }

    pub fn endpoints(&self) -> Vec<String> {
        self.agents.iter().map(|a| a.endpoint.clone()).collect()
    }

    /// The agent with this id.
    pub fn agent(&mut self, id: &str) -> Option<&mut Agent> {
        self.agents.iter_mut().find(|a| a.spec.id == id)
    }

    /// A console on this fleet's network.
    pub fn console(&self) -> Result<Console, HarnessError> {
        Ok(Console::new(
            &binaries()?.console,
            self.topology.console_args(&self.endpoints()),
        ))
    }

    /// `trainer push` on this fleet's network (the trainer takes the console's network arguments).
    pub fn trainer(&self) -> Result<Trainer, HarnessError> {
        Ok(Trainer::new(
            &trainer_binary()?,
            self.topology.console_args(&self.endpoints()),
        ))
    }

    /// Network settings for a client in the test process.
    pub fn net_config(&self) -> NetConfig {
        self.topology.net_config(&self.endpoints())
    }

    /// Every agent's captured output, for failure messages.
    pub fn output(&self) -> String {
        self.agents
            .iter()
            .map(|a| a.proc.output())
            .collect::<Vec<_>>()
            .join("\n")
    }
}
