//! The ground the robot falls on: a flat slab, or stairs of a given rise and tread placed from a seed.

use crate::error::InvalidConfig;
use rand::{Rng, SeedableRng};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// Steps on each side of the one under the robot's start; the stairs then continue flat.
const STAIR_STEPS: i32 = 12;
/// Half-width of the stairs across the walking direction (m).
const STAIR_HALF_WIDTH: f32 = 10.0;
/// How far the first and last step extend flat beyond the stairs (m).
const STAIR_RUNOUT: f32 = 20.0;
/// Half the side of the flat ground (m): far more than a fall, a kick or a day of pushes carries the robot.
const FLAT_HALF_SIDE: f32 = 100.0;
/// Thickness of the flat ground slab (m), its top at z = 0.
const FLAT_THICKNESS: f32 = 2.0;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TerrainConfig {
    Flat,
    /// Flat too, as rapier's infinite half-space: ≈ 10 % slower a step than `flat` (see `Terrain::Plane`).
    Plane,
    /// A straight staircase along x. The seed picks where the step edges fall under the start and whether it rises
    /// toward +x or −x.
    Stairs {
        rise: f32,
        tread: f32,
    },
}

impl TerrainConfig {
    pub fn validate(&self) -> Result<(), InvalidConfig> {
        match *self {
            TerrainConfig::Flat | TerrainConfig::Plane => Ok(()),
            TerrainConfig::Stairs { rise, tread } => {
                if !(rise.is_finite() && (0.0..=0.5).contains(&rise)) {
                    return Err(InvalidConfig(format!(
                        "stairs rise must be in [0, 0.5] m, got {rise}"
                    )));
                }
                if !(tread.is_finite() && (0.1..=5.0).contains(&tread)) {
                    return Err(InvalidConfig(format!(
                        "stairs tread must be in [0.1, 5] m, got {tread}"
                    )));
                }
                Ok(())
            }
        }
    }
}

/// A terrain instance: its analytic height field and the colliders that realise it.
#[derive(Clone, Debug, PartialEq)]
pub enum Terrain {
    /// Flat ground, z = 0: a 200 m × 200 m slab.
    Flat,
    /// Flat ground, z = 0, as rapier's half-space: unbounded, but its infinite AABB pairs it with every robot
    /// collider in the broad phase. The ground of the physics before the slab (`sim/tests/rapier_patch.rs`).
    Plane,
    Stairs {
        rise: f32,
        tread: f32,
        /// x of the edge between step 0 and step 1.
        offset: f32,
        /// +1 if the stairs rise toward +x, −1 toward −x.
        direction: f32,
    },
}

