//! `console fleet init` and `console fleet add`: everything a secured fleet needs, made in one folder — the fleet CA,
//! every node's key and certificate, the passwords, the router's config with the ACL for exactly the fleet's robots,
//! operators and trainer, and each client's config (the structure of the annotated configs in `zenoh/`,
//! `docs/security.md`).
//!
//! ```text
//! fleet.json                          who is in the fleet (robots, operators, trainer), the router's names
//! router-tls.json5                    the router: TLS only, mTLS, the password dictionary, the ACL
//! agent-<id>.json5, <name>.json5      each client: robots, operators, the trainer
//! certs/ca.pem, certs/ca.key          the fleet CA (keep ca.key off the robots)
//! certs/<subject>.pem, .key           each node's certificate and key (router, agent-<id>, operators, trainer)
//! credentials/router.txt              one `user:password` line per client (the router's dictionary)
//! credentials/<subject>.txt           each client's own line
//! ```
//!
//! Runs are idempotent: a key, certificate or password that exists is kept (and checked: a certificate must name its
//! subject, match its key and come from the fleet CA), a missing one is made. The configs are generated files,
//! written again from `fleet.json` when their content changes. Keys and password files are 0600, `certs/` and
//! `credentials/` 0700. Everything is read and checked before the first file is written.

mod files;
mod manifest;
mod names;
mod pki;
mod zenoh_config;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use agent::protocol::KeyError;
use rcgen::KeyPair;

use crate::exit_code::Exit;

pub use manifest::{Manifest, DEFAULT_CERT_DAYS, FILE as MANIFEST_FILE, MAX_CERT_DAYS, PORT};
pub use names::{check_host, check_member, check_robot, robot_subject, Role};
pub use pki::CA_NAME;
pub use zenoh_config::ROUTER_CONFIG;

/// Why a fleet could not be made or extended. Nothing is written when the inputs or the existing files are wrong.
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    #[error("robot id {id:?}: {source}")]
    RobotId {
        id: String,
        #[source]
        source: KeyError,
    },
    #[error("{role} name {name:?}: {why}")]
    Name {
        role: Role,
        name: String,
        why: String,
    },
    #[error(
        "{0} is in the fleet twice (every robot, operator and the trainer is a subject of its own)"
    )]
    Duplicate(String),
    #[error("router host {host:?}: {why}")]
    RouterHost { host: String, why: String },
    #[error("nothing to add: name robot ids, or operators with --operators")]
    NothingToAdd,
    #[error(
        "{}: not empty and not a fleet (no fleet.json); `console fleet init` makes a fleet in an empty or new folder",
        .0.display()
    )]
    NotAFleet(PathBuf),
    #[error("{}: no fleet here (no fleet.json); make one with `console fleet init --dir {}`", .0.display(), .0.display())]
    NoFleet(PathBuf),
    #[error("{0}")]
    Conflict(String),
    #[error("{}: {why}", path.display())]
    Inconsistent { path: PathBuf, why: String },
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("certificate for {subject}: {source}")]
    Certificate {
        subject: String,
        #[source]
        source: rcgen::Error,
    },
    #[error("no random bytes from the operating system: {0}")]
    Random(String),
    #[error("clock: {0}")]
    Clock(String),
}

impl FleetError {
    /// The console's exit code: bad names and requests are usage errors (2), existing files that do not fit
    /// together are bad data (5), the machine failing is internal (1).
    pub fn exit(&self) -> Exit {
        match self {
            FleetError::RobotId { .. }
            | FleetError::Name { .. }
            | FleetError::Duplicate(_)
            | FleetError::RouterHost { .. }
            | FleetError::NothingToAdd
            | FleetError::NotAFleet(_)
            | FleetError::NoFleet(_)
            | FleetError::Conflict(_) => Exit::Usage,
            FleetError::Inconsistent { .. } => Exit::BadData,
            FleetError::Io { .. }
            | FleetError::Certificate { .. }
            | FleetError::Random(_)
            | FleetError::Clock(_) => Exit::Internal,
        }
    }
}

