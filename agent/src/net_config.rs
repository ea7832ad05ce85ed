//! How an agent or a client joins the Zenoh network: an optional Zenoh json5 config file, overridden by explicit
//! listen/connect endpoints. Without a file: peer mode, multicast scouting off, listening on loopback only, so that
//! nothing is found by accident and tests are hermetic.
//!
//! Two conveniences for the secured configs in `zenoh/` (TLS files and credentials are per machine, the configs are
//! not):
//! - In the file-path keys ([`PATH_KEYS`]: TLS certificates and keys, the user/password dictionary) `${VAR}` expands
//!   from the environment, and a relative path is taken from the config file's directory.
//! - A client (mode `client`) with a `transport.auth.usrpwd.dictionary_file` and no user or password takes both from
//!   that file, which holds exactly one line in zenoh's own `user:password` format: no password sits in a config
//!   file. The dictionary is then dropped from the client's config (only a listener checks one).

use std::path::{Path, PathBuf};

/// Why a Zenoh config could not be built or a session opened.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    #[error("zenoh config {path}: {message}")]
    ConfigFile { path: PathBuf, message: String },
    #[error("zenoh config key {key}: {message}")]
    ConfigKey { key: String, message: String },
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("credentials {path}: {message}")]
    Credentials { path: PathBuf, message: String },
}

/// The config keys that hold file paths (see the module docs).
pub const PATH_KEYS: &[&str] = &[
    "transport/link/tls/root_ca_certificate",
    "transport/link/tls/listen_private_key",
    "transport/link/tls/listen_certificate",
    "transport/link/tls/connect_private_key",
    "transport/link/tls/connect_certificate",
    "transport/auth/usrpwd/dictionary_file",
];

const USER: &str = "transport/auth/usrpwd/user";
const PASSWORD: &str = "transport/auth/usrpwd/password";
const DICTIONARY: &str = "transport/auth/usrpwd/dictionary_file";

