//! Domain randomisation (paper Table 2): base mass, friction, and pushes that change the base velocity.

use crate::world::BodyParams;
use rand::Rng;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Randomization {
    /// Mass added to the base (kg), uniform in this range.
    pub base_mass_delta: [f32; 2],
    pub friction: [f32; 2],
    /// Seconds between pushes (counted across episodes); 0 disables them.
    pub push_interval: f32,
    /// Largest base velocity change of a push in x and y (m/s).
    pub push_max_velocity: f32,
}

impl Default for Randomization {
    fn default() -> Self {
        Self {
            base_mass_delta: [-5.0, 5.0],
            friction: [0.5, 1.25],
            push_interval: 10.0,
            push_max_velocity: 2.0,
        }
    }
}

impl Randomization {
    /// No randomisation: nominal mass, friction 0.8, no pushes.
    pub fn none() -> Self {
        Self {
            base_mass_delta: [0.0, 0.0],
            friction: [0.8, 0.8],
            push_interval: 0.0,
            push_max_velocity: 0.0,
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        let ordered = |r: [f32; 2]| r[0].is_finite() && r[1].is_finite() && r[0] <= r[1];
        if !ordered(self.base_mass_delta) || self.base_mass_delta[0] < -20.0 {
            return Err(format!(
                "randomization.base_mass_delta must be an ordered range above -20 kg, got {:?}",
                self.base_mass_delta
            ));
        }
        if !ordered(self.friction) || self.friction[0] < 0.0 {
            return Err(format!(
                "randomization.friction must be an ordered range >= 0, got {:?}",
                self.friction
            ));
        }
        if !(self.push_interval.is_finite() && self.push_interval >= 0.0) {
            return Err(format!(
                "randomization.push_interval must be >= 0, got {}",
                self.push_interval
            ));
        }
        if !(self.push_max_velocity.is_finite() && self.push_max_velocity >= 0.0) {
            return Err(format!(
                "randomization.push_max_velocity must be >= 0, got {}",
                self.push_max_velocity
            ));
        }
        Ok(())
    }

    pub fn body(&self, rng: &mut impl Rng) -> BodyParams {
        let pick = |r: [f32; 2], rng: &mut dyn rand::RngCore| {
            if r[0] == r[1] {
                r[0]
            } else {
                rng.random_range(r[0]..=r[1])
            }
        };
        BodyParams {
            base_mass_delta: pick(self.base_mass_delta, rng),
            friction: pick(self.friction, rng),
        }
    }

    /// A push: a base velocity change in x and y.
    pub fn push(&self, rng: &mut impl Rng) -> [f32; 3] {
        let m = self.push_max_velocity;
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
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        let (mut m, mut f, mut p) = ([f32::MAX, f32::MIN], [f32::MAX, f32::MIN], 0.0f32);
        for _ in 0..5000 {
            let b = r.body(&mut rng);
            m = [m[0].min(b.base_mass_delta), m[1].max(b.base_mass_delta)];
            f = [f[0].min(b.friction), f[1].max(b.friction)];
            let v = r.push(&mut rng);
            p = p.max(v[0].abs()).max(v[1].abs());
            assert_eq!(v[2], 0.0);
        }
        assert!(
            m[0] >= -5.0 && m[0] < -4.9 && m[1] <= 5.0 && m[1] > 4.9,
            "{m:?}"
        );
        assert!(
            f[0] >= 0.5 && f[0] < 0.51 && f[1] <= 1.25 && f[1] > 1.24,
            "{f:?}"
        );
        assert!(p <= 2.0 && p > 1.99);
        assert!(Randomization {
            friction: [1.0, 0.5],
            ..Default::default()
        }
        .validate()
        .is_err());
    }
}
