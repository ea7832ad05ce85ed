//! Conversions between the agent's wire messages and the console's seam types: state and event publications
//! into `StateSample`/`RobotEvent`, operator commands into wire commands, client errors into link errors.
//! Pure functions, so the mapping is tested without a network.

use std::time::Duration;

use agent::client::ClientError;
use agent::link::{EventKind, Mode as WireMode};
use agent::protocol::{EventMsg, RefusalCode, StateMsg, WireCommand};

use crate::link::messages::{
    Disturbance, LoopStats, Mode, OperatorCommand, RobotEvent, StateSample, NUM_JOINTS,
};
use crate::link::source::LinkError;

/// What the state message does not carry and the link knows from elsewhere.
#[derive(Clone, Debug, PartialEq)]
pub struct StateExtras {
    pub tau_limit: [f32; NUM_JOINTS],
    pub simulated: bool,
    pub lease_holder: Option<String>,
    pub latency: Option<Duration>,
}

pub fn mode(m: WireMode) -> Mode {
    match m {
        WireMode::Damp => Mode::Damp,
        WireMode::Stand => Mode::Stand,
        WireMode::Recover => Mode::Recover,
        WireMode::Estop => Mode::Estop,
    }
}

/// Roll and pitch (rad) of a `[w, x, y, z]` quaternion, ZYX convention.
pub fn roll_pitch(q: [f32; 4]) -> (f32, f32) {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    (roll, pitch)
}

pub fn state(msg: &StateMsg, extras: &StateExtras) -> StateSample {
    let s = &msg.state;
    let (roll, pitch) = roll_pitch(s.base_quat);
    StateSample {
        robot: msg.robot.clone(),
        mode: mode(s.mode),
        policy_id: msg.policy_id.clone(),
        base_height: s.height,
        roll,
        pitch,
        projected_gravity: s.gravity,
        q: s.q,
        tau: s.tau,
        tau_limit: extras.tau_limit,
        loop_stats: LoopStats {
            p50_us: s.loop_stats.period_p50_us,
            p99_us: s.loop_stats.period_p99_us,
            max_us: s.loop_stats.period_max_us,
            missed: s.loop_stats.missed_deadlines,
        },
        lease_holder: extras.lease_holder.clone(),
        simulated: extras.simulated,
        latency: extras.latency,
    }
}

/// The one-line text the detail view lists for an event.
pub fn event_text(kind: &EventKind) -> String {
    match kind {
        EventKind::ModeChanged { from, to, cause } => format!("mode {from} → {to} ({cause})"),
        EventKind::FallDetected => "fall detected".into(),
        EventKind::Recovered { duration_s } => format!("recovered in {duration_s:.2} s"),
        EventKind::PolicySwapped { from, to } => format!("policy {from} → {to}"),
        EventKind::PolicyRolledBack { from, to } => format!("policy rolled back {from} → {to}"),
        EventKind::NonFiniteAction => "non-finite policy action; damping".into(),
        EventKind::LeaseTakenOver { from, to } => format!("lease taken over: {from} → {to}"),
        EventKind::PolicyRejected { policy_id, reason } => {
            format!("policy {policy_id} rejected: {reason}")
        }
        EventKind::RecorderStopped { reason } => format!("recorder stopped: {reason}"),
        EventKind::LogRecovered {
            name,
            messages,
            lost_bytes,
        } => format!("log {name} recovered: {messages} messages kept, {lost_bytes} bytes lost"),
        EventKind::Error { message } => format!("error: {message}"),
    }
}

pub fn event(msg: &EventMsg) -> RobotEvent {
    RobotEvent {
        robot: msg.robot.clone(),
        text: event_text(&msg.event),
    }
}

/// The wire command for an operator command. The console's kick is an impulse (N·s), which the agent calls
/// `impulse` (its `kick` is a force in N); drops keep the joints as they are.
pub fn command(c: &OperatorCommand) -> WireCommand {
    match c {
        OperatorCommand::Recover => WireCommand::Recover,
        OperatorCommand::Damp => WireCommand::Damp,
        OperatorCommand::Stand => WireCommand::Stand,
        OperatorCommand::Estop => WireCommand::Estop,
        OperatorCommand::Rearm => WireCommand::Rearm,
        OperatorCommand::Disturb(d) => WireCommand::Disturb {
            disturbance: match *d {
                Disturbance::Kick {
                    impulse,
                    point,
                    duration,
                } => sim::Disturbance::Impulse {
                    impulse,
                    point,
                    duration,
                },
                Disturbance::Push { delta_v } => sim::Disturbance::Push { delta_v },
                Disturbance::Flip { height } => sim::Disturbance::Flip { height },
                Disturbance::Drop { height, rpy } => sim::Disturbance::Drop {
                    height,
                    rpy,
                    q: None,
                },
            },
        },
    }
}

/// A client error that is not a refusal, as the seam's error.
/// A deploy's refusal as the operator reads it: the wire code first (`signature_required: this robot only runs …`),
/// so scripts and people can tell a missing signature from a bad one or from a held lease.
pub fn refusal(code: RefusalCode, reason: &str) -> String {
    let name = serde_json::to_value(code)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{code:?}"));
    format!("{name}: {reason}")
}

