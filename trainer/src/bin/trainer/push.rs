//! `trainer push`: a policy to robots over Zenoh behind its evaluation gate and, optionally, a canary.

use crate::Engine;
use anyhow::{bail, Context, Result};
use sim::Robot;
use std::path::PathBuf;
use trainer::ars::policy_io::robot_spec;

#[derive(clap::Args)]
pub struct PushCmd {
    policy: PathBuf,
    /// A robot id, or `all` (every robot alive).
    #[arg(long)]
    to: String,
    /// Deploy here first and prove it with simulated falls (or real ones on hardware).
    #[arg(long)]
    canary: Option<String>,
    /// Falls the canary must recover from.
    #[arg(long, default_value_t = 3)]
    falls: u32,
    /// Longest one recovery may take (s).
    #[arg(long, default_value_t = 15.0)]
    recover_timeout: f64,
    /// Lowest evaluation success rate (0..=1) a policy needs to be pushed.
    #[arg(long, default_value_t = trainer::deploy::push::DEFAULT_MIN_SUCCESS)]
    min_success: f64,
    /// `mujoco`: the policy must also reach --min-success in MuJoCo, judged before anything is sent.
    #[arg(long, value_enum, default_value_t = Engine::Rapier)]
    engine: Engine,
    /// Random drops the second engine judges (`--engine mujoco`).
    #[arg(long, default_value_t = 100, requires = "engine")]
    engine_episodes: usize,
    #[command(flatten)]
    net: agent::net_config::NetArgs,
    /// Operator name on the robots' leases.
    #[arg(long, default_value = "trainer")]
    operator: String,
    /// How long to look for robots (s).
    #[arg(long, default_value_t = 3.0)]
    discovery: f64,
    /// Reply timeout per request (s).
    #[arg(long, default_value_t = 5.0)]
    timeout: f64,
    #[arg(long, default_value_os_t = Robot::default_toml())]
    robot: PathBuf,
}

impl PushCmd {
    pub fn run(self) -> Result<()> {
        let a = self;
        use std::time::Duration;
        use trainer::deploy::push::{push, PushArgs, Targets};
        let secs = |what: &str, s: f64| {
            if s.is_finite() && s > 0.0 {
                Ok(Duration::from_secs_f64(s))
            } else {
                Err(anyhow::anyhow!(
                    "--{what} must be a positive number of seconds"
                ))
            }
        };
        let robot = Robot::load(&a.robot)?;
        let canary = match &a.canary {
            Some(id) => Some((
                agent::protocol::RobotId::new(id.clone()).context("--canary")?,
                agent::client::CanaryPlan {
                    falls: a.falls,
                    recover_timeout: secs("recover-timeout", a.recover_timeout)?,
                    ..agent::client::CanaryPlan::for_robot(&robot)
                },
            )),
            None => None,
        };
        let args = PushArgs {
            policy: a.policy,
            to: Targets::parse(&a.to).context("--to")?,
            canary,
            min_success: a.min_success,
            second_engine: (a.engine == Engine::Mujoco).then(|| {
                trainer::deploy::push::SecondEngine {
                    robot_toml: a.robot.clone(),
                    judge: trainer::ars::judge::JudgeConfig {
                        episodes: a.engine_episodes,
                        ..Default::default()
                    },
                }
            }),
            spec: robot_spec(&robot),
            net: a.net.client(),
            operator: a.operator,
            discovery: secs("discovery", a.discovery)?,
            timeout: secs("timeout", a.timeout)?,
        };
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .context("starting tokio")?;
        let report = rt.block_on(push(&args))?;
        let e = &report.evidence;
        eprintln!(
            "policy {} ({}), eval {:.1} % from {}{}",
            report.policy_id,
            report
                .signed_by
                .as_deref()
                .map_or("unsigned".to_string(), |k| format!("signed by {k}")),
            100.0 * e.success_rate,
            e.source,
            e.episodes
                .map_or(String::new(), |n| format!(" ({n} episodes)"))
        );
        if let Some(m) = &report.second_engine {
            eprintln!(
                "second engine: {:.1} % in {}",
                100.0 * m.success_rate,
                m.source
            );
        }
        for line in report.lines() {
            println!("{line}");
        }
        if !report.ok() {
            bail!("push failed on at least one robot");
        }
        Ok(())
    }
}
