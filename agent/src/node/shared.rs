//! What the node's tasks share: the runtime link, lease and replay tables, the pending upload, counters, node-made
//! events and the recorder. Handlers take `&Shared` and bytes and return reply bytes, so they are tested without Zenoh.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::lease::LeaseTable;
use crate::link::{EventKind, RobotLink};
use crate::mcap_recorder::{now_ns, Recorder, Topic};
use crate::policy::{RobotSpec, TrustedKeys};
use crate::protocol::{encode, ErrorCode, ErrorReply, NetCounters, RobotId, WireError};
use crate::replay::ReplayGuard;

use super::deploy::Upload;

/// Unix time in ms.
pub fn unix_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as u64)
        .unwrap_or(0)
}

/// Locks, recovering the data if a holder panicked (all guarded state stays consistent between statements).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[derive(Default)]
pub(crate) struct Counters {
    oversized: AtomicU64,
    malformed: AtomicU64,
    unknown_version: AtomicU64,
    empty: AtomicU64,
    refused: AtomicU64,
    acked: AtomicU64,
}

impl Counters {
    pub(crate) fn bump_refused(&self, refused: bool) {
        let c = if refused { &self.refused } else { &self.acked };
        c.fetch_add(1, Ordering::Relaxed);
    }
}

pub(crate) struct Shared {
    pub robot: RobotId,
    pub link: Arc<dyn RobotLink>,
    pub spec: RobotSpec,
    /// Keys an uploaded policy must be signed by; `None` accepts unsigned policies.
    pub trusted_keys: Option<Arc<TrustedKeys>>,
    pub link_timeout: Duration,
    pub counters: Counters,
    pub lease: Mutex<LeaseTable>,
    pub guard: Mutex<ReplayGuard>,
    pub upload: Mutex<Option<Upload>>,
    pub next_upload: AtomicU64,
    pub node_events: Arc<Mutex<Vec<EventKind>>>,
    pub recorder: Option<Recorder>,
    pub log_dir: Option<PathBuf>,
}

impl Shared {
    /// Counts a payload that could not be decoded and builds its error reply.
    pub fn bad(&self, e: &WireError) -> Vec<u8> {
        let c = match e.code {
            ErrorCode::Oversized => &self.counters.oversized,
            ErrorCode::Malformed => &self.counters.malformed,
            ErrorCode::UnknownVersion => &self.counters.unknown_version,
            ErrorCode::Empty | ErrorCode::Internal => &self.counters.empty,
        };
        c.fetch_add(1, Ordering::Relaxed);
        encode(&ErrorReply::from(e))
    }

    pub fn counters(&self) -> NetCounters {
        let c = &self.counters;
        let r = |a: &AtomicU64| a.load(Ordering::Relaxed);
        NetCounters {
            oversized: r(&c.oversized),
            malformed: r(&c.malformed),
            unknown_version: r(&c.unknown_version),
            empty: r(&c.empty),
            refused: r(&c.refused),
            acked: r(&c.acked),
            log_dropped: self.recorder.as_ref().map_or(0, Recorder::dropped),
        }
    }

    /// Queues an event the node itself raises; the event task publishes it.
    pub fn event(&self, kind: EventKind) {
        lock(&self.node_events).push(kind);
    }

    pub fn record(&self, topic: Topic, json: &[u8]) {
        if let Some(r) = &self.recorder {
            r.record(topic, now_ns(), json.to_vec());
        }
    }
}
