//! Policy files for the tests: small, tame random networks in the agent's format for the shipped robot (the robot
//! twitches and nothing blows up), and broken copies of them.

use std::path::{Path, PathBuf};

use agent::policy::synth::random_mlp;
use agent::policy::{Activation, Controller, Layer, Mlp, PolicyFile, TrainingMeta};

use crate::HarnessError;

fn err(e: impl ToString) -> HarnessError {
    HarnessError::Policy(e.to_string())
}

/// The bytes of a tame policy for the shipped robot; `hidden` sets its size (64 → ~15 KiB, 1024 → ~1 MiB).
pub fn tame_policy_bytes(seed: u64, hidden: usize) -> Result<Vec<u8>, HarnessError> {
    let robot = sim::Robot::aidin8().map_err(err)?;
    let sizes = [sim::OBS_DIM, hidden, hidden / 2, sim::ACTION_DIM];
    let raw = random_mlp("actor", &sizes, false, seed).map_err(err)?;
    // The output layer scaled down so actions stay small.
    let layers: Vec<Layer> = (0..raw.depth())
        .map(|l| {
            let layer = raw.layer(l).ok_or_else(|| err("layer index"))?;
            let s = if l + 1 == raw.depth() { 0.05 } else { 1.0 };
            Ok(Layer {
                weights: layer.weights.iter().map(|w| w * s).collect(),
                bias: layer.bias.iter().map(|b| b * s).collect(),
            })
        })
        .collect::<Result<_, HarnessError>>()?;
    let mlp = Mlp::new("actor", sizes.to_vec(), Activation::Elu, None, layers).map_err(err)?;
    PolicyFile::new(
        robot.name(),
        robot.config.joints.clone(),
        sim::action::ACTION_SCALE,
        Controller::single(mlp),
        TrainingMeta::default(),
    )
    .and_then(|p| p.to_bytes())
    .map_err(err)
}

/// Writes a tame policy to `dir/<id>.arspol` (the agent and console take the file stem as the policy id).
pub fn write_policy(
    dir: &Path,
    id: &str,
    seed: u64,
    hidden: usize,
) -> Result<PathBuf, HarnessError> {
    let path = dir.join(format!("{id}.arspol"));
    std::fs::write(&path, tame_policy_bytes(seed, hidden)?)?;
    Ok(path)
}

/// A copy with one byte flipped in the middle: the transfer checksums match, the file's own SHA-256 trailer does not.
pub fn corrupted(bytes: &[u8]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let mid = b.len() / 2;
    if let Some(x) = b.get_mut(mid) {
        *x ^= 0x5a;
    }
    b
}

/// The first half of the file.
pub fn truncated(bytes: &[u8]) -> Vec<u8> {
    bytes[..bytes.len() / 2].to_vec()
}
