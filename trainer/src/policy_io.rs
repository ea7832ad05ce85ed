//! Turning a trained actor into the agent's policy file, and reading one back for evaluation.

use crate::export::ExportedMlp;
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
