//! `trainer keygen` and `trainer sign`: an operator's ed25519 key pair and detached policy signatures.

use anyhow::Result;
use sim::Robot;
use std::path::PathBuf;
use trainer::ars::policy_io::robot_spec;

#[derive(clap::Args)]
pub struct KeygenCmd {
    /// Path prefix, e.g. keys/ops.
    #[arg(long)]
    out: PathBuf,
}

impl KeygenCmd {
    pub fn run(self) -> Result<()> {
        let Self { out } = self;

        let pair = trainer::deploy::signing::keygen(&out)?;
        println!(
            "key {}: secret {} (mode 0600; keep it out of git), public {}",
            pair.key_id,
            pair.secret.display(),
            pair.public.display()
        );
        Ok(())
    }
}

#[derive(clap::Args)]
pub struct SignCmd {
    policy: PathBuf,
    /// The secret key (from `trainer keygen`).
    #[arg(long)]
    key: PathBuf,
    #[arg(long, default_value_os_t = Robot::default_toml())]
    robot: PathBuf,
}

impl SignCmd {
    pub fn run(self) -> Result<()> {
        let Self { policy, key, robot } = self;

        let robot = Robot::load(&robot)?;
        let (sig, key_id) = trainer::deploy::signing::sign(&policy, &key, &robot_spec(&robot))?;
        println!("wrote {} (key {key_id})", sig.display());
        Ok(())
    }
}
