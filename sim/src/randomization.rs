//! Domain randomisation (paper Table 2): base mass, friction, and pushes that change the base velocity.
//!
//! Sizes are relative to the robot so that one setting serves every robot: the paper's ±5 kg on its 60 kg robot is
//! a fraction of the total mass, and its pushes are a speed in units of √(g·h) at the standing height h (the
//! velocity scale of a body of that height: equal values give dynamically similar pushes).

use crate::error::InvalidConfig;
use crate::robot::Robot;
use crate::world::BodyParams;
use rand::Rng;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Randomization {
    /// Mass added to the base as a fraction of the robot's total mass, uniform in this range.
    pub base_mass_fraction: [f32; 2],
    pub friction: [f32; 2],
    /// Seconds between pushes (counted across episodes); 0 disables them.
    pub push_interval: f32,
    /// Largest base velocity change of a push in x and y, in units of √(g·h_standing).
    pub push_max_froude: f32,
}

const G: f32 = 9.81;

impl Default for Randomization {
    fn default() -> Self {
        Self {
            // ±5 kg on the paper's 60 kg robot.
            base_mass_fraction: [-5.0 / 60.0, 5.0 / 60.0],
            friction: [0.5, 1.25],
            push_interval: 10.0,
            // 2 m/s on the paper's robot, standing at 0.61 m.
            push_max_froude: 0.82,
        }
    }
}

impl Randomization {
    /// No randomisation: nominal mass, friction 0.8, no pushes.
    pub fn none() -> Self {
        Self {
            base_mass_fraction: [0.0, 0.0],
            friction: [0.8, 0.8],
            push_interval: 0.0,
            push_max_froude: 0.0,
        }
    }

    pub fn validate(&self) -> Result<(), InvalidConfig> {
        let ordered = |r: [f32; 2]| r[0].is_finite() && r[1].is_finite() && r[0] <= r[1];
        if !ordered(self.base_mass_fraction) || self.base_mass_fraction[0] <= -0.5 {
            return Err(InvalidConfig(format!(
                "randomization.base_mass_fraction must be an ordered range above -0.5, got {:?}",
                self.base_mass_fraction
            )));
        }
        if !ordered(self.friction) || self.friction[0] < 0.0 {
            return Err(InvalidConfig(format!(
                "randomization.friction must be an ordered range >= 0, got {:?}",
                self.friction
            )));
        }
        if !(self.push_interval.is_finite() && self.push_interval >= 0.0) {
            return Err(InvalidConfig(format!(
                "randomization.push_interval must be >= 0, got {}",
                self.push_interval
            )));
        }
        if !(self.push_max_froude.is_finite() && (0.0..=5.0).contains(&self.push_max_froude)) {
            return Err(InvalidConfig(format!(
                "randomization.push_max_froude must be in [0, 5], got {}",
                self.push_max_froude
            )));
        }
        Ok(())
    }

    /// The body parameters of one episode of `robot`.
    pub fn body(&self, robot: &Robot, rng: &mut impl Rng) -> BodyParams {
        let pick = |r: [f32; 2], rng: &mut dyn rand::RngCore| {
            if r[0] == r[1] {
                r[0]
            } else {
                rng.random_range(r[0]..=r[1])
            }
        };
        BodyParams {
            base_mass_delta: pick(self.base_mass_fraction, rng) * robot.total_mass,
            friction: pick(self.friction, rng),
        }
    }

    /// Largest velocity change of a push on `robot` (m/s).
    pub fn push_max_velocity(&self, robot: &Robot) -> f32 {
        self.push_max_froude * (G * robot.standing_height()).sqrt()
    }

    /// A push on `robot`: a base velocity change in x and y (m/s).
    pub fn push(&self, robot: &Robot, rng: &mut impl Rng) -> [f32; 3] {
        let m = self.push_max_velocity(robot);
        if m == 0.0 {
            return [0.0; 3];
        }
        [rng.random_range(-m..=m), rng.random_range(-m..=m), 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn draws_cover_the_table_2_ranges() {
        let r = Randomization::default();
        let robot = Robot::aidin8().unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        let (mut m, mut f, mut p) = ([f32::MAX, f32::MIN], [f32::MAX, f32::MIN], 0.0f32);
        for _ in 0..5000 {
            let b = r.body(&robot, &mut rng);
            m = [m[0].min(b.base_mass_delta), m[1].max(b.base_mass_delta)];
            f = [f[0].min(b.friction), f[1].max(b.friction)];
            let v = r.push(&robot, &mut rng);
            p = p.max(v[0].abs()).max(v[1].abs());
            assert_eq!(v[2], 0.0);
        }
        // The paper's ±5 kg and 2 m/s on the 60 kg robot it was written for.
        let five = 5.0 * robot.total_mass / 60.0;
        assert!(
            m[0] >= -five && m[0] < -five + 0.1 && m[1] <= five && m[1] > five - 0.1,
            "{m:?}"
        );
        assert!(
            f[0] >= 0.5 && f[0] < 0.51 && f[1] <= 1.25 && f[1] > 1.24,
            "{f:?}"
        );
        let pmax = r.push_max_velocity(&robot);
        assert!((pmax - 2.0).abs() < 0.05, "{pmax}");
        assert!(p <= pmax && p > pmax - 0.01);
        // A robot half the size gets pushes 1/√2 as fast and a mass change 1/5 as large.
        let mini = Robot::load(Robot::shipped_dir().join("mini12.toml")).unwrap();
        let ratio = r.push_max_velocity(&mini) / pmax;
        let want = (mini.standing_height() / robot.standing_height()).sqrt();
        assert!((ratio - want).abs() < 1e-4, "{ratio} vs {want}");
        assert!(Randomization {
            friction: [1.0, 0.5],
            ..Default::default()
        }
        .validate()
        .is_err());
    }
}
