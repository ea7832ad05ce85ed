//! A robot description: the URDF (bodies, joints, limits, collision primitives) plus a TOML beside it for what URDF
//! cannot say (postures, actuator gains and limits, the hip/knee torque map, the success height).
//!
//! Any 12-DoF quadruped whose TOML names its joints in the order FL, FR, HL, HR × (scap, hip, knee) loads through here.

use crate::error::{Result, SimError};
use crate::pd::Actuators;
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Joints of a quadruped: 4 legs × (scap, hip, knee).
pub const NUM_JOINTS: usize = 12;
/// Legs in order FL, FR, HL, HR.
pub const NUM_LEGS: usize = 4;

/// The robot's TOML file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    pub name: String,
    /// Path of the URDF, relative to the TOML file.
    pub urdf: PathBuf,
    pub base_link: String,
    pub joints: Vec<String>,
    pub feet: Vec<String>,
    pub postures: Postures,
    pub actuators: Actuators,
    pub task: Task,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Postures {
    pub standing: [f32; NUM_JOINTS],
    pub sitting: [f32; NUM_JOINTS],
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Base height above the terrain that counts as recovered (m).
    pub success_height: f32,
}

/// A loaded robot: its description, joint limits, and a rapier template that each environment clones.
#[derive(Clone)]
pub struct Robot {
    pub config: RobotConfig,
    /// Joint position limits from the URDF, in joint order.
    pub lower: [f32; NUM_JOINTS],
    pub upper: [f32; NUM_JOINTS],
    pub total_mass: f32,
    /// Base height above flat ground at the standing posture, from forward kinematics (m).
    standing_height: f32,
    pub(crate) template: UrdfRobot,
    /// Index into `template.links` of the base and of each joint's child link, in joint order.
    pub(crate) base_link: usize,
    pub(crate) joint_links: [usize; NUM_JOINTS],
    /// Index into `template.links` of each foot link, and of the foot's sphere among its colliders.
    pub(crate) feet: [(usize, usize); NUM_LEGS],
}

impl std::fmt::Debug for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Robot")
            .field("name", &self.config.name)
            .field("total_mass", &self.total_mass)
            .finish_non_exhaustive()
    }
}

impl Robot {
    /// Loads a robot from its TOML file (which names the URDF beside it).
    pub fn load(toml_path: impl AsRef<Path>) -> Result<Self> {
        let toml_path = toml_path.as_ref();
        let text = std::fs::read_to_string(toml_path).map_err(|source| SimError::Io {
            path: toml_path.to_path_buf(),
            source,
        })?;
        let config: RobotConfig = toml::from_str(&text).map_err(|e| SimError::Toml {
            path: toml_path.to_path_buf(),
            message: e.to_string(),
        })?;
        let urdf_path = toml_path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join(&config.urdf);
        let urdf = std::fs::read_to_string(&urdf_path).map_err(|source| SimError::Io {
            path: urdf_path.clone(),
            source,
        })?;
        Self::from_parts(config, &urdf, &urdf_path)
    }

    /// The robot shipped with the repository (AiDIN-VIII class, 60 kg).
    pub fn aidin8() -> Result<Self> {
        Self::load(Self::shipped_dir().join("aidin8.toml"))
    }

