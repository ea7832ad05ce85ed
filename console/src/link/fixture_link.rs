//! `FixtureLink`: the `FleetLink` of `console ui --fixture N`, the tests and the bench. It runs `FixtureFleet`
//! on the tokio clock at a chosen rate and answers requests as a robot would, after a short simulated delay.

use std::path::Path;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::sync::mpsc;
use tokio::time::Instant;

use agent::policy::RobotSpec;

use crate::link::fixture::{log_bytes, FixtureFleet};
use crate::link::log_pull::{self, ChunkSource};
use crate::link::messages::{
    DeployOutcome, DeployTargets, LogEntry, OperatorCommand, PullProgress, PulledLog, Reply, Update,
};
use crate::link::source::{FleetLink, LinkError};
use crate::policy_info::{default_spec, PolicySummary};

/// Updates buffered per subscriber; a subscriber that falls this far behind makes the animation wait.
const UPDATE_QUEUE: usize = 8192;

/// A fake fleet behind the `FleetLink` seam.
#[derive(Clone)]
pub struct FixtureLink {
    fleet: Arc<Mutex<FixtureFleet>>,
    start: Instant,
    rate_hz: f64,
    delay: Duration,
    spec: RobotSpec,
}

impl FixtureLink {
    /// `n` robots publishing at `rate_hz` (the agent's default is 50).
    pub fn new(n: usize, rate_hz: f64) -> FixtureLink {
        FixtureLink {
            fleet: Arc::new(Mutex::new(FixtureFleet::new(n))),
            start: Instant::now(),
            rate_hz: rate_hz.max(0.1),
            delay: Duration::from_millis(5),
            spec: default_spec(),
        }
    }

    /// Simulated round-trip per request.
    pub fn with_delay(mut self, delay: Duration) -> FixtureLink {
        self.delay = delay;
        self
    }

    fn lock(&self) -> MutexGuard<'_, FixtureFleet> {
        // A panic elsewhere while holding the lock leaves the fixture usable: its state is always consistent.
        self.fleet.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn targets(&self, targets: &DeployTargets) -> Vec<String> {
        match targets {
            DeployTargets::One(id) => vec![id.clone()],
            DeployTargets::All => self.lock().ids(),
        }
    }
}

struct FixtureLog {
    data: Vec<u8>,
}

impl ChunkSource for FixtureLog {
    async fn chunk(&self, offset: u64, len: u64) -> Result<Vec<u8>, LinkError> {
        let start = (offset as usize).min(self.data.len());
        let end = (start + len as usize).min(self.data.len());
        Ok(self.data[start..end].to_vec())
    }
}

