//! Training presets: how many environments, how long, and the PPO and environment settings (`trainer/presets/`).

use crate::rl::algorithms::config::PpoConfig;
use serde::{Deserialize, Serialize};
use sim::EnvConfig;
use std::path::Path;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    pub num_envs: usize,
    pub iterations: u64,
    pub checkpoint_every: u64,
    /// Simulation threads; 0 uses every core.
    #[serde(default)]
    pub threads: usize,
    #[serde(default)]
    pub ppo: PpoConfig,
    #[serde(default)]
    pub env: EnvConfig,
    /// Imitate a scripted reference for the first iterations (none: pure PPO, as the paper trains its skills).
    #[serde(default)]
    pub warm_start: Option<WarmStart>,
    /// Stage sizes for `trainer pipeline` (none: the preset only trains single runs).
    #[serde(default)]
    pub pipeline: Option<crate::ars::pipeline::PipelineSizes>,
}

/// A warm start: for the first `iterations`, the loss gets β·‖π_ref(s) − π(s)‖² with β falling linearly from
/// `beta` to 0, where π_ref drives every joint to the task's posture, the legs leaning against the base's tilt by
/// `balance` (`scripted::balance_tracker`; zero gains: straight to the posture).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarmStart {
    pub beta: f32,
    pub iterations: u64,
    /// β never falls below this, during the warm start or after it (0: the imitation ends at `iterations`). Keeps
    /// PPO near a reference that is better than what PPO alone drifts to, as ARS keeps its student near π_base.
    #[serde(default)]
    pub beta_floor: f32,
    #[serde(default)]
    pub balance: crate::reference::scripted::Balance,
    /// The angles of the roll-over reference, for tasks whose reference it is.
    #[serde(default)]
    pub roll_over: crate::reference::roll_over::RollOverConfig,
    /// The thresholds of the tilt rule, for the selector whose reference it is.
    #[serde(default)]
    pub tilt_switch: crate::reference::tilt_switch::TiltSwitchConfig,
    /// Imitate this policy file (the agent's format; relative to the working directory) instead of the task's
    /// scripted reference — e.g. π_base, whose hand-over rights the falls a skill alone cannot.
    #[serde(default)]
    pub policy: Option<std::path::PathBuf>,
}

/// A warm start's setting out of range; `table` is where it sits in the preset (`warm_start`,
/// `pipeline.selector_warm_start`), and the message names the field and its value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InvalidWarmStart {
    #[error("{table} needs beta > 0 and iterations >= 1, got {beta} and {iterations}")]
    Schedule {
        table: String,
        beta: f32,
        iterations: u64,
    },
    #[error("{table}.beta_floor must be in 0..=beta ({beta}), got {beta_floor}")]
    BetaFloor {
        table: String,
        beta: f32,
        beta_floor: f32,
    },
    /// The balance gains' own message starts with the field (`balance.k_roll …`).
    #[error("{table}.{reason}")]
    Balance { table: String, reason: String },
    #[error("{table}.roll_over: {reason}")]
    RollOver { table: String, reason: String },
    #[error("{table}.tilt_switch: {reason}")]
    TiltSwitch { table: String, reason: String },
    #[error("{table}.policy is empty")]
    EmptyPolicy { table: String },
}

impl WarmStart {
    /// Checks every number; errors name the field under `table` (`warm_start`, `pipeline.selector_warm_start`).
    pub fn validate(&self, table: &str) -> Result<(), InvalidWarmStart> {
        let table = table.to_string();
        if !(self.beta.is_finite() && self.beta > 0.0 && self.iterations > 0) {
            return Err(InvalidWarmStart::Schedule {
                table,
                beta: self.beta,
                iterations: self.iterations,
            });
        }
        if !(self.beta_floor.is_finite() && (0.0..=self.beta).contains(&self.beta_floor)) {
            return Err(InvalidWarmStart::BetaFloor {
                table,
                beta: self.beta,
                beta_floor: self.beta_floor,
            });
        }
        // The references' validators report text: it stays the reason, after the table's name.
        self.balance
            .validate()
            .map_err(|e| InvalidWarmStart::Balance {
                table: table.clone(),
                reason: e.to_string(),
            })?;
        self.roll_over
            .validate()
            .map_err(|e| InvalidWarmStart::RollOver {
                table: table.clone(),
                reason: e.to_string(),
            })?;
        self.tilt_switch
            .validate()
            .map_err(|e| InvalidWarmStart::TiltSwitch {
                table: table.clone(),
                reason: e.to_string(),
            })?;
        match &self.policy {
            Some(p) if p.as_os_str().is_empty() => Err(InvalidWarmStart::EmptyPolicy { table }),
            _ => Ok(()),
        }
    }

