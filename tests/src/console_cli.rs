//! Running `console` subcommands against a fleet: exit code, stdout and stderr of each run, `--json` output parsed, and
//! a poll for "the fleet looks like this" (each `console fleet` is a fresh process, so discovery is part of every run).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::process::Proc;
use crate::HarnessError;

/// Wall-clock limit of one console run beyond its own `--timeout`.
const SLACK: Duration = Duration::from_secs(30);

/// A console invocation prefix: the binary, the network arguments, operator and reply timeout.
#[derive(Clone, Debug)]
pub struct Console {
    bin: PathBuf,
    net_args: Vec<String>,
    pub operator: String,
    /// `--timeout` (s): how long the console waits for a robot's reply or discovery.
    pub timeout_s: f64,
}

/// One finished run.
#[derive(Clone, Debug)]
pub struct Run {
    pub args: Vec<String>,
    /// The exit code (-1 if killed by a signal).
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    /// Panics with the whole run if the exit code is not `code`.
    #[track_caller]
    pub fn expect_code(&self, code: i32) -> &Run {
        assert_eq!(
            self.code,
            code,
            "console {:?}\n{}",
            self.args,
            self.describe()
        );
        self
    }

    /// stdout parsed as JSON.
    pub fn json(&self) -> Result<Value, HarnessError> {
        serde_json::from_str(&self.stdout).map_err(|e| HarnessError::Parse {
            what: format!("console {:?} stdout", self.args),
            message: format!("{e}\n{}", self.describe()),
        })
    }

    pub fn describe(&self) -> String {
        format!(
            "exit {}\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.code, self.stdout, self.stderr
        )
    }
}

impl Console {
    pub fn new(bin: &Path, net_args: Vec<String>) -> Console {
        Console {
            bin: bin.to_path_buf(),
            net_args,
            operator: "console".into(),
            timeout_s: 5.0,
        }
    }

    fn command(&self, args: &[&str]) -> Command {
        let mut cmd = Command::new(&self.bin);
        cmd.args(&self.net_args)
            .args(["--operator", &self.operator])
            .args(["--timeout", &self.timeout_s.to_string()])
            .args(args);
        cmd
    }

    /// Starts a subcommand in the background (e.g. `watch`).
    pub fn spawn(&self, args: &[&str]) -> Result<Proc, HarnessError> {
        Proc::spawn(&format!("console {}", args.join(" ")), self.command(args))
    }

    /// Runs a subcommand to completion.
    pub fn run(&self, args: &[&str]) -> Result<Run, HarnessError> {
        let mut p = self.spawn(args)?;
        let status = p.wait(Duration::from_secs_f64(self.timeout_s * 4.0) + SLACK)?;
        Ok(Run {
            args: args.iter().map(|s| s.to_string()).collect(),
            code: status.code().unwrap_or(-1),
            stdout: p.stdout_text(),
            stderr: p.stderr_text(),
        })
    }

    /// `console fleet --json`, once.
    pub fn fleet(&self) -> Result<Vec<Value>, HarnessError> {
        let run = self.run(&["fleet", "--json"])?;
        if run.code != 0 {
            return Err(HarnessError::Exited {
                what: "console fleet --json".into(),
                status: run.code.to_string(),
                output: run.describe(),
            });
        }
        match run.json()? {
            Value::Array(rows) => Ok(rows),
            other => Err(HarnessError::Parse {
                what: "console fleet --json".into(),
                message: format!("not an array: {other}"),
            }),
        }
    }

    /// Runs `console fleet --json` until `ok(rows)` holds; returns those rows, or the last ones in the error.
    pub fn fleet_until(
        &self,
        what: &str,
        within: Duration,
        ok: impl Fn(&[Value]) -> bool,
    ) -> Result<Vec<Value>, HarnessError> {
        let end = Instant::now() + within;
        loop {
            let last = match self.fleet() {
                Ok(rows) if ok(&rows) => return Ok(rows),
                Ok(rows) => format!("{rows:#?}"),
                Err(e) => e.to_string(),
            };
            if Instant::now() >= end {
                return Err(HarnessError::Timeout {
                    what: "console fleet".into(),
                    until: format!("show {what}"),
                    within,
                    output: last,
                });
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

/// The ids of the online rows of a `console fleet --json` answer, sorted.
pub fn online_ids(rows: &[Value]) -> Vec<String> {
    let mut ids: Vec<String> = rows
        .iter()
        .filter(|r| r["online"] == Value::Bool(true))
        .filter_map(|r| r["id"].as_str().map(str::to_string))
        .collect();
    ids.sort();
    ids
}

/// The row of robot `id`.
pub fn row<'a>(rows: &'a [Value], id: &str) -> Option<&'a Value> {
    rows.iter().find(|r| r["id"] == id)
}
