//! What a published URDF needs before it becomes one rapier multibody: every fixed joint collapsed into its parent
//! (as MuJoCo's compiler and Isaac Gym do), so a massless root link, an IMU link or a `dont_collapse` foot link
//! become part of the body they are welded to, with one mass, one inertia and all their collision shapes.
//!
//! Vendor URDFs name frames freely; a name that the robot's TOML uses (the base, the feet) is resolved through
//! [`Collapsed::link_of`] to the body that carries it. Anything the simulator cannot use (a collision mesh, a joint
//! type it does not simulate) is refused with the element named.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs::{self, Geometry, JointType};
use std::collections::HashMap;

/// A URDF with its fixed joints collapsed.
pub struct Collapsed {
    pub robot: urdf_rs::Robot,
    /// Original link name → (name of the link that now carries it, the original link's frame in that link's frame).
    merged_into: HashMap<String, (String, Isometry3<f64>)>,
    /// Per link of `robot`, per collision element in order: the original link the element was written on.
    pub collision_sources: HashMap<String, Vec<String>>,
}

impl Collapsed {
    /// The link that carries the original link `name`, or `None` if the URDF has no such link.
    pub fn link_of(&self, name: &str) -> Option<&str> {
        if let Some((into, _)) = self.merged_into.get(name) {
            return Some(into);
        }
        self.robot
            .links
            .iter()
            .find(|l| l.name == name)
            .map(|l| l.name.as_str())
    }
}

/// Why a URDF cannot become one simulated multibody; the message names the element at fault.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// Not readable as URDF (urdf-rs says where).
    #[error(transparent)]
    Parse(#[from] urdf_rs::UrdfError),
    #[error(
        "link {link:?}: collision element {index} is a mesh ({filename}); only boxes, cylinders, capsules and \
         spheres are simulated: replace it by a primitive"
    )]
    MeshCollision {
        link: String,
        index: usize,
        filename: String,
    },
    #[error("link {link:?}: inertial mass {mass} is not a finite, non-negative number")]
    BadMass { link: String, mass: f64 },
    #[error(
        "joint {joint:?}: type {kind:?} is not simulated (only revolute, continuous and fixed joints)"
    )]
    UnsupportedJoint { joint: String, kind: JointType },
    #[error("joint {joint:?}: no link named {link:?}")]
    MissingLink { joint: String, link: String },
    #[error("joint {joint:?} joins link {link:?} to itself")]
    SelfJoint { joint: String, link: String },
    #[error("the links must form one tree with one root; roots: {roots:?}")]
    NotOneTree { roots: Vec<String> },
}

/// Reads the URDF text, refuses what cannot be simulated, and collapses its fixed joints.
pub fn collapse(text: &str) -> Result<Collapsed, UrdfError> {
    let mut robot = urdf_rs::read_from_string(text)?;
    for link in &mut robot.links {
        // A zero-sized box is what an empty `<geometry/>` reads as: it has no shape to collide with.
        link.collision.retain(
            |c| !matches!(&c.geometry, Geometry::Box { size } if size.0.iter().all(|&s| s == 0.0)),
        );
        for (i, c) in link.collision.iter().enumerate() {
            if let Geometry::Mesh { filename, .. } = &c.geometry {
                return Err(UrdfError::MeshCollision {
                    link: link.name.clone(),
                    index: i,
                    filename: filename.clone(),
                });
            }
        }
        if !(link.inertial.mass.value.is_finite() && link.inertial.mass.value >= 0.0) {
            return Err(UrdfError::BadMass {
                link: link.name.clone(),
                mass: link.inertial.mass.value,
            });
        }
    }
    for j in &robot.joints {
        match j.joint_type {
            JointType::Fixed | JointType::Revolute | JointType::Continuous => {}
            ref other => {
                return Err(UrdfError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: other.clone(),
                })
            }
        }
        for end in [&j.parent.link, &j.child.link] {
            if !robot.links.iter().any(|l| &l.name == end) {
                return Err(UrdfError::MissingLink {
                    joint: j.name.clone(),
                    link: end.clone(),
                });
            }
        }
    }
    let mut collision_sources: HashMap<String, Vec<String>> = robot
        .links
        .iter()
        .map(|l| (l.name.clone(), vec![l.name.clone(); l.collision.len()]))
        .collect();
    let mut merged_into: HashMap<String, (String, Isometry3<f64>)> = HashMap::new();
    while let Some(ji) = robot
        .joints
        .iter()
        .position(|j| j.joint_type == JointType::Fixed)
    {
        let joint = robot.joints.remove(ji);
        let (parent, child) = (joint.parent.link, joint.child.link);
        if parent == child {
            return Err(UrdfError::SelfJoint {
                joint: joint.name,
                link: parent,
            });
        }
        let t = iso(&joint.origin);
        let missing = |link: &String| UrdfError::MissingLink {
            joint: joint.name.clone(),
            link: link.clone(),
        };
        let ci = robot
            .links
            .iter()
            .position(|l| l.name == child)
            .ok_or_else(|| missing(&child))?;
        let c = robot.links.remove(ci);
        let p = robot
            .links
            .iter_mut()
            .find(|l| l.name == parent)
            .ok_or_else(|| missing(&parent))?;
        p.inertial = combine(&p.inertial, &c.inertial, &t);
        for mut col in c.collision {
            col.origin = pose(&(t * iso(&col.origin)));
            p.collision.push(col);
        }
        for mut vis in c.visual {
            vis.origin = pose(&(t * iso(&vis.origin)));
            p.visual.push(vis);
        }
        let sources = collision_sources.remove(&child).unwrap_or_default();
        collision_sources
            .entry(parent.clone())
            .or_default()
            .extend(sources);
        for j in robot.joints.iter_mut().filter(|j| j.parent.link == child) {
            j.parent.link = parent.clone();
            j.origin = pose(&(t * iso(&j.origin)));
        }
        for (into, frame) in merged_into.values_mut() {
            if *into == child {
                *into = parent.clone();
                *frame = t * *frame;
            }
        }
        merged_into.insert(child, (parent, t));
    }
    let roots: Vec<_> = robot
        .links
        .iter()
        .filter(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
        .map(|l| l.name.clone())
        .collect();
    if roots.len() != 1 {
        return Err(UrdfError::NotOneTree { roots });
    }
    Ok(Collapsed {
        robot,
        merged_into,
        collision_sources,
    })
}