    /// β for iteration `it` (0-based), `None` once the warm start is over and no floor holds it.
    pub fn beta_at(&self, it: u64) -> Option<f32> {
        let falling =
            (it < self.iterations).then(|| self.beta * (1.0 - it as f32 / self.iterations as f32));
        match falling {
            Some(b) => Some(b.max(self.beta_floor)),
            None => (self.beta_floor > 0.0).then_some(self.beta_floor),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    #[error("cannot read preset {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("invalid preset {path}: {message}")]
    Invalid { path: String, message: String },
    #[error("unknown preset {0:?}: built-in presets are cpu, paper and tiny, or give a path to a TOML file")]
    Unknown(String),
}

impl Preset {
    pub fn resolve(name_or_path: &str) -> Result<Self, PresetError> {
        match name_or_path {
            "cpu" => Self::parse(include_str!("../../presets/cpu.toml"), "cpu"),
            "paper" => Self::parse(include_str!("../../presets/paper.toml"), "paper"),
            "tiny" => Self::parse(include_str!("../../presets/tiny.toml"), "tiny"),
            p if Path::new(p).exists() => {
                let text = std::fs::read_to_string(p).map_err(|source| PresetError::Io {
                    path: p.to_string(),
                    source,
                })?;
                Self::parse(&text, p)
            }
            other => Err(PresetError::Unknown(other.to_string())),
        }
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, PresetError> {
        let invalid = |message: String| PresetError::Invalid {
            path: origin.to_string(),
            message,
        };
        let p: Preset = toml::from_str(text).map_err(|e| invalid(e.to_string()))?;
        p.ppo.validate().map_err(|e| invalid(e.to_string()))?;
        p.env.validate().map_err(|e| invalid(e.0))?;
        if p.num_envs == 0 || p.num_envs > 1 << 16 {
            return Err(invalid(format!(
                "num_envs must be in 1..=65536, got {}",
                p.num_envs
            )));
        }
        if let Some(w) = &p.warm_start {
            w.validate("warm_start")
                .map_err(|e| invalid(e.to_string()))?;
        }
        if let Some(sizes) = &p.pipeline {
            sizes.validate().map_err(|e| invalid(e.to_string()))?;
        }
        if p.iterations == 0 || p.checkpoint_every == 0 {
            return Err(invalid(
                "iterations and checkpoint_every must be at least 1".into(),
            ));
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_presets_parse() {
        for name in ["cpu", "paper", "tiny"] {
            Preset::resolve(name).unwrap();
        }
        let paper = Preset::resolve("paper").unwrap();
        assert_eq!(paper.num_envs, 4096);
        assert_eq!(paper.ppo.actor_hidden, vec![512, 256, 128]);
        assert_eq!(paper.iterations, 5000);
    }

    #[test]
    fn the_warm_start_falls_linearly_and_bad_ones_are_refused() {
        let cpu = Preset::resolve("cpu").unwrap();
        let w = cpu.warm_start.expect("cpu has a warm start");
        assert_eq!(w.beta_at(0), Some(w.beta));
        assert!((w.beta_at(w.iterations / 2).unwrap() - w.beta / 2.0).abs() < 1e-6);
        assert_eq!(w.beta_at(w.iterations), None);
        let base = "num_envs = 4\niterations = 1\ncheckpoint_every = 1\n[warm_start]\n";
        assert!(Preset::parse(&format!("{base}beta = 0.0\niterations = 5"), "t").is_err());
        assert!(Preset::parse(&format!("{base}beta = 1.0\niterations = 0"), "t").is_err());
        assert!(Preset::parse(&format!("{base}beta = 1.0\niterations = 5"), "t").is_ok());
        for bad in ["-0.1", "1.5", "nan"] {
            let text = format!("{base}beta = 1.0\niterations = 5\nbeta_floor = {bad}");
            let err = Preset::parse(&text, "t").unwrap_err().to_string();
            assert!(err.contains("beta_floor"), "{err}");
        }
        let floored = Preset::parse(
            &format!("{base}beta = 1.0\niterations = 4\nbeta_floor = 0.25"),
            "t",
        )
        .unwrap()
        .warm_start
        .unwrap();
        // Falls 1 → 0.25 (held there from iteration 3), and stays at the floor after the warm start.
        assert_eq!(floored.beta_at(1), Some(0.75));
        assert_eq!(floored.beta_at(3), Some(0.25));
        assert_eq!(floored.beta_at(4), Some(0.25));
        assert_eq!(floored.beta_at(10_000), Some(0.25));
        let lean = |b: &str| {
            Preset::parse(
                &format!("{base}beta = 1.0\niterations = 5\nbalance = {b}"),
                "t",
            )
        };
        assert_eq!(
            lean("{ k_roll = 1.0 }")
                .unwrap()
                .warm_start
                .unwrap()
                .balance,
            crate::reference::scripted::Balance {
                k_roll: 1.0,
                ..Default::default()
            }
        );
        assert!(lean("{ k_roll = 19.0 }").is_err());
        assert!(lean("{ k_roll = nan }").is_err());
        assert!(lean("{ k_yaw = 1.0 }").is_err());
    }

    #[test]
    fn warm_start_errors_name_the_table_and_the_value() {
        let cpu = Preset::resolve("cpu").unwrap();
        let good = cpu.warm_start.expect("cpu has a warm start");
        let bad = WarmStart {
            beta: 0.0,
            ..good.clone()
        };
        let e = bad.validate("warm_start").unwrap_err();
        assert!(matches!(e, InvalidWarmStart::Schedule { .. }), "{e}");
        let e = e.to_string();
        assert!(
            e.starts_with("warm_start needs beta > 0") && e.contains("got 0 and"),
            "{e}"
        );
        let bad = WarmStart {
            policy: Some(std::path::PathBuf::new()),
            ..good
        };
        let e = bad.validate("pipeline.selector_warm_start").unwrap_err();
        assert_eq!(
            e.to_string(),
            "pipeline.selector_warm_start.policy is empty"
        );
    }

    #[test]
    fn bad_presets_are_refused() {
        assert!(Preset::parse("num_envs = 0\niterations = 1\ncheckpoint_every = 1", "t").is_err());
        assert!(Preset::parse(
            "num_envs = 4\niterations = 1\ncheckpoint_every = 1\nbogus = 3",
            "t"
        )
        .is_err());
        assert!(matches!(
            Preset::resolve("huge"),
            Err(PresetError::Unknown(_))
        ));
        let e = Preset::parse(
            "num_envs = 4\niterations = 1\ncheckpoint_every = 1\n[warm_start]\nbeta = 1.0\niterations = 1\n\
             roll_over = { push_hip = 9.0 }",
            "t",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("push_hip"), "{e}");
    }
}