    /// The directory holding the shipped robot descriptions.
    pub fn shipped_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")
    }

    /// Builds a robot from an already parsed TOML and the URDF text; `urdf_path` only names it in errors.
    pub fn from_parts(config: RobotConfig, urdf: &str, urdf_path: &Path) -> Result<Self> {
        let bad = |message: String| SimError::Robot {
            name: config.name.clone(),
            message,
        };
        config.actuators.validate().map_err(bad)?;
        if !(config.task.success_height.is_finite() && config.task.success_height > 0.0) {
            return Err(bad(format!(
                "task.success_height must be > 0, got {}",
                config.task.success_height
            )));
        }
        if config.joints.len() != NUM_JOINTS {
            return Err(bad(format!(
                "expected {NUM_JOINTS} joints (FL, FR, HL, HR × scap, hip, knee), the TOML lists {}",
                config.joints.len()
            )));
        }
        if config.feet.len() != NUM_LEGS {
            return Err(bad(format!(
                "expected {NUM_LEGS} feet, the TOML lists {}",
                config.feet.len()
            )));
        }
        let options = UrdfLoaderOptions {
            // Contacts between links joined by a joint are off; all other self-contacts stay on.
            enable_joint_collisions: false,
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..Default::default()
        };
        let (template, urdf_robot) =
            UrdfRobot::from_str(urdf, options, Path::new(".")).map_err(|e| SimError::Urdf {
                path: urdf_path.to_path_buf(),
                message: e.to_string(),
            })?;
        let link_index = |name: &str| -> Result<usize> {
            template
                .links
                .iter()
                .position(|l| urdf_robot.links[l.urdf_link_index].name == name)
                .ok_or_else(|| bad(format!("no link named {name:?} in the URDF")))
        };
        let base_link = link_index(&config.base_link)?;
        let mut joint_links = [0; NUM_JOINTS];
        let mut lower = [0.0; NUM_JOINTS];
        let mut upper = [0.0; NUM_JOINTS];
        for (i, name) in config.joints.iter().enumerate() {
            let joint = template
                .joints
                .iter()
                .find(|j| urdf_robot.joints[j.urdf_joint_index].name == *name)
                .ok_or_else(|| bad(format!("no joint named {name:?} in the URDF")))?;
            let src = &urdf_robot.joints[joint.urdf_joint_index];
            if !matches!(src.joint_type, rapier3d_urdf::urdf_rs::JointType::Revolute) {
                return Err(bad(format!("joint {name:?} must be revolute")));
            }
            if src.limit.lower.partial_cmp(&src.limit.upper) != Some(std::cmp::Ordering::Less) {
                return Err(bad(format!(
                    "joint {name:?} has no valid limits ({} .. {})",
                    src.limit.lower, src.limit.upper
                )));
            }
            joint_links[i] = joint.link2;
            lower[i] = src.limit.lower as f32;
            upper[i] = src.limit.upper as f32;
        }
        let mut feet = [(0, 0); NUM_LEGS];
        for (i, name) in config.feet.iter().enumerate() {
            let link = link_index(name)?;
            let ball = template.links[link]
                .colliders
                .iter()
                .position(|c| c.collider.shape().as_ball().is_some())
                .ok_or_else(|| bad(format!("foot link {name:?} has no sphere collision shape")))?;
            feet[i] = (link, ball);
        }
        for (name, posture) in [
            ("standing", &config.postures.standing),
            ("sitting", &config.postures.sitting),
        ] {
            for (j, &q) in posture.iter().enumerate() {
                if !(lower[j]..=upper[j]).contains(&q) {
                    return Err(bad(format!(
                        "postures.{name}[{j}] = {q} is outside the limits of {} ({} .. {})",
                        config.joints[j], lower[j], upper[j]
                    )));
                }
            }
        }
        let total_mass = urdf_robot
            .links
            .iter()
            .map(|l| l.inertial.mass.value as f32)
            .sum();
        let mut robot = Self {
            config,
            lower,
            upper,
            total_mass,
            standing_height: 0.0,
            template,
            base_link,
            joint_links,
            feet,
        };
        robot.standing_height = robot.kinematic_height(&robot.config.postures.standing.clone());
        Ok(robot)
    }

    /// Base height above flat ground when the lowest foot touches it, upright, joints at `q`.
    pub fn kinematic_height(&self, q: &[f32; NUM_JOINTS]) -> f32 {
        let z0 = 10.0;
        let w = crate::world::World::new(
            std::sync::Arc::new(self.clone()),
            crate::terrain::Terrain::Flat,
            &crate::world::PhysicsParams::default(),
            crate::world::BodyParams::default(),
            crate::Pose::from_translation(crate::Vector::new(0.0, 0.0, z0)),
            q,
        );
        let lowest = w
            .robot_colliders()
            .filter(|(_, foot)| *foot)
            .map(|(c, _)| c.translation().z - c.shape().as_ball().map_or(0.0, |b| b.radius))
            .fold(f32::INFINITY, f32::min);
        z0 - lowest
    }

    pub fn standing_height(&self) -> f32 {
        self.standing_height
    }

    pub fn name(&self) -> &str {
        &self.config.name
    }

    pub fn actuators(&self) -> &Actuators {
        &self.config.actuators
    }

    pub fn standing(&self) -> &[f32; NUM_JOINTS] {
        &self.config.postures.standing
    }

    pub fn sitting(&self) -> &[f32; NUM_JOINTS] {
        &self.config.postures.sitting
    }

    pub fn success_height(&self) -> f32 {
        self.config.task.success_height
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aidin8_matches_the_paper() {
        let r = Robot::aidin8().unwrap();
        assert!((r.total_mass - 60.0).abs() <= 1.0, "mass {}", r.total_mass);
        assert_eq!(r.config.joints[0], "FL_scap");
        assert_eq!(r.config.joints[11], "HR_knee");
        assert_eq!(r.actuators().kp, 200.0);
        assert_eq!(r.actuators().torque_limit, 89.8);
        assert_eq!(r.success_height(), 0.55);
        assert!(
            (0.60..=0.65).contains(&r.standing_height()),
            "{}",
            r.standing_height()
        );
        assert!(r.kinematic_height(r.sitting()) < 0.4);
    }

    #[test]
    fn second_robot_loads_through_the_same_path() {
        let r = Robot::load(Robot::shipped_dir().join("mini12.toml")).unwrap();
        assert!((r.total_mass - 12.0).abs() < 0.5, "mass {}", r.total_mass);
    }

    fn config() -> RobotConfig {
        let text = std::fs::read_to_string(Robot::shipped_dir().join("aidin8.toml")).unwrap();
        toml::from_str(&text).unwrap()
    }

    fn urdf() -> String {
        std::fs::read_to_string(Robot::shipped_dir().join("aidin8.urdf")).unwrap()
    }

    #[test]
    fn bad_descriptions_are_refused_with_a_reason() {
        let p = Path::new("x.urdf");
        let mut c = config();
        c.joints[3] = "nope".into();
        let e = Robot::from_parts(c, &urdf(), p).unwrap_err().to_string();
        assert!(e.contains("no joint named \"nope\""), "{e}");

        let mut c = config();
        c.joints.pop();
        let e = Robot::from_parts(c, &urdf(), p).unwrap_err().to_string();
        assert!(e.contains("expected 12 joints"), "{e}");

        let mut c = config();
        c.postures.standing[2] = 1.0;
        let e = Robot::from_parts(c, &urdf(), p).unwrap_err().to_string();
        assert!(e.contains("outside the limits"), "{e}");

        let e = Robot::from_parts(config(), "<robot", p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("invalid URDF"), "{e}");

        let e = Robot::load("/nonexistent/robot.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot read"), "{e}");
    }
}
