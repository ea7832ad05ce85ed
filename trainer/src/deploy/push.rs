//! `trainer push`: send a policy to robots over Zenoh, gated by its evaluation and (optionally) a canary.
//!
//! The gate: a policy goes nowhere without an evaluation at or above `--min-success`. The evidence is, in order:
//! 1. the policy file's own metadata `eval_success` (bound to the bytes, and covered by their signature);
//! 2. `eval.json` beside the policy (what `trainer eval --json eval.json` writes: `success_rate`);
//! 3. `summary.json` beside the policy (what `trainer train` writes into the run directory: `eval.success_rate`).
//!
//! A report file older than the policy file is stale (it cannot be about these bytes) and is not used.
//!
//! With a [`SecondEngine`] (`--engine mujoco`) the policy must also reach `--min-success` in MuJoCo, judged there and
//! then by [`crate::ars::judge`]: evidence from a second physics engine that the skill is not an artefact of the first.
//!
//! Then the rollout of [`agent::client::Client::rollout`]: the canary first (deploy, K falls it must recover from,
//! rollback on failure), then everyone else. A `<policy>.sig` beside the policy is sent along when present (robots with
//! trusted keys refuse a policy without one).

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use agent::client::{CanaryPlan, Client, ClientError, Outcome, RobotOutcome, Rollout};
use agent::net_config::NetConfig;
use agent::policy::signature::signature_path;
use agent::policy::{PolicyError, PolicyFile, PolicySignature, RobotSpec, SignatureError};
use agent::protocol::{KeyError, RobotId};

pub use crate::ars::judge::SecondEngine;
use crate::ars::judge::{judge, JudgeError};

/// The default `--min-success`.
pub const DEFAULT_MIN_SUCCESS: f64 = 0.5;

