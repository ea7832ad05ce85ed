//! What crosses the FleetLink seam: state samples, events, operator commands, replies, logs and deploys.
//!
//! These mirror the agent's wire messages (`agent::protocol`) without depending on the wire: `ZenohLink` converts
//! the payloads into these (`wire_map`), so the rest of the console never sees bytes.

use std::fmt;
use std::path::PathBuf;
use std::time::Duration;

use serde::Serialize;

/// Joints per robot (the 12-DoF quadruped: FL, FR, HL, HR × scap, hip, knee).
pub const NUM_JOINTS: usize = 12;

/// A robot's control mode as the agent reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Damp,
    Stand,
    Recover,
    Estop,
}

impl Mode {
    pub fn label(self) -> &'static str {
        match self {
            Mode::Damp => "damp",
            Mode::Stand => "stand",
            Mode::Recover => "recover",
            Mode::Estop => "ESTOP",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// The control loop's timing as the agent measures it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LoopStats {
    pub p50_us: f32,
    pub p99_us: f32,
    pub max_us: f32,
    pub missed: u64,
}

/// One state message of one robot (the agent publishes these at 50 Hz by default).
#[derive(Clone, Debug, PartialEq)]
pub struct StateSample {
    pub robot: String,
    pub mode: Mode,
    pub policy_id: String,
    pub base_height: f32,
    /// Roll and pitch of the base (rad).
    pub roll: f32,
    pub pitch: f32,
    /// Gravity in the base frame; z < 0 means upright.
    pub projected_gravity: [f32; 3],
    pub q: [f32; NUM_JOINTS],
    pub tau: [f32; NUM_JOINTS],
    /// Peak torque per joint (N·m), drawn on the torque chart.
    pub tau_limit: [f32; NUM_JOINTS],
    pub loop_stats: LoopStats,
    pub lease_holder: Option<String>,
    pub simulated: bool,
    /// Link round-trip as the client measured it, when it did.
    pub latency: Option<Duration>,
}

/// Something that happened on a robot (mode change, fall, recovery, swap, error).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobotEvent {
    pub robot: String,
    pub text: String,
}

/// What the link delivers to the app, in arrival order.
#[derive(Clone, Debug, PartialEq)]
pub enum Update {
    /// A robot's liveliness token appeared.
    Appeared {
        robot: String,
    },
    /// A robot's liveliness token disappeared.
    Gone {
        robot: String,
    },
    State(Box<StateSample>),
    Event(RobotEvent),
}

/// Disturbances a simulated robot accepts (the agent refuses them on hardware).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Disturbance {
    /// Impulse (N·s, world frame) at a point of the base (m, base frame) over `duration` (s).
    Kick {
        impulse: [f32; 3],
        point: [f32; 3],
        duration: f32,
    },
    /// Change of base velocity (m/s, world frame).
    Push { delta_v: [f32; 3] },
    /// Roll by π, then drop from `height` (m).
    Flip { height: f32 },
    /// Rest at `height` (m) with roll, pitch, yaw (rad).
    Drop { height: f32, rpy: [f32; 3] },
}

/// What an operator asks a robot to do.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum OperatorCommand {
    Recover,
    Damp,
    Stand,
    Estop,
    Rearm,
    Disturb(Disturbance),
}

impl OperatorCommand {
    pub fn label(&self) -> &'static str {
        match self {
            OperatorCommand::Recover => "recover",
            OperatorCommand::Damp => "damp",
            OperatorCommand::Stand => "stand",
            OperatorCommand::Estop => "estop",
            OperatorCommand::Rearm => "rearm",
            OperatorCommand::Disturb(Disturbance::Kick { .. }) => "kick",
            OperatorCommand::Disturb(Disturbance::Push { .. }) => "push",
            OperatorCommand::Disturb(Disturbance::Flip { .. }) => "flip",
            OperatorCommand::Disturb(Disturbance::Drop { .. }) => "drop",
        }
    }
}

/// A robot's answer to a command it received.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "reply", content = "reason", rename_all = "snake_case")]
pub enum Reply {
    Ack,
    Refused(String),
}

/// One recorded MCAP file on a robot.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct LogEntry {
    pub name: String,
    pub bytes: u64,
    /// Hex SHA-256 of the whole file, as the robot computed it.
    pub sha256: String,
}

/// How far a log pull has come; `done == total` at the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PullProgress {
    pub done: u64,
    pub total: u64,
}

/// A finished, verified log pull.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PulledLog {
    pub path: PathBuf,
    pub bytes: u64,
    /// Bytes that were already on disk from an earlier, interrupted pull.
    pub resumed_from: u64,
    pub sha256: String,
}

/// Where a deploy goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DeployTargets {
    One(String),
    All,
}

/// Per-robot outcome of a deploy or rollback.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct DeployOutcome {
    pub robot: String,
    pub reply: Reply,
}
