//! A second physics engine as judge: a policy file run in MuJoCo on the robot's own URDF, with the same PD law,
//! limits, observation, action mapping, starts and success rule as [`crate::ars::eval`] (`docs/mujoco.md`).
//!
//! The judge is a Python script (`trainer/judge/mujoco_judge.py`) built into the binary and fed to `python3` on its
//! standard input, so that it runs from any directory; it needs the PyPI packages in [`PACKAGES`].

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde::{Deserialize, Serialize};

/// The judge's source.
pub const SCRIPT: &str = include_str!("../../judge/mujoco_judge.py");

/// What the judge imports, pinned as `.ci/run` installs it.
pub const PACKAGES: &str = "mujoco==4.2.0 numpy==2.4.6";

/// Which episodes the judge runs.
#[derive(Clone, Debug, PartialEq)]
pub struct JudgeConfig {
    pub episodes: usize,
    /// Episode i starts from seed `seed + i`.
    pub seed: u64,
    /// Ground friction coefficient, on every geom.
    pub friction: f32,
    /// The Python interpreter.
    pub python: PathBuf,
    /// Where torques are clipped; none: the robot's own model.
    pub actuators: Option<sim::pd::ActuatorModel>,
}

impl Default for JudgeConfig {
    fn default() -> Self {
        let eval = crate::ars::eval::EvalConfig::default();
        Self {
            episodes: eval.episodes,
            seed: eval.seed,
            friction: eval.friction,
            python: "python3".into(),
            actuators: None,
        }
    }
}

/// A second physics engine to judge policies in: MuJoCo on the robot of `robot_toml`, over `judge`'s episodes.
#[derive(Clone, Debug)]
pub struct SecondEngine {
    pub robot_toml: PathBuf,
    pub judge: JudgeConfig,
}

/// The judge's verdict (the JSON object the script prints).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JudgeReport {
    pub engine: String,
    /// MuJoCo's version.
    pub version: String,
    pub robot: String,
    pub episodes: usize,
    pub seed: u64,
    pub friction: f64,
    pub cone: String,
    pub noslip: u32,
    pub impratio: f64,
    pub noise: bool,
    /// The actuator model the judge ran (`ideal` or `motor`).
    #[serde(default)]
    pub actuators: String,
    pub success_height: f64,
    /// Where the robot settles standing under PD in MuJoCo (the default success height is 0.9 of it).
    pub standing_height_pd: f64,
    pub successes: usize,
    pub success_rate: f64,
    pub time_to_recover_p50: Option<f64>,
    /// σ of the clipped action's step-to-step change and of the joint acceleration, as `trainer eval` reports them.
    pub sigma_action_rate: f64,
    pub sigma_joint_acceleration: f64,
    pub sigma_action_rate_per_joint: Vec<f64>,
    pub sigma_joint_acceleration_per_joint: Vec<f64>,
    /// Per episode: when the base rose above the success height for good (s), or `None`.
    pub recovered_at: Vec<Option<f64>>,
}

impl JudgeReport {
    /// One line for a terminal.
    pub fn line(&self) -> String {
        format!(
            "MuJoCo {}: {}/{} drops recovered within 5 s ({:.1} %), median {}, σ action rate {:.3}, σ joint \
             acceleration {:.1} rad/s², friction {}, {} cone, noslip {}, {} actuators",
            self.version,
            self.successes,
            self.episodes,
            100.0 * self.success_rate,
            self.time_to_recover_p50
                .map_or_else(|| "-".into(), |t| format!("{t:.2} s")),
            self.sigma_action_rate,
            self.sigma_joint_acceleration,
            self.friction,
            self.cone,
            self.noslip,
            self.actuators,
        )
    }
}

#[derive(Debug, thiserror::Error)]
pub enum JudgeError {
    #[error("the MuJoCo judge needs --episodes >= 1 and a positive --friction")]
    BadConfig,
    #[error("cannot run {python}: {source} (the MuJoCo judge needs Python 3 with `python3 -m pip install {PACKAGES}`)")]
    Spawn {
        python: PathBuf,
        source: std::io::Error,
    },
    /// The judge refused its inputs (a missing file, a policy for another robot…): its own message.
    #[error("{0}")]
    Refused(String),
    #[error("the MuJoCo judge failed ({status}): {stderr}")]
    Failed { status: String, stderr: String },
    #[error("the MuJoCo judge printed no report ({0})")]
    Output(serde_json::Error),
}

/// Runs `policy` on the robot of `robot_toml` in MuJoCo.
pub fn judge(
    robot_toml: &Path,
    policy: &Path,
    cfg: &JudgeConfig,
) -> Result<JudgeReport, JudgeError> {
    if cfg.episodes == 0 || !(cfg.friction.is_finite() && cfg.friction > 0.0) {
        return Err(JudgeError::BadConfig);
    }
    let spawn = |source| JudgeError::Spawn {
        python: cfg.python.clone(),
        source,
    };
    let mut child = Command::new(&cfg.python)
        .arg("-")
        .arg("--robot")
        .arg(robot_toml)
        .arg("--policy")
        .arg(policy)
        .args(["--episodes", &cfg.episodes.to_string()])
        .args(["--seed", &cfg.seed.to_string()])
        .args(["--friction", &cfg.friction.to_string()])
        .args(cfg.actuators.iter().flat_map(|m| ["--actuators", m.name()]))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(spawn)?;
    // The script is small: it fits the pipe, and python reads all of it before it starts.
    let written = child
        .stdin
        .take()
        .map(|mut stdin| stdin.write_all(SCRIPT.as_bytes()));
    let out = child.wait_with_output().map_err(spawn)?;
    if let Some(Err(e)) = written {
        if out.status.success() {
            return Err(spawn(e));
        }
    }
    let stderr = String::from_utf8_lossy(&out.stderr).trim().to_string();
    match out.status.code() {
        Some(0) => serde_json::from_slice(&out.stdout).map_err(JudgeError::Output),
        Some(2) => Err(JudgeError::Refused(stderr)),
        _ => Err(JudgeError::Failed {
            status: out.status.to_string(),
            stderr,
        }),
    }
}