impl Terrain {
    pub fn new(config: &TerrainConfig, seed: u64) -> Self {
        match *config {
            TerrainConfig::Flat => Terrain::Flat,
            TerrainConfig::Plane => Terrain::Plane,
            TerrainConfig::Stairs { rise, tread } => {
                let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x5EED_57A1);
                Terrain::Stairs {
                    rise,
                    tread,
                    offset: rng.random_range(0.0..tread),
                    direction: if rng.random_bool(0.5) { 1.0 } else { -1.0 },
                }
            }
        }
    }

    /// Index of the step under `x` (0 under the start), clamped to the built stairs.
    fn step_index(tread: f32, offset: f32, direction: f32, x: f32) -> i32 {
        let k = ((direction * x - offset) / tread).floor() as i32 + 1;
        k.clamp(-STAIR_STEPS, STAIR_STEPS)
    }

    /// Terrain height (m) at a horizontal position.
    pub fn height_at(&self, x: f32, _y: f32) -> f32 {
        match *self {
            Terrain::Flat | Terrain::Plane => 0.0,
            Terrain::Stairs {
                rise,
                tread,
                offset,
                direction,
            } => rise * Self::step_index(tread, offset, direction, x) as f32,
        }
    }

    /// Adds the terrain's colliders (no rigid body: they are fixed) with the given friction.
    pub fn insert(&self, colliders: &mut ColliderSet, friction: f32) {
        match *self {
            Terrain::Flat => {
                // A thick slab, not a half-space: the half-space's infinite AABB pairs it with every robot collider
                // in the broad phase, so every link ran the narrow phase every step (≈ 10 % of a step).
                colliders.insert(
                    ColliderBuilder::cuboid(FLAT_HALF_SIDE, FLAT_HALF_SIDE, 0.5 * FLAT_THICKNESS)
                        .translation(Vector::new(0.0, 0.0, -0.5 * FLAT_THICKNESS))
                        .friction(friction),
                );
            }
            Terrain::Plane => {
                colliders.insert(
                    ColliderBuilder::new(SharedShape::halfspace(Vector::Z)).friction(friction),
                );
            }
            Terrain::Stairs {
                rise,
                tread,
                offset,
                direction,
            } => {
                let bottom = -rise * STAIR_STEPS as f32 - 1.0;
                for k in -STAIR_STEPS..=STAIR_STEPS {
                    // Step k spans u ∈ [offset + (k−1)·tread, offset + k·tread) along u = direction·x.
                    let mut u0 = offset + (k - 1) as f32 * tread;
                    let mut u1 = u0 + tread;
                    if k == -STAIR_STEPS {
                        u0 -= STAIR_RUNOUT;
                    }
                    if k == STAIR_STEPS {
                        u1 += STAIR_RUNOUT;
                    }
                    let top = rise * k as f32;
                    let cx = direction * 0.5 * (u0 + u1);
                    let cz = 0.5 * (top + bottom);
                    colliders.insert(
                        ColliderBuilder::cuboid(
                            0.5 * (u1 - u0),
                            STAIR_HALF_WIDTH,
                            0.5 * (top - bottom),
                        )
                        .translation(Vector::new(cx, 0.0, cz))
                        .friction(friction),
                    );
                }
            }
        }
    }

    /// Boxes (centre, half extents) for drawing; the flat ground is drawn as a plane instead.
    pub fn boxes(&self) -> Vec<([f32; 3], [f32; 3])> {
        if matches!(self, Terrain::Flat | Terrain::Plane) {
            return Vec::new();
        }
        let mut set = ColliderSet::new();
        self.insert(&mut set, 1.0);
        set.iter()
            .filter_map(|(_, c)| {
                let b = c.shape().as_cuboid()?;
                let t = c.translation();
                Some((
                    [t.x, t.y, t.z],
                    [b.half_extents.x, b.half_extents.y, b.half_extents.z],
                ))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_is_zero_everywhere() {
        assert_eq!(Terrain::Flat.height_at(3.0, -2.0), 0.0);
    }

    /// Both flat grounds put their surface at z = 0 over the whole area a robot can reach, and neither is drawn
    /// as boxes.
    #[test]
    fn the_slab_and_the_plane_are_the_same_surface() {
        for t in [Terrain::Flat, Terrain::Plane] {
            let mut set = ColliderSet::new();
            t.insert(&mut set, 0.8);
            assert_eq!(set.len(), 1);
            let (_, c) = set.iter().next().unwrap();
            assert_eq!(c.friction(), 0.8);
            for (x, y) in [(0.0, 0.0), (-95.0, 40.0), (99.0, -99.0)] {
                let ray = Ray::new(Vector::new(x, y, 5.0), -Vector::Z);
                let toi = c.shape().cast_ray(c.position(), &ray, 100.0, true);
                assert!(
                    toi.is_some_and(|t| (t - 5.0).abs() < 1e-4),
                    "{t:?} at ({x}, {y}): {toi:?}"
                );
            }
            assert!(t.boxes().is_empty());
            assert_eq!(t.height_at(-50.0, 7.0), 0.0);
        }
        let plane: TerrainConfig = serde_json::from_str(r#"{"kind": "plane"}"#).unwrap();
        assert_eq!(Terrain::new(&plane, 1), Terrain::Plane);
    }

    #[test]
    fn stairs_have_the_requested_rise_and_tread() {
        let cfg = TerrainConfig::Stairs {
            rise: 0.075,
            tread: 0.3,
        };
        let t = Terrain::new(&cfg, 7);
        let Terrain::Stairs {
            offset, direction, ..
        } = t
        else {
            panic!("not stairs")
        };
        assert!((0.0..0.3).contains(&offset));
        // Walking along the rising direction, the height goes up one rise per tread.
        let x0 = direction * (offset - 0.15);
        let h0 = t.height_at(x0, 0.0);
        let h1 = t.height_at(x0 + direction * 0.3, 0.0);
        let h2 = t.height_at(x0 + direction * 0.6, 0.0);
        assert!((h1 - h0 - 0.075).abs() < 1e-6 && (h2 - h1 - 0.075).abs() < 1e-6);
        // The colliders agree with the height field: a ray cast down hits the analytic height.
        let mut set = ColliderSet::new();
        t.insert(&mut set, 1.0);
        for x in [-1.0f32, -0.37, 0.0, 0.21, 0.9, 2.5] {
            let ray = Ray::new(Vector::new(x, 0.3, 5.0), -Vector::Z);
            let best = set
                .iter()
                .filter_map(|(_, c)| c.shape().cast_ray(c.position(), &ray, 100.0, true))
                .fold(f32::INFINITY, f32::min);
            assert!((5.0 - best - t.height_at(x, 0.3)).abs() < 1e-4, "x={x}");
        }
    }

    #[test]
    fn stairs_are_deterministic_from_the_seed() {
        let cfg = TerrainConfig::Stairs {
            rise: 0.05,
            tread: 0.3,
        };
        assert_eq!(Terrain::new(&cfg, 3), Terrain::new(&cfg, 3));
        let differs = (0..8).any(|s| Terrain::new(&cfg, s) != Terrain::new(&cfg, 3));
        assert!(differs);
    }

    #[test]
    fn bad_stairs_are_refused() {
        assert!(TerrainConfig::Stairs {
            rise: -0.1,
            tread: 0.3
        }
        .validate()
        .is_err());
        assert!(TerrainConfig::Stairs {
            rise: 0.1,
            tread: f32::NAN
        }
        .validate()
        .is_err());
    }
}
