//! The errors the `sim` crate reports: everything that comes from outside (robot files, configs) is checked here.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("invalid robot TOML {path}: {message}")]
    Toml { path: PathBuf, message: String },
    #[error("invalid URDF {path}: {source}")]
    Urdf {
        path: PathBuf,
        source: crate::urdf::UrdfError,
    },
    #[error("robot description {name}: {message}")]
    Robot { name: String, message: String },
    #[error("invalid sim configuration: {0}")]
    Config(#[from] InvalidConfig),
}

/// A configuration value outside its range: the message names the field and the value it got.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidConfig(pub String);

pub type Result<T> = std::result::Result<T, SimError>;
