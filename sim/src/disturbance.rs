//! What an operator or a test can do to a simulated robot: kick it, push it, flip it, drop it.

use crate::error::InvalidConfig;
use crate::robot::NUM_JOINTS;
use crate::world::World;
use crate::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Disturbance {
    /// A force (N, world frame) at a point of the base (m, base frame) held for `duration` (s).
    Kick {
        force: [f32; 3],
        point: [f32; 3],
        duration: f32,
    },
    /// An impulse (N·s, world frame) at a point of the base, delivered over `duration` (s) as a constant force.
    Impulse {
        impulse: [f32; 3],
        point: [f32; 3],
        duration: f32,
    },
    /// A change of the base velocity (m/s, world frame).
    Push { delta_v: [f32; 3] },
    /// Turns the robot over in place (roll by π) and drops it from `height` above the terrain.
    Flip { height: f32 },
    /// Puts the robot at rest at `height` above the terrain with roll, pitch, yaw (rad), joints unchanged unless given.
    Drop {
        height: f32,
        rpy: [f32; 3],
        #[serde(default)]
        q: Option<[f32; NUM_JOINTS]>,
    },
}

/// Limits that keep operator input physical; anything beyond is refused.
pub const MAX_FORCE: f32 = 5000.0;
pub const MAX_IMPULSE: f32 = 500.0;
pub const MAX_DURATION: f32 = 2.0;
pub const MAX_DELTA_V: f32 = 10.0;
pub const MAX_HEIGHT: f32 = 5.0;
/// Kick points must lie within this distance of the base origin (m).
pub const MAX_POINT: f32 = 1.0;

impl Disturbance {
    /// Checks the arguments; the message names the bad one.
    pub fn validate(&self) -> Result<(), InvalidConfig> {
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        let norm = |v: &[f32; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let point_ok = |p: &[f32; 3]| finite(p) && norm(p) <= MAX_POINT;
        let duration_ok = |d: f32| d.is_finite() && d > 0.0 && d <= MAX_DURATION;
        match self {
            Disturbance::Kick {
                force,
                point,
                duration,
            } => {
                if !finite(force) || norm(force) > MAX_FORCE {
                    return Err(InvalidConfig(format!(
                        "kick force must be finite and at most {MAX_FORCE} N"
                    )));
                }
                if !point_ok(point) {
                    return Err(InvalidConfig(format!(
                        "kick point must be within {MAX_POINT} m of the base"
                    )));
                }
                if !duration_ok(*duration) {
                    return Err(InvalidConfig(format!(
                        "kick duration must be in (0, {MAX_DURATION}] s"
                    )));
                }
            }
            Disturbance::Impulse {
                impulse,
                point,
                duration,
            } => {
                if !finite(impulse) || norm(impulse) > MAX_IMPULSE {
                    return Err(InvalidConfig(format!(
                        "impulse must be finite and at most {MAX_IMPULSE} N·s"
                    )));
                }
                if !point_ok(point) {
                    return Err(InvalidConfig(format!(
                        "impulse point must be within {MAX_POINT} m of the base"
                    )));
                }
                if !duration_ok(*duration) {
                    return Err(InvalidConfig(format!(
                        "impulse duration must be in (0, {MAX_DURATION}] s"
                    )));
                }
            }
            Disturbance::Push { delta_v } => {
                if !finite(delta_v) || norm(delta_v) > MAX_DELTA_V {
                    return Err(InvalidConfig(format!(
                        "push delta_v must be finite and at most {MAX_DELTA_V} m/s"
                    )));
                }
            }
            Disturbance::Flip { height } => {
                if !(height.is_finite() && (0.0..=MAX_HEIGHT).contains(height)) {
                    return Err(InvalidConfig(format!(
                        "flip height must be in [0, {MAX_HEIGHT}] m"
                    )));
                }
            }
            Disturbance::Drop { height, rpy, q } => {
                if !(height.is_finite() && (0.0..=MAX_HEIGHT).contains(height)) {
                    return Err(InvalidConfig(format!(
                        "drop height must be in [0, {MAX_HEIGHT}] m"
                    )));
                }
                if !finite(rpy) {
                    return Err(InvalidConfig("drop rpy must be finite".to_string()));
                }
                if q.as_ref().is_some_and(|q| !finite(q)) {
                    return Err(InvalidConfig(
                        "drop joint angles must be finite".to_string(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Applies a validated disturbance to the world.
    pub fn apply(&self, world: &mut World) {
        match self {
            Disturbance::Kick {
                force,
                point,
                duration,
            } => world.kick(*force, *point, *duration),
            Disturbance::Impulse {
                impulse,
                point,
                duration,
            } => {
                let f = impulse.map(|i| i / duration);
                world.kick(f, *point, *duration)
            }
            Disturbance::Push { delta_v } => world.push(*delta_v),
            Disturbance::Flip { height } => {
                let pose = world.base_pose();
                let t = pose.translation;
                let ground = world.terrain().height_at(t.x, t.y);
                let rot = Rotation::from_rotation_x(std::f32::consts::PI) * pose.rotation;
                let q = world.joints().0;
                world.place(
                    Pose::from_parts(Vector::new(t.x, t.y, ground + height), rot),
                    &q,
                );
            }
            Disturbance::Drop { height, rpy, q } => {
                let t = world.base_pose().translation;
                let ground = world.terrain().height_at(t.x, t.y);
                let rot = Rotation::from_euler(glam_euler(), rpy[2], rpy[1], rpy[0]);
                let q = q.unwrap_or_else(|| world.joints().0);
                world.place(
                    Pose::from_parts(Vector::new(t.x, t.y, ground + height), rot),
                    &q,
                );
            }
        }
    }
}

/// Yaw–pitch–roll (ZYX intrinsic), the usual robotics convention for rpy.
fn glam_euler() -> rapier3d::glamx::EulerRot {
    rapier3d::glamx::EulerRot::ZYX
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_arguments_are_refused() {
        let bad = [
            Disturbance::Kick {
                force: [1e5, 0.0, 0.0],
                point: [0.0; 3],
                duration: 0.1,
            },
            Disturbance::Kick {
                force: [10.0, 0.0, 0.0],
                point: [0.0; 3],
                duration: 0.0,
            },
            Disturbance::Impulse {
                impulse: [f32::NAN, 0.0, 0.0],
                point: [0.0; 3],
                duration: 0.1,
            },
            Disturbance::Impulse {
                impulse: [10.0, 0.0, 0.0],
                point: [3.0, 0.0, 0.0],
                duration: 0.1,
            },
            Disturbance::Push {
                delta_v: [20.0, 0.0, 0.0],
            },
            Disturbance::Flip { height: -1.0 },
            Disturbance::Drop {
                height: 1.0,
                rpy: [f32::INFINITY, 0.0, 0.0],
                q: None,
            },
        ];
        for d in bad {
            assert!(d.validate().is_err(), "{d:?}");
        }
        assert!(Disturbance::Push {
            delta_v: [1.0, 0.0, 0.0]
        }
        .validate()
        .is_ok());
    }
}
