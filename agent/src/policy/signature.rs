//! Detached ed25519 signatures over whole policy files, and the key files they are made and checked with.
//!
//! A signature is a separate `<policy file name>.sig` (e.g. `ars.arspol.sig`) so that the policy format stays as it
//! is and a signed file runs anywhere an unsigned one does. It covers every byte of the policy file, as ed25519's
//! message (no pre-hash, no context), so `openssl pkeyutl -verify -rawin` checks it too.
//!
//! All three files are text: a header line naming the kind and version, then the data in lowercase hex; lines that
//! start with `#` and blank lines are ignored.
//!
//! ```text
//! ops.pub:          ars-ed25519-public-key v1 / <64 hex: the 32-byte public key>
//! ops.key:          ars-ed25519-secret-key v1 / <64 hex: the 32-byte secret seed>   (written 0600, never committed)
//! ars.arspol.sig:   ars-ed25519-signature v1 / key <16 hex: key id> / <128 hex: the 64-byte signature>
//! ```
//!
//! A key id is the first 8 bytes of the SHA-256 of the public key; it lets an agent tell "signed by a key I do not
//! trust" from "this file was changed after signing".

use std::fmt;
use std::path::{Path, PathBuf};

use ed25519_dalek::{Signer, SigningKey, VerifyingKey};
use sha2::{Digest, Sha256};

pub const PUBLIC_HEADER: &str = "ars-ed25519-public-key v1";
pub const SECRET_HEADER: &str = "ars-ed25519-secret-key v1";
pub const SIGNATURE_HEADER: &str = "ars-ed25519-signature v1";
/// What a signature file's name adds to the policy file's.
pub const SIGNATURE_SUFFIX: &str = ".sig";

/// Why a key or signature could not be read, made or checked.
#[derive(Debug, thiserror::Error)]
pub enum SignatureError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A key or signature text that is not in the format above.
    #[error("{what}: {message}")]
    Format { what: String, message: String },
    #[error("{0} is readable by group or others; `chmod 600` it (a secret key must be private)")]
    SecretKeyExposed(PathBuf),
    #[error("{0} exists; refusing to overwrite a key")]
    Exists(PathBuf),
    #[error("no trusted keys: {0} has no *.pub files")]
    NoKeys(PathBuf),
    #[error("the operating system gave no random bytes: {0}")]
    Random(String),
    #[error("unsigned: {0} does not exist (sign the policy with `trainer sign`)")]
    MissingSignature(PathBuf),
    #[error("signed by key {key_id}, which is not one of the trusted keys ({trusted})")]
    UntrustedKey { key_id: String, trusted: String },
    #[error("the signature by key {key_id} does not match the policy bytes (changed after signing, or the signature of another file)")]
    Mismatch { key_id: String },
}

fn format_err(what: impl fmt::Display, message: impl Into<String>) -> SignatureError {
    SignatureError::Format {
        what: what.to_string(),
        message: message.into(),
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SignatureError + '_ {
    move |source| SignatureError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Exactly `N` bytes from lowercase or uppercase hex.
fn unhex<const N: usize>(text: &str, what: &str) -> Result<[u8; N], SignatureError> {
    if text.len() != 2 * N {
        return Err(format_err(
            what,
            format!("expected {} hex digits, found {}", 2 * N, text.len()),
        ));
    }
    let mut out = [0u8; N];
    hex::decode_to_slice(text, &mut out).map_err(|e| match e {
        hex::FromHexError::InvalidHexCharacter { index, .. } => {
            format_err(what, format!("not hex at digit {}", index + 1))
        }
        other => format_err(what, other.to_string()),
    })?;
    Ok(out)
}

/// The data lines after the header, which must be `header`.
fn body<'a>(text: &'a str, header: &str, what: &str) -> Result<Vec<&'a str>, SignatureError> {
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    match lines.next() {
        Some(h) if h == header => Ok(lines.collect()),
        Some(h) => {
            let hint = [
                (PUBLIC_HEADER, "a public key"),
                (SECRET_HEADER, "a secret key"),
                (SIGNATURE_HEADER, "a signature"),
            ]
            .iter()
            .find(|(known, _)| *known == h)
            .map_or(String::new(), |(_, kind)| format!(" (this is {kind})"));
            Err(format_err(
                what,
                format!("first line must be `{header}`, found `{h}`{hint}"),
            ))
        }
        None => Err(format_err(what, "empty file")),
    }
}

fn one_line<'a>(lines: &[&'a str], what: &str) -> Result<&'a str, SignatureError> {
    match lines {
        [line] => Ok(line),
        _ => Err(format_err(
            what,
            format!("expected one data line, found {}", lines.len()),
        )),
    }
}

fn read(path: &Path) -> Result<String, SignatureError> {
    std::fs::read_to_string(path).map_err(io_err(path))
}

