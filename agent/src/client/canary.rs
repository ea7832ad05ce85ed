//! The canary trial: before a policy goes to the fleet, the robot running it must recover from K falls. On a
//! simulated backend each fall is made on purpose (a `drop` disturbance, then `recover`) and must end in a
//! `recovered` event within the timeout; a hardware backend refuses the drop, and the trial then waits for K real
//! recoveries instead (each within the timeout), saying so.

use std::time::Duration;

use tokio::time::Instant;

use super::{Client, ClientError, Subscription};
use crate::link::EventKind;
use crate::protocol::{EventMsg, RefusalCode, RobotId, WireCommand};

/// What the canary must survive.
#[derive(Clone, Debug, PartialEq)]
pub struct CanaryPlan {
    /// Falls to recover from (at least 1).
    pub falls: u32,
    /// Longest one recovery may take: from the drop (sim), or from the start / previous recovery (hardware).
    pub recover_timeout: Duration,
    /// The simulated fall.
    pub drop: sim::Disturbance,
    /// Pause after each recovery before the next drop.
    pub settle: Duration,
}

impl CanaryPlan {
    /// Three drops onto the back (rolled 180°) from the robot's standing height (0.63 m for the 60 kg robot),
    /// 15 s each.
    pub fn for_robot(robot: &sim::Robot) -> CanaryPlan {
        CanaryPlan {
            falls: 3,
            recover_timeout: Duration::from_secs(15),
            drop: sim::Disturbance::Drop {
                height: robot.standing_height(),
                rpy: [std::f32::consts::PI, 0.0, 0.0],
                q: None,
            },
            settle: Duration::from_millis(500),
        }
    }
}

/// How the falls were made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FallSource {
    /// Drops sent to a simulated robot.
    Simulated,
    /// A hardware robot: real falls, watched.
    Watched,
}

/// A passed trial.
#[derive(Clone, Debug, PartialEq)]
pub struct CanaryReport {
    pub source: FallSource,
    /// Each recovery's duration as the robot measured it (s).
    pub recoveries: Vec<f32>,
}

impl CanaryReport {
    /// E.g. "3/3 simulated falls recovered, mean 2.4 s, max 3.1 s".
    pub fn summary(&self) -> String {
        let n = self.recoveries.len();
        let mean = self.recoveries.iter().sum::<f32>() / n.max(1) as f32;
        let max = self.recoveries.iter().copied().fold(0.0, f32::max);
        let kind = match self.source {
            FallSource::Simulated => "simulated",
            FallSource::Watched => "real",
        };
        format!("{n}/{n} {kind} falls recovered, mean {mean:.1} s, max {max:.1} s")
    }
}

/// Why a trial failed.
#[derive(Debug, thiserror::Error)]
pub enum CanaryError {
    #[error("{0}")]
    Client(#[from] ClientError),
    #[error("the plan needs at least one fall")]
    NoFalls,
    #[error("simulated fall {fall} of {falls}: no recovery within {timeout:?}")]
    NotRecovered {
        fall: u32,
        falls: u32,
        timeout: Duration,
    },
    #[error("hardware robot (drops are refused): watched for real falls, recovery {fall} of {falls} did not come within {timeout:?}; rerun when the robot can be knocked over, or use a simulated canary")]
    NoRealRecovery {
        fall: u32,
        falls: u32,
        timeout: Duration,
    },
    #[error("the robot's event stream ended")]
    EventsEnded,
}

/// True for the refusal a hardware backend gives a sim-only command (the runtime's and the fake's wording).
pub fn is_hardware_refusal(e: &ClientError) -> bool {
    matches!(e, ClientError::Refused { code: RefusalCode::Runtime, reason }
        if reason.contains("non-simulated") || reason.contains("sim-only"))
}

/// The next `recovered` event's duration before `deadline`; `Ok(None)` at the deadline.
async fn next_recovery(
    events: &mut Subscription<EventMsg>,
    deadline: Instant,
) -> Result<Option<f32>, CanaryError> {
    loop {
        match tokio::time::timeout_at(deadline, events.next()).await {
            Err(_) => return Ok(None),
            Ok(None) => return Err(CanaryError::EventsEnded),
            // Another version's event: not ours to judge.
            Ok(Some(Err(_))) => continue,
            Ok(Some(Ok(msg))) => {
                if let EventKind::Recovered { duration_s } = msg.event {
                    return Ok(Some(duration_s));
                }
            }
        }
    }
}

impl Client {
    /// Runs the trial on `robot`, which already runs the policy under test and whose lease this client holds.
    /// `events` must be subscribed to the robot's events before the call (so no recovery is missed). Renews the
    /// lease before each fall, so a trial may outlast one lease period.
    pub async fn canary_trial(
        &self,
        robot: &RobotId,
        events: &mut Subscription<EventMsg>,
        plan: &CanaryPlan,
        lease_ttl: Duration,
    ) -> Result<CanaryReport, CanaryError> {
        if plan.falls == 0 {
            return Err(CanaryError::NoFalls);
        }
        let mut recoveries = Vec::with_capacity(plan.falls as usize);
        for fall in 1..=plan.falls {
            self.renew_lease(robot, lease_ttl).await?;
            let drop = WireCommand::Disturb {
                disturbance: plan.drop.clone(),
            };
            match self.command_ok(robot, drop).await {
                Ok(_) => {}
                Err(e) if is_hardware_refusal(&e) && fall == 1 => {
                    return self.watch_real(robot, events, plan, lease_ttl).await;
                }
                Err(e) => return Err(e.into()),
            }
            self.command_ok(robot, WireCommand::Recover).await?;
            let deadline = Instant::now() + plan.recover_timeout;
            match next_recovery(events, deadline).await? {
                Some(d) => recoveries.push(d),
                None => {
                    return Err(CanaryError::NotRecovered {
                        fall,
                        falls: plan.falls,
                        timeout: plan.recover_timeout,
                    })
                }
            }
            tokio::time::sleep(plan.settle).await;
        }
        Ok(CanaryReport {
            source: FallSource::Simulated,
            recoveries,
        })
    }

    /// A hardware canary: K real recoveries, each within the timeout of the last; the lease is renewed while waiting.
    async fn watch_real(
        &self,
        robot: &RobotId,
        events: &mut Subscription<EventMsg>,
        plan: &CanaryPlan,
        lease_ttl: Duration,
    ) -> Result<CanaryReport, CanaryError> {
        let mut recoveries = Vec::with_capacity(plan.falls as usize);
        let slice = lease_ttl / 2;
        for fall in 1..=plan.falls {
            let deadline = Instant::now() + plan.recover_timeout;
            loop {
                let until = deadline.min(Instant::now() + slice);
                if let Some(d) = next_recovery(events, until).await? {
                    recoveries.push(d);
                    break;
                }
                if Instant::now() >= deadline {
                    return Err(CanaryError::NoRealRecovery {
                        fall,
                        falls: plan.falls,
                        timeout: plan.recover_timeout,
                    });
                }
                self.renew_lease(robot, lease_ttl).await?;
            }
        }
        Ok(CanaryReport {
            source: FallSource::Watched,
            recoveries,
        })
    }
}
