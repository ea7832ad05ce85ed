//! Turning a trained actor into the agent's policy file, and reading one back for evaluation.

use crate::rl::export::ExportedMlp;
use agent::policy::{
    Activation, Controller, Layer, Mlp, Normaliser, PolicyError, PolicyFile, RobotSpec,
    TrainingMeta,
};
use sim::{Robot, ACTION_DIM, OBS_DIM};

/// The robot contract a policy for `robot` must meet.
pub fn robot_spec(robot: &Robot) -> RobotSpec {
    RobotSpec {
        name: robot.name().to_string(),
        obs_dim: OBS_DIM,
        act_dim: ACTION_DIM,
    }
}

/// The controller in a policy file, checked against `robot` as the agent checks it.
pub fn load_controller(path: &std::path::Path, robot: &Robot) -> Result<Controller, PolicyError> {
    Ok(PolicyFile::load(path, &robot_spec(robot))?.into_controller())
}

/// The agent's MLP for an exported actor (only ELU is supported on the robot).
pub fn to_mlp(name: &str, e: &ExportedMlp) -> Result<Mlp, PolicyError> {
    let normaliser = (!e.obs_mean.is_empty()).then(|| Normaliser {
        mean: e.obs_mean.clone(),
        std: e.obs_std.clone(),
        clip: e.clip,
    });
    let layers = e
        .layers
        .iter()
        .map(|(w, b)| Layer {
            weights: w.clone(),
            bias: b.clone(),
        })
        .collect();
    Mlp::new(name, e.widths.clone(), Activation::Elu, normaliser, layers)
}

/// A single-network policy file for `robot`.
pub fn single_policy(
    robot: &Robot,
    actor: &ExportedMlp,
    meta: TrainingMeta,
) -> Result<PolicyFile, PolicyError> {
    let controller = Controller::single(to_mlp("actor", actor)?);
    PolicyFile::new(
        robot.name().to_string(),
        robot.config.joints.clone(),
        sim::action::ACTION_SCALE,
        controller,
        meta,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::algorithms::config::WeightPrecision;
    use crate::rl::test_envs::point_mass::{PointMassEnv, ACT_DIM, OBS_DIM};
    use crate::{Ppo, PpoConfig};
    use agent::policy::synth::SplitMix64;

    #[test]
    fn the_agent_runs_the_trainers_actor_within_1e_5_with_f32_and_bf16_weights() {
        for weights in [WeightPrecision::F32, WeightPrecision::Bf16] {
            let config = PpoConfig {
                actor_hidden: vec![512, 256, 128],
                critic_hidden: vec![16],
                horizon: 8,
                actor_weights: weights,
                ..PpoConfig::default()
            };
            let mut ppo = Ppo::new(config, OBS_DIM, ACT_DIM, 5).expect("valid config");
            let mut env = PointMassEnv::new(8, 1);
            // One update, so that the normaliser holds statistics and the master weights moved off bf16 numbers.
            ppo.collect(&mut env).expect("collect");
            ppo.update().expect("update");
            let controller = Controller::single(
                to_mlp("actor", &ppo.export_actor().expect("export")).expect("mlp"),
            );
            assert_eq!(
                controller.has_bf16_weights(),
                weights == WeightPrecision::Bf16,
                "{weights:?}"
            );

            let mut rng = SplitMix64::new(11);
            let obs: Vec<f32> = (0..64 * OBS_DIM).map(|_| 3.0 * rng.next_signed()).collect();
            let want = ppo.act_deterministic(&obs).expect("act");
            let mut scratch = controller.scratch();
            let mut got = vec![0.0; ACT_DIM];
            for (row, want) in obs.chunks(OBS_DIM).zip(want.chunks(ACT_DIM)) {
                controller.act(row, &mut scratch, &mut got);
                assert!(
                    got.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-5),
                    "{weights:?}: agent {got:?} vs trainer {want:?}"
                );
            }
        }
    }
}
