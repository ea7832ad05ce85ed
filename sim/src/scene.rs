//! Turns a world into a scene for the software renderer: the robot's collision primitives and the terrain.

use crate::render::{Item, Scene, Shape};
use crate::terrain::Terrain;
use crate::world::World;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

const BODY: [u8; 3] = [70, 110, 170];
const LEG: [u8; 3] = [200, 200, 205];
const FOOT: [u8; 3] = [40, 40, 45];
const STAIRS: [u8; 3] = [150, 140, 120];

fn point(v: crate::Vector) -> Point3<f32> {
    Point3::new(v.x, v.y, v.z)
}

/// The robot and terrain of `world` as render items.
pub fn scene_of(world: &World) -> Scene {
    let mut items = Vec::new();
    for (c, is_foot) in world.robot_colliders() {
        let pose = c.position();
        let shape = c.shape();
        if let Some(b) = shape.as_ball() {
            items.push(Item {
                shape: Shape::Sphere {
                    center: point(pose.translation),
                    radius: b.radius,
                },
                color: if is_foot { FOOT } else { LEG },
            });
        } else if let Some(cap) = shape.as_capsule() {
            items.push(Item {
                shape: Shape::Capsule {
                    a: point(pose * cap.segment.a),
                    b: point(pose * cap.segment.b),
                    radius: cap.radius,
                },
                color: LEG,
            });
        } else if let Some(cube) = shape.as_cuboid() {
            let r = pose.rotation;
            let t = pose.translation;
            let iso = Isometry3::from_parts(
                Translation3::new(t.x, t.y, t.z),
                UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
            );
            let h = cube.half_extents;
            items.push(Item {
                shape: Shape::Cuboid {
                    pose: iso,
                    half_extents: Vector3::new(h.x, h.y, h.z),
                },
                color: BODY,
            });
        }
    }
    let ground = match world.terrain() {
        Terrain::Flat | Terrain::Plane => Some(0.0),
        stairs => {
            for (c, h) in stairs.boxes() {
                items.push(Item {
                    shape: Shape::Cuboid {
                        pose: Isometry3::translation(c[0], c[1], c[2]),
                        half_extents: Vector3::new(h[0], h[1], h[2]),
                    },
                    color: STAIRS,
                });
            }
            None
        }
    };
    Scene { items, ground }
}