impl FleetLink for FixtureLink {
    fn updates(&self) -> mpsc::Receiver<Update> {
        let (tx, rx) = mpsc::channel(UPDATE_QUEUE);
        let link = self.clone();
        tokio::spawn(async move {
            let ids = link.lock().ids();
            for robot in ids {
                if tx.send(Update::Appeared { robot }).await.is_err() {
                    return;
                }
            }
            let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / link.rate_hz));
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let mut batch = Vec::new();
            loop {
                tick.tick().await;
                let t = link.now();
                link.lock().tick(t, &mut batch);
                for u in batch.drain(..) {
                    if tx.send(u).await.is_err() {
                        return;
                    }
                }
            }
        });
        rx
    }

    async fn send(&self, robot: &str, command: OperatorCommand) -> Result<Reply, LinkError> {
        tokio::time::sleep(self.delay).await;
        let t = self.now();
        self.lock()
            .command(robot, &command, t)
            .ok_or_else(|| LinkError::UnknownRobot(robot.into()))
    }

    async fn logs_list(&self, robot: &str) -> Result<Vec<LogEntry>, LinkError> {
        tokio::time::sleep(self.delay).await;
        self.lock()
            .logs(robot)
            .ok_or_else(|| LinkError::UnknownRobot(robot.into()))
    }

    async fn logs_pull(
        &self,
        robot: &str,
        name: &str,
        dest_dir: &Path,
        progress: mpsc::Sender<PullProgress>,
    ) -> Result<PulledLog, LinkError> {
        let entries = self.logs_list(robot).await?;
        let entry = entries
            .into_iter()
            .find(|e| e.name == name)
            .ok_or_else(|| LinkError::NoSuchLog {
                robot: robot.into(),
                name: name.into(),
            })?;
        let source = FixtureLog {
            data: log_bytes(robot, name),
        };
        log_pull::pull(&source, robot, &entry, dest_dir, &progress).await
    }

    async fn deploy(
        &self,
        targets: DeployTargets,
        policy: &Path,
        canary: Option<&str>,
    ) -> Result<Vec<DeployOutcome>, LinkError> {
        let summary =
            PolicySummary::load(policy, &self.spec).map_err(|e| LinkError::BadPolicy {
                path: policy.to_path_buf(),
                reason: e.to_string(),
            })?;
        let mut order = self.targets(&targets);
        if let Some(c) = canary {
            order.retain(|id| id != c);
            order.insert(0, c.to_string());
        }
        let mut out = Vec::with_capacity(order.len());
        for (i, robot) in order.into_iter().enumerate() {
            tokio::time::sleep(self.delay).await;
            let reply = self
                .lock()
                .deploy(&robot, &summary.policy_id)
                .ok_or_else(|| LinkError::UnknownRobot(robot.clone()))?;
            let canary_failed = i == 0 && canary.is_some() && reply != Reply::Ack;
            out.push(DeployOutcome { robot, reply });
            if canary_failed {
                for robot in self.targets(&targets) {
                    if Some(robot.as_str()) != canary {
                        out.push(DeployOutcome {
                            robot,
                            reply: Reply::Refused("not sent: canary refused".into()),
                        });
                    }
                }
                break;
            }
        }
        Ok(out)
    }

    async fn rollback(&self, targets: DeployTargets) -> Result<Vec<DeployOutcome>, LinkError> {
        let mut out = Vec::new();
        for robot in self.targets(&targets) {
            tokio::time::sleep(self.delay).await;
            let reply = self
                .lock()
                .rollback(&robot)
                .ok_or_else(|| LinkError::UnknownRobot(robot.clone()))?;
            out.push(DeployOutcome { robot, reply });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn streams_liveliness_then_states() {
        let link = FixtureLink::new(3, 200.0);
        let mut rx = link.updates();
        let mut appeared = 0;
        let mut states = 0;
        while states < 6 {
            match rx.recv().await {
                Some(Update::Appeared { .. }) => appeared += 1,
                Some(Update::State(_)) => states += 1,
                Some(_) => {}
                None => break,
            }
        }
        assert_eq!((appeared, states), (3, 6));
    }

    #[tokio::test]
    async fn unknown_robot_is_an_error_not_a_reply() {
        let link = FixtureLink::new(1, 50.0).with_delay(Duration::ZERO);
        let r = link.send("ghost", OperatorCommand::Damp).await;
        assert!(matches!(r, Err(LinkError::UnknownRobot(_))));
    }

    #[tokio::test]
    async fn canary_refusal_stops_the_rollout() {
        let dir = std::env::temp_dir().join(format!("console-canary-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let path = dir.join("p.arsp");
        assert!(crate::policy_info::write_test_policy(&path, &default_spec(), "run-7").is_ok());
        let link = FixtureLink::new(3, 50.0).with_delay(Duration::ZERO);
        assert!(matches!(
            link.send("r02", OperatorCommand::Estop).await,
            Ok(Reply::Ack)
        ));
        let out = link.deploy(DeployTargets::All, &path, Some("r02")).await;
        let out = out.unwrap_or_default();
        assert_eq!(out.len(), 3);
        assert_eq!(out[0].robot, "r02");
        assert!(out.iter().all(|o| o.reply != Reply::Ack), "{out:?}");
        let ok = link
            .deploy(DeployTargets::All, &path, Some("r01"))
            .await
            .unwrap_or_default();
        assert_eq!(
            ok.iter().filter(|o| o.reply == Reply::Ack).count(),
            2,
            "r02 is still e-stopped: {ok:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
