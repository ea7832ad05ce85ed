//! A log's 3D channels drawn back by the software renderer (feature `foxglove`): the frame transforms and scene
//! updates of an MCAP log — an agent's, `sim drop --mcap`'s or `trainer eval --record`'s — decoded with the SDK's
//! schemas and turned into [`Scene`]s, one per transforms message. What `sim view` draws is only what the log holds,
//! so a picture from it shows what Foxglove's 3D panel is given.

use crate::foxglove::WORLD_FRAME;
use crate::render::{Item, Scene, Shape};
use foxglove::messages::{FrameTransforms, SceneEntity, SceneUpdate};
use foxglove::Decode;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;

/// Why a log cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("not a readable MCAP file: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("message {index} on {topic} does not decode as {schema}: {message}")]
    Decode {
        index: usize,
        topic: String,
        schema: String,
        message: String,
    },
    #[error("the log has no foxglove.FrameTransforms messages (recorded without the robot's description?)")]
    NoTransforms,
    #[error("the log has no foxglove.SceneUpdate with the robot's shapes")]
    NoScene,
}

/// One drawn instant of a log.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Log time (ns).
    pub time_ns: u64,
    pub scene: Scene,
    /// Where the robot's base is (the frame hanging from `world`), for a camera to follow.
    pub base: Point3<f32>,
}

fn iso(
    p: Option<&foxglove::messages::Vector3>,
    q: Option<&foxglove::messages::Quaternion>,
) -> Isometry3<f32> {
    let t = p.map_or(Translation3::identity(), |v| {
        Translation3::new(v.x as f32, v.y as f32, v.z as f32)
    });
    let r = q.map_or(UnitQuaternion::identity(), |q| {
        UnitQuaternion::from_quaternion(Quaternion::new(
            q.w as f32, q.x as f32, q.y as f32, q.z as f32,
        ))
    });
    Isometry3::from_parts(t, r)
}

fn rgb(c: Option<&foxglove::messages::Color>) -> [u8; 3] {
    c.map_or([200, 200, 200], |c| {
        [c.r, c.g, c.b].map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
    })
}

/// The shapes of one entity, placed with its frame's world pose.
fn entity_items(e: &SceneEntity, at: &Isometry3<f32>, out: &mut Vec<Item>) {
    let local = |p: Option<&foxglove::messages::Pose>| {
        at * p.map_or(Isometry3::identity(), |p| {
            iso(p.position.as_ref(), p.orientation.as_ref())
        })
    };
    for c in &e.cubes {
        let s = c.size.unwrap_or_default();
        out.push(Item {
            shape: Shape::Cuboid {
                pose: local(c.pose.as_ref()),
                half_extents: Vector3::new(s.x as f32, s.y as f32, s.z as f32) * 0.5,
            },
            color: rgb(c.color.as_ref()),
        });
    }
    for s in &e.spheres {
        let pose = local(s.pose.as_ref());
        out.push(Item {
            shape: Shape::Sphere {
                center: pose.translation.vector.into(),
                radius: 0.5 * s.size.unwrap_or_default().x as f32,
            },
            color: rgb(s.color.as_ref()),
        });
    }
    for c in &e.cylinders {
        // The renderer has no cylinder: a capsule of its radius that ends at its flat faces.
        let pose = local(c.pose.as_ref());
        let s = c.size.unwrap_or_default();
        let radius = 0.25 * (s.x + s.y) as f32;
        let half = (0.5 * s.z as f32 - radius).max(0.0);
        out.push(Item {
            shape: Shape::Capsule {
                a: pose * Point3::new(0.0, 0.0, -half),
                b: pose * Point3::new(0.0, 0.0, half),
                radius,
            },
            color: rgb(c.color.as_ref()),
        });
    }
}

