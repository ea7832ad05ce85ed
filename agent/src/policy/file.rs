//! A policy file in memory: which robot it is for, its controller and where it came from; load and save.

use std::io::Read;
use std::path::Path;

use super::controller::Controller;
use super::error::PolicyError;
use super::format::{self, MAX_FILE_BYTES};
use super::meta::TrainingMeta;

/// What the robot loading a policy requires of it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RobotSpec {
    pub name: String,
    pub obs_dim: usize,
    pub act_dim: usize,
}

/// A validated policy: robot description, controller and training metadata.
#[derive(Clone, Debug)]
pub struct PolicyFile {
    robot: String,
    joint_names: Vec<String>,
    action_scale: f32,
    controller: Controller,
    training: TrainingMeta,
}

impl PolicyFile {
    /// `joint_names` must have one unique, non-empty name per action; `action_scale` must be finite and > 0.
    pub fn new(
        robot: impl Into<String>,
        joint_names: Vec<String>,
        action_scale: f32,
        controller: Controller,
        training: TrainingMeta,
    ) -> Result<PolicyFile, PolicyError> {
        let robot = robot.into();
        let invalid = |reason: String| Err(PolicyError::InvalidRobot { reason });
        if robot.is_empty() {
            return invalid("robot name is empty".into());
        }
        if joint_names.len() != controller.act_dim() {
            return invalid(format!(
                "need one joint name per action ({}), found {} names",
                controller.act_dim(),
                joint_names.len()
            ));
        }
        for (i, name) in joint_names.iter().enumerate() {
            if name.is_empty() {
                return invalid(format!("joint name {i} is empty"));
            }
            if joint_names[..i].contains(name) {
                return invalid(format!("joint name {name:?} appears twice"));
            }
        }
        if !(action_scale.is_finite() && action_scale > 0.0) {
            return invalid(format!(
                "action_scale must be finite and > 0, found {action_scale}"
            ));
        }
        Ok(PolicyFile {
            robot,
            joint_names,
            action_scale,
            controller,
            training,
        })
    }

    /// Decodes and validates a policy file for the robot `expect` describes.
    pub fn from_bytes(bytes: &[u8], expect: &RobotSpec) -> Result<PolicyFile, PolicyError> {
        format::decode(bytes, expect)
    }

    /// Encodes in the current format version; fails only if the result would exceed the loader's size limits.
    pub fn to_bytes(&self) -> Result<Vec<u8>, PolicyError> {
        format::encode(self)
    }

    /// Reads and validates `path`; files over the size limit are refused before their contents are read.
    pub fn load(path: impl AsRef<Path>, expect: &RobotSpec) -> Result<PolicyFile, PolicyError> {
        let path = path.as_ref();
        let io = |source| PolicyError::Io {
            action: "read",
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        if size > MAX_FILE_BYTES {
            return Err(PolicyError::FileTooLarge {
                limit: MAX_FILE_BYTES,
                found: size,
            });
        }
        // take() guards against a file that grows after the size check.
        let mut bytes = Vec::with_capacity(size as usize);
        file.take(MAX_FILE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        PolicyFile::from_bytes(&bytes, expect)
    }

    /// Writes atomically ([`crate::atomic_file`]), so a reader never sees half a file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), PolicyError> {
        let bytes = self.to_bytes()?;
        crate::atomic_file::write(path.as_ref(), &bytes).map_err(|e| PolicyError::Io {
            action: e.action,
            path: e.path,
            source: e.source,
        })
    }

    pub fn robot(&self) -> &str {
        &self.robot
    }

    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// q_des = q + action_scale · a.
    pub fn action_scale(&self) -> f32 {
        self.action_scale
    }

    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    pub fn training(&self) -> &TrainingMeta {
        &self.training
    }

    /// The spec this policy satisfies.
    pub fn spec(&self) -> RobotSpec {
        RobotSpec {
            name: self.robot.clone(),
            obs_dim: self.controller.obs_dim(),
            act_dim: self.controller.act_dim(),
        }
    }

    pub fn into_controller(self) -> Controller {
        self.controller
    }
}
