//! A policy rollout to several robots, optionally behind a canary: the canary gets the policy first and must pass
//! [`Client::canary_trial`]; if it fails it is rolled back and nobody else gets the policy. Each robot's outcome is
//! reported on its own (one unreachable robot is that robot's outcome, not the rollout's).

use std::fmt;
use std::time::Duration;

use super::canary::{CanaryError, CanaryPlan, CanaryReport};
use super::{Client, ClientError};
use crate::policy::PolicySignature;
use crate::protocol::{RefusalCode, RobotId};

/// What to roll out, where, and how.
#[derive(Clone, Debug)]
pub struct Rollout<'a> {
    pub policy_id: &'a str,
    pub bytes: &'a [u8],
    /// Sent with every upload when present (robots with trusted keys require one).
    pub signature: Option<&'a PolicySignature>,
    /// Every robot the policy goes to (the canary may be among them or not; it goes first either way).
    pub targets: Vec<RobotId>,
    pub canary: Option<(RobotId, CanaryPlan)>,
    /// The lease taken on each robot for the deploy (and renewed through the canary trial).
    pub lease_ttl: Duration,
}

/// How it went for one robot.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Runs the new policy; `canary` is the trial it passed, for the canary robot.
    Deployed {
        previous: String,
        canary: Option<CanaryReport>,
    },
    /// Got the policy as the canary, failed the trial, and runs `restored` again.
    RolledBack { reason: String, restored: String },
    /// Failed the trial and the rollback failed too: the robot may still run the new policy.
    RollbackFailed { reason: String, rollback: String },
    /// The robot (or its lease holder) said no; it runs what it ran.
    Refused { code: RefusalCode, reason: String },
    /// No answer (gone, or the network is down).
    Unreachable { reason: String },
    /// Not tried, because the canary failed.
    NotSent { reason: String },
    /// Anything else (a protocol error): the robot's state is not known.
    Failed { reason: String },
}

impl Outcome {
    /// True when the robot runs the new policy.
    pub fn ok(&self) -> bool {
        matches!(self, Outcome::Deployed { .. })
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Deployed {
                previous,
                canary: None,
            } => write!(f, "deployed (was {previous})"),
            Outcome::Deployed {
                previous,
                canary: Some(r),
            } => write!(f, "deployed (was {previous}); canary passed: {}", r.summary()),
            Outcome::RolledBack { reason, restored } => {
                write!(f, "rolled back to {restored}: canary failed: {reason}")
            }
            Outcome::RollbackFailed { reason, rollback } => write!(
                f,
                "ROLLBACK FAILED (may still run the new policy): canary failed: {reason}; rollback: {rollback}"
            ),
            Outcome::Refused { code, reason } => write!(f, "refused ({code:?}): {reason}"),
            Outcome::Unreachable { reason } => write!(f, "unreachable: {reason}"),
            Outcome::NotSent { reason } => write!(f, "not sent: {reason}"),
            Outcome::Failed { reason } => write!(f, "failed: {reason}"),
        }
    }
}

/// A robot and its outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotOutcome {
    pub robot: RobotId,
    pub outcome: Outcome,
}

fn outcome_of(e: ClientError) -> Outcome {
    match e {
        ClientError::Refused { code, reason } => Outcome::Refused { code, reason },
        e @ (ClientError::NoReply { .. } | ClientError::Zenoh(_) | ClientError::Net(_)) => {
            Outcome::Unreachable {
                reason: e.to_string(),
            }
        }
        other => Outcome::Failed {
            reason: other.to_string(),
        },
    }
}

impl Client {
    /// Rolls `r` out: canary first (deploy, trial, rollback on failure), then the other targets in order.
    pub async fn rollout(&self, r: &Rollout<'_>) -> Vec<RobotOutcome> {
        let mut order: Vec<RobotId> = Vec::with_capacity(r.targets.len() + 1);
        if let Some((c, _)) = &r.canary {
            order.push(c.clone());
        }
        for t in &r.targets {
            if !order.contains(t) {
                order.push(t.clone());
            }
        }
        let mut out = Vec::with_capacity(order.len());
        let mut stop: Option<String> = None;
        for (i, robot) in order.into_iter().enumerate() {
            let outcome = match &stop {
                Some(why) => Outcome::NotSent {
                    reason: why.clone(),
                },
                None => {
                    let plan = r.canary.as_ref().filter(|_| i == 0).map(|(_, p)| p);
                    let o = self.deploy_one(&robot, r, plan).await;
                    if plan.is_some() && !o.ok() {
                        stop = Some(format!("canary {robot} did not pass"));
                    }
                    o
                }
            };
            out.push(RobotOutcome { robot, outcome });
        }
        out
    }

    async fn deploy_one(
        &self,
        robot: &RobotId,
        r: &Rollout<'_>,
        plan: Option<&CanaryPlan>,
    ) -> Outcome {
        if let Err(e) = self.acquire_lease(robot, r.lease_ttl).await {
            return outcome_of(e);
        }
        let outcome = self
            .deploy_locked(robot, r, plan)
            .await
            .unwrap_or_else(outcome_of);
        // Best effort: an expired or taken lease needs no release.
        let _ = self.release_lease(robot).await;
        outcome
    }

    /// The upload and (for the canary) the trial, with the lease held; a request that fails before the policy is
    /// staged is the error, which [`outcome_of`] maps.
    async fn deploy_locked(
        &self,
        robot: &RobotId,
        r: &Rollout<'_>,
        plan: Option<&CanaryPlan>,
    ) -> Result<Outcome, ClientError> {
        // Subscribed before the deploy so that no recovery event of the trial is missed.
        let mut events = match plan {
            Some(_) => Some(self.subscribe_events(robot).await?),
            None => None,
        };
        let staged = self
            .deploy_signed_policy(robot, r.policy_id, r.bytes, r.signature, |_, _| {})
            .await?;
        let canary = match (plan, events.as_mut()) {
            (Some(plan), Some(events)) => {
                match self.canary_trial(robot, events, plan, r.lease_ttl).await {
                    Ok(report) => Some(report),
                    Err(e) => return Ok(self.roll_back(robot, e).await),
                }
            }
            _ => None,
        };
        Ok(Outcome::Deployed {
            previous: staged.previous,
            canary,
        })
    }

    async fn roll_back(&self, robot: &RobotId, failure: CanaryError) -> Outcome {
        let reason = failure.to_string();
        // The trial may have lost the lease (that can be why it failed); take it back to undo the deploy.
        if self.lease(robot).is_none() {
            let _ = self.acquire_lease(robot, Duration::from_secs(10)).await;
        }
        match self.rollback_policy(robot).await {
            Ok((restored, _)) => Outcome::RolledBack { reason, restored },
            Err(e) => Outcome::RollbackFailed {
                reason,
                rollback: e.to_string(),
            },
        }
    }
}
