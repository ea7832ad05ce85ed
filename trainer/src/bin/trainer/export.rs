//! `trainer export`: the policy file of a run's checkpoint.

use anyhow::Result;
use sim::Robot;
use std::path::PathBuf;
use trainer::ars::train::export;

#[derive(clap::Args)]
pub struct ExportCmd {
    /// The run directory (holding `checkpoint/`).
    run: PathBuf,
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, default_value_os_t = Robot::default_toml())]
    robot: PathBuf,
}

impl ExportCmd {
    pub fn run(self) -> Result<()> {
        let Self { run, out, robot } = self;

        let robot = Robot::load(&robot)?;
        let out = out.unwrap_or_else(|| run.join("policy.arspol"));
        export(&run, &out, &robot, None)?;
        println!("wrote {}", out.display());
        Ok(())
    }
}
