//! The scriptable subcommands, run against any `FleetLink`. Output goes to the writers given (stdout/stderr in
//! the binary, buffers in tests); the result is an `Exit` code from `exit_code`.

use agent::policy::RobotSpec;
use std::collections::BTreeMap;
use std::io::Write;
use std::sync::Arc;
use std::time::Duration;

use tokio::sync::mpsc;
use tokio::time::Instant;

use crate::cli::{Command, FleetAction, LogsAction, Verb};
use crate::disturb_form::validate;
use crate::exit_code::Exit;
use crate::fleet::{Fleet, Sort};
use crate::fleet_init;
use crate::link::messages::{DeployOutcome, Disturbance, OperatorCommand, Reply, Update};
use crate::link::source::{FleetLink, LinkError};
use crate::policy_info::PolicySummary;
use crate::runtime::parse_targets;

/// How long `fleet` listens at most before printing what it has.
const FLEET_LISTEN: Duration = Duration::from_millis(1000);

/// Runs one scriptable subcommand (`ui` is the binary's business and answers `Usage` here).
pub async fn run<L: FleetLink>(
    cmd: &Command,
    link: Arc<L>,
    spec: &RobotSpec,
    timeout: Duration,
    out: &mut impl Write,
    err: &mut impl Write,
) -> Exit {
    let result = match cmd {
        Command::Ui(_) => Err((Exit::Usage, "ui is not a scriptable command".to_string())),
        Command::Demo(_) => Err((
            Exit::Usage,
            "demo runs its own fleet; it is not a scriptable command".to_string(),
        )),
        Command::Fleet { json, action: None } => {
            fleet(&*link, timeout.min(FLEET_LISTEN), *json, out).await
        }
        Command::Fleet {
            action: Some(action),
            ..
        } => return fleet_files(action, out, err),
        Command::Cmd { robot, verb } => {
            let command = match verb {
                Verb::Recover => OperatorCommand::Recover,
                Verb::Damp => OperatorCommand::Damp,
                Verb::Stand => OperatorCommand::Stand,
                Verb::Estop => OperatorCommand::Estop,
                Verb::Rearm => OperatorCommand::Rearm,
            };
            send(&*link, robot, command, timeout, out).await
        }
        Command::Kick {
            robot,
            dir,
            impulse,
            point,
            duration,
        } => {
            let d = dir.to_radians();
            let kick = Disturbance::Kick {
                impulse: [impulse * d.cos(), impulse * d.sin(), 0.0],
                point: *point,
                duration: *duration,
            };
            disturb(&*link, robot, kick, timeout, out).await
        }
        Command::Push { robot, dv } => {
            disturb(
                &*link,
                robot,
                Disturbance::Push { delta_v: *dv },
                timeout,
                out,
            )
            .await
        }
        Command::Flip { robot, height } => {
            disturb(
                &*link,
                robot,
                Disturbance::Flip { height: *height },
                timeout,
                out,
            )
            .await
        }
        Command::Drop { robot, height, rpy } => {
            let d = Disturbance::Drop {
                height: *height,
                rpy: rpy.map(f32::to_radians),
            };
            disturb(&*link, robot, d, timeout, out).await
        }
        Command::Logs { action } => logs(&*link, action, timeout, out, err).await,
        Command::Deploy {
            target,
            policy,
            canary,
        } => match PolicySummary::load(policy, spec) {
            Err(e) => Err((Exit::BadData, format!("{}: {e}", policy.display()))),
            Ok(s) => {
                let _ = writeln!(
                    err,
                    "deploying {} ({}, obs {} → act {}, {})",
                    s.policy_id,
                    s.kind,
                    s.obs_dim,
                    s.act_dim,
                    s.signing()
                );
                let r = link
                    .deploy(parse_targets(target), policy, canary.as_deref())
                    .await;
                outcomes(r, out)
            }
        },
        Command::Rollback { target } => outcomes(link.rollback(parse_targets(target)).await, out),
        Command::Watch { robot, count } => watch(&*link, robot, *count, timeout, out).await,
    };
    match result {
        Ok(()) => Exit::Ok,
        Err((exit, msg)) => {
            let _ = writeln!(err, "console: {msg}");
            exit
        }
    }
}

type Run = Result<(), (Exit, String)>;

