//! Where an episode starts (paper §2.4): dropped from the air in a random orientation with random joint angles,
//! an upright-biased drop for the stand-up task, or a Gaussian around the standing posture. An inverted-biased drop
//! (not in the paper) is a curriculum for self-righting: uniform drops land on the back too rarely to learn the
//! roll off it quickly.

use crate::error::InvalidConfig;
use crate::robot::{Robot, NUM_JOINTS};
use crate::{Pose, Rotation, Vector};
use rand::Rng;
use rand_distr::{Distribution, Normal, StandardNormal};
use serde::{Deserialize, Serialize};

/// Probabilities of each kind of start; they are normalised, so weights work too.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitConfig {
    /// Uniformly random orientation, fully inverted included.
    pub p_random_drop: f32,
    /// Tilt at most `upright_max_tilt` from upright.
    pub p_upright_drop: f32,
    /// Gaussian around the standing posture.
    pub p_standing: f32,
    /// Tilt at most `inverted_max_tilt` from fully inverted (on the back).
    pub p_inverted_drop: f32,
    /// Base height above the terrain for drops, in units of the robot's kinematic standing height, uniform in this
    /// range (the paper's 0.8–1.0 m on its robot standing at 0.627 m is 1.28–1.6).
    pub drop_height: [f32; 2],
    pub upright_max_tilt: f32,
    /// Largest angle between the base's up axis and straight down, for inverted drops (rad).
    pub inverted_max_tilt: f32,
    /// Standard deviations of the standing Gaussian: joint angles (rad) and base roll/pitch (rad).
    pub standing_sigma_q: f32,
    pub standing_sigma_tilt: f32,
}

