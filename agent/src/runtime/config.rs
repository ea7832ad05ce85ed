//! Runtime settings (a `[runtime]` TOML table or JSON): rates, soft limits, fall detection; all checked by `validate`.

use serde::Deserialize;

use super::mode::Mode;

/// Joint soft limits, enforced on every PD period before the command reaches the robot.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SoftLimits {
    /// Targets are kept this far inside the joint position limits (rad).
    pub position_margin: f32,
    /// A joint over this speed (rad/s) while its drive pushes it faster (τ·q̇ > 0), for `velocity_hold_s`, sends the
    /// robot to damp with a `LimitExceeded` event; `None`: 1.5 × the motor's speed limit. Speeds a fall or a landing
    /// forces on the legs while the servos brake do not count: a recovery runs through them (in the sim, 17 rad/s on
    /// a side drop tripped the ARS recovery at the landing when any speed over the limit counted).
    pub velocity: Option<f32>,
    /// How long (s) the drive must keep a joint over `velocity` before it trips.
    pub velocity_hold_s: f32,
    /// The PD torque the target asks for is capped at this (N·m); `None`: the motor's peak torque.
    pub torque: Option<f32>,
}

impl Default for SoftLimits {
    fn default() -> Self {
        Self {
            position_margin: 0.02,
            velocity: None,
            velocity_hold_s: 0.02,
            torque: None,
        }
    }
}

/// The default fallen height as a fraction of the success height (0.3 m on the 0.55 m success height of the paper's
/// robot): a base that low is on the ground whatever its tilt.
pub const FALLEN_HEIGHT_FRACTION: f32 = 0.55;

/// When the robot counts as fallen and as recovered.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FallDetection {
    /// Base tilt from upright (deg, from projected gravity) beyond which the robot has fallen.
    pub max_tilt_deg: f32,
    /// Base height (m) below which the robot has fallen, whatever its tilt; `FALLEN_HEIGHT_FRACTION` of the
    /// robot's success height when absent.
    pub min_height: Option<f32>,
    /// Recovered: tilt below this (deg) and height at least the robot's success height, held for `hold_s`.
    pub recovered_tilt_deg: f32,
    pub hold_s: f32,
}

