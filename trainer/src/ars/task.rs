//! A training task: the target posture, the reward weights and the initial-state mix, read from a TOML file
//! (`trainer/tasks/*.toml` ship the paper's `standup` and `selfright`).

use crate::ars::reward::{RewardSpec, Weights};
use serde::{Deserialize, Serialize};
use sim::{InitConfig, Robot};
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Posture {
    Standing,
    Sitting,
}

/// The scripted reference a preset's warm start imitates for this task.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reference {
    /// Straight to q_task, the legs leaning by the preset's balance gains (`scripted::balance_tracker`).
    #[default]
    Tracker,
    /// Roll over the low side, then sit (`roll_over::RollOver`): the self-right skill's.
    RollOver,
    /// The selector's: which skill the tilt rule picks (`tilt_switch::TiltChoiceTeacher`).
    TiltSwitch,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    pub name: String,
    /// q_task of the joint-position term.
    pub posture: Posture,
    #[serde(default = "default_alpha")]
    pub kernel_alpha: f32,
    /// Height for the base-height term (m); the robot's success height when absent.
    #[serde(default)]
    pub h_des: Option<f32>,
    pub weights: Weights,
    /// Count the joint-position and base-height terms only once upright (SingleNet's staged reward).
    #[serde(default)]
    pub upright_gate: bool,
    /// The initial-state mix; fields left out keep their defaults.
    #[serde(default)]
    pub init: InitConfig,
    #[serde(default)]
    pub reference: Reference,
    /// Under a warm start β never falls below this, during it or after it (the preset's `warm_start.beta_floor`
    /// where that is higher): for a task whose reward alone drifts away from what its reference does well.
    #[serde(default)]
    pub imitation_floor: f32,
}

fn default_alpha() -> f32 {
    2.0
}

#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error("cannot read task {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("invalid task {path}: {message}")]
    Invalid { path: String, message: String },
    #[error("unknown task {0:?}: built-in tasks are standup, selfright, ars, selector and singlenet, or give a path to a TOML file")]
    Unknown(String),
}

impl TaskConfig {
    /// A built-in task by name, or a TOML file by path.
    pub fn resolve(name_or_path: &str) -> Result<Self, TaskError> {
        match name_or_path {
            "standup" => Self::parse(include_str!("../../tasks/standup.toml"), "standup"),
            "selfright" => Self::parse(include_str!("../../tasks/selfright.toml"), "selfright"),
            "ars" => Self::parse(include_str!("../../tasks/ars.toml"), "ars"),
            "selector" => Self::parse(include_str!("../../tasks/selector.toml"), "selector"),
            "singlenet" => Self::parse(include_str!("../../tasks/singlenet.toml"), "singlenet"),
            p if Path::new(p).exists() => {
                let text = std::fs::read_to_string(p).map_err(|source| TaskError::Io {
                    path: p.to_string(),
                    source,
                })?;
                Self::parse(&text, p)
            }
            other => Err(TaskError::Unknown(other.to_string())),
        }
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, TaskError> {
        let invalid = |message: String| TaskError::Invalid {
            path: origin.to_string(),
            message,
        };
        let task: TaskConfig = toml::from_str(text).map_err(|e| invalid(e.to_string()))?;
        task.weights
            .validate()
            .map_err(|e| invalid(e.to_string()))?;
        task.init.validate().map_err(|e| invalid(e.0))?;
        if !(task.kernel_alpha.is_finite() && task.kernel_alpha > 0.0) {
            return Err(invalid(format!(
                "kernel_alpha must be > 0, got {}",
                task.kernel_alpha
            )));
        }
        if !(task.imitation_floor.is_finite() && task.imitation_floor >= 0.0) {
            return Err(invalid(format!(
                "imitation_floor must be a finite number >= 0, got {}",
                task.imitation_floor
            )));
        }
        if let Some(h) = task.h_des {
            if !(h.is_finite() && h > 0.0) {
                return Err(invalid(format!("h_des must be > 0 m, got {h}")));
            }
        }
        Ok(task)
    }

    /// The posture of the joint-position term on `robot`.
    pub fn q_task(&self, robot: &Robot) -> [f32; sim::NUM_JOINTS] {
        match self.posture {
            Posture::Standing => *robot.standing(),
            Posture::Sitting => *robot.sitting(),
        }
    }

    /// The reward on `robot` for a policy stepping every `dt` seconds.
    pub fn reward_spec(&self, robot: &Robot, dt: f32) -> RewardSpec {
        let mut spec = RewardSpec::new(
            self.weights.clone(),
            self.q_task(robot),
            self.kernel_alpha,
            self.h_des.unwrap_or(robot.success_height()),
            robot.actuators(),
            dt,
        );
        spec.upright_gate = self.upright_gate;
        spec
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_tasks_carry_the_paper_weights() {
        let s = TaskConfig::resolve("standup").unwrap();
        assert_eq!(
            s.weights.as_array(),
            [1.0, -5.0, 1.0, -1e-5, -0.025, -1.0, -1e-6, -1.0]
        );
        assert_eq!(s.posture, Posture::Standing);
        let r = TaskConfig::resolve("selfright").unwrap();
        assert_eq!(r.weights.base_height, 0.0);
        assert_eq!(r.weights.joint_position, 8.0);
        assert_eq!(r.posture, Posture::Sitting);
        assert_eq!(r.init.p_random_drop, 1.0);
        let ars = TaskConfig::resolve("ars").unwrap();
        assert_eq!(ars.weights, s.weights);
        assert!(ars.init.p_random_drop > 0.5);
        let sel = TaskConfig::resolve("selector").unwrap();
        assert_eq!(sel.weights.joint_position, 0.0);
        assert_eq!(sel.weights.orientation, -5.0);
        let single = TaskConfig::resolve("singlenet").unwrap();
        assert!(single.upright_gate && !ars.upright_gate);
        assert_eq!(single.weights, s.weights);
        assert_eq!(s.reference, Reference::Tracker);
        assert_eq!(
            r.reference,
            Reference::RollOver,
            "self-right imitates the roll-over"
        );
    }

    #[test]
    fn bad_tasks_are_refused_with_a_reason() {
        assert!(matches!(
            TaskConfig::resolve("walk"),
            Err(TaskError::Unknown(_))
        ));
        let text = include_str!("../../tasks/standup.toml")
            .replace("orientation = -5.0", "orientation = nan");
        let e = TaskConfig::parse(&text, "t").unwrap_err().to_string();
        assert!(e.contains("finite"), "{e}");
        let text = include_str!("../../tasks/standup.toml")
            .replace("posture = \"standing\"", "posture = \"lying\"");
        assert!(TaskConfig::parse(&text, "t").is_err());
        let text = include_str!("../../tasks/standup.toml")
            .replace("p_standing = 0.2", "p_standing = -1.0");
        assert!(TaskConfig::parse(&text, "t").is_err());
        let text = include_str!("../../tasks/selfright.toml")
            .replace("reference = \"roll-over\"", "reference = \"cartwheel\"");
        let e = TaskConfig::parse(&text, "t").unwrap_err().to_string();
        assert!(e.contains("cartwheel"), "{e}");
        for bad in ["-0.1", "nan"] {
            let text = format!(
                "imitation_floor = {bad}\n{}",
                include_str!("../../tasks/selfright.toml")
            );
            let e = TaskConfig::parse(&text, "t").unwrap_err().to_string();
            assert!(e.contains("imitation_floor"), "{e}");
        }
    }
}
