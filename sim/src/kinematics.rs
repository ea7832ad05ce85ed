//! Forward kinematics of the robot description without a physics world: every link's pose from the base pose and
//! the joint angles, and each link's collision primitives in its own frame. Logs and 3D views draw the robot from
//! these; the physics world composes its links the same way (rapier's multibody: parent · frame₁ · R_x(q) · frame₂⁻¹).

use crate::robot::{Robot, NUM_JOINTS};
use crate::{Pose, Rotation, Vector};

/// One link below the base: its parent, the joint frames, and the actuated joint that moves it (none: fixed).
#[derive(Clone, Debug)]
struct Step {
    parent: usize,
    child: usize,
    frame1: Pose,
    frame2_inv: Pose,
    joint: Option<usize>,
}

/// A collision primitive in its link's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primitive {
    Sphere {
        radius: f32,
    },
    /// Along the local z axis from −half_length to +half_length (the pose is turned so).
    Capsule {
        half_length: f32,
        radius: f32,
    },
    Cuboid {
        half_extents: [f32; 3],
    },
    /// Along the local z axis (the pose is turned so).
    Cylinder {
        half_height: f32,
        radius: f32,
    },
}

/// One collision shape of a link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkShape {
    /// Its pose in the link's frame.
    pub pose: Pose,
    pub primitive: Primitive,
    /// Whether it is a foot's contact sphere.
    pub foot: bool,
}

/// The kinematic tree of a robot, parents before children.
#[derive(Clone, Debug)]
pub struct Kinematics {
    base: usize,
    links: usize,
    steps: Vec<Step>,
}

impl Kinematics {
    pub fn new(robot: &Robot) -> Self {
        let t = &robot.template;
        let mut pending: Vec<Step> = t
            .joints
            .iter()
            .map(|j| Step {
                parent: j.link1,
                child: j.link2,
                frame1: j.joint.local_frame1,
                frame2_inv: j.joint.local_frame2.inverse(),
                joint: robot.joint_links.iter().position(|&l| l == j.link2),
            })
            .collect();
        // Order by depth from the base: a link's pose is known before its children's.
        let mut known = vec![false; t.links.len()];
        known[robot.base_link] = true;
        let mut steps = Vec::with_capacity(pending.len());
        while !pending.is_empty() {
            let before = pending.len();
            pending.retain(|s| {
                if known[s.parent] {
                    known[s.child] = true;
                    steps.push(s.clone());
                    false
                } else {
                    true
                }
            });
            if pending.len() == before {
                // Links not connected to the base (a loaded robot is a tree from its base: not reached).
                break;
            }
        }
        Self {
            base: robot.base_link,
            links: t.links.len(),
            steps,
        }
    }

    /// Number of links (the robot's link indices, as [`Robot::link_name`] names them).
    pub fn len(&self) -> usize {
        self.links
    }

    pub fn is_empty(&self) -> bool {
        self.links == 0
    }

    pub fn base(&self) -> usize {
        self.base
    }

    /// The parent of each link (none for the base), for a frame tree.
    pub fn parents(&self) -> Vec<Option<usize>> {
        let mut p = vec![None; self.links];
        for s in &self.steps {
            p[s.child] = Some(s.parent);
        }
        p
    }

    /// Each link's pose relative to its parent (the base's: `base` itself), written into `out` (resized to
    /// [`len`](Self::len)); no allocation once `out` has the length.
    pub fn local_poses(&self, base: &Pose, q: &[f32; NUM_JOINTS], out: &mut Vec<Pose>) {
        out.resize(self.links, Pose::IDENTITY);
        out[self.base] = *base;
        for s in &self.steps {
            let turn = s.joint.map_or(Rotation::IDENTITY, |j| {
                Rotation::from_axis_angle(Vector::X, q[j])
            });
            out[s.child] = s.frame1 * Pose::from_rotation(turn) * s.frame2_inv;
        }
    }

    /// Each link's pose in the world, written into `out`.
    pub fn world_poses(&self, base: &Pose, q: &[f32; NUM_JOINTS], out: &mut Vec<Pose>) {
        self.local_poses(base, q, out);
        for s in &self.steps {
            out[s.child] = out[s.parent] * out[s.child];
        }
    }
}