/// Fills `buf` from the operating system's generator.
fn random(buf: &mut [u8]) -> Result<(), FleetError> {
    getrandom::fill(buf).map_err(|e| FleetError::Random(e.to_string()))
}

/// `console fleet init`: a new fleet, or more members and settings for an existing one.
#[derive(Clone, Debug, Default)]
pub struct InitOptions {
    pub dir: PathBuf,
    /// Robot ids to have in the fleet (added to those it has).
    pub robots: Vec<String>,
    /// Operators to have (added to those it has); `None`: a new fleet gets one, `operator`.
    pub operators: Option<Vec<String>>,
    /// The trainer's name; `None`: `trainer`, or the fleet's own. A fleet has one trainer: another name is refused.
    pub trainer: Option<String>,
    /// The names the router is reached by (its certificate's names; clients dial the first). Empty: `localhost`,
    /// `127.0.0.1`, or the fleet's own. Other names than those of a kept router certificate are refused.
    pub router_hosts: Vec<String>,
    /// Validity of the certificates made from now on; `None`: 365 days, or the fleet's own.
    pub cert_days: Option<u32>,
}

/// `console fleet add`: more robots (and operators) for an existing fleet.
#[derive(Clone, Debug, Default)]
pub struct AddOptions {
    pub dir: PathBuf,
    pub robots: Vec<String>,
    pub operators: Vec<String>,
}

/// What a run did to a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Change {
    Created,
    Updated,
    Kept,
}

impl fmt::Display for Change {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Change::Created => "created",
            Change::Updated => "updated",
            Change::Kept => "kept",
        })
    }
}

/// What a run did: every file of the fleet (relative to its folder) and how, and notes worth reading (certificates
/// close to expiry, permissions tightened, unknown users in the router's dictionary).
#[derive(Debug, Default)]
pub struct Report {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub files: Vec<(String, Change)>,
    pub notes: Vec<String>,
}

impl Report {
    /// The files a run left as `change`.
    pub fn with(&self, change: Change) -> impl Iterator<Item = &str> {
        self.files
            .iter()
            .filter(move |(_, c)| *c == change)
            .map(|(f, _)| f.as_str())
    }

    fn push(&mut self, file: &str, change: Change) {
        self.files.push((file.to_string(), change));
    }
}

/// Makes the fleet in `o.dir`, or completes and extends the one there (see the module docs).
pub fn init(o: &InitOptions) -> Result<Report, FleetError> {
    for id in &o.robots {
        check_robot(id)?;
    }
    for name in o.operators.iter().flatten() {
        check_member(Role::Operator, name)?;
    }
    if let Some(t) = &o.trainer {
        check_member(Role::Trainer, t)?;
    }
    for h in &o.router_hosts {
        check_host(h)?;
    }
    let mut m = match Manifest::load(&o.dir)? {
        Some(m) => {
            if let Some(t) = o.trainer.as_ref().filter(|t| **t != m.trainer) {
                return Err(FleetError::Conflict(format!(
                    "the fleet in {} has the trainer {:?}; a fleet has one trainer, so {t:?} is not taken",
                    o.dir.display(),
                    m.trainer
                )));
            }
            m
        }
        None => {
            refuse_foreign(&o.dir)?;
            let mut m = Manifest::new();
            if o.operators.is_none() {
                m.operators = vec!["operator".into()];
            }
            if let Some(t) = &o.trainer {
                m.trainer.clone_from(t);
            }
            m
        }
    };
    manifest::extend(&mut m.robots, &o.robots);
    manifest::extend(&mut m.operators, o.operators.as_deref().unwrap_or(&[]));
    if !o.router_hosts.is_empty() {
        m.router_hosts.clear();
        manifest::extend(&mut m.router_hosts, &o.router_hosts);
    }
    if let Some(days) = o.cert_days {
        m.cert_days = days;
    }
    m.check()?;
    provision(&o.dir, m)
}

