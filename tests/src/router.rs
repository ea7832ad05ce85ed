//! The router of the through-a-router tests: the `ars-router` binary (a router-mode Zenoh session of our own, see
//! `src/bin/ars_router.rs`), which can be killed and started again on the same endpoint.

use std::process::Command;
use std::time::Duration;

use crate::bins::binaries;
use crate::ports::free_endpoint;
use crate::process::Proc;
use crate::HarnessError;

/// How long a router may take to listen.
const UP_WITHIN: Duration = Duration::from_secs(30);

pub struct Router {
    /// Its loopback endpoint.
    pub endpoint: String,
    /// Every endpoint it listens on (the loopback one first).
    pub endpoints: Vec<String>,
    proc: Option<Proc>,
}

impl Router {
    /// A router on a free loopback port.
    pub fn start() -> Result<Router, HarnessError> {
        Router::start_on(vec![free_endpoint()?])
    }

    /// A router listening on each of `endpoints` (the first is [`Router::endpoint`]).
    pub fn start_on(endpoints: Vec<String>) -> Result<Router, HarnessError> {
        let endpoint = endpoints
            .first()
            .cloned()
            .ok_or_else(|| HarnessError::Build("a router needs an endpoint".into()))?;
        let mut r = Router {
            endpoint,
            endpoints,
            proc: None,
        };
        r.restart()?;
        Ok(r)
    }

    /// Starts the router (again) on its endpoint; retries a few times while the port is still being released.
    pub fn restart(&mut self) -> Result<(), HarnessError> {
        let bins = binaries()?;
        let mut last = None;
        for _ in 0..5 {
            let mut cmd = Command::new(&bins.router);
            for ep in &self.endpoints {
                cmd.args(["--listen", ep]);
            }
            let mut p = Proc::spawn("ars-router", cmd)?;
            match p.wait_for_output("ars-router: up", UP_WITHIN) {
                Ok(()) => {
                    self.proc = Some(p);
                    return Ok(());
                }
                Err(e) => last = Some(e),
            }
            std::thread::sleep(Duration::from_millis(300));
        }
        Err(last.unwrap_or_else(|| HarnessError::Build("router never started".into())))
    }

    /// `kill -9` the router.
    pub fn kill9(&mut self) -> Result<(), HarnessError> {
        if let Some(mut p) = self.proc.take() {
            p.kill9()?;
        }
        Ok(())
    }

    pub fn pid(&self) -> Option<u32> {
        self.proc.as_ref().map(Proc::pid)
    }

    /// The router's captured output (for failure messages).
    pub fn output(&self) -> String {
        self.proc.as_ref().map(Proc::output).unwrap_or_default()
    }
}