#[derive(Debug, thiserror::Error)]
pub enum PushError {
    #[error("{path}: {source}")]
    Policy {
        path: PathBuf,
        source: Box<PolicyError>,
    },
    #[error("no evaluation for {policy}: the file has no eval_success and there is no current eval.json or summary.json beside it{stale}; run `trainer eval --policy {policy} --json {eval_json}` first")]
    NoEval {
        policy: PathBuf,
        eval_json: PathBuf,
        stale: String,
    },
    #[error("{source_name} says the policy succeeds in {rate:.1} % of evaluation episodes, below the required {min:.1} % (--min-success)")]
    BelowThreshold {
        source_name: String,
        rate: f64,
        min: f64,
    },
    #[error("{path}: {message}")]
    BadReport { path: PathBuf, message: String },
    #[error("--min-success {0} is outside 0..=1")]
    BadThreshold(f64),
    #[error("signature: {0}")]
    Signature(#[from] SignatureError),
    #[error("robot id: {0}")]
    Target(#[from] KeyError),
    #[error("no robots found within {0:?}")]
    NoRobots(Duration),
    #[error("{0}")]
    Client(#[from] ClientError),
    #[error("second engine: {0}")]
    Judge(#[from] JudgeError),
}

/// Where the evaluation that let the policy through came from.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalEvidence {
    /// `policy metadata`, or the report file's path.
    pub source: String,
    pub success_rate: f64,
    pub episodes: Option<u64>,
}

/// `--to`: one robot or every robot alive.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Targets {
    One(RobotId),
    All,
}

impl Targets {
    pub fn parse(s: &str) -> Result<Targets, KeyError> {
        if s == "all" {
            Ok(Targets::All)
        } else {
            RobotId::new(s).map(Targets::One)
        }
    }
}

/// Everything `trainer push` needs.
#[derive(Clone, Debug)]
pub struct PushArgs {
    pub policy: PathBuf,
    pub to: Targets,
    /// The canary and what it must survive.
    pub canary: Option<(RobotId, CanaryPlan)>,
    pub min_success: f64,
    /// Also require `min_success` in a second physics engine.
    pub second_engine: Option<SecondEngine>,
    pub spec: RobotSpec,
    pub net: NetConfig,
    pub operator: String,
    /// How long to look for robots (liveliness) before deciding who is there.
    pub discovery: Duration,
    /// Per-request reply timeout.
    pub timeout: Duration,
}

/// What a push did.
#[derive(Clone, Debug)]
pub struct PushReport {
    pub policy_id: String,
    pub evidence: EvalEvidence,
    /// The second engine's verdict, when the gate asked for one.
    pub second_engine: Option<EvalEvidence>,
    pub signed_by: Option<String>,
    pub outcomes: Vec<RobotOutcome>,
}

impl PushReport {
    /// True when every robot runs the new policy.
    pub fn ok(&self) -> bool {
        !self.outcomes.is_empty() && self.outcomes.iter().all(|o| o.outcome.ok())
    }

    /// One line per robot: `r1: deployed (was p0)`.
    pub fn lines(&self) -> Vec<String> {
        self.outcomes
            .iter()
            .map(|o| format!("{}: {}", o.robot, o.outcome))
            .collect()
    }
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The success rate of a report file at `pointer` (a JSON pointer), if the file is there and not older than the policy.
fn report(
    path: &Path,
    rate_at: &str,
    episodes_at: &str,
    policy_time: Option<SystemTime>,
    stale: &mut Vec<String>,
) -> Result<Option<EvalEvidence>, PushError> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(None);
    };
    if let (Some(r), Some(p)) = (modified(path), policy_time) {
        if r < p {
            stale.push(path.display().to_string());
            return Ok(None);
        }
    }
    let bad = |message: String| PushError::BadReport {
        path: path.to_path_buf(),
        message,
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let rate = v
        .pointer(rate_at)
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| bad(format!("no number at {rate_at}")))?;
    Ok(Some(EvalEvidence {
        source: path.display().to_string(),
        success_rate: rate,
        episodes: v.pointer(episodes_at).and_then(serde_json::Value::as_u64),
    }))
}

/// The evaluation gate (see the module docs for where the evidence comes from).
pub fn check_eval(
    path: &Path,
    file: &PolicyFile,
    min_success: f64,
) -> Result<EvalEvidence, PushError> {
    if !(0.0..=1.0).contains(&min_success) {
        return Err(PushError::BadThreshold(min_success));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut stale = Vec::new();
    let evidence = match file.training().eval_success {
        Some(rate) => Some(EvalEvidence {
            source: "policy metadata".into(),
            success_rate: rate,
            episodes: None,
        }),
        None => {
            let t = modified(path);
            match report(
                &dir.join("eval.json"),
                "/success_rate",
                "/config/episodes",
                t,
                &mut stale,
            )? {
                Some(e) => Some(e),
                None => report(
                    &dir.join("summary.json"),
                    "/eval/success_rate",
                    "/eval/config/episodes",
                    t,
                    &mut stale,
                )?,
            }
        }
    };
    let Some(e) = evidence else {
        return Err(PushError::NoEval {
            policy: path.to_path_buf(),
            eval_json: dir.join("eval.json"),
            stale: if stale.is_empty() {
                String::new()
            } else {
                format!(" ({} older than the policy)", stale.join(", "))
            },
        });
    };
    if !e.success_rate.is_finite() || e.success_rate < min_success {
        return Err(PushError::BelowThreshold {
            source_name: e.source,
            rate: 100.0 * e.success_rate,
            min: 100.0 * min_success,
        });
    }
    Ok(e)
}

/// The second engine's gate: the policy judged in MuJoCo now, at or above `min_success`.
pub fn check_second_engine(
    path: &Path,
    engine: &SecondEngine,
    min_success: f64,
) -> Result<EvalEvidence, PushError> {
    if !(0.0..=1.0).contains(&min_success) {
        return Err(PushError::BadThreshold(min_success));
    }
    let report = judge(&engine.robot_toml, path, &engine.judge)?;
    let e = EvalEvidence {
        source: format!("MuJoCo {} ({} drops)", report.version, report.episodes),
        success_rate: report.success_rate,
        episodes: Some(report.episodes as u64),
    };
    if e.success_rate.is_nan() || e.success_rate < min_success {
        return Err(PushError::BelowThreshold {
            source_name: e.source,
            rate: 100.0 * e.success_rate,
            min: 100.0 * min_success,
        });
    }
    Ok(e)
}

/// The id robots will report: the training run name, else the file stem (as the console does).
pub fn policy_id(path: &Path, file: &PolicyFile) -> String {
    file.training().run_name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map_or_else(|| "policy".into(), |s| s.to_string_lossy().into_owned())
    })
}

