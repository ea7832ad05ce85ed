//! The control thread's tick. Every PD period: take requests (commands, a staged policy) at the tick boundary →
//! read state → safety checks → targets for the mode (every `decimation` ticks in recover: the shared observation
//! builder → policy → the shared action mapping) → soft limits → write → publish a snapshot → one PD period.
//! Nothing here allocates, locks or does I/O once the loop is built.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use sim::action::{clip_action, joint_targets, ACTION_DIM};
use sim::{build_observation, RobotState, NUM_JOINTS, OBS_DIM};

use super::channels::Shared;
use super::command::{Applied, RtCommand, RtRefusal, RtReply, RtRequest};
use super::config::RuntimeConfig;
use super::events::{Event, LimitKind, ModeCause};
use super::mode::{transition, Mode, ModeRequest};
use super::safety::{all_finite, FallUpdate, Safety};
use super::snapshot::{Snapshot, SnapshotWriter};
use super::stats::{LoopStats, PeriodHistogram};
use super::swap::{LoadedPolicy, PolicySlots};
use crate::robot::Backend;

/// Commands taken per tick at most, so that a flood cannot stretch one tick.
const COMMANDS_PER_TICK: usize = 8;

/// What the loop did, returned when it stops.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LoopReport {
    pub ticks: u64,
    pub policy_steps: u64,
    pub final_mode: Mode,
    pub stats: LoopStats,
    pub events_dropped: u64,
}

pub(crate) struct ControlLoop {
    robot: Box<dyn Backend>,
    shared: Arc<Shared>,
    snapshots: SnapshotWriter,
    policies: PolicySlots,
    safety: Safety,
    hist: PeriodHistogram,
    stats: LoopStats,
    stats_every: u32,
    auto_recover: bool,
    decimation: u32,
    stand_ticks: u64,
    standing: [f32; NUM_JOINTS],
    tick: u64,
    mode: Mode,
    state: RobotState,
    q_des: [f32; NUM_JOINTS],
    obs: [f32; OBS_DIM],
    action: [f32; ACTION_DIM],
    prev_action: [f32; ACTION_DIM],
    /// Targets from the last policy step, held until the next (as in training).
    policy_targets: [f32; NUM_JOINTS],
    /// Ticks until the next policy step in recover.
    until_policy: u32,
    policy_steps: u64,
    stand_from: [f32; NUM_JOINTS],
    stand_start: u64,
    /// Re-plan the mode's targets from the next measured state (mode entry, disturbance).
    replan: bool,
    faulted: bool,
    last_start: Option<Instant>,
}

impl ControlLoop {
    pub fn new(
        robot: Box<dyn Backend>,
        shared: Arc<Shared>,
        snapshots: SnapshotWriter,
        policy: Option<Box<LoadedPolicy>>,
        cfg: &RuntimeConfig,
        decimation: u32,
    ) -> ControlLoop {
        let info = robot.info().clone();
        let pd_period = Duration::from_secs_f64(1.0 / robot.pd_rate_hz());
        let paced = robot.is_paced();
        let stand_ticks = ((cfg.stand_duration_s as f64) * robot.pd_rate_hz())
            .round()
            .max(1.0);
        ControlLoop {
            robot,
            shared,
            snapshots,
            policies: PolicySlots::new(policy),
            safety: Safety::new(&info, &cfg.limits, &cfg.fall),
            hist: PeriodHistogram::new(pd_period, paced),
            stats: LoopStats::default(),
            stats_every: cfg.stats_every,
            auto_recover: cfg.auto_recover,
            decimation,
            stand_ticks: stand_ticks as u64,
            standing: info.standing,
            tick: 0,
            mode: cfg.initial_mode,
            state: RobotState::default(),
            q_des: [0.0; NUM_JOINTS],
            obs: [0.0; OBS_DIM],
            action: [0.0; ACTION_DIM],
            prev_action: [0.0; ACTION_DIM],
            policy_targets: [0.0; NUM_JOINTS],
            until_policy: 0,
            policy_steps: 0,
            stand_from: [0.0; NUM_JOINTS],
            stand_start: 0,
            replan: true,
            faulted: false,
            last_start: None,
        }
    }