/// Adds robots and operators to the fleet in `o.dir` (already there: kept as they are).
pub fn add(o: &AddOptions) -> Result<Report, FleetError> {
    if o.robots.is_empty() && o.operators.is_empty() {
        return Err(FleetError::NothingToAdd);
    }
    for id in &o.robots {
        check_robot(id)?;
    }
    for name in &o.operators {
        check_member(Role::Operator, name)?;
    }
    let mut m = Manifest::load(&o.dir)?.ok_or_else(|| FleetError::NoFleet(o.dir.clone()))?;
    manifest::extend(&mut m.robots, &o.robots);
    manifest::extend(&mut m.operators, &o.operators);
    m.check()?;
    provision(&o.dir, m)
}

/// A folder without `fleet.json` becomes a fleet only when it is new or empty: the router's config is rewritten on
/// every run, and keys do not belong among unrelated files.
fn refuse_foreign(dir: &Path) -> Result<(), FleetError> {
    match std::fs::read_dir(dir) {
        Ok(mut entries) => {
            if entries.next().is_some() {
                return Err(FleetError::NotAFleet(dir.to_path_buf()));
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(FleetError::Io {
            action: "read the folder",
            path: dir.to_path_buf(),
            source,
        }),
    }
}

/// A key and certificate pair as found, and what is to be written.
struct Pair {
    stem: String,
    key: KeyPair,
    /// The key is new: to be written.
    new_key: bool,
    /// The certificate to write, when there is none.
    new_cert: Option<String>,
}

/// A member's password and where it is missing.
struct Password {
    subject: String,
    password: String,
    new_client_file: bool,
}

/// The router's dictionary: its lines as they are, and the users they name.
struct Dictionary {
    text: String,
    users: BTreeMap<String, String>,
}

fn parse_dictionary(bytes: &[u8], path: &Path) -> Result<Dictionary, FleetError> {
    let bad = |why: String| FleetError::Inconsistent {
        path: path.to_path_buf(),
        why,
    };
    let text = String::from_utf8(bytes.to_vec()).map_err(|_| bad("not text".into()))?;
    let mut users = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let (user, pw) = line
            .split_once(':')
            .map(|(u, p)| (u.trim(), p.trim()))
            .filter(|(u, p)| !u.is_empty() && !p.is_empty())
            .ok_or_else(|| bad(format!("line {} is not `user:password`", n + 1)))?;
        if users.insert(user.to_string(), pw.to_string()).is_some() {
            return Err(bad(format!("{user} has two lines")));
        }
    }
    Ok(Dictionary { text, users })
}

/// A client's credentials file: exactly `subject:password`.
fn parse_client_line(bytes: &[u8], path: &Path, subject: &str) -> Result<String, FleetError> {
    let d = parse_dictionary(bytes, path)?;
    match d.users.get(subject) {
        Some(pw) if d.users.len() == 1 => Ok(pw.clone()),
        _ => Err(FleetError::Inconsistent {
            path: path.to_path_buf(),
            why: format!("a client's credentials file holds the one line `{subject}:<password>`"),
        }),
    }
}

fn new_password() -> Result<String, FleetError> {
    let mut b = [0u8; 16];
    random(&mut b)?;
    Ok(hex::encode(b))
}

fn renew_hint(cert: &str) -> String {
    format!("remove {cert} (the key may stay) and run again to issue a new certificate")
}

/// Reads and checks everything, then writes what is missing or changed.
fn provision(dir: &Path, m: Manifest) -> Result<Report, FleetError> {
    use zenoh_config::{cert_file, client_config_file, credentials_file, key_file, CA, ROUTER};
    let at = |rel: &str| dir.join(rel);
    let mut report = Report {
        dir: dir.to_path_buf(),
        ..Report::default()
    };

    // --- The CA: kept, completed from its key, or new.
    let (ca_cert_rel, ca_key_rel) = (cert_file(CA), key_file(CA));
    let ca_key_bytes = files::read(&at(&ca_key_rel))?;
    let ca_cert_bytes = files::read(&at(&ca_cert_rel))?;
    let members = m.members();
    let mut stems: Vec<(String, Option<Vec<String>>)> =
        vec![(ROUTER.to_string(), Some(m.router_hosts.clone()))];
    stems.extend(members.iter().map(|(_, s)| (s.clone(), None)));
    let (ca_key, new_ca_key) = match &ca_key_bytes {
        Some(b) => (pki::load_key(b, &at(&ca_key_rel))?, false),
        None => {
            if ca_cert_bytes.is_some() {
                return Err(FleetError::Inconsistent {
                    path: at(&ca_cert_rel),
                    why: format!("its key {ca_key_rel} is missing: no certificate can be signed"),
                });
            }
            for (stem, _) in &stems {
                if files::exists(&at(&cert_file(stem)))? {
                    return Err(FleetError::Inconsistent {
                        path: at(&cert_file(stem)),
                        why: format!("the CA that signed it ({ca_cert_rel}, {ca_key_rel}) is gone"),
                    });
                }
            }
            (pki::new_key(CA_NAME)?, true)
        }
    };
    let (ca_pem, new_ca_cert) = match ca_cert_bytes {
        Some(b) => (b, false),
        None => (pki::ca_cert(&ca_key)?.into_bytes(), true),
    };
    let ca_key_pem = ca_key.serialize_pem();
    let ca = pki::load_ca(&ca_pem, ca_key, &at(&ca_cert_rel))?;

    // --- Each node's key and certificate.
    let mut pairs = Vec::new();
    for (stem, sans) in &stems {
        let (cert_rel, key_rel) = (cert_file(stem), key_file(stem));
        let key_bytes = files::read(&at(&key_rel))?;
        let cert_bytes = files::read(&at(&cert_rel))?;
        let (key, new_key) = match &key_bytes {
            Some(b) => (pki::load_key(b, &at(&key_rel))?, false),
            None if cert_bytes.is_some() => {
                let why = format!(
                    "its key {key_rel} is missing; remove the certificate to have a new pair made"
                );
                return Err(FleetError::Inconsistent {
                    path: at(&cert_rel),
                    why,
                });
            }
            None => (pki::new_key(stem)?, true),
        };
        let new_cert = match &cert_bytes {
            Some(b) => {
                let kept =
                    pki::check_node_cert(&ca, b, &key, stem, sans.as_deref()).map_err(|why| {
                        FleetError::Inconsistent {
                            path: at(&cert_rel),
                            why: format!("{why}; {}", renew_hint(&cert_rel)),
                        }
                    })?;
                if kept.days_left < pki::RENEW_NOTE_DAYS {
                    let when = if kept.days_left < 0 {
                        "expired"
                    } else {
                        "expires"
                    };
                    report.notes.push(format!(
                        "{cert_rel} {when} {} ({} days): {}",
                        kept.not_after,
                        kept.days_left,
                        renew_hint(&cert_rel)
                    ));
                }
                None
            }
            None => Some(pki::node_cert(
                &ca,
                &key,
                stem,
                sans.as_deref().unwrap_or(std::slice::from_ref(stem)),
                sans.is_some(),
                m.cert_days,
            )?),
        };
        pairs.push(Pair {
            stem: stem.clone(),
            key,
            new_key,
            new_cert,
        });
    }

    // --- Passwords: each client's file and the router's dictionary agree, or one is made from the other.
    let dict_rel = credentials_file(ROUTER);
    let mut dict = match files::read(&at(&dict_rel))? {
        Some(b) => parse_dictionary(&b, &at(&dict_rel))?,
        None => Dictionary {
            text: String::new(),
            users: BTreeMap::new(),
        },
    };
    let mut passwords = Vec::new();
    for (_, subject) in &members {
        let rel = credentials_file(subject);
        let own = files::read(&at(&rel))?
            .map(|b| parse_client_line(&b, &at(&rel), subject))
            .transpose()?;
        let password = match (own.as_ref(), dict.users.get(subject)) {
            (Some(a), Some(b)) if a != b => {
                return Err(FleetError::Inconsistent {
                    path: at(&rel),
                    why: format!("its password for {subject} is not the one in {dict_rel}"),
                })
            }
            (Some(p), _) | (None, Some(p)) => p.clone(),
            (None, None) => new_password()?,
        };
        passwords.push(Password {
            subject: subject.clone(),
            password,
            new_client_file: own.is_none(),
        });
    }
    let strangers: Vec<&str> = dict
        .users
        .keys()
        .filter(|u| !members.iter().any(|(_, s)| s == *u))
        .map(String::as_str)
        .collect();
    if !strangers.is_empty() {
        report.notes.push(format!(
            "{dict_rel} also lets {} log in (not in fleet.json: the ACL allows them nothing)",
            strangers.join(", ")
        ));
    }

    // --- Everything checked: write.
    files::make_dir(dir, 0o755)?;
    files::make_dir(&at("certs"), files::PRIVATE_DIR)?;
    files::make_dir(&at("credentials"), files::PRIVATE_DIR)?;
    let manifest_change = replace(&at(manifest::FILE), m.to_text().as_bytes(), files::PUBLIC)?;
    report.push(manifest::FILE, manifest_change);
    secret(
        &mut report,
        dir,
        &ca_key_rel,
        new_ca_key.then_some(ca_key_pem.as_bytes()),
    )?;
    public(
        &mut report,
        dir,
        &ca_cert_rel,
        new_ca_cert.then_some(ca_pem.as_slice()),
    )?;
    for p in &pairs {
        let pem = p.key.serialize_pem();
        secret(
            &mut report,
            dir,
            &key_file(&p.stem),
            p.new_key.then_some(pem.as_bytes()),
        )?;
        public(
            &mut report,
            dir,
            &cert_file(&p.stem),
            p.new_cert.as_deref().map(str::as_bytes),
        )?;
    }
    for p in &passwords {
        let line = format!("{}:{}\n", p.subject, p.password);
        let rel = credentials_file(&p.subject);
        secret(
            &mut report,
            dir,
            &rel,
            p.new_client_file.then_some(line.as_bytes()),
        )?;
        if !dict.users.contains_key(&p.subject) {
            if !dict.text.is_empty() && !dict.text.ends_with('\n') {
                dict.text.push('\n');
            }
            dict.text.push_str(&line);
            dict.users.insert(p.subject.clone(), p.password.clone());
        }
    }
    let dict_change = replace(&at(&dict_rel), dict.text.as_bytes(), files::SECRET)?;
    if dict_change == Change::Kept && files::tighten(&at(&dict_rel))? {
        report
            .notes
            .push(format!("{dict_rel}: made private (0600)"));
    }
    report.push(&dict_rel, dict_change);
    let router = zenoh_config::router_config(&m);
    let change = replace(&at(ROUTER_CONFIG), router.as_bytes(), files::PUBLIC)?;
    report.push(ROUTER_CONFIG, change);
    for (role, subject) in &members {
        let rel = client_config_file(subject);
        let text = zenoh_config::client_config(&m, *role, subject);
        let change = replace(&at(&rel), text.as_bytes(), files::PUBLIC)?;
        report.push(&rel, change);
    }
    report.manifest = m;
    Ok(report)
}

fn replace(path: &Path, bytes: &[u8], mode: u32) -> Result<Change, FleetError> {
    let existed = files::exists(path)?;
    Ok(match (files::replace(path, bytes, mode)?, existed) {
        (false, _) => Change::Kept,
        (true, true) => Change::Updated,
        (true, false) => Change::Created,
    })
}

/// A key or password file: created from `new`, or kept (and made private if it was not).
fn secret(
    report: &mut Report,
    dir: &Path,
    rel: &str,
    new: Option<&[u8]>,
) -> Result<(), FleetError> {
    let path = dir.join(rel);
    match new {
        Some(bytes) => {
            files::create_new(&path, bytes, files::SECRET)?;
            report.push(rel, Change::Created);
        }
        None => {
            if files::tighten(&path)? {
                report.notes.push(format!("{rel}: made private (0600)"));
            }
            report.push(rel, Change::Kept);
        }
    }
    Ok(())
}

/// A certificate: created from `new`, or kept.
fn public(
    report: &mut Report,
    dir: &Path,
    rel: &str,
    new: Option<&[u8]>,
) -> Result<(), FleetError> {
    match new {
        Some(bytes) => {
            files::create_new(&dir.join(rel), bytes, files::PUBLIC)?;
            report.push(rel, Change::Created);
        }
        None => report.push(rel, Change::Kept),
    }
    Ok(())
}