/// Network settings shared by the agent binary, the client library and tests.
#[derive(Clone, Debug, Default)]
pub struct NetConfig {
    /// A Zenoh json5 config file (mode, endpoints, TLS, auth, ACL); the fields below override it where set.
    pub file: Option<PathBuf>,
    /// `peer`, `client` or `router`; default `peer`.
    pub mode: Option<String>,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`. Without a file and without endpoints: `tcp/127.0.0.1:0`
    /// (none in client mode).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
}

impl NetConfig {
    /// Loopback peer listening on `listen` and connecting to `connect`.
    pub fn loopback(listen: &[&str], connect: &[&str]) -> NetConfig {
        NetConfig {
            listen: listen.iter().map(|s| s.to_string()).collect(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
            ..NetConfig::default()
        }
    }

    /// The Zenoh config these settings describe.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, NetError> {
        let mut c = match &self.file {
            Some(path) => {
                let mut c = zenoh::Config::from_file(path).map_err(|e| NetError::ConfigFile {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
                resolve_paths(&mut c, path.parent().unwrap_or(Path::new(".")))?;
                read_password(&mut c)?;
                c
            }
            None => {
                let mut c = zenoh::Config::default();
                set(&mut c, "scouting/multicast/enabled", "false")?;
                set(&mut c, "mode", "\"peer\"")?;
                // A client only connects; everything else listens somewhere so that others can reach it.
                if self.listen.is_empty() && self.mode.as_deref() != Some("client") {
                    set(&mut c, "listen/endpoints", "[\"tcp/127.0.0.1:0\"]")?;
                }
                c
            }
        };
        if let Some(mode) = &self.mode {
            let quoted = serde_json::Value::String(mode.clone()).to_string();
            set(&mut c, "mode", &quoted)?;
        }
        if !self.listen.is_empty() {
            set(&mut c, "listen/endpoints", &json(&self.listen))?;
        }
        if !self.connect.is_empty() {
            set(&mut c, "connect/endpoints", &json(&self.connect))?;
        }
        Ok(c)
    }

    /// Opens a Zenoh session with these settings.
    pub async fn open(&self) -> Result<zenoh::Session, NetError> {
        let config = self.zenoh_config()?;
        zenoh::open(config)
            .await
            .map_err(|e| NetError::Zenoh(e.to_string()))
    }
}

/// The endpoint the agent listens on, and clients connect to, when neither a config file nor an endpoint is given.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// The network flags every binary takes (`--zenoh-config`, `--connect`, `--listen`), flattened into its clap
/// command. Global, so that they may stand before or after a subcommand.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct NetArgs {
    /// Zenoh json5 config (mode, endpoints, TLS, credentials, ACL); --listen and --connect, when given, override its
    /// endpoints.
    #[arg(long, global = true, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Endpoint to connect to (repeatable), e.g. tls/10.0.0.1:7447. A client without it and without
    /// --zenoh-config connects to the agent's default, tcp/127.0.0.1:7447.
    #[arg(long, global = true, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoint to listen on (repeatable). The agent without it and without --zenoh-config listens on
    /// tcp/127.0.0.1:7447.
    #[arg(long, global = true, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
}

impl NetArgs {
    /// A client's settings (console, trainer push): without a config file and without `--connect`, connect to
    /// [`DEFAULT_ENDPOINT`]; a config file's own endpoints stand unless a flag is given.
    pub fn client(&self) -> NetConfig {
        NetConfig {
            file: self.zenoh_config.clone(),
            mode: None,
            listen: self.listen.clone(),
            connect: self.defaulted(&self.connect),
        }
    }

    /// A server's settings (the agent): without a config file and without `--listen`, listen on
    /// [`DEFAULT_ENDPOINT`].
    pub fn server(&self) -> NetConfig {
        NetConfig {
            file: self.zenoh_config.clone(),
            mode: None,
            listen: self.defaulted(&self.listen),
            connect: self.connect.clone(),
        }
    }

    fn defaulted(&self, endpoints: &[String]) -> Vec<String> {
        if endpoints.is_empty() && self.zenoh_config.is_none() {
            vec![DEFAULT_ENDPOINT.to_string()]
        } else {
            endpoints.to_vec()
        }
    }
}

/// A string-valued key, `None` when unset (null).
fn get_str(c: &zenoh::Config, key: &str) -> Result<Option<String>, NetError> {
    let text = c.get_json(key).map_err(|e| NetError::ConfigKey {
        key: key.to_string(),
        message: e.to_string(),
    })?;
    match serde_json::from_str::<serde_json::Value>(&text) {
        Ok(serde_json::Value::String(s)) => Ok(Some(s)),
        Ok(serde_json::Value::Null) => Ok(None),
        _ => Err(NetError::ConfigKey {
            key: key.to_string(),
            message: format!("expected a string, found {text}"),
        }),
    }
}

/// `${VAR}` from the environment; an unset variable is an error naming it.
fn expand_env(value: &str, key: &str) -> Result<String, NetError> {
    let mut out = String::new();
    let mut rest = value;
    while let Some(start) = rest.find("${") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let Some(end) = after.find('}') else {
            return Err(NetError::ConfigKey {
                key: key.to_string(),
                message: format!("unclosed ${{ in {value:?}"),
            });
        };
        let name = &after[..end];
        let v = std::env::var(name).map_err(|_| NetError::ConfigKey {
            key: key.to_string(),
            message: format!("environment variable {name} (used in {value:?}) is not set"),
        })?;
        out.push_str(&v);
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

fn resolve_paths(c: &mut zenoh::Config, base: &Path) -> Result<(), NetError> {
    for key in PATH_KEYS {
        let Some(value) = get_str(c, key)? else {
            continue;
        };
        let expanded = PathBuf::from(expand_env(&value, key)?);
        let path = if expanded.is_relative() {
            base.join(expanded)
        } else {
            expanded
        };
        let quoted = serde_json::Value::String(path.to_string_lossy().into_owned()).to_string();
        set(c, key, &quoted)?;
    }
    Ok(())
}

/// A client with a `dictionary_file` and no user/password takes both from it: exactly one `user:password` line.
fn read_password(c: &mut zenoh::Config) -> Result<(), NetError> {
    let client = get_str(c, "mode")?.as_deref() == Some("client");
    let (true, None, None, Some(dict)) = (
        client,
        get_str(c, USER)?,
        get_str(c, PASSWORD)?,
        get_str(c, DICTIONARY)?,
    ) else {
        return Ok(());
    };
    let path = PathBuf::from(dict);
    let cred_err = |message: String| NetError::Credentials {
        path: path.clone(),
        message,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| cred_err(e.to_string()))?;
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    let [line] = lines.as_slice() else {
        return Err(cred_err(format!(
            "a client's credentials file holds exactly one `user:password` line, found {}",
            lines.len()
        )));
    };
    let (user, password) = line
        .split_once(':')
        .map(|(u, p)| (u.trim(), p.trim()))
        .filter(|(u, p)| !u.is_empty() && !p.is_empty())
        .ok_or_else(|| cred_err("expected `user:password`".into()))?;
    // One insertion: zenoh refuses a user without a password at every step.
    let usrpwd = serde_json::json!({"user": user, "password": password, "dictionary_file": null});
    set(c, "transport/auth/usrpwd", &usrpwd.to_string())
}

fn json(items: &[String]) -> String {
    serde_json::to_string(items).unwrap_or_else(|_| "[]".into())
}

fn set(c: &mut zenoh::Config, key: &str, value: &str) -> Result<(), NetError> {
    c.insert_json5(key, value).map_err(|e| NetError::ConfigKey {
        key: key.to_string(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn net_args(args: &[&str]) -> NetArgs {
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            net: NetArgs,
        }
        <Cli as clap::Parser>::try_parse_from(std::iter::once("bin").chain(args.iter().copied()))
            .map(|c| c.net)
            .unwrap_or_else(|e| panic!("{args:?}: {e}"))
    }

    #[test]
    fn the_default_endpoint_stands_in_only_without_a_file_or_a_flag() {
        let plain = net_args(&[]);
        assert_eq!(plain.server().listen, [DEFAULT_ENDPOINT]);
        assert!(plain.server().connect.is_empty());
        assert_eq!(plain.client().connect, [DEFAULT_ENDPOINT]);
        assert!(plain.client().listen.is_empty());

        // A config file's own endpoints stand.
        let file = net_args(&["--zenoh-config", "zenoh/agent.json5"]);
        assert!(file.server().listen.is_empty() && file.client().connect.is_empty());
        assert_eq!(
            file.server().file.as_deref(),
            Some(Path::new("zenoh/agent.json5"))
        );

        // Flags, given, are used as given and in order.
        let both = net_args(&[
            "--listen",
            "tcp/0.0.0.0:7447",
            "--connect",
            "tls/10.0.0.1:7447",
            "--connect",
            "tls/10.0.0.2:7447",
        ]);
        assert_eq!(both.server().listen, ["tcp/0.0.0.0:7447"]);
        assert_eq!(
            both.client().connect,
            ["tls/10.0.0.1:7447", "tls/10.0.0.2:7447"]
        );
        assert!(NetArgs::default().client().file.is_none());
    }

    #[test]
    fn bad_endpoints_and_missing_files_are_reported() {
        let missing = NetConfig {
            file: Some("/nonexistent/zenoh.json5".into()),
            ..NetConfig::default()
        };
        assert!(matches!(
            missing.zenoh_config(),
            Err(NetError::ConfigFile { .. })
        ));
        let bad_mode = NetConfig {
            mode: Some("satellite".into()),
            ..NetConfig::default()
        };
        assert!(bad_mode.zenoh_config().is_err());
        assert!(NetConfig::loopback(&["tcp/127.0.0.1:7447"], &[])
            .zenoh_config()
            .is_ok());
        let shipped = NetConfig {
            file: Some(concat!(env!("CARGO_MANIFEST_DIR"), "/zenoh/agent-peer.json5").into()),
            connect: vec!["tcp/127.0.0.1:7448".into()],
            ..NetConfig::default()
        };
        let c = shipped.zenoh_config().expect("the shipped config loads");
        assert!(c.to_string().contains("7448"), "override applied");
    }
}
