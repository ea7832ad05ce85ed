//! `trainer report`: a finished pipeline evaluated, Table 4 beside the paper's, in one or two engines.

use crate::Engine;
use anyhow::{bail, Result};
use sim::Robot;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(clap::Args)]
pub struct ReportCmd {
    /// The pipeline's output directory.
    run: PathBuf,
    /// Default: RUN/report.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Random drops per policy and seed.
    #[arg(long, default_value_t = 200)]
    episodes: usize,
    /// `mujoco`: also judge every policy in MuJoCo (success and σ in both engines).
    #[arg(long, value_enum, default_value_t = Engine::Rapier)]
    engine: Engine,
    #[arg(long, default_value_os_t = Robot::default_toml())]
    robot: PathBuf,
}

impl ReportCmd {
    pub fn run(self) -> Result<()> {
        let Self {
            run,
            out,
            episodes,
            engine,
            robot: robot_toml,
        } = self;

        if episodes == 0 {
            bail!("--episodes must be at least 1");
        }
        let robot = Arc::new(Robot::load(&robot_toml)?);
        let dest = out.unwrap_or_else(|| run.join("report"));
        let second = (engine == Engine::Mujoco).then(|| trainer::ars::judge::SecondEngine {
            robot_toml,
            judge: Default::default(),
        });
        let report = trainer::ars::report::report(&run, &dest, robot, episodes, second.as_ref())?;
        print!("{}", trainer::ars::report::markdown(&report));
        println!("\nwrote {}", dest.join("report.md").display());
        Ok(())
    }
}
