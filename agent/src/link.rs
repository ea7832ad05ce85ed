//! The node's view of the real-time runtime: [`RobotLink`] and the wire-independent types it speaks.
//!
//! The runtime's `RuntimeHandle` implements this trait (an adapter maps its types onto these); tests and the
//! `--fake-runtime` mode of the binary use [`crate::fake_link::FakeLink`]. Every method is called from tokio tasks, never
//! from the control thread, and may block for at most the timeout it is given.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::policy::PolicyFile;

/// Number of joints a snapshot carries.
pub const JOINTS: usize = sim::NUM_JOINTS;
/// Number of feet a snapshot carries contact flags for.
pub const FEET: usize = sim::NUM_LEGS;

/// The controller's mode and the operator commands are the runtime's own types.
pub use crate::runtime::{Command, Mode};

/// The runtime took a command (or a policy) at this tick and is now in `mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Applied {
    pub tick: u64,
    pub mode: Mode,
}

/// The runtime did not take it, and why (e.g. "estop is latched; rearm first").
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refusal {
    pub reason: String,
}

impl Refusal {
    pub fn new(reason: impl Into<String>) -> Refusal {
        Refusal {
            reason: reason.into(),
        }
    }
}

/// Control-loop timing since start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct LoopStats {
    pub period_p50_us: f32,
    pub period_p99_us: f32,
    pub period_max_us: f32,
    pub missed_deadlines: u64,
}

/// One copy of the robot's state as the control loop last published it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Snapshot {
    /// Seconds since the runtime started (simulated clock in sim).
    pub time: f64,
    pub tick: u64,
    pub mode: Mode,
    /// Which of the two policy slots is active (the other holds the rollback policy).
    #[cfg_attr(feature = "schema", schemars(range(max = 1)))]
    pub policy_slot: u8,
    /// Base position (m, world frame).
    pub base_pos: [f32; 3],
    /// Base orientation quaternion `[w, x, y, z]`.
    pub base_quat: [f32; 4],
    /// Base height above the terrain (m).
    pub height: f32,
    /// Gravity direction in the base frame (unit vector).
    pub gravity: [f32; 3],
    pub q: [f32; JOINTS],
    pub qd: [f32; JOINTS],
    pub tau: [f32; JOINTS],
    pub contacts: [bool; FEET],
    pub loop_stats: LoopStats,
    /// The joint targets sent at this tick (rad): what the servos were commanded, beside the measured `q`. Absent
    /// in payloads of agents before it (read as zeros).
    #[serde(default)]
    pub q_des: [f32; JOINTS],
    /// Base linear and angular velocity (m/s, rad/s, base frame): with pose, `q` and `qd` the whole state, so a
    /// recorded instant can be rebuilt in the simulator. Absent before (zeros).
    #[serde(default)]
    pub lin_vel: [f32; 3],
    #[serde(default)]
    pub ang_vel: [f32; 3],
}

impl Default for Snapshot {
    fn default() -> Snapshot {
        Snapshot {
            time: 0.0,
            tick: 0,
            mode: Mode::Damp,
            policy_slot: 0,
            base_pos: [0.0; 3],
            base_quat: [1.0, 0.0, 0.0, 0.0],
            height: 0.0,
            gravity: [0.0, 0.0, -1.0],
            q: [0.0; JOINTS],
            qd: [0.0; JOINTS],
            tau: [0.0; JOINTS],
            contacts: [false; FEET],
            loop_stats: LoopStats::default(),
            q_des: [0.0; JOINTS],
            lin_vel: [0.0; 3],
            ang_vel: [0.0; 3],
        }
    }
}

/// Something that happened, stamped with the runtime's clock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub time: f64,
    pub tick: u64,
    pub kind: EventKind,
}

/// What happened. The runtime emits the first group; the node adds lease, deploy and recorder events.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    ModeChanged {
        from: Mode,
        to: Mode,
        cause: String,
    },
    FallDetected,
    Recovered {
        duration_s: f32,
    },
    PolicySwapped {
        from: String,
        to: String,
    },
    PolicyRolledBack {
        from: String,
        to: String,
    },
    NonFiniteAction,
    /// `to` took the command lease from `from` (an explicit take-over).
    LeaseTakenOver {
        from: String,
        to: String,
    },
    /// A policy upload failed validation; the running policy is unchanged.
    PolicyRejected {
        policy_id: String,
        reason: String,
    },
    /// The MCAP recorder hit a write error and stopped; control goes on.
    RecorderStopped {
        reason: String,
    },
    /// At start-up, an unfinished log (the agent was killed or lost power) was rewritten as a finished MCAP with every
    /// complete record; `lost_bytes` were after the last of them (at most the chunk that was open).
    LogRecovered {
        name: String,
        messages: u64,
        lost_bytes: u64,
    },
    Error {
        message: String,
    },
}

/// The runtime, as the network node uses it. Implementations are cheap to call and never block past `timeout`.
pub trait RobotLink: Send + Sync + 'static {
    /// Applies a mode command (or a sim disturbance) at the next tick boundary.
    fn command(&self, cmd: Command, timeout: Duration) -> Result<Applied, Refusal>;
    /// The latest state the control loop published.
    fn snapshot(&self) -> Snapshot;
    /// Moves every event since the last call into `out`.
    fn drain_events(&self, out: &mut Vec<Event>);
    /// Makes `policy` the running one at a tick boundary; the current one is kept for rollback.
    fn stage_policy(
        &self,
        id: String,
        policy: PolicyFile,
        timeout: Duration,
    ) -> Result<Applied, Refusal>;
    /// Swaps back to the previous policy.
    fn rollback_policy(&self, timeout: Duration) -> Result<Applied, Refusal>;
    /// Id of the running policy.
    fn policy_id(&self) -> String;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_snapshot_from_before_the_commanded_angles_and_velocities_still_decodes() {
        let mut old = serde_json::to_value(Snapshot::default()).unwrap();
        let fields = old.as_object_mut().unwrap();
        for f in ["q_des", "lin_vel", "ang_vel"] {
            assert!(fields.remove(f).is_some(), "{f} is on the wire");
        }
        let back: Snapshot = serde_json::from_value(old).unwrap();
        assert_eq!(back, Snapshot::default());
    }
}
