//! A robot description: the URDF (bodies, joints, limits, collision primitives) plus a TOML beside it for what URDF
//! cannot say (postures, joint order, actuator gains, the success height).
//!
//! Any 12-DoF quadruped whose TOML names its joints in the order FL, FR, HL, HR × (scap, hip, knee) loads through here,
//! URDFs as vendors publish them included: fixed joints are collapsed into the body they weld (see [`crate::urdf`]),
//! each joint's torque and speed limits come from its `<limit>` unless the TOML overrides them, and `continuous`
//! joints work in [−π, π].

use crate::error::{Result, SimError};
use crate::pd::{ActuatorConfig, Actuators};
use rapier3d::prelude::*;
use rapier3d_urdf::{urdf_rs::JointType, UrdfLoaderOptions, UrdfRobot};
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
    /// The link whose pose is the robot's base pose (any link welded to the trunk: a massless root link is fine).
    pub base_link: String,
    pub joints: Vec<String>,
    /// The link of each leg that carries the foot's sphere collision shape (a foot link fixed to the shank is fine).
    pub feet: Vec<String>,
    pub postures: Postures,
    pub actuators: ActuatorConfig,
    #[serde(default)]
    pub task: Task,
    /// What to do with collision shapes that overlap a shape of another link at the standing posture (rotor
    /// cylinders inside a trunk box, say): they would be permanent self-contacts.
    #[serde(default)]
    pub overlapping_shapes: OverlappingShapes,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OverlappingShapes {
    /// Refuse the description, naming the shapes.
    #[default]
    Refuse,
    /// Drop the smaller shape of each overlapping pair (it lies inside the other and adds no contact).
    DropSmaller,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Postures {
    pub standing: [f32; NUM_JOINTS],
    pub sitting: [f32; NUM_JOINTS],
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Base height above the terrain that counts as recovered (m); [`DEFAULT_SUCCESS_FRACTION`] of the height the
    /// robot stands at under its PD servos when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success_height: Option<f32>,
}

/// The success height as a fraction of the standing height under PD when the TOML gives none: the paper's 0.55 m
/// on its robot, which stands at 0.607 m.
pub const DEFAULT_SUCCESS_FRACTION: f32 = 0.9;

/// A loaded robot: its description, joint limits, and a rapier template that each environment clones.
#[derive(Clone)]
pub struct Robot {
    pub config: RobotConfig,
    /// The actuators with every per-joint limit resolved (TOML over URDF).
    pub actuators: Actuators,
    /// Joint position limits from the URDF, in joint order ([−π, π] for a continuous joint).
    pub lower: [f32; NUM_JOINTS],
    pub upper: [f32; NUM_JOINTS],
    pub total_mass: f32,
    /// Base height above flat ground at the standing posture, from forward kinematics (m).
    standing_height: f32,
    /// Base height the robot settles at standing on flat ground under its PD servos (m).
    pd_standing_height: f32,
    success_height: f32,
    pub(crate) template: UrdfRobot,
    /// Index into `template.links` of the base and of each joint's child link, in joint order.
    pub(crate) base_link: usize,
    pub(crate) joint_links: [usize; NUM_JOINTS],
    /// Index into `template.links` of each foot link, and of the foot's sphere among its colliders.
    pub(crate) feet: [(usize, usize); NUM_LEGS],
    /// Pairs of `template.links` indices joined by a joint (their contacts are off).
    pub(crate) joined: Vec<(usize, usize)>,
    /// Link names of `template.links`, for messages.
    link_names: Vec<String>,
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
        Self::load(Self::default_toml())
    }

    /// The description every binary's `--robot` defaults to: the shipped aidin8.
    pub fn default_toml() -> PathBuf {
        Self::shipped_dir().join("aidin8.toml")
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
        if let Some(h) = config.task.success_height {
            if !(h.is_finite() && h > 0.0) {
                return Err(bad(format!("task.success_height must be > 0, got {h}")));
            }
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
        let collapsed = crate::urdf::collapse(urdf).map_err(|source| SimError::Urdf {
            path: urdf_path.to_path_buf(),
            source,
        })?;
        let src = &collapsed.robot;
        let options = UrdfLoaderOptions {
            // Contacts between links joined by a joint are off; all other self-contacts stay on.
            enable_joint_collisions: false,
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            // Fixed joints are already collapsed; keep every remaining link so indices match `src.links`.
            squeeze_empty_fixed_links: false,
            ..Default::default()
        };
        let mut template = UrdfRobot::from_robot(src, options, Path::new("."));
        let link_names: Vec<String> = template
            .links
            .iter()
            .map(|l| src.links[l.urdf_link_index].name.clone())
            .collect();
        let link_index = |name: &str, what: &str| -> Result<usize> {
            let carrier = collapsed
                .link_of(name)
                .ok_or_else(|| bad(format!("{what}: no link named {name:?} in the URDF")))?;
            Ok(link_names
                .iter()
                .position(|n| n == carrier)
                .expect("every collapsed link is a template link"))
        };
        let base_link = link_index(&config.base_link, "base_link")?;
        for (li, l) in template.links.iter().enumerate() {
            let moving = template.joints.iter().any(|j| j.link2 == li) || li == base_link;
            let mass = src.links[l.urdf_link_index].inertial.mass.value;
            if moving && mass <= 0.0 {
                return Err(bad(format!(
                    "link {:?} (with everything welded to it) has no mass: a simulated body needs an <inertial>",
                    link_names[li]
                )));
            }
        }
        let mut joint_links = [0; NUM_JOINTS];
        let mut lower = [0.0; NUM_JOINTS];
        let mut upper = [0.0; NUM_JOINTS];
        let mut effort = [0.0; NUM_JOINTS];
        let mut velocity = [0.0; NUM_JOINTS];
        for (i, name) in config.joints.iter().enumerate() {
            let joint = template
                .joints
                .iter()
                .find(|j| src.joints[j.urdf_joint_index].name == *name)
                .ok_or_else(|| {
                    bad(format!(
                        "no revolute or continuous joint named {name:?} in the URDF"
                    ))
                })?;
            let j = &src.joints[joint.urdf_joint_index];
            let (lo, hi) = match j.joint_type {
                JointType::Revolute => (j.limit.lower, j.limit.upper),
                JointType::Continuous => (-std::f64::consts::PI, std::f64::consts::PI),
                ref t => return Err(bad(format!("joint {name:?} is {t:?}, not revolute"))),
            };
            if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
                return Err(bad(format!(
                    "joint {name:?} has no valid limits ({lo} .. {hi})"
                )));
            }
            joint_links[i] = joint.link2;
            lower[i] = lo as f32;
            upper[i] = hi as f32;
            effort[i] = j.limit.effort as f32;
            velocity[i] = j.limit.velocity as f32;
        }
        let actuators = config
            .actuators
            .resolve(&effort, &velocity, &config.joints)
            .map_err(|e| bad(e.0))?;
        let mut feet = [(0, 0); NUM_LEGS];
        for (i, name) in config.feet.iter().enumerate() {
            let link = link_index(name, "feet")?;
            let sources = &collapsed.collision_sources[&link_names[link]];
            let ball = template.links[link]
                .colliders
                .iter()
                .enumerate()
                .position(|(ci, c)| {
                    sources.get(ci).map(String::as_str) == Some(name.as_str())
                        && c.collider.shape().as_ball().is_some()
                })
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
        let total_mass = src.links.iter().map(|l| l.inertial.mass.value as f32).sum();
        let joined = template.joints.iter().map(|j| (j.link1, j.link2)).collect();
        // Nothing in a template needs its URDF visuals (meshes we do not load).
        for l in &mut template.links {
            for c in &mut l.colliders {
                c.visual = None;
            }
        }
        let mut robot = Self {
            config,
            actuators,
            lower,
            upper,
            total_mass,
            standing_height: 0.0,
            pd_standing_height: 0.0,
            success_height: 0.0,
            template,
            base_link,
            joint_links,
            feet,
            joined,
            link_names,
        };
        robot.resolve_overlaps()?;
        robot.standing_height = robot.kinematic_height(&robot.config.postures.standing.clone());
        robot.pd_standing_height = robot.settle_standing()?;
        robot.success_height = robot
            .config
            .task
            .success_height
            .unwrap_or(DEFAULT_SUCCESS_FRACTION * robot.pd_standing_height);
        if robot.success_height >= robot.pd_standing_height {
            return Err(SimError::Robot {
                name: robot.config.name.clone(),
                message: format!(
                    "task.success_height {} m is not below the height it stands at under PD, {:.3} m",
                    robot.success_height, robot.pd_standing_height
                ),
            });
        }
        Ok(robot)
    }

    /// Finds collision shapes of links that are not joined to each other but overlap at the standing posture, and
    /// refuses them or drops the smaller of each pair, as the TOML says.
    fn resolve_overlaps(&mut self) -> Result<()> {
        loop {
            let w = self.posed_world(&self.config.postures.standing.clone());
            let Some(((l1, c1, v1), (l2, c2, v2))) = w.overlapping_shapes().next() else {
                return Ok(());
            };
            let name = |l: usize, c: usize| format!("link {:?} shape {c}", self.link_names[l]);
            if self.config.overlapping_shapes == OverlappingShapes::Refuse {
                return Err(SimError::Robot {
                    name: self.config.name.clone(),
                    message: format!(
                        "{} and {} overlap at the standing posture (a permanent self-contact); set \
                         overlapping_shapes = \"drop_smaller\" in the TOML to drop the smaller one",
                        name(l1, c1),
                        name(l2, c2)
                    ),
                });
            }
            let (l, c) = if v1 <= v2 { (l1, c1) } else { (l2, c2) };
            if self.feet.contains(&(l, c)) {
                return Err(SimError::Robot {
                    name: self.config.name.clone(),
                    message: format!(
                        "the foot sphere {} overlaps {} at the standing posture",
                        name(l, c),
                        if (l, c) == (l1, c1) {
                            name(l2, c2)
                        } else {
                            name(l1, c1)
                        }
                    ),
                });
            }
            self.template.links[l].colliders.remove(c);
            for foot in self.feet.iter_mut().filter(|f| f.0 == l && f.1 > c) {
                foot.1 -= 1;
            }
        }
    }

    /// Stands the robot on flat ground at its standing posture for 1.5 s of PD control and returns the base height
    /// it settles at; an error if it does not stay up.
    fn settle_standing(&self) -> Result<f32> {
        let bad = |message: String| SimError::Robot {
            name: self.config.name.clone(),
            message,
        };
        let q = self.config.postures.standing;
        let mut w = crate::world::World::new(
            std::sync::Arc::new(self.clone()),
            crate::terrain::Terrain::Flat,
            &crate::world::PhysicsParams::default(),
            crate::world::BodyParams::default(),
            crate::Pose::from_translation(crate::Vector::new(
                0.0,
                0.0,
                self.standing_height + 0.005,
            )),
            &q,
        );
        for _ in 0..600 {
            w.step().map_err(|f| {
                bad(format!(
                    "standing under PD at postures.standing faults: {f:?}"
                ))
            })?;
        }
        let h = w.state().height;
        if h.is_nan() || h <= 0.5 * self.standing_height {
            return Err(bad(format!(
                "does not stand under PD at postures.standing: the base sinks to {h:.3} m of {:.3} m \
                 (gains too soft for the weight?)",
                self.standing_height
            )));
        }
        Ok(h)
    }

    /// The base height the robot stands at under its PD servos on flat ground (m).
    pub fn pd_standing_height(&self) -> f32 {
        self.pd_standing_height
    }

    /// The robot upright 10 m above flat ground, joints at `q`, at rest.
    fn posed_world(&self, q: &[f32; NUM_JOINTS]) -> crate::world::World {
        crate::world::World::new(
            std::sync::Arc::new(self.clone()),
            crate::terrain::Terrain::Flat,
            &crate::world::PhysicsParams::default(),
            crate::world::BodyParams::default(),
            crate::Pose::from_translation(crate::Vector::new(0.0, 0.0, 10.0)),
            q,
        )
    }

    /// Whether template links `a` and `b` are joined by a joint.
    pub(crate) fn joined(&self, a: usize, b: usize) -> bool {
        self.joined
            .iter()
            .any(|&(p, c)| (p, c) == (a, b) || (c, p) == (a, b))
    }

    /// Name of a template link.
    pub fn link_name(&self, link: usize) -> &str {
        &self.link_names[link]
    }

    /// Base height above flat ground when the lowest foot touches it, upright, joints at `q`.
    pub fn kinematic_height(&self, q: &[f32; NUM_JOINTS]) -> f32 {
        let z0 = 10.0;
        let w = self.posed_world(q);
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
        &self.actuators
    }

    /// The same robot with its torques clipped by `model` instead of its TOML's (`--actuators`); `motor` needs an
    /// invertible torque map.
    pub fn with_actuator_model(mut self, model: crate::pd::ActuatorModel) -> crate::Result<Self> {
        self.actuators.set_model(model)?;
        Ok(self)
    }

    pub fn standing(&self) -> &[f32; NUM_JOINTS] {
        &self.config.postures.standing
    }

    pub fn sitting(&self) -> &[f32; NUM_JOINTS] {
        &self.config.postures.sitting
    }

    pub fn success_height(&self) -> f32 {
        self.success_height
    }

    /// Which way each leg's knee bends, read off the standing posture: −1 where the knee angle is negative (its
    /// extension is toward +), +1 where it is positive. Scripted references move hips and knees in this sense, so
    /// the same numbers fold or extend every leg alike, whichever way its knee points.
    pub fn knee_bend(&self) -> [f32; NUM_LEGS] {
        std::array::from_fn(|leg| {
            if self.standing()[3 * leg + 2] < 0.0 {
                -1.0
            } else {
                1.0
            }
        })
    }

    /// The range a random start draws joint `j` from: its limits, within one turn around the standing posture.
    /// Vendors write wide limits for joints that only cables stop (ANYmal B: ±3π); three turns of a leg are not a
    /// posture a fall leaves it in, and the PD servos would unwind them the long way.
    pub fn start_range(&self, j: usize) -> (f32, f32) {
        let pi = std::f32::consts::PI;
        let s = self.standing()[j];
        (self.lower[j].max(s - pi), self.upper[j].min(s + pi))
    }

    /// Clamps joint targets into the joints' position limits.
    pub fn clamp_to_limits(&self, q: &mut [f32; NUM_JOINTS]) {
        for (j, v) in q.iter_mut().enumerate() {
            *v = v.clamp(self.lower[j], self.upper[j]);
        }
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
        assert_eq!(r.actuators().torque_limit, [89.8; NUM_JOINTS]);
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
        assert!(e.contains("joint named \"nope\""), "{e}");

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

        // Gains far too soft for 60 kg: it cannot hold its standing posture.
        let mut c = config();
        c.actuators.kp = Some(1.0);
        c.actuators.kd = Some(0.1);
        let e = Robot::from_parts(c, &urdf(), p).unwrap_err().to_string();
        assert!(
            e.contains("robot description aidin8") && e.contains("under PD at postures.standing"),
            "{e}"
        );

        let e = Robot::load("/nonexistent/robot.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot read"), "{e}");
    }
}
