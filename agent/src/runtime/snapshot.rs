//! The latest state of the loop for network tasks, through a triple buffer: the control thread writes without
//! waiting (wait-free), readers always get the newest complete snapshot. Readers share the output end behind a
//! mutex that only readers ever take, so the control thread can never block on it.

use std::sync::Mutex;

use sim::{RobotState, NUM_JOINTS};

use super::mode::Mode;
use super::stats::LoopStats;

/// Everything a state publisher needs, as of one tick.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Snapshot {
    /// PD periods since start.
    pub tick: u64,
    /// Robot time (s): the simulator's clock, or the hardware's.
    pub time: f64,
    pub mode: Mode,
    /// Slot of the acting policy (0: none); `RuntimeHandle::policy_id` gives its id.
    pub policy_slot: u32,
    /// Policy steps run since start.
    pub policy_steps: u64,
    /// The measured state (base pose, height, projected gravity, q, q̇, τ, contacts).
    pub state: RobotState,
    /// The joint targets sent at this tick.
    pub q_des: [f32; NUM_JOINTS],
    /// True between a detected fall and the recovery.
    pub fallen: bool,
    pub stats: LoopStats,
    pub events_dropped: u64,
}

impl Default for Snapshot {
    fn default() -> Self {
        Snapshot {
            tick: 0,
            time: 0.0,
            mode: Mode::Damp,
            policy_slot: 0,
            policy_steps: 0,
            state: RobotState::default(),
            q_des: [0.0; NUM_JOINTS],
            fallen: false,
            stats: LoopStats::default(),
            events_dropped: 0,
        }
    }
}

/// The control thread's end.
pub struct SnapshotWriter(triple_buffer::Input<Snapshot>);

/// The readers' end (shared by every handle).
pub struct SnapshotReader(Mutex<triple_buffer::Output<Snapshot>>);

pub fn snapshot_channel(initial: Snapshot) -> (SnapshotWriter, SnapshotReader) {
    let (input, output) = triple_buffer::triple_buffer(&initial);
    (SnapshotWriter(input), SnapshotReader(Mutex::new(output)))
}

impl SnapshotWriter {
    /// Wait-free: copies into the back buffer and publishes it.
    #[inline]
    pub fn publish(&mut self, s: &Snapshot) {
        self.0.write(*s);
    }
}

impl SnapshotReader {
    pub fn latest(&self) -> Snapshot {
        // A reader that panicked mid-copy leaves nothing inconsistent: the buffer holds Copy data only.
        let mut out = self.0.lock().unwrap_or_else(|p| p.into_inner());
        *out.read()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readers_see_the_latest_publication() {
        let (mut w, r) = snapshot_channel(Snapshot::default());
        assert_eq!(r.latest().tick, 0);
        for tick in 1..=3 {
            w.publish(&Snapshot {
                tick,
                ..Default::default()
            });
        }
        assert_eq!(r.latest().tick, 3);
        assert_eq!(r.latest().tick, 3);
    }
}
