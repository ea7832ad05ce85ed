//! `trainer keygen` and `trainer sign`: an operator's ed25519 key pair and detached policy signatures, in the text
//! formats of `agent::policy::signature` (the agent checks them with `--trusted-keys`).

use std::path::{Path, PathBuf};

use agent::policy::signature::signature_path;
use agent::policy::{PolicyError, PolicyFile, RobotSpec, SecretKey, SignatureError};

#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    #[error(transparent)]
    Signature(#[from] SignatureError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not a policy this robot can run, so it is not signed: {source}")]
    NotAPolicy {
        path: PathBuf,
        source: Box<PolicyError>,
    },
    #[error("--out {0} must name the key files (e.g. keys/ops → keys/ops.key + keys/ops.pub)")]
    BadPrefix(PathBuf),
}

/// The files `keygen` wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyPair {
    pub secret: PathBuf,
    pub public: PathBuf,
    pub key_id: String,
}

fn with_ext(prefix: &Path, ext: &str) -> PathBuf {
    let mut s = prefix.as_os_str().to_os_string();
    s.push(ext);
    PathBuf::from(s)
}

/// Makes a new key pair `<prefix>.key` (0600) + `<prefix>.pub`, creating the directory; never overwrites a key.
pub fn keygen(prefix: &Path) -> Result<KeyPair, KeyError> {
    if prefix.file_name().is_none() {
        return Err(KeyError::BadPrefix(prefix.to_path_buf()));
    }
    if let Some(dir) = prefix.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| KeyError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let (secret, public) = (with_ext(prefix, ".key"), with_ext(prefix, ".pub"));
    // Both are checked first so that a refusal leaves no half pair behind.
    for p in [&secret, &public] {
        if p.exists() {
            return Err(SignatureError::Exists(p.clone()).into());
        }
    }
    let key = SecretKey::generate()?;
    key.save(&secret)?;
    key.public().save(&public)?;
    Ok(KeyPair {
        secret,
        public,
        key_id: key.public().key_id(),
    })
}

/// Signs the policy file at `policy` with the secret key at `key` into `<policy>.sig`, after checking that the file
/// is a valid policy for `spec`. Returns the signature's path and the key id.
pub fn sign(policy: &Path, key: &Path, spec: &RobotSpec) -> Result<(PathBuf, String), KeyError> {
    let key = SecretKey::load(key)?;
    let bytes = std::fs::read(policy).map_err(|source| KeyError::Io {
        path: policy.to_path_buf(),
        source,
    })?;
    PolicyFile::from_bytes(&bytes, spec).map_err(|source| KeyError::NotAPolicy {
        path: policy.to_path_buf(),
        source: Box::new(source),
    })?;
    let sig = key.sign(&bytes);
    let path = signature_path(policy);
    sig.save(&path)?;
    Ok((path, sig.key_id))
}

#[cfg(test)]
mod tests {
    use super::*;
    use agent::policy::synth::random_mlp;
    use agent::policy::{Controller, PolicySignature, TrainingMeta, TrustedKeys};

    fn spec() -> RobotSpec {
        RobotSpec {
            name: "aidin8".into(),
            obs_dim: 45,
            act_dim: 12,
        }
    }

    #[test]
    fn keygen_then_sign_makes_a_signature_the_agent_accepts() {
        let dir = std::env::temp_dir().join(format!("ars-keys-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let pair = keygen(&dir.join("keys/ops")).expect("keygen");
        assert!(pair.secret.ends_with("keys/ops.key") && pair.public.ends_with("keys/ops.pub"));
        assert!(matches!(
            keygen(&dir.join("keys/ops")),
            Err(KeyError::Signature(SignatureError::Exists(_)))
        ));
        let joints = (0..12).map(|i| format!("j{i}")).collect();
        let actor = random_mlp("actor", &[45, 8, 12], true, 1).expect("net");
        let file = PolicyFile::new(
            "aidin8",
            joints,
            0.1,
            Controller::single(actor),
            TrainingMeta::default(),
        )
        .expect("policy");
        let policy = dir.join("p.arspol");
        file.save(&policy).expect("save");
        let (sig_path, key_id) = sign(&policy, &pair.secret, &spec()).expect("sign");
        assert_eq!(key_id, pair.key_id);
        let trusted = TrustedKeys::load(&pair.public).expect("trusted");
        assert!(trusted.verify_file(&policy).is_ok());
        assert_eq!(
            PolicySignature::load(&sig_path).expect("sig").key_id,
            pair.key_id
        );
        let junk = dir.join("junk.arspol");
        std::fs::write(&junk, b"not a policy").expect("junk");
        assert!(matches!(
            sign(&junk, &pair.secret, &spec()),
            Err(KeyError::NotAPolicy { .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
