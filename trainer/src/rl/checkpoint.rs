//! Saving and resuming a learner: everything needed for training to continue as if uninterrupted.
//!
//! A checkpoint is a directory:
//! - `manifest.json`: format version, config, sizes, iteration, learning rate, the RNG state, the
//!   observation normaliser and, per parameter in module order, its id and shape;
//! - `params.bin`: `PARAMS_MAGIC`, then every parameter's values as little-endian f32 in that order;
//! - `optimizer.bpk`: burn's Adam state (burnpack), keyed by the parameter ids above, which is why
//!   the ids are restored with the values.
//!
//! The rollout buffer is not saved: a checkpoint is taken between iterations, where it is empty.

use std::fs;
use std::path::{Path, PathBuf};

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId};
use burn::tensor::{Bytes, Device, Tensor, TensorData};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::rl::algorithms::config::PpoConfig;
use crate::rl::algorithms::grad_clip::ParamIds;
use crate::rl::algorithms::ppo::{adam, Ppo, PpoError};
use crate::rl::modules::normalizer::ObsNormalizer;

pub const FORMAT: &str = "ars-trainer-checkpoint";
pub const VERSION: u32 = 1;
pub const PARAMS_MAGIC: &[u8; 8] = b"ARSPRM01";
const MANIFEST: &str = "manifest.json";
const PARAMS: &str = "params.bin";
const OPTIMIZER: &str = "optimizer.bpk";

#[derive(Debug, Clone, Serialize, Deserialize)]
struct SavedParam {
    id: u64,
    shape: Vec<usize>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Manifest {
    format: String,
    version: u32,
    config: PpoConfig,
    obs_dim: usize,
    act_dim: usize,
    iteration: u64,
    learning_rate: f64,
    rng: ChaCha8Rng,
    normalizer: Option<ObsNormalizer>,
    params: Vec<SavedParam>,
}

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a valid checkpoint manifest: {source}")]
    Manifest {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{path}: {why}")]
    Format { path: PathBuf, why: String },
    #[error("{path}: optimizer state: {why}")]
    Optimizer { path: PathBuf, why: String },
    #[error(transparent)]
    Ppo(#[from] PpoError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Collects every float parameter's id, shape and values, in module order.
#[derive(Default)]
struct CollectParams {
    saved: Vec<SavedParam>,
    values: Vec<f32>,
    error: Option<String>,
}

impl ModuleVisitor for CollectParams {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        self.saved.push(SavedParam {
            id: param.id.val(),
            shape: value.dims().to_vec(),
        });
        match value.into_data().try_into_vec::<f32>() {
            Ok(v) => self.values.extend(v),
            Err(e) => self.error = Some(format!("{e:?}")),
        }
    }
}

/// Replaces every float parameter, in module order, with the saved values and id.
struct LoadParams<'a> {
    saved: &'a [SavedParam],
    values: &'a [f32],
    next: usize,
    offset: usize,
    device: Device,
    error: Option<String>,
}

impl ModuleMapper for LoadParams<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        if self.error.is_some() {
            return param;
        }
        let Some(entry) = self.saved.get(self.next) else {
            self.error = Some(format!(
                "the model has more than the {} saved parameters",
                self.saved.len()
            ));
            return param;
        };
        let want = param.val().dims().to_vec();
        if entry.shape != want {
            self.error = Some(format!(
                "parameter {} has shape {:?}, the model expects {want:?}",
                self.next, entry.shape
            ));
            return param;
        }
        let n: usize = want.iter().product();
        let Some(values) = self.values.get(self.offset..self.offset + n) else {
            self.error = Some("params.bin is shorter than the manifest says".to_string());
            return param;
        };
        let tensor = Tensor::<D>::from_data(TensorData::new(values.to_vec(), want), &self.device);
        let mut loaded = Param::from_tensor(tensor);
        loaded.id = ParamId::from(entry.id);
        self.next += 1;
        self.offset += n;
        loaded
    }
}

