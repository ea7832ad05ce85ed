//! What the deploy view shows about a policy file before it is pushed: loaded and validated with the agent's own
//! loader, so a file the robot would reject is rejected here first; and its detached signature (`<policy>.sig`,
//! `trainer sign`), which a deploy sends along. A `.sig` that is there but unreadable or malformed rejects the file:
//! sending the policy unsigned instead would only be refused by robots with trusted keys, for a less clear reason.

use std::path::{Path, PathBuf};

use agent::policy::signature::signature_path;
use agent::policy::{Kind, PolicyError, PolicyFile, PolicySignature, RobotSpec, SignatureError};

/// Why a policy file cannot be deployed from here.
#[derive(Debug, thiserror::Error)]
pub enum SummaryError {
    #[error(transparent)]
    Policy(#[from] PolicyError),
    #[error("signature {path}: {source}")]
    Signature {
        path: PathBuf,
        source: SignatureError,
    },
}

/// The robot the console deploys to by default: the shipped `sim/robots/aidin8.toml` (12 joints, 45
/// observations), the robot the agent binary and `console demo` run.
pub fn default_spec() -> RobotSpec {
    RobotSpec {
        name: "aidin8".into(),
        obs_dim: sim::OBS_DIM,
        act_dim: sim::ACTION_DIM,
    }
}

/// What a policy for `robot` must fit: its name and the observation and action sizes.
pub fn spec_of(robot: &sim::Robot) -> RobotSpec {
    RobotSpec {
        name: robot.name().to_string(),
        obs_dim: sim::OBS_DIM,
        act_dim: sim::ACTION_DIM,
    }
}

/// A validated policy file's metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicySummary {
    pub path: PathBuf,
    /// The id robots will report: the training run name, else the file stem.
    pub policy_id: String,
    pub robot: String,
    pub kind: &'static str,
    pub obs_dim: usize,
    pub act_dim: usize,
    /// `name: w0-w1-…` per network.
    pub networks: Vec<String>,
    pub run_name: Option<String>,
    pub task: Option<String>,
    pub eval_success: Option<f64>,
    pub created_at: Option<String>,
    /// The detached signature beside the file, if there is one (not verified here: the robot holds the keys).
    /// Boxed: it is most of a summary's size, and summaries sit in the UI's panel enum.
    pub signature: Option<Box<PolicySignature>>,
}

impl PolicySummary {
    /// Loads and validates the policy at `path` and reads `<path>.sig` when it exists.
    pub fn load(path: &Path, spec: &RobotSpec) -> Result<PolicySummary, SummaryError> {
        let file = PolicyFile::load(path, spec)?;
        let signature = load_signature(path)?;
        let c = file.controller();
        let t = file.training();
        let stem = path
            .file_stem()
            .map_or_else(|| "policy".into(), |s| s.to_string_lossy().into_owned());
        Ok(PolicySummary {
            path: path.to_path_buf(),
            policy_id: t.run_name.clone().unwrap_or(stem),
            robot: file.robot().to_string(),
            kind: match c.kind() {
                Kind::Single => "single (ARS)",
                Kind::Hierarchical => "hierarchical (selector + skills)",
            },
            obs_dim: c.obs_dim(),
            act_dim: c.act_dim(),
            networks: c
                .networks()
                .map(|m| {
                    let w: Vec<String> = m.widths().iter().map(usize::to_string).collect();
                    format!("{}: {}", m.name(), w.join("-"))
                })
                .collect(),
            run_name: t.run_name.clone(),
            task: t.task.clone(),
            eval_success: t.eval_success,
            created_at: t.created_at.clone(),
            signature,
        })
    }

    /// `signed (key <id>)` or `unsigned`, as the deploy view and `console deploy` show it.
    pub fn signing(&self) -> String {
        match &self.signature {
            Some(s) => format!("signed (key {})", s.key_id),
            None => "unsigned".into(),
        }
    }
}

/// The signature file beside `policy`: `None` when there is none, an error when it is there but cannot be used.
fn load_signature(policy: &Path) -> Result<Option<Box<PolicySignature>>, SummaryError> {
    let path = signature_path(policy);
    // `symlink_metadata` so that a dangling link is reported as unreadable, not taken for "unsigned".
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(None);
    }
    PolicySignature::load(&path)
        .map(|s| Some(Box::new(s)))
        .map_err(|source| SummaryError::Signature { path, source })
}

/// Writes a small valid policy for `spec` to `path` (tests and the fixture preview use it).
pub fn write_test_policy(path: &Path, spec: &RobotSpec, run_name: &str) -> Result<(), PolicyError> {
    use agent::policy::{synth, Controller, TrainingMeta};
    let mlp = synth::random_mlp("actor", &[spec.obs_dim, 16, spec.act_dim], true, 7)?;
    let joints = (0..spec.act_dim).map(|j| format!("j{j}")).collect();
    let meta = TrainingMeta {
        run_name: Some(run_name.into()),
        task: Some("ars".into()),
        eval_success: Some(0.93),
        ..TrainingMeta::default()
    };
    PolicyFile::new(&spec.name, joints, 0.25, Controller::single(mlp), meta)?.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_shows_dims_run_and_eval() {
        let dir = std::env::temp_dir().join(format!("console-policy-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let path = dir.join("p.arsp");
        let spec = default_spec();
        assert!(write_test_policy(&path, &spec, "run-42").is_ok());
        let s = PolicySummary::load(&path, &spec).map_err(|e| e.to_string());
        assert_eq!(s.as_ref().map(|s| (s.obs_dim, s.act_dim)), Ok((45, 12)));
        let s = s.unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.policy_id, "run-42");
        assert_eq!(s.eval_success, Some(0.93));
        assert_eq!(s.networks, ["actor: 45-16-12"]);
        let other = RobotSpec {
            name: "mini12".into(),
            ..spec
        };
        assert!(
            PolicySummary::load(&path, &other).is_err(),
            "wrong robot is refused"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_signature_beside_the_file_is_read_and_a_malformed_one_rejects_it() {
        let dir = std::env::temp_dir().join(format!("console-policy-sig-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let path = dir.join("p.arsp");
        let spec = default_spec();
        assert!(write_test_policy(&path, &spec, "run-7").is_ok());
        let unsigned = PolicySummary::load(&path, &spec).map_err(|e| e.to_string());
        assert_eq!(unsigned.map(|s| s.signing()), Ok("unsigned".to_string()));

        let key = agent::policy::SecretKey::from_seed([3; 32]);
        let bytes = std::fs::read(&path).unwrap_or_default();
        let sig = key.sign(&bytes);
        assert!(sig.save(&signature_path(&path)).is_ok());
        let signed = PolicySummary::load(&path, &spec).map_err(|e| e.to_string());
        assert_eq!(
            signed.map(|s| s.signing()),
            Ok(format!("signed (key {})", key.public().key_id()))
        );

        assert!(std::fs::write(
            signature_path(&path),
            "ars-ed25519-signature v1\nkey zz\n00\n"
        )
        .is_ok());
        match PolicySummary::load(&path, &spec) {
            Err(SummaryError::Signature { path: p, .. }) => assert_eq!(p, signature_path(&path)),
            other => panic!("a malformed .sig must reject the file, got {other:?}"),
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
