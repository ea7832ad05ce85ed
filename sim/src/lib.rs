//! The robot and its world: a 12-DoF quadruped loaded from URDF + TOML into rapier3d as a reduced-coordinate multibody,
//! torque-limited PD joints at 400 Hz, flat ground or stairs, random falls, domain randomisation, disturbances, and a
//! vectorised stepper for many environments in parallel. The observation builder and the action mapping that both
//! training and the robot use live here. No neural networks.

pub mod action;
pub mod disturbance;
pub mod env;
pub mod env_batch;
#[cfg(feature = "foxglove")]
pub mod episode_log;
pub mod error;
#[cfg(feature = "foxglove")]
pub mod foxglove;
pub mod init_state;
pub mod kinematics;
#[cfg(feature = "foxglove")]
pub mod log_view;
pub mod observation;
pub mod pd;
pub mod randomization;
pub mod render;
pub mod robot;
pub mod scene;
pub mod state;
pub mod terrain;
pub mod urdf;
pub mod world;

pub use action::{joint_targets, ACTION_DIM};
pub use disturbance::Disturbance;
pub use env::{Env, EnvConfig, StepOutcome};
pub use env_batch::{Buffers, EnvBatch, StepBuffers};
pub use error::{InvalidConfig, Result, SimError};
pub use init_state::{InitConfig, InitKind};
pub use kinematics::{Kinematics, LinkShape, Primitive};
pub use observation::{build_observation, ObsNoise, OBS_DIM};
pub use randomization::Randomization;
pub use rapier3d::math::{Pose, Rotation, Vector};
pub use robot::{OverlappingShapes, Robot, NUM_JOINTS, NUM_LEGS};
pub use state::RobotState;
pub use terrain::{Terrain, TerrainConfig};
pub use world::{BodyParams, Fault, PhysicsParams, World};
