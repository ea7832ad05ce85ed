//! The robot as Foxglove draws it (feature `foxglove`): `foxglove.FrameTransforms` for every link (world → base →
//! links, through [`Kinematics`]) and `foxglove.SceneUpdate`s — each link's collision primitives in its own frame,
//! the terrain, and the feet in contact — protobuf-encoded with the official SDK's schemas, so that a log carrying
//! them opens in Foxglove's 3D panel with no configuration. Frames are named `<robot id>/<link>` under `world`, so
//! several robots share one view.

use crate::kinematics::{Kinematics, LinkShape, Primitive};
use crate::robot::{Robot, NUM_JOINTS, NUM_LEGS};
use crate::terrain::Terrain;
use crate::{Pose, Rotation, Vector};
use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, FrameTransforms,
    Pose as FxPose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use foxglove::Encode;

/// The root frame every robot's base hangs from.
pub const WORLD_FRAME: &str = "world";

/// A message schema for an MCAP file or a WebSocket channel.
#[derive(Clone, Debug, PartialEq)]
pub struct SchemaInfo {
    pub name: String,
    /// "protobuf": the data is a serialised `FileDescriptorSet`.
    pub encoding: String,
    pub data: Vec<u8>,
    /// The message encoding of the channels that use it.
    pub message_encoding: String,
}

fn schema_of<T: Encode>() -> SchemaInfo {
    let s = T::get_schema().expect("the SDK's well-known schemas carry their descriptors");
    SchemaInfo {
        name: s.name,
        encoding: s.encoding,
        data: s.data.into_owned(),
        message_encoding: T::get_message_encoding(),
    }
}

/// `foxglove.FrameTransforms`.
pub fn transforms_schema() -> SchemaInfo {
    schema_of::<FrameTransforms>()
}

/// `foxglove.SceneUpdate`.
pub fn scene_schema() -> SchemaInfo {
    schema_of::<SceneUpdate>()
}

fn encode(msg: &impl Encode) -> Vec<u8> {
    let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
    // A Vec grows as needed: encoding into it cannot run out of room.
    let _ = msg.encode(&mut buf);
    buf
}

fn timestamp(time_ns: u64) -> Timestamp {
    let sec = (time_ns / 1_000_000_000).min(u32::MAX as u64) as u32;
    Timestamp::new(sec, (time_ns % 1_000_000_000) as u32)
}

fn vec3(v: Vector) -> Vector3 {
    Vector3 {
        x: v.x as f64,
        y: v.y as f64,
        z: v.z as f64,
    }
}

fn quat(r: Rotation) -> Quaternion {
    Quaternion {
        x: r.x as f64,
        y: r.y as f64,
        z: r.z as f64,
        w: r.w as f64,
    }
}

fn pose(p: &Pose) -> FxPose {
    FxPose {
        position: Some(vec3(p.translation)),
        orientation: Some(quat(p.rotation)),
    }
}

fn color(rgb: [u8; 3], a: f64) -> Color {
    Color {
        r: rgb[0] as f64 / 255.0,
        g: rgb[1] as f64 / 255.0,
        b: rgb[2] as f64 / 255.0,
        a,
    }
}

const BODY: [u8; 3] = [70, 110, 170];
const LEG: [u8; 3] = [200, 200, 205];
const FOOT: [u8; 3] = [40, 40, 45];
const CONTACT: [u8; 3] = [230, 60, 40];
const TERRAIN: [u8; 3] = [150, 140, 120];

/// Draws one robot: a frame tree and the scene in it.
pub struct RobotView {
    id: String,
    kin: Kinematics,
    frames: Vec<String>,
    parents: Vec<Option<usize>>,
    shapes: Vec<Vec<LinkShape>>,
    /// Link index of each foot.
    feet: [usize; NUM_LEGS],
    poses: Vec<Pose>,
}