    /// Runs ticks until `shutdown`; returns the report (the policies are dropped by the caller's thread).
    pub fn run(mut self) -> (LoopReport, PolicySlots) {
        while !self.shared.stop.load(Ordering::Acquire) {
            self.tick_once();
        }
        self.shared.running.store(false, Ordering::Release);
        let report = LoopReport {
            ticks: self.tick,
            policy_steps: self.policy_steps,
            final_mode: self.mode,
            stats: self.hist.summary(),
            events_dropped: self.shared.events.dropped(),
        };
        (report, self.policies)
    }

    pub fn tick_once(&mut self) {
        let start = Instant::now();
        if let Some(prev) = self.last_start.replace(start) {
            self.hist.record(start - prev);
        }
        self.take_requests();
        self.robot.read(&mut self.state);
        self.check_safety();
        self.targets();
        self.safety.limit_targets(&mut self.q_des, &self.state);
        self.robot.write(&self.q_des);
        if self.tick.is_multiple_of(self.stats_every as u64) {
            self.stats = self.hist.summary();
        }
        self.publish();
        match self.robot.tick_pd() {
            Ok(()) => self.faulted = false,
            Err(e) => {
                if !self.faulted {
                    self.faulted = true;
                    let reason = match e {
                        crate::robot::BackendError::NotSimulated { reason }
                        | crate::robot::BackendError::Fault { reason } => reason,
                    };
                    self.event(Event::Fault {
                        tick: self.tick,
                        reason,
                    });
                    self.set_mode(Mode::Estop, ModeCause::Fault);
                }
            }
        }
        self.tick += 1;
    }

    fn event(&self, e: Event) {
        self.shared.events.push(e);
    }

    fn reply(&self, id: u64, result: Result<Applied, RtRefusal>) {
        // A full reply queue means nobody is waiting any more: the waiter times out.
        let _ = self.shared.replies.push(RtReply { id, result });
    }

    fn applied(&self) -> Applied {
        Applied {
            tick: self.tick,
            mode: self.mode,
        }
    }

    fn set_mode(&mut self, to: Mode, cause: ModeCause) {
        if to == self.mode {
            return;
        }
        self.event(Event::ModeChanged {
            tick: self.tick,
            from: self.mode,
            to,
            cause,
        });
        self.mode = to;
        self.replan = true;
    }

    fn take_requests(&mut self) {
        for _ in 0..COMMANDS_PER_TICK {
            let Some(RtCommand { id, req }) = self.shared.commands.pop() else {
                break;
            };
            let result = match req {
                RtRequest::Mode(m) => self.request_mode(m),
                RtRequest::Disturb(d) => match self.robot.disturb(&d) {
                    Ok(()) => {
                        self.replan = true;
                        Ok(self.applied())
                    }
                    Err(crate::robot::BackendError::NotSimulated { reason }) => {
                        Err(RtRefusal::NotSimulated(reason))
                    }
                    Err(crate::robot::BackendError::Fault { reason }) => {
                        Err(RtRefusal::Backend(reason))
                    }
                },
                RtRequest::Rollback => match self.policies.rollback() {
                    Some((from_slot, to_slot)) => {
                        self.event(Event::PolicySwapped {
                            tick: self.tick,
                            from_slot,
                            to_slot,
                            rollback: true,
                        });
                        Ok(self.applied())
                    }
                    None => Err(RtRefusal::NoPrevious),
                },
            };
            // Disturbance payloads are plain data: dropping them frees nothing.
            self.reply(id, result);
        }
        // One policy per tick; left queued while the retired queue has no room (a waiting handle drains it).
        if self.policies.can_install(&self.shared.retired) {
            if let Some(staged) = self.shared.staged.pop() {
                let (from_slot, to_slot) =
                    self.policies.install(staged.policy, &self.shared.retired);
                self.event(Event::PolicySwapped {
                    tick: self.tick,
                    from_slot,
                    to_slot,
                    rollback: false,
                });
                self.reply(staged.id, Ok(self.applied()));
            }
        }
    }

