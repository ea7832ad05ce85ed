//! Everything shared between the control thread and the handles: lock-free queues both ways, the event queue,
//! the snapshot reader and the stop flag. The control thread touches only the lock-free parts; the mutexes here
//! are taken by handle threads only.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64};
use std::sync::Mutex;
use std::time::Instant;

use crossbeam_queue::ArrayQueue;

use super::command::{RtCommand, RtReply};
use super::events::EventQueue;
use super::snapshot::SnapshotReader;
use super::swap::{LoadedPolicy, Staged, RETIRED_CAPACITY, STAGED_CAPACITY};
use crate::policy::RobotSpec;

pub(crate) const COMMAND_CAPACITY: usize = 64;
pub(crate) const REPLY_CAPACITY: usize = 256;

pub(crate) struct Shared {
    pub commands: ArrayQueue<RtCommand>,
    pub staged: ArrayQueue<Staged>,
    pub retired: ArrayQueue<Box<LoadedPolicy>>,
    pub replies: ArrayQueue<RtReply>,
    pub events: EventQueue,
    pub snapshot: SnapshotReader,
    /// Set by `shutdown`; the control thread leaves at the next tick.
    pub stop: AtomicBool,
    /// Cleared by the control thread as it leaves, so that waiters stop waiting.
    pub running: AtomicBool,
    pub next_id: AtomicU64,
    pub next_slot: AtomicU32,
    /// Replies popped by one waiter for another (handle side only), with when they arrived.
    pub mailbox: Mutex<Vec<(RtReply, Instant)>>,
    /// Policy ids by slot (handle side only).
    pub policy_ids: Mutex<HashMap<u32, String>>,
    pub spec: RobotSpec,
    pub simulated: bool,
    pub pd_rate_hz: f64,
}

impl Shared {
    pub fn new(
        events: EventQueue,
        snapshot: SnapshotReader,
        spec: RobotSpec,
        simulated: bool,
        pd_rate_hz: f64,
    ) -> Shared {
        Shared {
            commands: ArrayQueue::new(COMMAND_CAPACITY),
            staged: ArrayQueue::new(STAGED_CAPACITY),
            retired: ArrayQueue::new(RETIRED_CAPACITY),
            replies: ArrayQueue::new(REPLY_CAPACITY),
            events,
            snapshot,
            stop: AtomicBool::new(false),
            running: AtomicBool::new(true),
            next_id: AtomicU64::new(1),
            next_slot: AtomicU32::new(1),
            mailbox: Mutex::new(Vec::new()),
            policy_ids: Mutex::new(HashMap::new()),
            spec,
            simulated,
            pd_rate_hz,
        }
    }
}
