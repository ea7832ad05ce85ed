//! Where an episode starts (paper §2.4): dropped from the air in a random orientation with random joint angles,
//! an upright-biased drop for the stand-up task, or a Gaussian around the standing posture.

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
    /// Base height above the terrain for drops (m), uniform in this range.
    pub drop_height: [f32; 2],
    pub upright_max_tilt: f32,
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
            drop_height: [0.8, 1.0],
            upright_max_tilt: 0.8,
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
}

impl InitConfig {
    pub fn validate(&self) -> Result<(), String> {
        let p = [self.p_random_drop, self.p_upright_drop, self.p_standing];
        if p.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || p.iter().sum::<f32>() <= 0.0 {
            return Err(format!(
                "init probabilities must be >= 0 and not all 0, got {p:?}"
            ));
        }
        let [lo, hi] = self.drop_height;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi && hi <= 10.0) {
            return Err(format!(
                "init.drop_height must satisfy 0 < min <= max <= 10 m, got {lo}..{hi}"
            ));
        }
        for (name, v) in [
            ("upright_max_tilt", self.upright_max_tilt),
            ("standing_sigma_q", self.standing_sigma_q),
            ("standing_sigma_tilt", self.standing_sigma_tilt),
        ] {
            if !(v.is_finite() && (0.0..=std::f32::consts::PI).contains(&v)) {
                return Err(format!("init.{name} must be in [0, π], got {v}"));
            }
        }
        Ok(())
    }

    /// Picks the kind of start.
    pub fn kind(&self, rng: &mut impl Rng) -> InitKind {
        let total = self.p_random_drop + self.p_upright_drop + self.p_standing;
        let u = rng.random::<f32>() * total;
        if u < self.p_random_drop {
            InitKind::RandomDrop
        } else if u < self.p_random_drop + self.p_upright_drop {
            InitKind::UprightDrop
        } else {
            InitKind::Standing
        }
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
        let [lo, hi] = self.drop_height;
        let uniform_q: [f32; NUM_JOINTS] =
            std::array::from_fn(|j| rng.random_range(robot.lower[j]..=robot.upper[j]));
        match kind {
            InitKind::RandomDrop => {
                let rot = uniform_rotation(rng);
                let z = ground + rng.random_range(lo..=hi);
                (Pose::from_parts(Vector::new(0.0, 0.0, z), rot), uniform_q)
            }
            InitKind::UprightDrop => {
                let tilt_axis = rng.random_range(0.0..std::f32::consts::TAU);
                let tilt = rng.random_range(0.0..=self.upright_max_tilt);
                let axis = Vector::new(tilt_axis.cos(), tilt_axis.sin(), 0.0);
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
            assert!((0.8..=1.0).contains(&pose.translation.z));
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
    }
}
