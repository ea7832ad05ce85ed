//! Running `trainer push` (the `ars-trainer` binary) against a fleet: the exit code, the per-robot lines it prints
//! (`r1: deployed (was p0)`), and its stderr, as a [`Run`].

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use crate::console_cli::Run;
use crate::process::Proc;
use crate::HarnessError;

/// Wall-clock limit of one push beyond its own discovery, timeouts and canary trial.
const SLACK: Duration = Duration::from_secs(60);

/// A `trainer push` invocation prefix: the binary, the network arguments (the console's), operator and timeouts.
#[derive(Clone, Debug)]
pub struct Trainer {
    bin: PathBuf,
    net_args: Vec<String>,
    pub operator: String,
    /// `--discovery` (s): how long it looks for robots.
    pub discovery_s: f64,
    /// `--timeout` (s): reply timeout per request.
    pub timeout_s: f64,
    /// `--recover-timeout` (s): how long the canary has to get up after each fall.
    pub recover_timeout_s: f64,
}

/// A canary for [`Trainer::push`]: the robot, and the simulated falls it must recover from.
#[derive(Clone, Copy, Debug)]
pub struct Canary<'a> {
    pub robot: &'a str,
    pub falls: u32,
}

impl Trainer {
    pub fn new(bin: &Path, net_args: Vec<String>) -> Trainer {
        Trainer {
            bin: bin.to_path_buf(),
            net_args,
            operator: "trainer".into(),
            discovery_s: 3.0,
            timeout_s: 5.0,
            recover_timeout_s: 15.0,
        }
    }

    /// `trainer push <policy> --to <to> [--canary <id> --falls K]`, run to completion.
    pub fn push(
        &self,
        policy: &Path,
        to: &str,
        canary: Option<Canary<'_>>,
    ) -> Result<Run, HarnessError> {
        let mut args: Vec<String> = vec![
            "push".into(),
            policy.display().to_string(),
            "--to".into(),
            to.into(),
        ];
        if let Some(c) = canary {
            args.extend([
                "--canary".into(),
                c.robot.into(),
                "--falls".into(),
                c.falls.to_string(),
            ]);
        }
        let mut cmd = Command::new(&self.bin);
        cmd.args(&args)
            .args(&self.net_args)
            .args(["--operator", &self.operator])
            .args(["--discovery", &self.discovery_s.to_string()])
            .args(["--timeout", &self.timeout_s.to_string()])
            .args(["--recover-timeout", &self.recover_timeout_s.to_string()]);
        let falls = canary.map_or(0, |c| c.falls);
        let limit = self.discovery_s
            + self.timeout_s * 8.0
            + f64::from(falls) * (self.recover_timeout_s + self.timeout_s * 2.0);
        let mut p = Proc::spawn(&format!("trainer {}", args.join(" ")), cmd)?;
        let status = p.wait(Duration::from_secs_f64(limit) + SLACK)?;
        Ok(Run {
            args,
            code: status.code().unwrap_or(-1),
            stdout: p.stdout_text(),
            stderr: p.stderr_text(),
        })
    }
}

/// Writes `eval.json` beside `policy` as `trainer eval --json` does (only the fields the push gate reads), after the
/// policy file, so the gate takes it as current.
pub fn write_eval_report(
    policy: &Path,
    success_rate: f64,
    episodes: u64,
) -> Result<PathBuf, HarnessError> {
    let dir = policy.parent().unwrap_or(Path::new("."));
    let path = dir.join("eval.json");
    let report =
        serde_json::json!({"success_rate": success_rate, "config": {"episodes": episodes}});
    std::fs::write(&path, report.to_string())?;
    Ok(path)
}