/// Writes `text` to a new file (never over an existing one), 0600 on Unix when `private`.
fn write_new(path: &Path, text: &str, private: bool) -> Result<(), SignatureError> {
    use std::io::Write;
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.mode(if private { 0o600 } else { 0o644 });
    }
    #[cfg(not(unix))]
    let _ = private;
    let mut f = opts.open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::AlreadyExists => SignatureError::Exists(path.to_path_buf()),
        _ => SignatureError::Io {
            path: path.to_path_buf(),
            source: e,
        },
    })?;
    f.write_all(text.as_bytes()).map_err(io_err(path))
}

/// The signature file of a policy file: its name with [`SIGNATURE_SUFFIX`] appended.
pub fn signature_path(policy: &Path) -> PathBuf {
    let mut name = policy.as_os_str().to_os_string();
    name.push(SIGNATURE_SUFFIX);
    PathBuf::from(name)
}

/// An ed25519 public key: who may sign policies.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PublicKey(VerifyingKey);

impl PublicKey {
    /// Reads the text of a `.pub` file.
    pub fn parse(text: &str, what: &str) -> Result<PublicKey, SignatureError> {
        let line = one_line(&body(text, PUBLIC_HEADER, what)?, what)?;
        let bytes = unhex::<32>(line, what)?;
        VerifyingKey::from_bytes(&bytes)
            .map(PublicKey)
            .map_err(|_| format_err(what, "not an ed25519 public key (not a curve point)"))
    }

    pub fn load(path: &Path) -> Result<PublicKey, SignatureError> {
        PublicKey::parse(&read(path)?, &path.display().to_string())
    }

    /// The text of a `.pub` file.
    pub fn to_text(&self) -> String {
        format!("{PUBLIC_HEADER}\n{}\n", hex::encode(self.0.as_bytes()))
    }

    pub fn save(&self, path: &Path) -> Result<(), SignatureError> {
        write_new(path, &self.to_text(), false)
    }

    /// First 8 bytes of the SHA-256 of the key, in hex.
    pub fn key_id(&self) -> String {
        hex::encode(&Sha256::digest(self.0.as_bytes())[..8])
    }

    /// Checks `sig` over `bytes` (strict verification: no malleable or small-order forms).
    pub fn verify(&self, bytes: &[u8], sig: &PolicySignature) -> Result<(), SignatureError> {
        self.0
            .verify_strict(bytes, &sig.signature)
            .map_err(|_| SignatureError::Mismatch {
                key_id: sig.key_id.clone(),
            })
    }
}

/// An ed25519 secret key; its bytes are wiped when it is dropped.
pub struct SecretKey(SigningKey);

impl fmt::Debug for SecretKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SecretKey({})", self.public().key_id())
    }
}

impl SecretKey {
    /// A fresh key from the operating system's random source.
    pub fn generate() -> Result<SecretKey, SignatureError> {
        let mut seed = [0u8; 32];
        getrandom::fill(&mut seed).map_err(|e| SignatureError::Random(e.to_string()))?;
        let key = SecretKey(SigningKey::from_bytes(&seed));
        seed.fill(0);
        Ok(key)
    }

    /// The key of a 32-byte seed (tests; a real key comes from [`SecretKey::generate`]).
    pub fn from_seed(seed: [u8; 32]) -> SecretKey {
        SecretKey(SigningKey::from_bytes(&seed))
    }

    /// Reads the text of a `.key` file.
    pub fn parse(text: &str, what: &str) -> Result<SecretKey, SignatureError> {
        let line = one_line(&body(text, SECRET_HEADER, what)?, what)?;
        Ok(SecretKey::from_seed(unhex::<32>(line, what)?))
    }

    /// Loads a `.key` file, refusing one that group or others can read.
    pub fn load(path: &Path) -> Result<SecretKey, SignatureError> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(path).map_err(io_err(path))?.permissions();
            if mode.mode() & 0o077 != 0 {
                return Err(SignatureError::SecretKeyExposed(path.to_path_buf()));
            }
        }
        SecretKey::parse(&read(path)?, &path.display().to_string())
    }

    /// The text of a `.key` file.
    pub fn to_text(&self) -> String {
        format!("{SECRET_HEADER}\n{}\n", hex::encode(self.0.as_bytes()))
    }

    /// Writes a new `.key` file, mode 0600.
    pub fn save(&self, path: &Path) -> Result<(), SignatureError> {
        write_new(path, &self.to_text(), true)
    }

    pub fn public(&self) -> PublicKey {
        PublicKey(self.0.verifying_key())
    }

    /// Signs every byte of a policy file.
    pub fn sign(&self, bytes: &[u8]) -> PolicySignature {
        PolicySignature {
            key_id: self.public().key_id(),
            signature: self.0.sign(bytes),
        }
    }
}

