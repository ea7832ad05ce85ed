//! A child process of a test: stdout and stderr go to files (no pipe to fill up, and the text is there to print when a
//! test fails), and it is killed when the handle drops — also while a failing test unwinds. On Linux the child also gets
//! `PR_SET_PDEATHSIG = SIGKILL`, so a test process that is itself killed leaves no agents behind; the signal follows the
//! *thread* that spawned the child, so spawn from the test's own thread (not a short-lived pool thread).

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use crate::HarnessError;

/// How much of each stream a failure report shows.
const TAIL_BYTES: u64 = 6 * 1024;

/// A running (or finished) child with captured output.
pub struct Proc {
    name: String,
    child: Child,
    status: Option<ExitStatus>,
    stdout: PathBuf,
    stderr: PathBuf,
    _capture: tempfile::TempDir,
}

impl Proc {
    /// Spawns `cmd` (its stdin closed, its output captured) under the label `name`.
    pub fn spawn(name: &str, mut cmd: Command) -> Result<Proc, HarnessError> {
        let capture = tempfile::Builder::new().prefix("ars-proc-").tempdir()?;
        let stdout = capture.path().join("stdout");
        let stderr = capture.path().join("stderr");
        cmd.stdin(Stdio::null())
            .stdout(File::create(&stdout)?)
            .stderr(File::create(&stderr)?);
        // SAFETY: prctl is async-signal-safe and touches no memory of the parent.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                Ok(())
            });
        }
        let child = cmd.spawn().map_err(|source| HarnessError::Spawn {
            what: name.to_string(),
            source,
        })?;
        Ok(Proc {
            name: name.to_string(),
            child,
            status: None,
            stdout,
            stderr,
            _capture: capture,
        })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The exit status if it has exited.
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            self.status = self.child.try_wait().ok().flatten();
        }
        self.status
    }

    pub fn stdout_text(&self) -> String {
        std::fs::read_to_string(&self.stdout).unwrap_or_default()
    }

    pub fn stderr_text(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// The last few KiB of both streams, labelled, for failure messages.
    pub fn output(&self) -> String {
        format!(
            "--- {} stdout (tail) ---\n{}\n--- {} stderr (tail) ---\n{}",
            self.name,
            tail(&self.stdout),
            self.name,
            tail(&self.stderr)
        )
    }

    /// Waits until stdout or stderr contains `needle`; fails if the child exits first or `within` passes.
    pub fn wait_for_output(&mut self, needle: &str, within: Duration) -> Result<(), HarnessError> {
        let end = Instant::now() + within;
        loop {
            if self.stdout_text().contains(needle) || self.stderr_text().contains(needle) {
                return Ok(());
            }
            if let Some(status) = self.try_status() {
                return Err(HarnessError::Exited {
                    what: self.name.clone(),
                    status: status.to_string(),
                    output: self.output(),
                });
            }
            if Instant::now() >= end {
                return Err(HarnessError::Timeout {
                    what: self.name.clone(),
                    until: format!("print {needle:?}"),
                    within,
                    output: self.output(),
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for the child to exit by itself.
    pub fn wait(&mut self, within: Duration) -> Result<ExitStatus, HarnessError> {
        let end = Instant::now() + within;
        loop {
            if let Some(s) = self.try_status() {
                return Ok(s);
            }
            if Instant::now() >= end {
                return Err(HarnessError::Timeout {
                    what: self.name.clone(),
                    until: "exit".into(),
                    within,
                    output: self.output(),
                });
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// `kill -9`: no chance to clean up.
    pub fn kill9(&mut self) -> Result<ExitStatus, HarnessError> {
        if let Some(s) = self.try_status() {
            return Ok(s);
        }
        self.child.kill()?;
        let s = self.child.wait()?;
        self.status = Some(s);
        Ok(s)
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.try_status().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn tail(path: &Path) -> String {
    let Ok(mut f) = File::open(path) else {
        return String::new();
    };
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    let _ = f.seek(SeekFrom::Start(len.saturating_sub(TAIL_BYTES)));
    let mut buf = Vec::new();
    let _ = f.read_to_end(&mut buf);
    String::from_utf8_lossy(&buf).into_owned()
}