/// Every transforms message of the log as a frame: the latest scene (shapes by entity id) placed with the
/// transforms of that instant; entities in `world` (terrain, contacts) as they are. A flat checkered ground is drawn
/// unless the scene brings its own terrain.
pub fn frames(bytes: &[u8]) -> Result<Vec<Frame>, ViewError> {
    let mut entities: HashMap<String, (SceneEntity, u64)> = HashMap::new();
    let mut frames = Vec::new();
    let mut terrain = false;
    let mut seen_scene = false;
    for (index, m) in mcap::MessageStream::new(bytes)?.enumerate() {
        let m = m?;
        let Some(schema) = m.channel.schema.as_ref() else {
            continue;
        };
        let decode_err = |e: &dyn std::fmt::Display| ViewError::Decode {
            index,
            topic: m.channel.topic.clone(),
            schema: schema.name.clone(),
            message: e.to_string(),
        };
        match schema.name.as_str() {
            "foxglove.SceneUpdate" => {
                let u = SceneUpdate::decode(m.data.as_ref()).map_err(|e| decode_err(&e))?;
                for d in &u.deletions {
                    entities.remove(&d.id);
                }
                for e in u.entities {
                    seen_scene |= e.frame_id != WORLD_FRAME;
                    terrain |= e.id.ends_with("/terrain");
                    let until = e.lifetime.as_ref().map_or(u64::MAX, |l| {
                        m.log_time + l.sec() as u64 * 1_000_000_000 + l.nsec() as u64
                    });
                    entities.insert(e.id.clone(), (e, until));
                }
            }
            "foxglove.FrameTransforms" => {
                let tf = FrameTransforms::decode(m.data.as_ref()).map_err(|e| decode_err(&e))?;
                let mut local: HashMap<&str, (&str, Isometry3<f32>)> = HashMap::new();
                for t in &tf.transforms {
                    local.insert(
                        t.child_frame_id.as_str(),
                        (
                            t.parent_frame_id.as_str(),
                            iso(t.translation.as_ref(), t.rotation.as_ref()),
                        ),
                    );
                }
                // A frame's world pose: up its parents to `world` (bounded: a cycle ends the walk).
                let world_pose = |frame: &str| -> Option<Isometry3<f32>> {
                    if frame == WORLD_FRAME {
                        return Some(Isometry3::identity());
                    }
                    let mut pose = Isometry3::identity();
                    let mut f = frame;
                    for _ in 0..64 {
                        let (parent, p) = local.get(f)?;
                        pose = p * pose;
                        if *parent == WORLD_FRAME {
                            return Some(pose);
                        }
                        f = parent;
                    }
                    None
                };
                let mut items = Vec::new();
                for (e, until) in entities.values() {
                    if *until < m.log_time {
                        continue;
                    }
                    if let Some(at) = world_pose(&e.frame_id) {
                        entity_items(e, &at, &mut items);
                    }
                }
                let base = tf
                    .transforms
                    .iter()
                    .find(|t| t.parent_frame_id == WORLD_FRAME)
                    .and_then(|t| t.translation)
                    .map_or(Point3::origin(), |v| {
                        Point3::new(v.x as f32, v.y as f32, v.z as f32)
                    });
                frames.push(Frame {
                    time_ns: m.log_time,
                    scene: Scene {
                        items,
                        ground: (!terrain).then_some(0.0),
                    },
                    base,
                });
            }
            _ => {}
        }
    }
    if frames.is_empty() {
        return Err(ViewError::NoTransforms);
    }
    if !seen_scene {
        return Err(ViewError::NoScene);
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode_log::EpisodeLog;
    use crate::robot::Robot;
    use crate::state::RobotState;
    use crate::terrain::Terrain;

    #[test]
    fn a_logged_robot_is_drawn_where_the_physics_world_has_it() {
        let robot = std::sync::Arc::new(Robot::load(Robot::shipped_dir().join("a1.toml")).unwrap());
        let world = crate::World::new(
            robot.clone(),
            Terrain::Flat,
            &crate::PhysicsParams::default(),
            crate::BodyParams::default(),
            crate::Pose::from_translation(crate::Vector::new(0.5, 0.0, 1.0)),
            robot.standing(),
        );
        let state: RobotState = world.state();
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut log = EpisodeLog::create(&mut buf, &robot, "t", &Terrain::Flat, 0).unwrap();
        log.record(1, &state).unwrap();
        log.finish().unwrap();
        let frames = frames(buf.get_ref()).unwrap();
        assert_eq!(frames.len(), 1);
        let drawn = &frames[0].scene;
        let direct = crate::scene::scene_of(&world);
        // The same spheres (the feet among them) where the world's colliders are.
        let centres = |s: &Scene| {
            let mut c: Vec<[i32; 3]> = s
                .items
                .iter()
                .filter_map(|i| match i.shape {
                    Shape::Sphere { center, .. } => {
                        Some([center.x, center.y, center.z].map(|v| (v * 1000.0).round() as i32))
                    }
                    _ => None,
                })
                .collect();
            c.sort();
            c
        };
        let (d, w) = (centres(drawn), centres(&direct));
        assert!(
            !w.is_empty()
                && w.iter().all(|p| d
                    .iter()
                    .any(|q| { p.iter().zip(q).all(|(a, b)| (a - b).abs() <= 1) })),
            "world {w:?}\nlog {d:?}"
        );
        assert!((frames[0].base - Point3::new(0.5, 0.0, 1.0)).norm() < 1e-3);
    }

    #[test]
    fn a_log_without_the_3d_channels_is_refused_with_why() {
        let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
        w.finish().unwrap();
        let bytes = w.into_inner().into_inner();
        assert!(matches!(frames(&bytes), Err(ViewError::NoTransforms)));
        assert!(matches!(frames(b"not an mcap"), Err(ViewError::Mcap(_))));
    }
}