impl Robot {
    /// The collision shapes of template link `link`, in the link's frame.
    pub fn link_shapes(&self, link: usize) -> Vec<LinkShape> {
        let Some(l) = self.template.links.get(link) else {
            return Vec::new();
        };
        let along_z = Pose::from_rotation(Rotation::from_rotation_arc(Vector::Z, Vector::Y));
        l.colliders
            .iter()
            .enumerate()
            .filter_map(|(ci, c)| {
                // A template collider is not attached yet: its position is the one in the link's frame.
                let pose = *c.collider.position();
                let shape = c.collider.shape();
                let foot = self.feet.contains(&(link, ci));
                let (pose, primitive) = if let Some(b) = shape.as_ball() {
                    (pose, Primitive::Sphere { radius: b.radius })
                } else if let Some(cap) = shape.as_capsule() {
                    let (a, b) = (cap.segment.a, cap.segment.b);
                    let mid = (a + b) * 0.5;
                    let dir = (b - a).try_normalize().unwrap_or(Vector::Z);
                    let turn = Rotation::from_rotation_arc(Vector::Z, dir);
                    (
                        pose * Pose::from_parts(mid, turn),
                        Primitive::Capsule {
                            half_length: 0.5 * (b - a).length(),
                            radius: cap.radius,
                        },
                    )
                } else if let Some(cube) = shape.as_cuboid() {
                    let h = cube.half_extents;
                    (
                        pose,
                        Primitive::Cuboid {
                            half_extents: [h.x, h.y, h.z],
                        },
                    )
                } else if let Some(cyl) = shape.as_cylinder() {
                    // rapier's cylinders stand along their local y axis.
                    (
                        pose * along_z,
                        Primitive::Cylinder {
                            half_height: cyl.half_height,
                            radius: cyl.radius,
                        },
                    )
                } else {
                    return None;
                };
                Some(LinkShape {
                    pose,
                    primitive,
                    foot,
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{BodyParams, PhysicsParams, World};
    use rand::{Rng, SeedableRng};
    use std::sync::Arc;

    #[test]
    fn link_poses_match_the_physics_worlds_colliders_for_every_shipped_robot() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for name in ["aidin8", "mini12", "a1", "anymal_b"] {
            let robot =
                Arc::new(Robot::load(Robot::shipped_dir().join(format!("{name}.toml"))).unwrap());
            let kin = Kinematics::new(&robot);
            assert_eq!(
                kin.parents().iter().filter(|p| p.is_none()).count(),
                1,
                "{name}"
            );
            for _ in 0..5 {
                let q: [f32; NUM_JOINTS] = std::array::from_fn(|j| {
                    let (lo, hi) = robot.start_range(j);
                    rng.random_range(lo..=hi)
                });
                let base = Pose::from_parts(
                    Vector::new(0.3, -0.2, 5.0),
                    crate::init_state::uniform_rotation(&mut rng),
                );
                let world = World::new(
                    robot.clone(),
                    crate::Terrain::Flat,
                    &PhysicsParams::default(),
                    BodyParams::default(),
                    base,
                    &q,
                );
                let mut poses = Vec::new();
                kin.world_poses(&world.base_pose(), &q, &mut poses);
                let mut checked = 0;
                for (c, _) in world.robot_colliders() {
                    let link = ((c.user_data >> 8) & 0xff_ffff) as usize;
                    let ci = ((c.user_data >> 32) & 0xffff_ffff) as usize;
                    let local = *robot.template.links[link].colliders[ci].collider.position();
                    let want = c.position();
                    let got = poses[link] * local;
                    let dp = (got.translation - want.translation).length();
                    // (acos of a quaternion dot is too coarse in f32 near identity: compare turned axes.)
                    let dr = [Vector::X, Vector::Y, Vector::Z]
                        .iter()
                        .map(|&a| (got.rotation * a - want.rotation * a).length())
                        .fold(0.0, f32::max);
                    assert!(dp < 1e-4 && dr < 1e-4, "{name} link {link}: {dp} m, {dr}");
                    checked += 1;
                }
                assert!(checked > 12, "{name}: {checked} colliders");
            }
        }
    }

    #[test]
    fn every_link_shape_is_a_primitive_and_each_foot_has_its_sphere() {
        for name in ["aidin8", "a1", "anymal_b"] {
            let robot = Robot::load(Robot::shipped_dir().join(format!("{name}.toml"))).unwrap();
            let kin = Kinematics::new(&robot);
            let shapes: Vec<LinkShape> =
                (0..kin.len()).flat_map(|l| robot.link_shapes(l)).collect();
            assert_eq!(shapes.iter().filter(|s| s.foot).count(), 4, "{name}");
            assert!(shapes
                .iter()
                .filter(|s| s.foot)
                .all(|s| matches!(s.primitive, Primitive::Sphere { radius } if radius > 0.0)));
            let colliders: usize = robot.template.links.iter().map(|l| l.colliders.len()).sum();
            assert_eq!(shapes.len(), colliders, "{name}: a shape left out");
        }
    }
}