/// A detached signature and the id of the key that made it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PolicySignature {
    pub key_id: String,
    pub signature: ed25519_dalek::Signature,
}

impl PolicySignature {
    /// From the key id (16 hex digits) and the signature (128 hex digits), as they travel on the wire.
    pub fn from_hex(key_id: &str, signature: &str) -> Result<PolicySignature, SignatureError> {
        if unhex::<8>(key_id, "key id").is_err() {
            return Err(format_err("key id", "expected 16 hex digits"));
        }
        let bytes = unhex::<64>(signature, "signature")?;
        Ok(PolicySignature {
            key_id: key_id.to_ascii_lowercase(),
            signature: ed25519_dalek::Signature::from_bytes(&bytes),
        })
    }

    /// The 64 signature bytes in hex.
    pub fn signature_hex(&self) -> String {
        hex::encode(self.signature.to_bytes())
    }

    /// Reads the text of a `.sig` file.
    pub fn parse(text: &str, what: &str) -> Result<PolicySignature, SignatureError> {
        let lines = body(text, SIGNATURE_HEADER, what)?;
        let [key, sig] = lines.as_slice() else {
            return Err(format_err(
                what,
                format!(
                    "expected `key <id>` and the signature, found {} lines",
                    lines.len()
                ),
            ));
        };
        let Some(key_id) = key.strip_prefix("key ") else {
            return Err(format_err(
                what,
                "second line must be `key <16 hex digits>`",
            ));
        };
        PolicySignature::from_hex(key_id.trim(), sig).map_err(|e| match e {
            SignatureError::Format { message, what: w } => {
                format_err(what, format!("{w}: {message}"))
            }
            other => other,
        })
    }

    pub fn load(path: &Path) -> Result<PolicySignature, SignatureError> {
        PolicySignature::parse(&read(path)?, &path.display().to_string())
    }

    /// The signature of the policy file at `policy` (its `.sig` beside it); a missing one is
    /// [`SignatureError::MissingSignature`].
    pub fn load_for(policy: &Path) -> Result<PolicySignature, SignatureError> {
        let path = signature_path(policy);
        if !path.exists() {
            return Err(SignatureError::MissingSignature(path));
        }
        PolicySignature::load(&path)
    }

    /// The text of a `.sig` file.
    pub fn to_text(&self) -> String {
        format!(
            "{SIGNATURE_HEADER}\nkey {}\n{}\n",
            self.key_id,
            self.signature_hex()
        )
    }

    /// Writes the `.sig` file (replacing an old signature: it is public and re-made at will).
    pub fn save(&self, path: &Path) -> Result<(), SignatureError> {
        std::fs::write(path, self.to_text()).map_err(io_err(path))
    }
}

/// The keys an agent accepts policies from.
#[derive(Clone, Debug)]
pub struct TrustedKeys {
    keys: Vec<PublicKey>,
}

impl TrustedKeys {
    /// At least one key.
    pub fn new(keys: Vec<PublicKey>, origin: &Path) -> Result<TrustedKeys, SignatureError> {
        if keys.is_empty() {
            return Err(SignatureError::NoKeys(origin.to_path_buf()));
        }
        Ok(TrustedKeys { keys })
    }

    /// One `.pub` file, or every `*.pub` in a directory (at least one).
    pub fn load(path: &Path) -> Result<TrustedKeys, SignatureError> {
        let meta = std::fs::metadata(path).map_err(io_err(path))?;
        if !meta.is_dir() {
            return TrustedKeys::new(vec![PublicKey::load(path)?], path);
        }
        let mut files = Vec::new();
        for entry in std::fs::read_dir(path).map_err(io_err(path))? {
            let p = entry.map_err(io_err(path))?.path();
            if p.extension().is_some_and(|e| e == "pub") && p.is_file() {
                files.push(p);
            }
        }
        files.sort();
        let keys = files
            .iter()
            .map(|p| PublicKey::load(p))
            .collect::<Result<Vec<_>, _>>()?;
        TrustedKeys::new(keys, path)
    }

    /// The key ids, comma-separated (for messages).
    pub fn key_ids(&self) -> String {
        let ids: Vec<String> = self.keys.iter().map(PublicKey::key_id).collect();
        ids.join(", ")
    }

    pub fn trusts(&self, key_id: &str) -> bool {
        self.keys.iter().any(|k| k.key_id() == key_id)
    }

    /// Checks that a trusted key made `sig` over exactly `bytes`.
    pub fn verify(&self, bytes: &[u8], sig: &PolicySignature) -> Result<(), SignatureError> {
        let key = self.keys.iter().find(|k| k.key_id() == sig.key_id);
        match key {
            Some(k) => k.verify(bytes, sig),
            None => Err(SignatureError::UntrustedKey {
                key_id: sig.key_id.clone(),
                trusted: self.key_ids(),
            }),
        }
    }

