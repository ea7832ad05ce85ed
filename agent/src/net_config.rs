//! How an agent or a client joins the Zenoh network: an optional Zenoh json5 config file, overridden by explicit
//! listen/connect endpoints. Without a file: peer mode, multicast scouting off, listening on loopback only, so that
//! nothing is found by accident and tests are hermetic.

use std::path::PathBuf;

/// Why a Zenoh config could not be built or a session opened.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    #[error("zenoh config {path}: {message}")]
    ConfigFile { path: PathBuf, message: String },
    #[error("zenoh config key {key}: {message}")]
    ConfigKey { key: String, message: String },
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// Network settings shared by the agent binary, the client library and tests.
#[derive(Clone, Debug, Default)]
pub struct NetConfig {
    /// A Zenoh json5 config file (mode, endpoints, TLS, auth, ACL); the fields below override it where set.
    pub file: Option<PathBuf>,
    /// `peer`, `client` or `router`; default `peer`.
    pub mode: Option<String>,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`. Without a file and without endpoints: `tcp/127.0.0.1:0`.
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
            Some(path) => zenoh::Config::from_file(path).map_err(|e| NetError::ConfigFile {
                path: path.clone(),
                message: e.to_string(),
            })?,
            None => {
                let mut c = zenoh::Config::default();
                set(&mut c, "scouting/multicast/enabled", "false")?;
                set(&mut c, "mode", "\"peer\"")?;
                if self.listen.is_empty() {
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