/// The complete checkpoint at `dir`: `dir` itself, or `dir.old` when a save was killed between its two renames.
fn complete_checkpoint(dir: &Path) -> PathBuf {
    let old = dir.with_extension("old");
    if !dir.exists() && old.exists() {
        old
    } else {
        dir.to_path_buf()
    }
}

/// Whether a checkpoint saved by [`Ppo::save_checkpoint`] is at `dir` (a half-written `dir.new` does not count).
pub fn checkpoint_exists(dir: &Path) -> bool {
    complete_checkpoint(dir).exists()
}

impl Ppo {
    /// Writes the checkpoint into `dir`, replacing the one there as a whole: the files go to `dir.new` first and
    /// the directories are swapped by two renames, so a kill at any point leaves one complete checkpoint (`dir`, or
    /// `dir.old` between the renames, which [`checkpoint_exists`] and the loaders fall back on).
    pub fn save_checkpoint(&self, dir: &Path) -> Result<(), CheckpointError> {
        let staging = dir.with_extension("new");
        if staging.exists() {
            fs::remove_dir_all(&staging).map_err(io(&staging))?;
        }
        self.write_checkpoint_files(&staging)?;
        let old = dir.with_extension("old");
        if dir.exists() {
            if old.exists() {
                fs::remove_dir_all(&old).map_err(io(&old))?;
            }
            fs::rename(dir, &old).map_err(io(dir))?;
        }
        fs::rename(&staging, dir).map_err(io(&staging))?;
        if old.exists() {
            fs::remove_dir_all(&old).map_err(io(&old))?;
        }
        Ok(())
    }

    fn write_checkpoint_files(&self, dir: &Path) -> Result<(), CheckpointError> {
        fs::create_dir_all(dir).map_err(io(dir))?;
        let mut collect = CollectParams::default();
        self.model.visit(&mut collect);
        if let Some(why) = collect.error {
            return Err(PpoError::Tensor(why).into());
        }
        let manifest = Manifest {
            format: FORMAT.to_string(),
            version: VERSION,
            config: self.config.clone(),
            obs_dim: self.obs_dim,
            act_dim: self.act_dim,
            iteration: self.iteration,
            learning_rate: self.lr,
            rng: self.rng.clone(),
            normalizer: self.normalizer.clone(),
            params: collect.saved,
        };
        let path = dir.join(MANIFEST);
        let json =
            serde_json::to_vec_pretty(&manifest).map_err(|source| CheckpointError::Manifest {
                path: path.clone(),
                source,
            })?;
        fs::write(&path, json).map_err(io(&path))?;

        let mut bin = Vec::with_capacity(PARAMS_MAGIC.len() + 4 * collect.values.len());
        bin.extend_from_slice(PARAMS_MAGIC);
        collect
            .values
            .iter()
            .for_each(|v| bin.extend_from_slice(&v.to_le_bytes()));
        let path = dir.join(PARAMS);
        fs::write(&path, bin).map_err(io(&path))?;

        let path = dir.join(OPTIMIZER);
        let bytes = self
            .optimizer
            .into_bytes()
            .map_err(|e| CheckpointError::Optimizer {
                path: path.clone(),
                why: e.to_string(),
            })?;
        fs::write(&path, &bytes[..]).map_err(io(&path))?;
        Ok(())
    }

    /// Restores a learner saved by [`Ppo::save_checkpoint`] on the default backend.
    pub fn load_checkpoint(dir: &Path) -> Result<Ppo, CheckpointError> {
        Self::load_checkpoint_on(dir, crate::rl::backend::DEFAULT_BACKEND)
    }

