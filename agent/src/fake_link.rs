//! A [`RobotLink`] without a robot: mode logic (with the latched e-stop), two policy slots and events, advancing a tick
//! counter on the wall clock. For node and client tests, and for the binary's `--fake-runtime` mode until the real
//! runtime is wired in.

use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::link::{Applied, Command, Event, EventKind, Mode, Refusal, RobotLink, Snapshot};
use crate::policy::PolicyFile;

/// Tick rate the fake pretends to run at.
const TICK_HZ: f64 = 400.0;

struct State {
    mode: Mode,
    slot: u8,
    policy: [String; 2],
    has_previous: bool,
    events: Vec<Event>,
    commands: Vec<Command>,
}

/// A fake runtime. `hardware` makes it refuse disturbances as a hardware backend would.
pub struct FakeLink {
    start: Instant,
    hardware: bool,
    state: Mutex<State>,
}

impl FakeLink {
    /// A sim-like fake running `policy_id` in `damp`.
    pub fn new(policy_id: impl Into<String>) -> FakeLink {
        FakeLink {
            start: Instant::now(),
            hardware: false,
            state: Mutex::new(State {
                mode: Mode::Damp,
                slot: 0,
                policy: [policy_id.into(), String::new()],
                has_previous: false,
                events: Vec::new(),
                commands: Vec::new(),
            }),
        }
    }

    /// A fake that refuses sim-only commands, as a hardware backend does.
    pub fn hardware(policy_id: impl Into<String>) -> FakeLink {
        FakeLink {
            hardware: true,
            ..FakeLink::new(policy_id)
        }
    }

    /// Every command the fake has applied, oldest first.
    pub fn applied_commands(&self) -> Vec<Command> {
        self.lock().commands.clone()
    }

    /// Queues a runtime event, as the control loop would.
    pub fn push_event(&self, kind: EventKind) {
        let (time, tick) = self.clock();
        self.lock().events.push(Event { time, tick, kind });
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic while holding the lock leaves consistent plain data; keep serving.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn clock(&self) -> (f64, u64) {
        let t = self.start.elapsed().as_secs_f64();
        (t, (t * TICK_HZ) as u64)
    }

    fn set_mode(&self, st: &mut State, to: Mode, cause: &str) {
        if st.mode != to {
            let (time, tick) = self.clock();
            st.events.push(Event {
                time,
                tick,
                kind: EventKind::ModeChanged {
                    from: st.mode,
                    to,
                    cause: cause.to_string(),
                },
            });
            st.mode = to;
        }
    }
}

impl RobotLink for FakeLink {
    fn command(&self, cmd: Command, _timeout: Duration) -> Result<Applied, Refusal> {
        let mut st = self.lock();
        let to = match &cmd {
            Command::Estop => Mode::Estop,
            Command::Rearm if st.mode == Mode::Estop => Mode::Damp,
            Command::Rearm => return Err(Refusal::new("not in estop; nothing to rearm")),
            _ if st.mode == Mode::Estop => {
                return Err(Refusal::new("estop is latched; rearm first"))
            }
            Command::Recover => Mode::Recover,
            Command::Damp => Mode::Damp,
            Command::Stand => Mode::Stand,
            Command::Disturb(_) if self.hardware => {
                return Err(Refusal::new(
                    "disturbances are sim-only; this is a hardware backend",
                ))
            }
            Command::Disturb(_) => st.mode,
        };
        self.set_mode(&mut st, to, "operator command");
        st.commands.push(cmd);
        Ok(Applied {
            tick: self.clock().1,
            mode: st.mode,
        })
    }

    fn snapshot(&self) -> Snapshot {
        let (time, tick) = self.clock();
        let st = self.lock();
        Snapshot {
            time,
            tick,
            mode: st.mode,
            policy_slot: st.slot,
            height: 0.45,
            ..Snapshot::default()
        }
    }

    fn drain_events(&self, out: &mut Vec<Event>) {
        out.append(&mut self.lock().events);
    }

    fn stage_policy(
        &self,
        id: String,
        _policy: PolicyFile,
        _timeout: Duration,
    ) -> Result<Applied, Refusal> {
        let mut st = self.lock();
        let from = st.policy[st.slot as usize].clone();
        let next = 1 - st.slot;
        st.policy[next as usize] = id.clone();
        st.slot = next;
        st.has_previous = true;
        let (time, tick) = self.clock();
        st.events.push(Event {
            time,
            tick,
            kind: EventKind::PolicySwapped { from, to: id },
        });
        Ok(Applied {
            tick,
            mode: st.mode,
        })
    }

    fn rollback_policy(&self, _timeout: Duration) -> Result<Applied, Refusal> {
        let mut st = self.lock();
        if !st.has_previous {
            return Err(Refusal::new("no previous policy to roll back to"));
        }
        let from = st.policy[st.slot as usize].clone();
        st.slot = 1 - st.slot;
        st.has_previous = false;
        let to = st.policy[st.slot as usize].clone();
        let (time, tick) = self.clock();
        st.events.push(Event {
            time,
            tick,
            kind: EventKind::PolicyRolledBack { from, to },
        });
        Ok(Applied {
            tick,
            mode: st.mode,
        })
    }

    fn policy_id(&self) -> String {
        let st = self.lock();
        st.policy[st.slot as usize].clone()
    }
}
