//! What happened on the control thread, for the network and the logs: `Copy` events through a bounded lock-free
//! queue. When nobody drains it, new events are dropped and counted rather than blocking or allocating.

use std::sync::atomic::{AtomicU64, Ordering};

use crossbeam_queue::ArrayQueue;

use super::mode::Mode;

/// Why the mode changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeCause {
    Command,
    /// A fall was detected and `auto_recover` is on.
    AutoRecover,
    NonFiniteAction,
    LimitExceeded,
    Fault,
}

/// Which soft limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitKind {
    Velocity,
}

/// One thing that happened at a tick (PD periods since start).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    ModeChanged {
        tick: u64,
        from: Mode,
        to: Mode,
        cause: ModeCause,
    },
    /// The base tilted or sank past the fall thresholds (once per fall).
    FallDetected { tick: u64 },
    /// Upright at standing height again, `duration_s` (robot time) after the fall was detected.
    Recovered { tick: u64, duration_s: f32 },
    /// The acting policy changed at this tick boundary. Slots name policies; `RuntimeHandle::policy_id_of` gives the id.
    PolicySwapped {
        tick: u64,
        from_slot: u32,
        to_slot: u32,
        rollback: bool,
    },
    /// The policy produced NaN or infinity; the robot went to damp.
    NonFiniteAction { tick: u64 },
    /// A joint exceeded a soft limit; the robot went to damp.
    LimitExceeded {
        tick: u64,
        joint: u8,
        limit: LimitKind,
        value: f32,
    },
    /// The backend failed; the robot went to e-stop.
    Fault { tick: u64, reason: &'static str },
}

impl Event {
    pub fn tick(&self) -> u64 {
        match *self {
            Event::ModeChanged { tick, .. }
            | Event::FallDetected { tick }
            | Event::Recovered { tick, .. }
            | Event::PolicySwapped { tick, .. }
            | Event::NonFiniteAction { tick }
            | Event::LimitExceeded { tick, .. }
            | Event::Fault { tick, .. } => tick,
        }
    }
}

/// Bounded multi-producer queue of events with a dropped-events counter.
pub struct EventQueue {
    queue: ArrayQueue<Event>,
    dropped: AtomicU64,
}

impl EventQueue {
    pub fn new(capacity: usize) -> EventQueue {
        EventQueue {
            queue: ArrayQueue::new(capacity.max(1)),
            dropped: AtomicU64::new(0),
        }
    }

    /// Never blocks, never allocates: a full queue drops the new event and counts it.
    pub fn push(&self, e: Event) {
        if self.queue.push(e).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    pub fn drain_into(&self, out: &mut Vec<Event>) {
        while let Some(e) = self.queue.pop() {
            out.push(e);
        }
    }

    /// Events lost because the queue was full, since start.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_queue_counts_drops_and_keeps_the_oldest() {
        let q = EventQueue::new(2);
        for tick in 0..5 {
            q.push(Event::FallDetected { tick });
        }
        assert_eq!(q.dropped(), 3);
        let mut out = Vec::new();
        q.drain_into(&mut out);
        assert_eq!(out.iter().map(Event::tick).collect::<Vec<_>>(), [0, 1]);
        q.push(Event::NonFiniteAction { tick: 9 });
        out.clear();
        q.drain_into(&mut out);
        assert_eq!(out, [Event::NonFiniteAction { tick: 9 }]);
    }
}