    fn request_mode(&mut self, req: ModeRequest) -> Result<Applied, RtRefusal> {
        let to =
            transition(self.mode, req, self.policies.has_current()).map_err(RtRefusal::Mode)?;
        // Re-sending stand restarts its interpolation from here; re-sending recover changes nothing.
        if to == self.mode && to == Mode::Stand {
            self.replan = true;
        }
        self.set_mode(to, ModeCause::Command);
        Ok(self.applied())
    }

    fn check_safety(&mut self) {
        if matches!(self.mode, Mode::Stand | Mode::Recover) {
            if let Some((joint, value)) = self.safety.velocity_violation(&self.state) {
                self.event(Event::LimitExceeded {
                    tick: self.tick,
                    joint: joint as u8,
                    limit: LimitKind::Velocity,
                    value,
                });
                self.set_mode(Mode::Damp, ModeCause::LimitExceeded);
            }
        }
        match self.safety.update_fall(&self.state) {
            FallUpdate::None => {}
            FallUpdate::Fell => {
                self.event(Event::FallDetected { tick: self.tick });
                let can = matches!(self.mode, Mode::Damp | Mode::Stand);
                if self.auto_recover && can && self.policies.has_current() {
                    self.set_mode(Mode::Recover, ModeCause::AutoRecover);
                }
            }
            FallUpdate::Recovered { duration_s } => self.event(Event::Recovered {
                tick: self.tick,
                duration_s,
            }),
        }
    }

    fn targets(&mut self) {
        if std::mem::take(&mut self.replan) {
            self.stand_from = self.state.q;
            self.stand_start = self.tick;
            self.until_policy = 0;
            self.prev_action = [0.0; ACTION_DIM];
            self.policy_targets = self.state.q;
        }
        match self.mode {
            // Target = measured position: the servo's torque is −kd·q̇ only.
            Mode::Damp | Mode::Estop => self.q_des = self.state.q,
            Mode::Stand => {
                let a = ((self.tick - self.stand_start) as f32 / self.stand_ticks as f32).min(1.0);
                for j in 0..NUM_JOINTS {
                    self.q_des[j] =
                        self.stand_from[j] + a * (self.standing[j] - self.stand_from[j]);
                }
            }
            Mode::Recover => {
                if self.until_policy == 0 {
                    self.until_policy = self.decimation;
                    self.policy_step();
                }
                self.until_policy -= 1;
                self.q_des = if self.mode == Mode::Recover {
                    self.policy_targets
                } else {
                    self.state.q
                };
            }
        }
    }

    fn policy_step(&mut self) {
        let Some(p) = self.policies.current() else {
            self.set_mode(Mode::Damp, ModeCause::Fault);
            return;
        };
        build_observation(&self.state, &self.prev_action, &mut self.obs);
        p.controller
            .act(&self.obs, &mut p.scratch, &mut self.action);
        self.policy_steps += 1;
        if !all_finite(&self.action) {
            self.event(Event::NonFiniteAction { tick: self.tick });
            self.set_mode(Mode::Damp, ModeCause::NonFiniteAction);
            return;
        }
        self.policy_targets = joint_targets(&self.state.q, &self.action);
        self.prev_action = clip_action(&self.action);
    }

    fn publish(&mut self) {
        let s = Snapshot {
            tick: self.tick,
            time: self.state.time,
            mode: self.mode,
            policy_slot: self.policies.current_slot(),
            policy_steps: self.policy_steps,
            state: self.state,
            q_des: self.q_des,
            fallen: self.safety.is_fallen(),
            stats: self.stats,
            events_dropped: self.shared.events.dropped(),
        };
        self.snapshots.publish(&s);
    }
}