impl Default for FallDetection {
    fn default() -> Self {
        Self {
            max_tilt_deg: 60.0,
            min_height: None,
            recovered_tilt_deg: 20.0,
            hold_s: 0.5,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RuntimeConfig {
    /// Policy steps per second (100 in the paper); the backend's PD rate must be a whole multiple of it.
    pub policy_rate_hz: f64,
    /// On a detected fall, switch to `recover` by itself (when a policy is loaded and not e-stopped).
    pub auto_recover: bool,
    pub limits: SoftLimits,
    pub fall: FallDetection,
    /// Time `stand` takes to interpolate from the current posture to the standing one (s).
    pub stand_duration_s: f32,
    /// Mode at start.
    pub initial_mode: Mode,
    /// Capacity of the event queue; when full, new events are counted as dropped.
    pub event_capacity: usize,
    /// Ticks between loop-statistics updates in the snapshot (the percentiles cost a pass over the histogram).
    pub stats_every: u32,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            policy_rate_hz: 100.0,
            auto_recover: false,
            limits: SoftLimits::default(),
            fall: FallDetection::default(),
            stand_duration_s: 2.0,
            initial_mode: Mode::Damp,
            event_capacity: 1024,
            stats_every: 40,
        }
    }
}

/// A runtime setting out of its range, or a backend rate it cannot run at: the message names the value.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidRuntimeConfig(pub String);

impl RuntimeConfig {
    /// Checks every value; the message names the bad one.
    pub fn validate(&self) -> Result<(), InvalidRuntimeConfig> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(InvalidRuntimeConfig(format!(
                    "{name} must be finite and > 0, got {v}"
                )))
            }
        };
        positive("policy_rate_hz", self.policy_rate_hz)?;
        if self.policy_rate_hz > 10_000.0 {
            return Err(InvalidRuntimeConfig(format!(
                "policy_rate_hz must be at most 10000, got {}",
                self.policy_rate_hz
            )));
        }
        let l = &self.limits;
        if !(l.position_margin.is_finite() && (0.0..0.5).contains(&l.position_margin)) {
            return Err(InvalidRuntimeConfig(format!(
                "limits.position_margin must be in [0, 0.5) rad, got {}",
                l.position_margin
            )));
        }
        if let Some(v) = l.velocity {
            positive("limits.velocity", v as f64)?;
        }
        if !(l.velocity_hold_s.is_finite() && (0.0..=1.0).contains(&l.velocity_hold_s)) {
            return Err(InvalidRuntimeConfig(format!(
                "limits.velocity_hold_s must be in [0, 1] s, got {}",
                l.velocity_hold_s
            )));
        }
        if let Some(t) = l.torque {
            positive("limits.torque", t as f64)?;
        }
        let f = &self.fall;
        for (name, v) in [
            ("fall.max_tilt_deg", f.max_tilt_deg),
            ("fall.recovered_tilt_deg", f.recovered_tilt_deg),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 180.0) {
                return Err(InvalidRuntimeConfig(format!(
                    "{name} must be in (0, 180], got {v}"
                )));
            }
        }
        if f.recovered_tilt_deg >= f.max_tilt_deg {
            return Err(InvalidRuntimeConfig(format!(
                "fall.recovered_tilt_deg ({}) must be below fall.max_tilt_deg ({})",
                f.recovered_tilt_deg, f.max_tilt_deg
            )));
        }
        if let Some(h) = f.min_height {
            if !(h.is_finite() && h >= 0.0) {
                return Err(InvalidRuntimeConfig(format!(
                    "fall.min_height must be >= 0, got {h}"
                )));
            }
        }
        if !(f.hold_s.is_finite() && (0.0..=10.0).contains(&f.hold_s)) {
            return Err(InvalidRuntimeConfig(format!(
                "fall.hold_s must be in [0, 10] s, got {}",
                f.hold_s
            )));
        }
        positive("stand_duration_s", self.stand_duration_s as f64)?;
        if self.initial_mode == Mode::Recover {
            return Err(InvalidRuntimeConfig(
                "initial_mode recover is not allowed: start in damp, stand or estop".into(),
            ));
        }
        if !(1..=1 << 20).contains(&self.event_capacity) {
            return Err(InvalidRuntimeConfig(format!(
                "event_capacity must be in 1..=1048576, got {}",
                self.event_capacity
            )));
        }
        if self.stats_every == 0 {
            return Err(InvalidRuntimeConfig("stats_every must be >= 1".into()));
        }
        Ok(())
    }

    /// PD periods per policy step for a backend at `pd_rate_hz`.
    pub fn decimation(&self, pd_rate_hz: f64) -> Result<u32, InvalidRuntimeConfig> {
        if !(pd_rate_hz.is_finite() && pd_rate_hz > 0.0) {
            return Err(InvalidRuntimeConfig(format!(
                "backend PD rate must be > 0 Hz, got {pd_rate_hz}"
            )));
        }
        let ratio = pd_rate_hz / self.policy_rate_hz;
        let n = ratio.round();
        if n < 1.0 || (ratio - n).abs() > 1e-6 * ratio {
            return Err(InvalidRuntimeConfig(format!(
                "backend PD rate {pd_rate_hz} Hz is not a whole multiple of policy_rate_hz {}",
                self.policy_rate_hz
            )));
        }
        Ok(n as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_give_the_papers_decimation() {
        let c = RuntimeConfig::default();
        c.validate().unwrap();
        assert_eq!(c.decimation(400.0), Ok(4));
        assert_eq!(c.decimation(1000.0), Ok(10));
        let e = c.decimation(450.0).unwrap_err();
        assert!(
            e.0.contains("450 Hz") && e.0.contains("whole multiple"),
            "{e}"
        );
        assert!(c.decimation(-1.0).unwrap_err().0.contains("got -1"));
    }

    #[test]
    fn bad_values_name_the_field() {
        let json = r#"{"policy_rate_hz": -1}"#;
        let c: RuntimeConfig = serde_json::from_str(json).unwrap();
        assert!(c.validate().unwrap_err().0.contains("policy_rate_hz"));
        let json = r#"{"fall": {"max_tilt_deg": 10, "recovered_tilt_deg": 20}}"#;
        let c: RuntimeConfig = serde_json::from_str(json).unwrap();
        assert!(c.validate().unwrap_err().0.contains("recovered_tilt_deg"));
        assert!(serde_json::from_str::<RuntimeConfig>(r#"{"polcy_rate_hz": 1}"#).is_err());
        for hold in ["-0.01", "2.0"] {
            let json = format!(r#"{{"limits": {{"velocity_hold_s": {hold}}}}}"#);
            let c: RuntimeConfig = serde_json::from_str(&json).unwrap();
            assert!(
                c.validate().unwrap_err().0.contains("velocity_hold_s"),
                "{hold}"
            );
        }
    }
}
