//! The trained actor as plain data, for the agent's policy format.
//!
//! Running it: `x = clamp((obs - obs_mean) / obs_std, -clip, clip)`, then for each layer
//! `x = W x + b` with `activation` between layers (not after the last). For a Gaussian policy the
//! output is the action mean (deterministic action) and `log_std` its learnt spread; for a
//! categorical one it is the logits (arg-max is the deterministic choice) and `log_std` is empty.

use serde::{Deserialize, Serialize};

use crate::rl::algorithms::config::{Activation, DistributionKind};

/// An MLP's weights and its input normalisation, without any burn types.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExportedMlp {
    /// `[input, hidden..., output]`.
    pub widths: Vec<usize>,
    /// Per layer: `W` as `[out][in]` row-major, then the bias.
    pub layers: Vec<(Vec<f32>, Vec<f32>)>,
    pub obs_mean: Vec<f32>,
    pub obs_std: Vec<f32>,
    pub clip: f32,
    pub log_std: Vec<f32>,
    pub activation: Activation,
    pub distribution: DistributionKind,
}

impl ExportedMlp {
    /// The network's output for one observation, in plain f32 (the reference for other runtimes).
    pub fn forward(&self, obs: &[f32]) -> Vec<f32> {
        let mut x: Vec<f32> = obs
            .iter()
            .zip(self.obs_mean.iter().zip(&self.obs_std))
            .map(|(&o, (&m, &s))| ((o - m) / s).clamp(-self.clip, self.clip))
            .collect();
        let last = self.layers.len().saturating_sub(1);
        for (i, (w, b)) in self.layers.iter().enumerate() {
            let fan_in = x.len();
            let mut y: Vec<f32> = b.clone();
            for (o, yo) in y.iter_mut().enumerate() {
                *yo += w[o * fan_in..(o + 1) * fan_in]
                    .iter()
                    .zip(&x)
                    .map(|(a, b)| a * b)
                    .sum::<f32>();
            }
            if i < last {
                for v in y.iter_mut() {
                    *v = match self.activation {
                        Activation::Elu => {
                            if *v > 0.0 {
                                *v
                            } else {
                                v.exp() - 1.0
                            }
                        }
                        Activation::Relu => v.max(0.0),
                        Activation::Tanh => v.tanh(),
                    };
                }
            }
            x = y;
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use crate::rl::test_envs::point_mass::{PointMassEnv, ACT_DIM, OBS_DIM};
    use crate::{Ppo, PpoConfig, VecEnv};

    #[test]
    fn exported_actor_reproduces_the_deterministic_policy() {
        let config = PpoConfig {
            actor_hidden: vec![16, 8],
            critic_hidden: vec![8],
            horizon: 8,
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(config, OBS_DIM, ACT_DIM, 3).expect("valid config");
        let mut env = PointMassEnv::new(8, 1);
        // One iteration so that the normaliser holds real statistics and the weights moved.
        ppo.collect(&mut env).expect("collect");
        ppo.update().expect("update");
        let export = ppo.export_actor().expect("export");
        assert_eq!(export.widths, vec![OBS_DIM, 16, 8, ACT_DIM]);
        assert_eq!(export.layers[0].0.len(), 16 * OBS_DIM);
        assert_eq!(export.log_std.len(), ACT_DIM);
        assert!(export.obs_std.iter().all(|&s| s > 0.0));

        let mut obs = vec![0.0; 8 * OBS_DIM];
        env.observations(&mut obs);
        let actions = ppo.act_deterministic(&obs).expect("act");
        for (row, want) in obs.chunks(OBS_DIM).zip(actions.chunks(ACT_DIM)) {
            let got = export.forward(row);
            assert!(
                got.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-4),
                "{got:?} vs {want:?}"
            );
        }
        let json = serde_json::to_string(&export).expect("serialise");
        let back: super::ExportedMlp = serde_json::from_str(&json).expect("parse");
        assert_eq!(back, export);
    }
}
