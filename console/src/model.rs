//! The console's view of one robot, built from state samples and events; independent of the wire.
//! Time is a parameter (`now`, time since the console started) so tests need no clock.

use std::collections::VecDeque;
use std::time::Duration;

use crate::history::History;
use crate::link::messages::{LoopStats, Mode, StateSample, NUM_JOINTS};

/// Points kept per chart series: 10 s at the agent's default 50 Hz.
pub const HISTORY_POINTS: usize = 500;
/// Events kept per robot for the detail view.
pub const RECENT_EVENTS: usize = 32;
/// Legs, each with hip and knee joints at `3 l + 1` and `3 l + 2` (joint order FL, FR, HL, HR × scap, hip, knee).
pub const LEGS: usize = 4;
pub const LEG_NAMES: [&str; LEGS] = ["FL", "FR", "HL", "HR"];

/// Chart series of one robot.
#[derive(Clone, Debug)]
pub struct Charts {
    pub base_height: History,
    pub roll: History,
    pub pitch: History,
    pub tau: Vec<History>,
    /// τ_hip − τ_knee per leg (the paper's hip-torque-limit quantity).
    pub hip_minus_knee: Vec<History>,
}

impl Charts {
    fn new(capacity: usize) -> Charts {
        Charts {
            base_height: History::new(capacity),
            roll: History::new(capacity),
            pitch: History::new(capacity),
            tau: (0..NUM_JOINTS).map(|_| History::new(capacity)).collect(),
            hip_minus_knee: (0..LEGS).map(|_| History::new(capacity)).collect(),
        }
    }
}

/// Everything the console shows about one robot.
#[derive(Clone, Debug)]
pub struct RobotView {
    pub id: String,
    /// `None` until the first state sample arrives (liveliness seen first).
    pub mode: Option<Mode>,
    pub policy_id: String,
    pub base_height: f32,
    pub upright: bool,
    /// When the last state sample or liveliness change arrived.
    pub last_seen: Duration,
    pub latency: Option<Duration>,
    pub lease_holder: Option<String>,
    pub simulated: bool,
    /// Liveliness token present.
    pub online: bool,
    pub q: [f32; NUM_JOINTS],
    pub tau: [f32; NUM_JOINTS],
    pub tau_limit: [f32; NUM_JOINTS],
    pub roll: f32,
    pub pitch: f32,
    pub loop_stats: LoopStats,
    /// `(when, text)`, newest last.
    pub events: VecDeque<(Duration, String)>,
    pub charts: Charts,
}

impl RobotView {
    pub fn new(id: impl Into<String>, now: Duration) -> RobotView {
        RobotView {
            id: id.into(),
            mode: None,
            policy_id: String::new(),
            base_height: 0.0,
            upright: false,
            last_seen: now,
            latency: None,
            lease_holder: None,
            simulated: false,
            online: true,
            q: [0.0; NUM_JOINTS],
            tau: [0.0; NUM_JOINTS],
            tau_limit: [0.0; NUM_JOINTS],
            roll: 0.0,
            pitch: 0.0,
            loop_stats: LoopStats::default(),
            events: VecDeque::with_capacity(RECENT_EVENTS),
            charts: Charts::new(HISTORY_POINTS),
        }
    }

    /// Takes a state sample received at `now`.
    pub fn apply(&mut self, s: &StateSample, now: Duration) {
        self.mode = Some(s.mode);
        if self.policy_id != s.policy_id {
            self.policy_id.clone_from(&s.policy_id);
        }
        self.base_height = s.base_height;
        // Gravity points down the base's −z when the robot stands on its feet.
        self.upright = s.projected_gravity[2] < -0.5;
        self.last_seen = now;
        if s.latency.is_some() {
            self.latency = s.latency;
        }
        if self.lease_holder != s.lease_holder {
            self.lease_holder.clone_from(&s.lease_holder);
        }
        self.simulated = s.simulated;
        self.online = true;
        self.q = s.q;
        self.tau = s.tau;
        self.tau_limit = s.tau_limit;
        self.roll = s.roll;
        self.pitch = s.pitch;
        self.loop_stats = s.loop_stats;
        let t = now.as_secs_f64();
        let c = &mut self.charts;
        c.base_height.push(t, f64::from(s.base_height));
        c.roll.push(t, f64::from(s.roll));
        c.pitch.push(t, f64::from(s.pitch));
        for (h, &tau) in c.tau.iter_mut().zip(&s.tau) {
            h.push(t, f64::from(tau));
        }
        for (leg, h) in c.hip_minus_knee.iter_mut().enumerate() {
            h.push(t, f64::from(s.tau[3 * leg + 1] - s.tau[3 * leg + 2]));
        }
    }

    pub fn push_event(&mut self, text: impl Into<String>, now: Duration) {
        if self.events.len() == RECENT_EVENTS {
            self.events.pop_front();
        }
        self.events.push_back((now, text.into()));
    }

    /// Seconds since the robot was last heard from.
    pub fn age(&self, now: Duration) -> Duration {
        now.saturating_sub(self.last_seen)
    }

    pub fn mode_label(&self) -> &'static str {
        self.mode.map_or("?", Mode::label)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn sample(robot: &str, mode: Mode, height: f32) -> StateSample {
        let mut tau = [0.0; NUM_JOINTS];
        tau[1] = 5.0;
        tau[2] = -3.0;
        StateSample {
            robot: robot.into(),
            mode,
            policy_id: "ars-v1".into(),
            base_height: height,
            roll: 0.1,
            pitch: -0.2,
            projected_gravity: [0.0, 0.0, -1.0],
            q: [0.0; NUM_JOINTS],
            tau,
            tau_limit: [20.0; NUM_JOINTS],
            loop_stats: LoopStats::default(),
            lease_holder: None,
            simulated: true,
            latency: Some(Duration::from_millis(3)),
        }
    }

    #[test]
    fn apply_updates_fields_and_charts() {
        let mut r = RobotView::new("r1", Duration::ZERO);
        assert_eq!(r.mode_label(), "?");
        r.apply(&sample("r1", Mode::Recover, 0.42), Duration::from_secs(2));
        assert_eq!(r.mode, Some(Mode::Recover));
        assert!(r.upright);
        assert_eq!(r.charts.base_height.last(), Some((2.0, f64::from(0.42f32))));
        assert_eq!(r.charts.hip_minus_knee[0].last(), Some((2.0, 8.0)));
        assert_eq!(r.age(Duration::from_secs(5)), Duration::from_secs(3));
    }

    #[test]
    fn upside_down_is_not_upright() {
        let mut r = RobotView::new("r1", Duration::ZERO);
        let mut s = sample("r1", Mode::Damp, 0.1);
        s.projected_gravity = [0.0, 0.0, 1.0];
        r.apply(&s, Duration::ZERO);
        assert!(!r.upright);
    }

    #[test]
    fn events_are_bounded() {
        let mut r = RobotView::new("r1", Duration::ZERO);
        for i in 0..(RECENT_EVENTS + 5) {
            r.push_event(format!("e{i}"), Duration::ZERO);
        }
        assert_eq!(r.events.len(), RECENT_EVENTS);
        assert_eq!(r.events.front().map(|e| e.1.as_str()), Some("e5"));
    }
}
