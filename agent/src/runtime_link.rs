//! The real runtime as the node's [`RobotLink`]: maps the control thread's `Copy` types (policy slots, static
//! reasons) onto the wire-independent ones the node publishes (policy ids, strings).

use std::time::Duration;

use crate::link::{self, Applied, Command, Event, EventKind, Refusal, RobotLink, Snapshot};
use crate::policy::PolicyFile;
use crate::runtime::{self as rt, RuntimeHandle};

fn applied(a: rt::Applied) -> Applied {
    Applied {
        tick: a.tick,
        mode: a.mode,
    }
}

fn refusal(r: rt::Refusal) -> Refusal {
    Refusal::new(r.to_string())
}

fn cause(c: rt::ModeCause) -> &'static str {
    match c {
        rt::ModeCause::Command => "command",
        rt::ModeCause::AutoRecover => "auto_recover",
        rt::ModeCause::NonFiniteAction => "non_finite_action",
        rt::ModeCause::LimitExceeded => "limit_exceeded",
        rt::ModeCause::Fault => "fault",
    }
}

impl RuntimeHandle {
    fn slot_name(&self, slot: u32) -> String {
        self.policy_id_of(slot).unwrap_or_else(|| {
            if slot == 0 {
                "none".into()
            } else {
                format!("slot {slot}")
            }
        })
    }

    fn wire_event(&self, e: rt::Event, dt: f64) -> Event {
        let (tick, kind) = match e {
            rt::Event::ModeChanged {
                tick,
                from,
                to,
                cause: c,
            } => (
                tick,
                EventKind::ModeChanged {
                    from,
                    to,
                    cause: cause(c).into(),
                },
            ),
            rt::Event::FallDetected { tick } => (tick, EventKind::FallDetected),
            rt::Event::Recovered { tick, duration_s } => {
                (tick, EventKind::Recovered { duration_s })
            }
            rt::Event::PolicySwapped {
                tick,
                from_slot,
                to_slot,
                rollback,
            } => {
                let (from, to) = (self.slot_name(from_slot), self.slot_name(to_slot));
                let kind = if rollback {
                    EventKind::PolicyRolledBack { from, to }
                } else {
                    EventKind::PolicySwapped { from, to }
                };
                (tick, kind)
            }
            rt::Event::NonFiniteAction { tick } => (tick, EventKind::NonFiniteAction),
            rt::Event::LimitExceeded {
                tick,
                joint,
                limit,
                value,
            } => (
                tick,
                EventKind::Error {
                    message: format!(
                        "joint {joint} over its {limit:?} limit ({value:.3}); damping"
                    ),
                },
            ),
            rt::Event::Fault { tick, reason } => (
                tick,
                EventKind::Error {
                    message: format!("backend fault: {reason}; e-stop"),
                },
            ),
        };
        Event {
            time: tick as f64 * dt,
            tick,
            kind,
        }
    }
}

impl RobotLink for RuntimeHandle {
    fn command(&self, cmd: Command, timeout: Duration) -> Result<Applied, Refusal> {
        RuntimeHandle::command(self, cmd, timeout)
            .map(applied)
            .map_err(refusal)
    }

    fn snapshot(&self) -> Snapshot {
        let s = RuntimeHandle::snapshot(self);
        let st = &s.state;
        Snapshot {
            time: s.time,
            tick: s.tick,
            mode: s.mode,
            // The wire names the slot modulo 256; the policy id travels beside it.
            policy_slot: (s.policy_slot % 256) as u8,
            base_pos: st.base_pos,
            base_quat: st.base_quat,
            height: st.height,
            gravity: st.projected_gravity,
            q: st.q,
            qd: st.qd,
            tau: st.tau,
            contacts: st.foot_contact,
            loop_stats: link::LoopStats {
                period_p50_us: s.stats.p50_us,
                period_p99_us: s.stats.p99_us,
                period_max_us: s.stats.max_us,
                missed_deadlines: s.stats.missed_deadlines,
            },
            q_des: s.q_des,
            lin_vel: st.lin_vel,
            ang_vel: st.ang_vel,
        }
    }

    fn drain_events(&self, out: &mut Vec<Event>) {
        let mut raw = Vec::new();
        RuntimeHandle::drain_events(self, &mut raw);
        let dt = 1.0 / self.pd_rate_hz();
        out.extend(raw.into_iter().map(|e| self.wire_event(e, dt)));
    }

    fn stage_policy(
        &self,
        id: String,
        policy: PolicyFile,
        timeout: Duration,
    ) -> Result<Applied, Refusal> {
        RuntimeHandle::stage_policy(self, id, policy, timeout)
            .map(applied)
            .map_err(refusal)
    }

    fn rollback_policy(&self, timeout: Duration) -> Result<Applied, Refusal> {
        RuntimeHandle::rollback_policy(self, timeout)
            .map(applied)
            .map_err(refusal)
    }

    fn policy_id(&self) -> String {
        RuntimeHandle::policy_id(self)
    }
}