/// Gate, connect, roll out, report. Only errors before any robot is touched are `Err`; per-robot failures are in
/// the report's outcomes.
pub async fn push(args: &PushArgs) -> Result<PushReport, PushError> {
    let bad = |source: PolicyError| PushError::Policy {
        path: args.policy.clone(),
        source: Box::new(source),
    };
    let bytes = std::fs::read(&args.policy).map_err(|source| {
        bad(PolicyError::Io {
            action: "read",
            path: args.policy.clone(),
            source,
        })
    })?;
    let file = PolicyFile::from_bytes(&bytes, &args.spec).map_err(bad)?;
    let evidence = check_eval(&args.policy, &file, args.min_success)?;
    let second_engine = match args.second_engine.clone() {
        // Seconds of simulation in another process: off the runtime's worker threads.
        Some(engine) => {
            let (path, min) = (args.policy.clone(), args.min_success);
            let judged =
                tokio::task::spawn_blocking(move || check_second_engine(&path, &engine, min))
                    .await
                    .map_err(|e| JudgeError::Failed {
                        status: "the judge's thread panicked".into(),
                        stderr: e.to_string(),
                    })?;
            Some(judged?)
        }
        None => None,
    };
    let sig_path = signature_path(&args.policy);
    let signature = if sig_path.exists() {
        Some(PolicySignature::load(&sig_path)?)
    } else {
        None
    };
    let policy_id = policy_id(&args.policy, &file);
    let mut client = Client::connect(&args.net, &args.operator).await?;
    client.timeout = args.timeout;
    let wanted: Vec<RobotId> = match &args.to {
        Targets::One(id) => std::iter::once(id)
            .chain(args.canary.as_ref().map(|c| &c.0))
            .cloned()
            .collect(),
        Targets::All => Vec::new(),
    };
    let alive = client.discover_robots(args.discovery, &wanted).await?;
    let targets = match &args.to {
        Targets::One(id) => vec![id.clone()],
        Targets::All if alive.is_empty() => return Err(PushError::NoRobots(args.discovery)),
        Targets::All => alive.clone(),
    };
    // A named robot that is not alive is reported without waiting for request timeouts.
    let (present, absent): (Vec<RobotId>, Vec<RobotId>) =
        targets.into_iter().partition(|t| alive.contains(t));
    let canary = args.canary.clone().filter(|(c, _)| alive.contains(c));
    let mut outcomes = Vec::new();
    if let Some((c, _)) = args.canary.as_ref().filter(|_| canary.is_none()) {
        outcomes.push(RobotOutcome {
            robot: c.clone(),
            outcome: Outcome::Unreachable {
                reason: "not alive (no liveliness token)".into(),
            },
        });
        for robot in present.into_iter().filter(|r| r != c) {
            outcomes.push(RobotOutcome {
                robot,
                outcome: Outcome::NotSent {
                    reason: format!("canary {c} is unreachable"),
                },
            });
        }
    } else {
        let rollout = Rollout {
            policy_id: &policy_id,
            bytes: &bytes,
            signature: signature.as_ref(),
            targets: present,
            canary,
            lease_ttl: Duration::from_secs(60),
        };
        outcomes.extend(client.rollout(&rollout).await);
    }
    let canary_id = args.canary.as_ref().map(|c| &c.0);
    let absent = absent.into_iter().filter(|r| Some(r) != canary_id);
    outcomes.extend(absent.map(|robot| RobotOutcome {
        robot,
        outcome: Outcome::Unreachable {
            reason: "not alive (no liveliness token)".into(),
        },
    }));
    // Closing is tidy-up; the outcomes are what matter.
    let _ = client.close().await;
    Ok(PushReport {
        policy_id,
        evidence,
        second_engine,
        signed_by: signature.map(|s| s.key_id),
        outcomes,
    })
}