impl Default for InitConfig {
    fn default() -> Self {
        Self {
            p_random_drop: 0.9,
            p_upright_drop: 0.0,
            p_standing: 0.1,
            drop_height: [1.28, 1.6],
            upright_max_tilt: 0.8,
            p_inverted_drop: 0.0,
            inverted_max_tilt: 1.0,
            standing_sigma_q: 0.1,
            standing_sigma_tilt: 0.05,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitKind {
    RandomDrop,
    UprightDrop,
    Standing,
    InvertedDrop,
}

impl InitConfig {
    pub fn validate(&self) -> Result<(), InvalidConfig> {
        let p = [
            self.p_random_drop,
            self.p_upright_drop,
            self.p_standing,
            self.p_inverted_drop,
        ];
        if p.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || p.iter().sum::<f32>() <= 0.0 {
            return Err(InvalidConfig(format!(
                "init probabilities must be >= 0 and not all 0, got {p:?}"
            )));
        }
        let [lo, hi] = self.drop_height;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi && hi <= 10.0) {
            return Err(InvalidConfig(format!(
                "init.drop_height must satisfy 0 < min <= max <= 10 standing heights, got {lo}..{hi}"
            )));
        }
        for (name, v) in [
            ("upright_max_tilt", self.upright_max_tilt),
            ("inverted_max_tilt", self.inverted_max_tilt),
            ("standing_sigma_q", self.standing_sigma_q),
            ("standing_sigma_tilt", self.standing_sigma_tilt),
        ] {
            if !(v.is_finite() && (0.0..=std::f32::consts::PI).contains(&v)) {
                return Err(InvalidConfig(format!(
                    "init.{name} must be in [0, π], got {v}"
                )));
            }
        }
        Ok(())
    }

    /// Picks the kind of start.
    pub fn kind(&self, rng: &mut impl Rng) -> InitKind {
        let kinds = [
            (InitKind::RandomDrop, self.p_random_drop),
            (InitKind::UprightDrop, self.p_upright_drop),
            (InitKind::InvertedDrop, self.p_inverted_drop),
            (InitKind::Standing, self.p_standing),
        ];
        let total: f32 = kinds.iter().map(|(_, p)| p).sum();
        let mut u = rng.random::<f32>() * total;
        for (kind, p) in kinds {
            if u < p {
                return kind;
            }
            u -= p;
        }
        // Rounding can leave u at the total: the last kind with any weight.
        kinds
            .iter()
            .rev()
            .find(|(_, p)| *p > 0.0)
            .map_or(InitKind::RandomDrop, |(k, _)| *k)
    }

    /// Base pose (relative to the terrain height `ground` under the start) and joint angles of one start.
    pub fn sample(
        &self,
        kind: InitKind,
        robot: &Robot,
        ground: f32,
        rng: &mut impl Rng,
    ) -> (Pose, [f32; NUM_JOINTS]) {
        let yaw = Rotation::from_rotation_z(
            rng.random_range(-std::f32::consts::PI..std::f32::consts::PI),
        );
        let h = robot.standing_height();
        let [lo, hi] = self.drop_height.map(|r| r * h);
        let uniform_q: [f32; NUM_JOINTS] = std::array::from_fn(|j| {
            let (lo, hi) = robot.start_range(j);
            rng.random_range(lo..=hi)
        });
        match kind {
            InitKind::RandomDrop => {
                let rot = uniform_rotation(rng);
                let z = ground + rng.random_range(lo..=hi);
                (Pose::from_parts(Vector::new(0.0, 0.0, z), rot), uniform_q)
            }
            InitKind::UprightDrop | InitKind::InvertedDrop => {
                let tilt_axis = rng.random_range(0.0..std::f32::consts::TAU);
                let axis = Vector::new(tilt_axis.cos(), tilt_axis.sin(), 0.0);
                let tilt = if kind == InitKind::UprightDrop {
                    rng.random_range(0.0..=self.upright_max_tilt)
                } else {
                    std::f32::consts::PI - rng.random_range(0.0..=self.inverted_max_tilt)
                };
                let rot = Rotation::from_axis_angle(axis, tilt) * yaw;
                let z = ground + rng.random_range(lo..=hi);
                (Pose::from_parts(Vector::new(0.0, 0.0, z), rot), uniform_q)
            }
            InitKind::Standing => {
                let sq = Normal::new(0.0, self.standing_sigma_q).expect("validated sigma");
                let st = Normal::new(0.0, self.standing_sigma_tilt).expect("validated sigma");
                let q = std::array::from_fn(|j| {
                    (robot.standing()[j] + sq.sample(rng)).clamp(robot.lower[j], robot.upper[j])
                });
                let tilt = Rotation::from_rotation_x(st.sample(rng))
                    * Rotation::from_rotation_y(st.sample(rng));
                // A little above the kinematic standing height so the feet do not start inside the ground.
                let z = ground + robot.standing_height() + 0.02;
                (Pose::from_parts(Vector::new(0.0, 0.0, z), tilt * yaw), q)
            }
        }
    }
}

/// A rotation drawn uniformly from SO(3) (a normalised 4-D Gaussian is uniform on the unit quaternions).
pub fn uniform_rotation(rng: &mut impl Rng) -> Rotation {
    loop {
        let v: [f32; 4] = std::array::from_fn(|_| StandardNormal.sample(rng));
        let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
        if n > 1e-3 {
            return Rotation::from_xyzw(v[0] / n, v[1] / n, v[2] / n, v[3] / n);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn starts_draw_wide_limits_within_one_turn_of_the_standing_posture() {
        // ANYmal B's URDF limits every joint to ±9.42 rad.
        let robot = Robot::load(Robot::shipped_dir().join("anymal_b.toml")).unwrap();
        assert!(robot.upper[1] > 9.0);
        let cfg = InitConfig::default();
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let mut widest = 0.0f32;
        for _ in 0..2000 {
            let (_, q) = cfg.sample(InitKind::RandomDrop, &robot, 0.0, &mut rng);
            for (j, qj) in q.iter().enumerate() {
                let off = (qj - robot.standing()[j]).abs();
                assert!(off <= std::f32::consts::PI, "joint {j}: {qj}");
                widest = widest.max(off);
            }
        }
        assert!(widest > 3.0, "the whole turn is drawn: {widest}");
        // Limits narrower than the turn are kept as they are.
        let aidin8 = Robot::aidin8().unwrap();
        for j in 0..NUM_JOINTS {
            assert_eq!(aidin8.start_range(j), (aidin8.lower[j], aidin8.upper[j]));
        }
    }

    #[test]
    fn random_drops_cover_inverted_and_joints_stay_in_limits() {
        let robot = Robot::aidin8().unwrap();
        let cfg = InitConfig::default();
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut inverted = 0;
        let mut up_z_mean = 0.0;
        let n = 4000;
        for _ in 0..n {
            let (pose, q) = cfg.sample(InitKind::RandomDrop, &robot, 0.0, &mut rng);
            let up = pose.rotation * Vector::Z;
            up_z_mean += up.z / n as f32;
            if up.z < -0.9 {
                inverted += 1;
            }
            let h = robot.standing_height();
            assert!((1.28 * h..=1.6 * h).contains(&pose.translation.z));
            for (j, qj) in q.iter().enumerate() {
                assert!(robot.lower[j] <= *qj && *qj <= robot.upper[j]);
            }
        }
        // Uniform on the sphere: P(up.z < -0.9) = 0.05, and the mean of up.z is 0.
        assert!((150..=250).contains(&inverted), "inverted {inverted}");
        assert!(up_z_mean.abs() < 0.05, "mean up.z {up_z_mean}");
    }

    #[test]
    fn upright_drops_respect_the_tilt_bound() {
        let robot = Robot::aidin8().unwrap();
        let cfg = InitConfig::default();
        let mut rng = rand::rngs::StdRng::seed_from_u64(6);
        for _ in 0..500 {
            let (pose, _) = cfg.sample(InitKind::UprightDrop, &robot, 0.0, &mut rng);
            let up = pose.rotation * Vector::Z;
            assert!(up.z >= cfg.upright_max_tilt.cos() - 1e-5);
        }
    }

    #[test]
    fn inverted_drops_respect_their_tilt_bound() {
        let robot = Robot::aidin8().unwrap();
        let cfg = InitConfig::default();
        let mut rng = rand::rngs::StdRng::seed_from_u64(8);
        let mut near_inverted = 0;
        for _ in 0..500 {
            let (pose, _) = cfg.sample(InitKind::InvertedDrop, &robot, 0.0, &mut rng);
            let up = pose.rotation * Vector::Z;
            assert!(up.z <= -cfg.inverted_max_tilt.cos() + 1e-5, "up.z {}", up.z);
            near_inverted += usize::from(up.z < -0.9);
        }
        // Tilt from inverted uniform in [0, 1] rad: P(up.z < -0.9) = acos(0.9) ≈ 0.45.
        assert!((180..=270).contains(&near_inverted), "{near_inverted}");
    }

    #[test]
    fn every_kind_is_drawn_in_proportion() {
        let cfg = InitConfig {
            p_random_drop: 1.0,
            p_upright_drop: 1.0,
            p_standing: 1.0,
            p_inverted_drop: 1.0,
            ..Default::default()
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let n = 8000;
        let mut counts = [0usize; 4];
        for _ in 0..n {
            counts[match cfg.kind(&mut rng) {
                InitKind::RandomDrop => 0,
                InitKind::UprightDrop => 1,
                InitKind::Standing => 2,
                InitKind::InvertedDrop => 3,
            }] += 1;
        }
        for c in counts {
            assert!((c as f32 / n as f32 - 0.25).abs() < 0.03, "{counts:?}");
        }
    }

    #[test]
    fn mixture_probabilities_are_honoured() {
        let cfg = InitConfig {
            p_random_drop: 1.0,
            p_upright_drop: 2.0,
            p_standing: 1.0,
            ..Default::default()
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let n = 8000;
        let up = (0..n)
            .filter(|_| cfg.kind(&mut rng) == InitKind::UprightDrop)
            .count();
        assert!((up as f32 / n as f32 - 0.5).abs() < 0.03);
        assert!(InitConfig {
            drop_height: [1.0, 0.5],
            ..Default::default()
        }
        .validate()
        .is_err());
        for bad in [
            InitConfig {
                p_inverted_drop: -0.5,
                ..Default::default()
            },
            InitConfig {
                inverted_max_tilt: 4.0,
                ..Default::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        let err = InitConfig {
            inverted_max_tilt: f32::NAN,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(err.0.contains("inverted_max_tilt"), "{err}");
    }
}