/// `console fleet init|add`: makes or completes a secured fleet's files (`fleet_init`; no network), and says which
/// files it made or changed.
pub fn fleet_files(action: &FleetAction, out: &mut impl Write, err: &mut impl Write) -> Exit {
    let report = match action {
        FleetAction::Init(a) => fleet_init::init(&fleet_init::InitOptions {
            dir: a.dir.clone(),
            robots: a.robots.clone(),
            operators: a.operators.clone(),
            trainer: a.trainer.clone(),
            router_hosts: a.router_hosts.clone(),
            cert_days: a.days,
        }),
        FleetAction::Add(a) => fleet_init::add(&fleet_init::AddOptions {
            dir: a.dir.clone(),
            robots: a.robots.clone(),
            operators: a.operators.clone(),
        }),
    };
    let r = match report {
        Ok(r) => r,
        Err(e) => {
            let _ = writeln!(err, "console fleet: {e}");
            return e.exit();
        }
    };
    for change in [fleet_init::Change::Created, fleet_init::Change::Updated] {
        for file in r.with(change) {
            let _ = writeln!(out, "{change} {}", r.dir.join(file).display());
        }
    }
    let kept = r.with(fleet_init::Change::Kept).count();
    if kept > 0 {
        let _ = writeln!(out, "kept {kept} files as they were");
    }
    for note in &r.notes {
        let _ = writeln!(err, "note: {note}");
    }
    let m = &r.manifest;
    let or_none = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let _ = writeln!(
        out,
        "fleet {}: robots {}; operators {}; trainer {}; router {} ({})",
        r.dir.display(),
        or_none(&m.robots),
        or_none(&m.operators),
        m.trainer,
        m.router_hosts.join(", "),
        fleet_init::ROUTER_CONFIG,
    );
    Exit::Ok
}

fn link_err(e: LinkError) -> (Exit, String) {
    (Exit::of(&e), e.to_string())
}

fn timed_out(robot: &str, timeout: Duration) -> (Exit, String) {
    link_err(LinkError::Timeout {
        robot: robot.into(),
        timeout_ms: timeout.as_millis() as u64,
    })
}

async fn send<L: FleetLink>(
    link: &L,
    robot: &str,
    cmd: OperatorCommand,
    timeout: Duration,
    out: &mut impl Write,
) -> Run {
    let label = cmd.label();
    match tokio::time::timeout(timeout, link.send(robot, cmd)).await {
        Err(_) => Err(timed_out(robot, timeout)),
        Ok(Err(e)) => Err(link_err(e)),
        Ok(Ok(Reply::Ack)) => {
            let _ = writeln!(out, "{label} → {robot}: ack");
            Ok(())
        }
        Ok(Ok(Reply::Refused(why))) => {
            Err((Exit::Refused, format!("{label} → {robot}: refused: {why}")))
        }
    }
}

async fn disturb<L: FleetLink>(
    link: &L,
    robot: &str,
    d: Disturbance,
    timeout: Duration,
    out: &mut impl Write,
) -> Run {
    validate(&d).map_err(|e| (Exit::Usage, e.0))?;
    send(link, robot, OperatorCommand::Disturb(d), timeout, out).await
}

async fn fleet<L: FleetLink>(link: &L, listen: Duration, json: bool, out: &mut impl Write) -> Run {
    let mut rx = link.updates();
    let start = Instant::now();
    let mut fleet = Fleet::new();
    // Until every announced robot has sent a state twice (one full round), or the listen time is up.
    let mut samples: BTreeMap<String, u32> = BTreeMap::new();
    while let Ok(Some(u)) = tokio::time::timeout_at(start + listen, rx.recv()).await {
        match &u {
            Update::Appeared { robot } => {
                samples.entry(robot.clone()).or_insert(0);
            }
            Update::State(s) => *samples.entry(s.robot.clone()).or_insert(0) += 1,
            _ => {}
        }
        fleet.apply(&u, start.elapsed());
        if !samples.is_empty() && samples.values().all(|&n| n >= 2) {
            break;
        }
    }
    let now = start.elapsed();
    let rows = fleet.rows("", Sort::default());
    if json {
        let list: Vec<serde_json::Value> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "id": r.id, "mode": r.mode, "policy_id": r.policy_id, "base_height": r.base_height,
                    "upright": r.upright, "online": r.online, "lease_holder": r.lease_holder,
                    "simulated": r.simulated, "latency_ms": r.latency.map(|l| l.as_secs_f64() * 1e3),
                    "age_s": r.age(now).as_secs_f64(),
                })
            })
            .collect();
        let text =
            serde_json::to_string_pretty(&list).map_err(|e| (Exit::Internal, e.to_string()))?;
        let _ = writeln!(out, "{text}");
    } else {
        let _ = writeln!(
            out,
            "{:<8} {:<8} {:<16} {:>7} {:<8} {:<10}",
            "robot", "mode", "policy", "height", "upright", "lease"
        );
        for r in rows {
            let _ = writeln!(
                out,
                "{:<8} {:<8} {:<16} {:>6.2}m {:<8} {:<10}",
                r.id,
                r.mode_label(),
                r.policy_id,
                r.base_height,
                if r.upright { "yes" } else { "no" },
                r.lease_holder.as_deref().unwrap_or("-")
            );
        }
    }
    Ok(())
}

