//! The hardware seam: everything the control thread needs from a robot, and nothing else.
//!
//! # Writing a backend
//! A hardware backend is one new file implementing [`Backend`]. The control thread calls, once per PD period:
//!
//! 1. [`Backend::read`] — fill a [`sim::RobotState`] from the encoders and the state estimator (base orientation,
//!    velocities in the body frame, projected gravity, height above the ground, joint q / q̇ / τ, foot contacts);
//! 2. [`Backend::write`] — the joint position targets `q_des` that the PD servo tracks from now on (the drives' own PD
//!    on hardware; gains are the robot's, see [`RobotInfo`]);
//! 3. [`Backend::tick_pd`] — advance one PD period. In simulation this is one physics step; on hardware the PD runs
//!    inside the drives, so this blocks until the next bus cycle (or the next period of a hardware timer). The
//!    backend owns the pacing: the control thread never sleeps by itself.
//!
//! Rules for implementors, because all of this runs on the real-time thread:
//! - no heap allocation, no lock another thread can hold, no blocking I/O except the bus transfer itself;
//! - errors are [`BackendError`], which is `Copy` and carries only `&'static str` reasons, so reporting one
//!   allocates nothing;
//! - [`Backend::disturb`] is for simulators; a hardware backend returns [`BackendError::NotSimulated`] with a reason.
//!
//! Damping (the `damp` and `estop` modes) is expressed through the same `write`: the control thread writes the
//! measured position as the target every PD period, so the servo's torque is `kp·0 − kd·q̇`, pure damping.

mod sim_backend;

pub use sim_backend::{Clock, SimBackend, SimBackendConfig};

use sim::{Disturbance, RobotState, NUM_JOINTS};

/// Why a backend call failed. `Copy` with static reasons so that the control thread can report it without allocating.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BackendError {
    /// A simulator-only operation (disturbances) asked of real hardware.
    #[error("not a simulated robot: {reason}")]
    NotSimulated { reason: &'static str },
    /// The robot or the simulation can no longer be trusted (bus loss, drive fault, physics blew up).
    #[error("robot fault: {reason}")]
    Fault { reason: &'static str },
}

/// What the control loop needs to know about the robot it drives, read once at start.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotInfo {
    /// Must equal the `robot` of every policy file loaded for it.
    pub name: String,
    /// The posture `stand` interpolates to (rad, joint order FL, FR, HL, HR × scap, hip, knee).
    pub standing: [f32; NUM_JOINTS],
    /// Joint position limits (rad).
    pub lower: [f32; NUM_JOINTS],
    pub upper: [f32; NUM_JOINTS],
    /// PD gains of the servo `write` feeds (N·m/rad, N·m·s/rad): the torque soft limit needs them.
    pub kp: f32,
    pub kd: f32,
    /// Peak torque (N·m) and speed (rad/s) of each joint's motor.
    pub torque_limit: [f32; NUM_JOINTS],
    pub velocity_limit: [f32; NUM_JOINTS],
    /// Base height that counts as standing again after a fall (m).
    pub success_height: f32,
}

impl RobotInfo {
    /// The description of a robot loaded by the `sim` crate (the same TOML + URDF describe the real one).
    pub fn from_sim(robot: &sim::Robot) -> RobotInfo {
        let act = robot.actuators();
        RobotInfo {
            name: robot.name().to_string(),
            standing: *robot.standing(),
            lower: robot.lower,
            upper: robot.upper,
            kp: act.kp,
            kd: act.kd,
            torque_limit: act.torque_limit,
            velocity_limit: act.velocity_limit,
            success_height: robot.success_height(),
        }
    }
}

/// A robot the control thread can drive: simulated or real. See the module docs for the calling sequence.
pub trait Backend: Send {
    /// The robot's description (name, standing posture, limits, gains).
    fn info(&self) -> &RobotInfo;

    /// The latest measured state. Called once per PD period, right before `write`.
    fn read(&mut self, out: &mut RobotState);

    /// PD position targets from now on (rad).
    fn write(&mut self, q_des: &[f32; NUM_JOINTS]);

    /// PD periods per second: the physics rate in simulation, the drive bus rate (typically 1 kHz) on hardware.
    fn pd_rate_hz(&self) -> f64;

    /// Advances one PD period; blocks until the period is over when the backend is paced to wall-clock time.
    fn tick_pd(&mut self) -> Result<(), BackendError>;

    /// Whether `tick_pd` follows wall-clock time (deadlines can be missed) or runs as fast as possible on a
    /// simulated clock (tests).
    fn is_paced(&self) -> bool {
        true
    }

    /// Applies a simulator disturbance (kick, push, flip, drop); hardware refuses with a reason.
    fn disturb(&mut self, d: &Disturbance) -> Result<(), BackendError>;

    /// True for simulators: disturbances work and nothing can be hurt.
    fn is_simulated(&self) -> bool;
}