    /// Reads the policy file at `policy` and its `.sig`, and checks them; returns the bytes that were verified.
    pub fn verify_file(&self, policy: &Path) -> Result<Vec<u8>, SignatureError> {
        let sig = PolicySignature::load_for(policy)?;
        let bytes = std::fs::read(policy).map_err(io_err(policy))?;
        self.verify(&bytes, &sig)?;
        Ok(bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(seed: u8) -> SecretKey {
        SecretKey::from_seed([seed; 32])
    }

    #[test]
    fn a_signature_verifies_only_over_the_same_bytes_and_key() {
        let (a, b) = (key(1), key(2));
        let trusted = TrustedKeys::new(vec![a.public()], Path::new("t")).expect("one key");
        let msg = b"policy bytes".to_vec();
        let sig = a.sign(&msg);
        assert!(trusted.verify(&msg, &sig).is_ok());
        let mut flipped = msg.clone();
        flipped[3] ^= 1;
        assert!(matches!(
            trusted.verify(&flipped, &sig),
            Err(SignatureError::Mismatch { .. })
        ));
        assert!(matches!(
            trusted.verify(&msg, &b.sign(&msg)),
            Err(SignatureError::UntrustedKey { .. })
        ));
        // A forged key id (b's signature claiming a's id) is a mismatch, not a pass.
        let forged = PolicySignature {
            key_id: a.public().key_id(),
            signature: b.sign(&msg).signature,
        };
        assert!(matches!(
            trusted.verify(&msg, &forged),
            Err(SignatureError::Mismatch { .. })
        ));
    }

    #[test]
    fn key_and_signature_texts_round_trip() {
        let k = key(7);
        let back = SecretKey::parse(&k.to_text(), "k").expect("secret key text");
        assert_eq!(back.public(), k.public());
        let p = PublicKey::parse(&k.public().to_text(), "p").expect("public key text");
        assert_eq!(p, k.public());
        let sig = k.sign(b"x");
        let text = format!("# made by a test\n\n{}", sig.to_text());
        assert_eq!(PolicySignature::parse(&text, "s").expect("sig text"), sig);
        assert_eq!(p.key_id().len(), 16);
    }

    #[test]
    fn malformed_key_texts_say_what_is_wrong() {
        let msg = |r: Result<PublicKey, SignatureError>| r.expect_err("must fail").to_string();
        let k = key(3);
        assert!(msg(PublicKey::parse(&k.to_text(), "ops.pub")).contains("this is a secret key"));
        assert!(msg(PublicKey::parse("", "ops.pub")).contains("empty file"));
        let short = format!("{PUBLIC_HEADER}\nabcd\n");
        assert!(
            msg(PublicKey::parse(&short, "ops.pub")).contains("expected 64 hex digits, found 4")
        );
        let not_hex = format!("{PUBLIC_HEADER}\n{}\n", "zz".repeat(32));
        assert!(msg(PublicKey::parse(&not_hex, "ops.pub")).contains("not hex"));
        let two = format!(
            "{PUBLIC_HEADER}\n{}\n{}\n",
            "00".repeat(32),
            "00".repeat(32)
        );
        assert!(msg(PublicKey::parse(&two, "ops.pub")).contains("one data line, found 2"));
        let sig = format!("{SIGNATURE_HEADER}\n{}\n", "00".repeat(64));
        let e = PolicySignature::parse(&sig, "p.sig").expect_err("no key line");
        assert!(e.to_string().contains("found 1 lines"), "{e}");
    }

    #[test]
    fn key_files_are_private_and_never_overwritten() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("ops.key");
        let k = key(9);
        k.save(&path).expect("written");
        assert!(matches!(k.save(&path), Err(SignatureError::Exists(_))));
        assert_eq!(SecretKey::load(&path).expect("loads").public(), k.public());
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).expect("meta").permissions().mode();
            assert_eq!(mode & 0o777, 0o600);
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).expect("chmod");
            assert!(matches!(
                SecretKey::load(&path),
                Err(SignatureError::SecretKeyExposed(_))
            ));
        }
        let keys = dir.path().join("keys");
        std::fs::create_dir(&keys).expect("mkdir");
        assert!(matches!(
            TrustedKeys::load(&keys),
            Err(SignatureError::NoKeys(_))
        ));
        key(1).public().save(&keys.join("a.pub")).expect("a");
        key(2).public().save(&keys.join("b.pub")).expect("b");
        std::fs::write(keys.join("notes.txt"), "ignored").expect("txt");
        let t = TrustedKeys::load(&keys).expect("two keys");
        assert!(t.trusts(&key(1).public().key_id()) && t.trusts(&key(2).public().key_id()));
        assert_eq!(
            signature_path(Path::new("a/p.arspol")),
            Path::new("a/p.arspol.sig")
        );
    }
}