fn iso(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, yaw] = p.rpy.0;
    // URDF's rpy: roll about x, then pitch about y, then yaw about z, all fixed axes: R = Rz Ry Rx.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(r, pi, yaw)),
    )
}

fn pose(i: &Isometry3<f64>) -> urdf_rs::Pose {
    let (r, p, y) = i.rotation.euler_angles();
    let t = i.translation.vector;
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3([t.x, t.y, t.z]),
        rpy: urdf_rs::Vec3([r, p, y]),
    }
}

fn inertia_matrix(i: &urdf_rs::Inertia) -> Matrix3<f64> {
    Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    )
}

/// The inertial of two bodies welded together, `b` given in a frame that is `t` in `a`'s link frame. The result is
/// at the joint centre of mass with the tensor in link axes (rpy zero), which also takes a rotated `<inertial>`
/// origin into account.
fn combine(a: &urdf_rs::Inertial, b: &urdf_rs::Inertial, t: &Isometry3<f64>) -> urdf_rs::Inertial {
    let parts = [(a, Isometry3::identity()), (b, *t)];
    let mass: f64 = parts.iter().map(|(p, _)| p.mass.value).sum();
    let placed: Vec<(f64, Vector3<f64>, Matrix3<f64>)> = parts
        .iter()
        .map(|(p, frame)| {
            let o = frame * iso(&p.origin);
            let r = o.rotation.to_rotation_matrix().into_inner();
            (
                p.mass.value,
                o.translation.vector,
                r * inertia_matrix(&p.inertia) * r.transpose(),
            )
        })
        .collect();
    let com = if mass > 0.0 {
        placed.iter().map(|(m, c, _)| c * *m).sum::<Vector3<f64>>() / mass
    } else {
        Vector3::zeros()
    };
    let mut inertia = Matrix3::zeros();
    for (m, c, i) in &placed {
        let d = c - com;
        // Parallel axes: I + m (|d|² E − d dᵀ).
        inertia += i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m;
    }
    urdf_rs::Inertial {
        origin: urdf_rs::Pose {
            xyz: urdf_rs::Vec3([com.x, com.y, com.z]),
            rpy: urdf_rs::Vec3([0.0; 3]),
        },
        mass: urdf_rs::Mass { value: mass },
        inertia: urdf_rs::Inertia {
            ixx: inertia[(0, 0)],
            ixy: inertia[(0, 1)],
            ixz: inertia[(0, 2)],
            iyy: inertia[(1, 1)],
            iyz: inertia[(1, 2)],
            izz: inertia[(2, 2)],
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const URDF: &str = r#"<robot name="t">
      <link name="root"><visual><geometry><box size="0.001 0.001 0.001"/></geometry></visual></link>
      <joint name="root_to_trunk" type="fixed"><parent link="root"/><child link="trunk"/></joint>
      <link name="trunk">
        <inertial><origin xyz="0 0 0"/><mass value="2"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
        <collision><geometry><box size="0.2 0.1 0.1"/></geometry></collision>
      </link>
      <joint name="imu" type="fixed"><origin xyz="0.5 0 0"/><parent link="trunk"/><child link="imu_link"/></joint>
      <link name="imu_link">
        <inertial><origin xyz="0.5 0 0"/><mass value="2"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
      </link>
      <joint name="hip" type="continuous"><origin xyz="0 0.1 0"/><parent link="imu_link"/><child link="leg"/><axis xyz="1 0 0"/></joint>
      <link name="leg">
        <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
      </link>
      <joint name="foot_fixed" type="fixed" dont_collapse="true"><origin xyz="0 0 -0.2"/><parent link="leg"/><child link="foot"/></joint>
      <link name="foot">
        <inertial><mass value="0.1"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
        <collision><geometry><sphere radius="0.02"/></geometry></collision>
      </link>
    </robot>"#;

    #[test]
    fn fixed_joints_become_one_body_with_mass_and_shapes() {
        let c = collapse(URDF).unwrap();
        let names: Vec<_> = c.robot.links.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["root", "leg"]);
        assert_eq!(c.robot.joints.len(), 1);
        assert_eq!(c.link_of("trunk"), Some("root"));
        assert_eq!(c.link_of("imu_link"), Some("root"));
        assert_eq!(c.link_of("foot"), Some("leg"));
        assert_eq!(c.link_of("nope"), None);
        let root = &c.robot.links[0];
        // 2 kg at the origin and 2 kg at x = 1 (the IMU link is 0.5 out, its mass 0.5 further).
        assert!((root.inertial.mass.value - 4.0).abs() < 1e-12);
        assert!((root.inertial.origin.xyz.0[0] - 0.5).abs() < 1e-12);
        // Parallel axes: 1 + 2·0.5² + 2·0.5² about y and z, x unchanged.
        assert!((root.inertial.inertia.iyy - 2.0).abs() < 1e-12);
        assert!((root.inertial.inertia.ixx - 1.0).abs() < 1e-12);
        // The hip now hangs from the merged root at the IMU's offset.
        let hip = &c.robot.joints[0];
        assert_eq!(hip.parent.link, "root");
        assert!((hip.origin.xyz.0[0] - 0.5).abs() < 1e-12);
        assert!((hip.origin.xyz.0[1] - 0.1).abs() < 1e-12);
        assert_eq!(c.collision_sources["root"], ["trunk"]);
        assert_eq!(c.collision_sources["leg"], ["foot"]);
        let foot = &c.robot.links[1].collision[0];
        assert!((foot.origin.xyz.0[2] + 0.2).abs() < 1e-12);
    }

    #[test]
    fn what_cannot_be_simulated_is_named() {
        let mesh = URDF.replace(
            r#"<sphere radius="0.02"/>"#,
            r#"<mesh filename="foot.stl"/>"#,
        );
        let e = collapse(&mesh).err().unwrap();
        assert!(matches!(e, UrdfError::MeshCollision { .. }), "{e:?}");
        let e = e.to_string();
        assert!(e.contains("link \"foot\"") && e.contains("mesh"), "{e}");
        let prismatic = URDF.replace(r#"type="continuous""#, r#"type="prismatic""#);
        let e = collapse(&prismatic).err().unwrap().to_string();
        assert!(
            e.contains("joint \"hip\"") && e.contains("Prismatic"),
            "{e}"
        );
        let dangling = URDF.replace(r#"<child link="leg"/>"#, r#"<child link="leg2"/>"#);
        let e = collapse(&dangling).err().unwrap().to_string();
        assert!(e.contains("no link named \"leg2\""), "{e}");
        let heavy = URDF.replace(r#"<mass value="1"/>"#, r#"<mass value="-1"/>"#);
        let e = collapse(&heavy).err().unwrap().to_string();
        assert!(e.contains("link \"leg\"") && e.contains("mass -1"), "{e}");
        let looped = URDF.replace(r#"<child link="trunk"/>"#, r#"<child link="root"/>"#);
        let e = collapse(&looped).err().unwrap().to_string();
        assert!(
            e.contains("joint \"root_to_trunk\" joins link \"root\""),
            "{e}"
        );
        assert!(matches!(collapse("<robot"), Err(UrdfError::Parse(_))));
    }
}