impl RobotView {
    /// `id` names the robot's frames (`<id>/<link>`) and entities.
    pub fn new(robot: &Robot, id: &str) -> Self {
        let kin = Kinematics::new(robot);
        let frames = (0..kin.len())
            .map(|l| format!("{id}/{}", robot.link_name(l)))
            .collect();
        let shapes = (0..kin.len()).map(|l| robot.link_shapes(l)).collect();
        Self {
            id: id.to_string(),
            parents: kin.parents(),
            frames,
            shapes,
            feet: robot.feet.map(|(link, _)| link),
            poses: Vec::with_capacity(kin.len()),
            kin,
        }
    }

    /// The frame of a link (`<id>/<link>`).
    pub fn frame(&self, link: usize) -> &str {
        &self.frames[link]
    }

    /// The base's frame.
    pub fn base_frame(&self) -> &str {
        &self.frames[self.kin.base()]
    }

    /// Every link's transform from its parent with the base at `base` and the joints at `q` (the base's from
    /// [`WORLD_FRAME`]), encoded.
    pub fn transforms(&mut self, time_ns: u64, base: &Pose, q: &[f32; NUM_JOINTS]) -> Vec<u8> {
        encode(&self.frame_transforms(time_ns, base, q))
    }

    /// The same, as the message.
    pub fn frame_transforms(
        &mut self,
        time_ns: u64,
        base: &Pose,
        q: &[f32; NUM_JOINTS],
    ) -> FrameTransforms {
        self.kin.local_poses(base, q, &mut self.poses);
        let stamp = timestamp(time_ns);
        let transforms = self
            .poses
            .iter()
            .enumerate()
            .map(|(link, p)| FrameTransform {
                timestamp: Some(stamp),
                parent_frame_id: self.parents[link].map_or(WORLD_FRAME.to_string(), |parent| {
                    self.frames[parent].clone()
                }),
                child_frame_id: self.frames[link].clone(),
                translation: Some(vec3(p.translation)),
                rotation: Some(quat(p.rotation)),
            })
            .collect();
        FrameTransforms { transforms }
    }

    /// The robot's collision primitives, one entity per link in the link's frame, and the terrain in
    /// [`WORLD_FRAME`]; they stay until replaced (no lifetime), so one message per log file is enough.
    pub fn scene(&self, time_ns: u64, terrain: &Terrain) -> Vec<u8> {
        encode(&self.scene_update(time_ns, terrain))
    }