pub fn link_error(robot: &str, e: ClientError) -> LinkError {
    match e {
        ClientError::NoReply { timeout, .. } => LinkError::Timeout {
            robot: robot.into(),
            timeout_ms: timeout.as_millis() as u64,
        },
        ClientError::Refused { reason, .. } => LinkError::Refused {
            robot: robot.into(),
            reason,
        },
        ClientError::Net(e) => LinkError::Network(e.to_string()),
        ClientError::Zenoh(e) => LinkError::Network(e),
        other => LinkError::Protocol {
            robot: robot.into(),
            message: other.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agent::link::Snapshot;
    use agent::protocol::{NetCounters, RefusalCode, VERSION};

    #[test]
    fn a_refusal_leads_with_its_wire_code() {
        assert_eq!(
            refusal(RefusalCode::SignatureRequired, "sign it"),
            "signature_required: sign it"
        );
    }

    #[test]
    fn quaternion_gives_roll_and_pitch() {
        let (r, p) = roll_pitch([1.0, 0.0, 0.0, 0.0]);
        assert!(r.abs() < 1e-6 && p.abs() < 1e-6);
        // 90° about x.
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let (r, p) = roll_pitch([h, h, 0.0, 0.0]);
        assert!((r - std::f32::consts::FRAC_PI_2).abs() < 1e-5, "{r}");
        assert!(p.abs() < 1e-5);
        // 30° about y.
        let a = 30f32.to_radians() / 2.0;
        let (r, p) = roll_pitch([a.cos(), 0.0, a.sin(), 0.0]);
        assert!(
            r.abs() < 1e-5 && (p - 30f32.to_radians()).abs() < 1e-5,
            "{r} {p}"
        );
    }

    #[test]
    fn state_message_maps_onto_a_sample() {
        let mut snap = Snapshot {
            mode: WireMode::Estop,
            height: 0.42,
            ..Snapshot::default()
        };
        snap.tau[3] = 12.5;
        snap.loop_stats.missed_deadlines = 4;
        let msg = StateMsg {
            v: VERSION,
            robot: "r7".into(),
            seq: 1,
            policy_id: "ars".into(),
            state: snap,
            net: NetCounters::default(),
        };
        let extras = StateExtras {
            tau_limit: [89.8; NUM_JOINTS],
            simulated: true,
            lease_holder: Some("ann".into()),
            latency: Some(Duration::from_millis(2)),
        };
        let s = state(&msg, &extras);
        assert_eq!(s.robot, "r7");
        assert_eq!(s.mode, Mode::Estop);
        assert_eq!(s.policy_id, "ars");
        assert_eq!(s.base_height, 0.42);
        assert_eq!(s.tau[3], 12.5);
        assert_eq!(s.tau_limit[0], 89.8);
        assert_eq!(s.loop_stats.missed, 4);
        assert_eq!(s.lease_holder.as_deref(), Some("ann"));
        assert_eq!(s.projected_gravity, [0.0, 0.0, -1.0]);
    }

    #[test]
    fn kick_becomes_an_impulse_and_drop_keeps_joints() {
        let kick = OperatorCommand::Disturb(Disturbance::Kick {
            impulse: [0.0, 80.0, 0.0],
            point: [0.0, 0.0, 0.05],
            duration: 0.1,
        });
        assert_eq!(
            command(&kick),
            WireCommand::Disturb {
                disturbance: sim::Disturbance::Impulse {
                    impulse: [0.0, 80.0, 0.0],
                    point: [0.0, 0.0, 0.05],
                    duration: 0.1
                }
            }
        );
        let drop = OperatorCommand::Disturb(Disturbance::Drop {
            height: 0.5,
            rpy: [0.1, 0.0, 0.0],
        });
        assert!(matches!(
            command(&drop),
            WireCommand::Disturb {
                disturbance: sim::Disturbance::Drop { q: None, .. }
            }
        ));
        assert_eq!(command(&OperatorCommand::Rearm), WireCommand::Rearm);
        assert!(command(&OperatorCommand::Estop).lease_free());
    }

    #[test]
    fn client_errors_map_to_link_errors() {
        let t = link_error(
            "r1",
            ClientError::NoReply {
                key: "k".into(),
                timeout: Duration::from_millis(300),
            },
        );
        assert!(matches!(
            t,
            LinkError::Timeout {
                timeout_ms: 300,
                ..
            }
        ));
        let r = link_error(
            "r1",
            ClientError::Refused {
                code: RefusalCode::Io,
                reason: "no log dir".into(),
            },
        );
        assert!(matches!(r, LinkError::Refused { ref reason, .. } if reason == "no log dir"));
        assert!(matches!(
            link_error("r1", ClientError::Decode("x".into())),
            LinkError::Protocol { .. }
        ));
    }

    #[test]
    fn events_read_as_text() {
        let text = event_text(&EventKind::ModeChanged {
            from: WireMode::Damp,
            to: WireMode::Recover,
            cause: "command".into(),
        });
        assert_eq!(text, "mode damp → recover (command)");
        assert_eq!(
            event_text(&EventKind::Recovered { duration_s: 1.5 }),
            "recovered in 1.50 s"
        );
    }
}