    pub fn load_checkpoint_on(
        dir: &Path,
        backend: crate::rl::backend::BackendKind,
    ) -> Result<Ppo, CheckpointError> {
        let dir = &complete_checkpoint(dir);
        let path = dir.join(MANIFEST);
        let text = fs::read(&path).map_err(io(&path))?;
        let m: Manifest =
            serde_json::from_slice(&text).map_err(|source| CheckpointError::Manifest {
                path: path.clone(),
                source,
            })?;
        let format_err = |why: String| CheckpointError::Format {
            path: path.clone(),
            why,
        };
        if m.format != FORMAT || m.version != VERSION {
            return Err(format_err(format!(
                "format {} v{}, expected {FORMAT} v{VERSION}",
                m.format, m.version
            )));
        }
        if let Some(n) = &m.normalizer {
            if n.dim() != m.obs_dim {
                return Err(format_err(format!(
                    "normaliser has {} dims, obs_dim is {}",
                    n.dim(),
                    m.obs_dim
                )));
            }
        }
        if m.config.normalize_obs != m.normalizer.is_some() {
            return Err(format_err(
                "normaliser presence disagrees with config.normalize_obs".to_string(),
            ));
        }
        if !(m.learning_rate.is_finite() && m.learning_rate > 0.0) {
            return Err(format_err(format!(
                "learning rate {} is not positive",
                m.learning_rate
            )));
        }

        let path = dir.join(PARAMS);
        let bin = fs::read(&path).map_err(io(&path))?;
        let body = bin
            .strip_prefix(&PARAMS_MAGIC[..])
            .filter(|b| b.len() % 4 == 0)
            .ok_or_else(|| CheckpointError::Format {
                path: path.clone(),
                why: "not a parameter file (bad magic or length)".to_string(),
            })?;
        let values: Vec<f32> = body
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let expected: usize = m
            .params
            .iter()
            .map(|p| p.shape.iter().product::<usize>())
            .sum();
        if values.len() != expected {
            return Err(CheckpointError::Format {
                path,
                why: format!("{} values, the manifest describes {expected}", values.len()),
            });
        }

        let mut ppo = Ppo::with_backend(m.config, m.obs_dim, m.act_dim, 0, backend)?;
        let mut loader = LoadParams {
            saved: &m.params,
            values: &values,
            next: 0,
            offset: 0,
            device: ppo.device.clone(),
            error: None,
        };
        let model = ppo.model.clone().map(&mut loader);
        if loader.error.is_none() && loader.next != m.params.len() {
            loader.error = Some(format!(
                "{} parameters saved, the model has {}",
                m.params.len(),
                loader.next
            ));
        }
        if let Some(why) = loader.error {
            return Err(CheckpointError::Format { path, why });
        }
        ppo.param_ids = ParamIds::of(&model);
        ppo.model = model;

        let path = dir.join(OPTIMIZER);
        let bytes = fs::read(&path).map_err(io(&path))?;
        ppo.optimizer = adam()
            .from_bytes(Bytes::from_bytes_vec(bytes))
            .map_err(|e| CheckpointError::Optimizer {
                path: path.clone(),
                why: e.to_string(),
            })?;
        ppo.lr = m.learning_rate;
        ppo.iteration = m.iteration;
        ppo.rng = m.rng;
        ppo.normalizer = m.normalizer;
        Ok(ppo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::test_envs::point_mass::{PointMassEnv, ACT_DIM, OBS_DIM};
    use crate::VecEnv;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("trainer-ckpt-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    fn trained() -> (Ppo, PointMassEnv) {
        let config = PpoConfig {
            actor_hidden: vec![32, 32],
            critic_hidden: vec![32, 32],
            horizon: 16,
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(config, OBS_DIM, ACT_DIM, 11).expect("valid config");
        let mut env = PointMassEnv::new(16, 4);
        for _ in 0..3 {
            ppo.collect(&mut env).expect("collect");
            ppo.update().expect("update");
        }
        (ppo, env)
    }

    #[test]
    fn a_save_killed_at_any_point_leaves_one_complete_checkpoint() {
        let (mut ppo, mut env) = trained();
        let dir = temp_dir("torn").join("checkpoint");
        let _ = fs::remove_dir_all(dir.with_extension("new"));
        let _ = fs::remove_dir_all(dir.with_extension("old"));
        ppo.save_checkpoint(&dir).expect("save");
        let first = ppo.iteration();
        ppo.collect(&mut env).expect("collect");
        ppo.update().expect("update");
        assert!(ppo.iteration() > first);

        // Killed while writing the new files: `checkpoint.new` is half there, `checkpoint` untouched.
        fs::create_dir_all(dir.with_extension("new")).unwrap();
        fs::write(dir.with_extension("new").join(MANIFEST), b"{\"form").unwrap();
        assert_eq!(Ppo::load_checkpoint(&dir).expect("load").iteration(), first);
        // The next save clears it and replaces the checkpoint as a whole.
        ppo.save_checkpoint(&dir).expect("save");
        assert!(!dir.with_extension("new").exists() && !dir.with_extension("old").exists());
        assert_eq!(
            Ppo::load_checkpoint(&dir).expect("load").iteration(),
            ppo.iteration()
        );

        // Killed between the two renames: only `checkpoint.old` is complete.
        fs::rename(&dir, dir.with_extension("old")).unwrap();
        assert!(checkpoint_exists(&dir));
        assert_eq!(
            Ppo::load_checkpoint(&dir).expect("load").iteration(),
            ppo.iteration()
        );
        ppo.save_checkpoint(&dir).expect("save after the torn one");
        assert!(dir.exists() && !dir.with_extension("old").exists());

        fs::remove_dir_all(&dir).unwrap();
        fs::create_dir_all(dir.with_extension("new")).unwrap();
        assert!(
            !checkpoint_exists(&dir),
            "a half-written checkpoint.new alone does not count"
        );
    }

    #[test]
    fn save_then_load_gives_the_same_actions_and_the_same_next_update() {
        let (mut original, env) = trained();
        let dir = temp_dir("roundtrip");
        original.save_checkpoint(&dir).expect("save");
        let mut restored = Ppo::load_checkpoint(&dir).expect("load");
        assert_eq!(
            (restored.iteration(), restored.learning_rate()),
            (original.iteration(), original.learning_rate())
        );

        let mut obs = vec![0.0; 16 * OBS_DIM];
        env.observations(&mut obs);
        assert_eq!(
            original.act_deterministic(&obs).expect("act"),
            restored.act_deterministic(&obs).expect("act")
        );

        // Same env state, same RNG, same Adam moments: the next iteration must agree.
        let (mut env_a, mut env_b) = (env.clone(), env);
        let ca = original.collect(&mut env_a).expect("collect");
        let cb = restored.collect(&mut env_b).expect("collect");
        assert_eq!(ca.mean_reward, cb.mean_reward, "same sampled actions");
        let (ua, ub) = (
            original.update().expect("update"),
            restored.update().expect("update"),
        );
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + a.abs());
        assert!(
            close(ua.surrogate_loss, ub.surrogate_loss) && close(ua.value_loss, ub.value_loss),
            "{ua:?} vs {ub:?}"
        );
        assert!(
            close(ua.kl, ub.kl)
                && close(ua.grad_norm, ub.grad_norm)
                && ua.learning_rate == ub.learning_rate
        );
        let (aa, ab) = (
            original.act_deterministic(&obs).expect("act"),
            restored.act_deterministic(&obs).expect("act"),
        );
        assert!(
            aa.iter().zip(&ab).all(|(x, y)| (x - y).abs() < 1e-5),
            "{aa:?} vs {ab:?}"
        );
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn damaged_or_missing_checkpoints_are_clear_errors() {
        let (ppo, _) = trained();
        let dir = temp_dir("damaged");
        ppo.save_checkpoint(&dir).expect("save");
        fs::write(dir.join(PARAMS), b"ARSPRM01abc").expect("write");
        assert!(matches!(
            Ppo::load_checkpoint(&dir),
            Err(CheckpointError::Format { .. })
        ));
        fs::write(dir.join(PARAMS), [&PARAMS_MAGIC[..], &[0u8; 8]].concat()).expect("write");
        let err = Ppo::load_checkpoint(&dir)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains("values, the manifest describes"), "{err}");
        fs::write(dir.join(MANIFEST), b"{ not json").expect("write");
        assert!(matches!(
            Ppo::load_checkpoint(&dir),
            Err(CheckpointError::Manifest { .. })
        ));
        let _ = fs::remove_dir_all(&dir);
        assert!(matches!(
            Ppo::load_checkpoint(&dir),
            Err(CheckpointError::Io { .. })
        ));
    }
}