    /// The same, as the message.
    pub fn scene_update(&self, time_ns: u64, terrain: &Terrain) -> SceneUpdate {
        let stamp = timestamp(time_ns);
        let mut entities: Vec<SceneEntity> = self
            .shapes
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.is_empty())
            .map(|(link, shapes)| {
                let mut e = SceneEntity {
                    timestamp: Some(stamp),
                    frame_id: self.frames[link].clone(),
                    id: self.frames[link].clone(),
                    frame_locked: true,
                    ..Default::default()
                };
                for s in shapes {
                    add_primitive(&mut e, s);
                }
                e
            })
            .collect();
        let boxes = terrain.boxes();
        if !boxes.is_empty() {
            entities.push(SceneEntity {
                timestamp: Some(stamp),
                frame_id: WORLD_FRAME.into(),
                id: format!("{}/terrain", self.id),
                frame_locked: true,
                cubes: boxes
                    .iter()
                    .map(|(c, h)| CubePrimitive {
                        pose: Some(pose(&Pose::from_translation(Vector::new(c[0], c[1], c[2])))),
                        size: Some(Vector3 {
                            x: 2.0 * h[0] as f64,
                            y: 2.0 * h[1] as f64,
                            z: 2.0 * h[2] as f64,
                        }),
                        color: Some(color(TERRAIN, 1.0)),
                    })
                    .collect(),
                ..Default::default()
            });
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    /// The feet touching the terrain (`contact`, legs FL, FR, HL, HR), as red spheres at the feet; each message
    /// lives 0.2 s, so a contact disappears when the messages stop saying so.
    pub fn contacts(
        &mut self,
        time_ns: u64,
        base: &Pose,
        q: &[f32; NUM_JOINTS],
        contact: &[bool; NUM_LEGS],
    ) -> Vec<u8> {
        self.kin.world_poses(base, q, &mut self.poses);
        let spheres = (0..NUM_LEGS)
            .filter(|&leg| contact[leg])
            .filter_map(|leg| {
                let link = self.feet[leg];
                let foot = self.shapes[link].iter().find(|s| s.foot)?;
                let Primitive::Sphere { radius } = foot.primitive else {
                    return None;
                };
                let at = self.poses[link] * foot.pose;
                let d = 2.4 * radius as f64;
                Some(SpherePrimitive {
                    pose: Some(pose(&Pose::from_translation(at.translation))),
                    size: Some(Vector3 { x: d, y: d, z: d }),
                    color: Some(color(CONTACT, 0.8)),
                })
            })
            .collect();
        encode(&SceneUpdate {
            deletions: Vec::new(),
            entities: vec![SceneEntity {
                timestamp: Some(timestamp(time_ns)),
                frame_id: WORLD_FRAME.into(),
                id: format!("{}/contacts", self.id),
                lifetime: Some(Duration::new(0, 200_000_000)),
                spheres,
                ..Default::default()
            }],
        })
    }
}

/// The base's pose in the world from a measured position and orientation (w, x, y, z), as
/// [`RobotState`](crate::RobotState) and the agent's snapshot carry them.
pub fn base_pose(position: [f32; 3], quat_wxyz: [f32; 4]) -> Pose {
    let [w, x, y, z] = quat_wxyz;
    let [px, py, pz] = position;
    let r = Rotation::from_xyzw(x, y, z, w);
    // A state that never had a pose (all zeros) draws the robot upright at the origin.
    let r = if r.length_squared() > 0.5 {
        r.normalize()
    } else {
        Rotation::IDENTITY
    };
    Pose::from_parts(Vector::new(px, py, pz), r)
}

fn add_primitive(e: &mut SceneEntity, s: &LinkShape) {
    let rgb = match s.primitive {
        _ if s.foot => FOOT,
        Primitive::Cuboid { .. } => BODY,
        _ => LEG,
    };
    let c = Some(color(rgb, 1.0));
    match s.primitive {
        Primitive::Sphere { radius } => {
            let d = 2.0 * radius as f64;
            e.spheres.push(SpherePrimitive {
                pose: Some(pose(&s.pose)),
                size: Some(Vector3 { x: d, y: d, z: d }),
                color: c,
            });
        }
        Primitive::Cuboid { half_extents: h } => e.cubes.push(CubePrimitive {
            pose: Some(pose(&s.pose)),
            size: Some(Vector3 {
                x: 2.0 * h[0] as f64,
                y: 2.0 * h[1] as f64,
                z: 2.0 * h[2] as f64,
            }),
            color: c,
        }),
        Primitive::Cylinder {
            half_height,
            radius,
        } => e.cylinders.push(cylinder(&s.pose, half_height, radius, c)),
        Primitive::Capsule {
            half_length,
            radius,
        } => {
            // Foxglove has no capsule: a cylinder and a sphere at each end.
            e.cylinders.push(cylinder(&s.pose, half_length, radius, c));
            let d = 2.0 * radius as f64;
            for end in [-half_length, half_length] {
                let at = s.pose * Pose::from_translation(Vector::new(0.0, 0.0, end));
                e.spheres.push(SpherePrimitive {
                    pose: Some(pose(&at)),
                    size: Some(Vector3 { x: d, y: d, z: d }),
                    color: c,
                });
            }
        }
    }
}

fn cylinder(p: &Pose, half_height: f32, radius: f32, color: Option<Color>) -> CylinderPrimitive {
    let d = 2.0 * radius as f64;
    CylinderPrimitive {
        pose: Some(pose(p)),
        size: Some(Vector3 {
            x: d,
            y: d,
            z: 2.0 * half_height as f64,
        }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::RobotState;
    use foxglove::Decode;

    fn robot() -> Robot {
        Robot::load(Robot::shipped_dir().join("a1.toml")).unwrap()
    }

    #[test]
    fn transforms_form_one_tree_under_world_and_round_trip_through_protobuf() {
        let robot = robot();
        let mut view = RobotView::new(&robot, "r1");
        let mut state = RobotState {
            base_pos: [1.0, 2.0, 0.3],
            base_quat: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        state.q = *robot.standing();
        let bytes = view.transforms(
            1_500_000_000,
            &base_pose(state.base_pos, state.base_quat),
            &state.q,
        );
        let msg = FrameTransforms::decode(bytes.as_slice()).unwrap();
        let kin = Kinematics::new(&robot);
        assert_eq!(msg.transforms.len(), kin.len());
        let roots: Vec<_> = msg
            .transforms
            .iter()
            .filter(|t| t.parent_frame_id == WORLD_FRAME)
            .collect();
        assert_eq!(roots.len(), 1);
        assert_eq!(roots[0].child_frame_id, view.base_frame());
        assert!(view.base_frame().starts_with("r1/"));
        let t = roots[0].translation.unwrap();
        assert_eq!((t.x, t.y, t.z), (1.0, 2.0, 0.30000001192092896));
        let names: std::collections::HashSet<_> = msg
            .transforms
            .iter()
            .map(|t| t.child_frame_id.clone())
            .collect();
        assert!(msg
            .transforms
            .iter()
            .all(|t| t.parent_frame_id == WORLD_FRAME || names.contains(&t.parent_frame_id)));
        let stamp = msg.transforms[0].timestamp.unwrap();
        assert_eq!((stamp.sec(), stamp.nsec()), (1, 500_000_000));
    }

    #[test]
    fn the_scene_draws_every_collision_shape_and_the_stairs() {
        let robot = robot();
        let view = RobotView::new(&robot, "r1");
        let flat = SceneUpdate::decode(view.scene(0, &Terrain::Flat).as_slice()).unwrap();
        let colliders: usize = robot.template.links.iter().map(|l| l.colliders.len()).sum();
        let drawn: usize = flat
            .entities
            .iter()
            .map(|e| e.cubes.len() + e.cylinders.len() + e.spheres.len())
            .sum();
        assert!(
            drawn >= colliders,
            "{drawn} primitives for {colliders} shapes"
        );
        assert!(flat.entities.iter().all(|e| e.frame_id.starts_with("r1/")));
        let stairs = Terrain::Stairs {
            rise: 0.05,
            tread: 0.3,
            offset: 0.1,
            direction: 1.0,
        };
        let with = SceneUpdate::decode(view.scene(0, &stairs).as_slice()).unwrap();
        let terrain = with
            .entities
            .iter()
            .find(|e| e.id == "r1/terrain")
            .expect("the stairs drawn");
        assert_eq!(terrain.cubes.len(), stairs.boxes().len());
    }

    #[test]
    fn contacts_mark_the_feet_on_the_ground() {
        let robot = robot();
        let mut view = RobotView::new(&robot, "r1");
        let mut state = RobotState {
            base_pos: [0.0, 0.0, robot.standing_height()],
            base_quat: [1.0, 0.0, 0.0, 0.0],
            foot_contact: [true, false, true, false],
            ..Default::default()
        };
        state.q = *robot.standing();
        let base = base_pose(state.base_pos, state.base_quat);
        let contacts = view.contacts(0, &base, &state.q, &state.foot_contact);
        let msg = SceneUpdate::decode(contacts.as_slice()).unwrap();
        let spheres = &msg.entities[0].spheres;
        assert_eq!(spheres.len(), 2);
        for s in spheres {
            let z = s.pose.as_ref().unwrap().position.unwrap().z;
            assert!(z.abs() < 0.05, "a foot in contact at z = {z}");
        }
    }
}