async fn logs<L: FleetLink>(
    link: &L,
    action: &LogsAction,
    timeout: Duration,
    out: &mut impl Write,
    err: &mut impl Write,
) -> Run {
    match action {
        LogsAction::List { robot, json } => {
            let list = tokio::time::timeout(timeout, link.logs_list(robot))
                .await
                .map_err(|_| timed_out(robot, timeout))?
                .map_err(link_err)?;
            if *json {
                let text = serde_json::to_string_pretty(&list)
                    .map_err(|e| (Exit::Internal, e.to_string()))?;
                let _ = writeln!(out, "{text}");
            } else {
                for e in list {
                    let _ = writeln!(out, "{}\t{}\t{}", e.name, e.bytes, e.sha256);
                }
            }
            Ok(())
        }
        LogsAction::Pull { robot, name, dest } => {
            let (tx, mut rx) = mpsc::channel(64);
            let pull = link.logs_pull(robot, name, dest, tx);
            tokio::pin!(pull);
            let mut last_tenth = None;
            let mut report = |p: crate::link::messages::PullProgress| {
                let tenth = (p.done * 10).checked_div(p.total).unwrap_or(10);
                if last_tenth != Some(tenth) {
                    let _ = writeln!(
                        err,
                        "{name}: {}%  ({}/{} bytes)",
                        tenth * 10,
                        p.done,
                        p.total
                    );
                    last_tenth = Some(tenth);
                }
            };
            let result = loop {
                tokio::select! {
                    r = &mut pull => break r,
                    Some(p) = rx.recv() => report(p),
                }
            };
            // Progress sent in the pull's last poll is still queued.
            while let Ok(p) = rx.try_recv() {
                report(p);
            }
            let pulled = result.map_err(link_err)?;
            if pulled.resumed_from > 0 {
                let _ = writeln!(err, "resumed at byte {}", pulled.resumed_from);
            }
            let _ = writeln!(
                out,
                "{}\tsha256 {} verified",
                pulled.path.display(),
                pulled.sha256
            );
            Ok(())
        }
    }
}

fn outcomes(result: Result<Vec<DeployOutcome>, LinkError>, out: &mut impl Write) -> Run {
    let list = result.map_err(link_err)?;
    let mut refused = 0;
    for o in &list {
        match &o.reply {
            Reply::Ack => {
                let _ = writeln!(out, "{}\tack", o.robot);
            }
            Reply::Refused(why) => {
                refused += 1;
                let _ = writeln!(out, "{}\trefused: {why}", o.robot);
            }
        }
    }
    if refused > 0 {
        return Err((
            Exit::Refused,
            format!("{refused} of {} robots refused", list.len()),
        ));
    }
    Ok(())
}

async fn watch<L: FleetLink>(
    link: &L,
    robot: &str,
    count: Option<u64>,
    timeout: Duration,
    out: &mut impl Write,
) -> Run {
    let mut rx = link.updates();
    let mut seen = 0u64;
    // A robot that stays silent for the timeout is unreachable, however busy the rest of the fleet is.
    let mut deadline = Instant::now() + timeout;
    loop {
        let u = match tokio::time::timeout_at(deadline, rx.recv()).await {
            Ok(Some(u)) => u,
            Ok(None) => return Err(link_err(LinkError::Closed)),
            Err(_) => return Err(timed_out(robot, timeout)),
        };
        match u {
            Update::State(s) if s.robot == robot => {
                seen += 1;
                deadline = Instant::now() + timeout;
                let _ = writeln!(
                    out,
                    "{} mode={} h={:.3} roll={:+.2} pitch={:+.2} policy={} missed={}",
                    s.robot,
                    s.mode,
                    s.base_height,
                    s.roll,
                    s.pitch,
                    s.policy_id,
                    s.loop_stats.missed
                );
                if count.is_some_and(|c| seen >= c) {
                    return Ok(());
                }
            }
            Update::Event(e) if e.robot == robot => {
                let _ = writeln!(out, "{} event: {}", e.robot, e.text);
            }
            Update::Gone { robot: r } if r == robot => {
                return Err((Exit::Unreachable, format!("{robot} left the network")));
            }
            _ => {}
        }
    }
}
