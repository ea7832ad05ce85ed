//! The disturbance panel's form: kick / push / flip / drop, presets and custom values, parsed and checked
//! before anything is sent. Limits mirror `sim::disturbance` so a bad value is caught here with a message.

use crate::link::messages::Disturbance;

pub const MAX_IMPULSE: f32 = 500.0;
pub const MAX_DURATION: f32 = 2.0;
pub const MAX_DELTA_V: f32 = 10.0;
pub const MAX_HEIGHT: f32 = 5.0;
pub const MAX_POINT: f32 = 1.0;

/// A rejected input; the message names the field and the allowed range.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidInput(pub String);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Kick,
    Push,
    Flip,
    Drop,
}

impl Kind {
    pub const ALL: [Kind; 4] = [Kind::Kick, Kind::Push, Kind::Flip, Kind::Drop];

    pub fn label(self) -> &'static str {
        match self {
            Kind::Kick => "kick",
            Kind::Push => "push",
            Kind::Flip => "flip",
            Kind::Drop => "drop",
        }
    }

    /// Field labels, in form order.
    pub fn fields(self) -> &'static [&'static str] {
        match self {
            Kind::Kick => &[
                "direction (°, 0 = +x)",
                "impulse (N·s)",
                "point x,y,z (m)",
                "duration (s)",
            ],
            Kind::Push => &["Δv x,y,z (m/s)"],
            Kind::Flip => &["height (m)"],
            Kind::Drop => &["height (m)", "roll,pitch,yaw (°)"],
        }
    }

    /// `(name, field values)` presets.
    pub fn presets(self) -> &'static [(&'static str, &'static [&'static str])] {
        match self {
            Kind::Kick => &[
                ("side kick", &["90", "80", "0,0,0.05", "0.1"]),
                ("hard front kick", &["180", "200", "0.2,0,0.05", "0.1"]),
                ("rear sweep", &["0", "120", "-0.3,0,-0.05", "0.2"]),
            ],
            Kind::Push => &[("shove left", &["0,1.5,0"]), ("shove forward", &["2,0,0"])],
            Kind::Flip => &[("flip in place", &["0.3"]), ("flip from 1 m", &["1.0"])],
            Kind::Drop => &[
                ("drop flat", &["0.6", "0,0,0"]),
                ("drop on side", &["0.8", "90,0,0"]),
            ],
        }
    }
}

/// The form's state: chosen kind, one text per field, the focused field and the last preset applied.
#[derive(Clone, Debug, PartialEq)]
pub struct DisturbForm {
    pub kind: Kind,
    pub values: Vec<String>,
    pub focus: usize,
    pub preset: usize,
    pub error: Option<String>,
}

impl DisturbForm {
    pub fn new() -> DisturbForm {
        let mut f = DisturbForm {
            kind: Kind::Kick,
            values: Vec::new(),
            focus: 0,
            preset: 0,
            error: None,
        };
        f.apply_preset(0);
        f
    }

    fn apply_preset(&mut self, i: usize) {
        let presets = self.kind.presets();
        self.preset = i % presets.len();
        self.values = presets[self.preset]
            .1
            .iter()
            .map(|s| s.to_string())
            .collect();
        self.focus = self.focus.min(self.values.len() - 1);
        self.error = None;
    }

    pub fn preset_name(&self) -> &'static str {
        self.kind.presets()[self.preset].0
    }

    pub fn next_preset(&mut self) {
        self.apply_preset(self.preset + 1);
    }

    /// Moves to the next (`+1`) or previous (`-1`) kind, loading its first preset.
    pub fn cycle_kind(&mut self, step: isize) {
        let n = Kind::ALL.len() as isize;
        let i = Kind::ALL.iter().position(|&k| k == self.kind).unwrap_or(0) as isize;
        self.kind = Kind::ALL[(i + step).rem_euclid(n) as usize];
        self.focus = 0;
        self.apply_preset(0);
    }

    pub fn cycle_focus(&mut self, step: isize) {
        let n = self.values.len() as isize;
        self.focus = (self.focus as isize + step).rem_euclid(n) as usize;
    }

    pub fn type_char(&mut self, c: char) {
        if c.is_ascii_digit() || matches!(c, '.' | ',' | '-' | '+' | 'e' | ' ') {
            self.values[self.focus].push(c);
            self.error = None;
        }
    }

    pub fn backspace(&mut self) {
        self.values[self.focus].pop();
        self.error = None;
    }

    /// Parses and checks the fields; on failure the message is also kept in `error` for the panel.
    pub fn submit(&mut self) -> Result<Disturbance, InvalidInput> {
        let result = self.build();
        self.error = result.as_ref().err().map(|e| e.0.clone());
        result
    }

    fn build(&self) -> Result<Disturbance, InvalidInput> {
        let labels = self.kind.fields();
        let num = |i: usize| number(labels[i], &self.values[i]);
        let vec3 = |i: usize| vector(labels[i], &self.values[i]);
        let d = match self.kind {
            Kind::Kick => {
                let dir = num(0)?.to_radians();
                let impulse = num(1)?;
                if impulse < 0.0 {
                    return invalid(format!("impulse must be ≥ 0 N·s, got {impulse}"));
                }
                Disturbance::Kick {
                    impulse: [impulse * dir.cos(), impulse * dir.sin(), 0.0],
                    point: vec3(2)?,
                    duration: num(3)?,
                }
            }
            Kind::Push => Disturbance::Push { delta_v: vec3(0)? },
            Kind::Flip => Disturbance::Flip { height: num(0)? },
            Kind::Drop => {
                let rpy = vec3(1)?;
                Disturbance::Drop {
                    height: num(0)?,
                    rpy: rpy.map(f32::to_radians),
                }
            }
        };
        validate(&d)?;
        Ok(d)
    }
}

impl Default for DisturbForm {
    fn default() -> DisturbForm {
        DisturbForm::new()
    }
}

fn invalid<T>(msg: String) -> Result<T, InvalidInput> {
    Err(InvalidInput(msg))
}

fn number(label: &str, text: &str) -> Result<f32, InvalidInput> {
    match text.trim().parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => invalid(format!("{label}: {text:?} is not a number")),
    }
}

fn vector(label: &str, text: &str) -> Result<[f32; 3], InvalidInput> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 3 {
        return invalid(format!(
            "{label}: need three comma-separated numbers, got {text:?}"
        ));
    }
    let mut v = [0.0; 3];
    for (slot, part) in v.iter_mut().zip(parts) {
        *slot = number(label, part)?;
    }
    Ok(v)
}

fn norm(v: &[f32; 3]) -> f32 {
    v.iter().map(|x| x * x).sum::<f32>().sqrt()
}

/// The range checks the agent applies, so out-of-range values never leave the console.
pub fn validate(d: &Disturbance) -> Result<(), InvalidInput> {
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    let height_ok = |h: f32| h.is_finite() && (0.0..=MAX_HEIGHT).contains(&h);
    match d {
        Disturbance::Kick {
            impulse,
            point,
            duration,
        } => {
            if !finite(impulse) || norm(impulse) > MAX_IMPULSE {
                return invalid(format!("impulse must be at most {MAX_IMPULSE} N·s"));
            }
            if !finite(point) || norm(point) > MAX_POINT {
                return invalid(format!(
                    "kick point must be within {MAX_POINT} m of the base"
                ));
            }
            if !(duration.is_finite() && *duration > 0.0 && *duration <= MAX_DURATION) {
                return invalid(format!("duration must be in (0, {MAX_DURATION}] s"));
            }
        }
        Disturbance::Push { delta_v } => {
            if !finite(delta_v) || norm(delta_v) > MAX_DELTA_V {
                return invalid(format!("push Δv must be at most {MAX_DELTA_V} m/s"));
            }
        }
        Disturbance::Flip { height } => {
            if !height_ok(*height) {
                return invalid(format!("flip height must be in [0, {MAX_HEIGHT}] m"));
            }
        }
        Disturbance::Drop { height, rpy } => {
            if !height_ok(*height) {
                return invalid(format!("drop height must be in [0, {MAX_HEIGHT}] m"));
            }
            if !finite(rpy) {
                return invalid("drop roll/pitch/yaw must be finite".into());
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid() {
        for kind in Kind::ALL {
            let mut f = DisturbForm::new();
            while f.kind != kind {
                f.cycle_kind(1);
            }
            for _ in kind.presets() {
                assert!(f.submit().is_ok(), "{kind:?} preset {}", f.preset_name());
                f.next_preset();
            }
        }
    }

    #[test]
    fn kick_direction_sets_impulse_axis() {
        let mut f = DisturbForm::new();
        let Ok(Disturbance::Kick { impulse, .. }) = f.submit() else {
            panic!("side kick preset should build");
        };
        assert!(
            impulse[0].abs() < 1e-3 && (impulse[1] - 80.0).abs() < 1e-3,
            "{impulse:?}"
        );
    }

    #[test]
    fn rejects_out_of_range_with_message() {
        let mut f = DisturbForm::new();
        f.focus = 1;
        f.values[1] = "900".into();
        let err = f.submit().err().map(|e| e.0);
        assert_eq!(err.as_deref(), Some("impulse must be at most 500 N·s"));
        assert_eq!(f.error.as_deref(), Some("impulse must be at most 500 N·s"));

        f.cycle_kind(2); // flip
        f.values[0] = "7.5".into();
        assert!(f.submit().is_err_and(|e| e.0.contains("flip height")));
        f.values[0] = "abc".into();
        assert!(f.submit().is_err_and(|e| e.0.contains("not a number")));
    }

    #[test]
    fn rejects_malformed_vectors() {
        let mut f = DisturbForm::new();
        f.cycle_kind(1); // push
        f.values[0] = "1,2".into();
        assert!(f
            .submit()
            .is_err_and(|e| e.0.contains("three comma-separated")));
        f.values[0] = "20,0,0".into();
        assert!(f.submit().is_err_and(|e| e.0.contains("at most 10")));
    }

    #[test]
    fn typing_accepts_only_numeric_characters() {
        let mut f = DisturbForm::new();
        f.values[0].clear();
        for c in "4x5".chars() {
            f.type_char(c);
        }
        assert_eq!(f.values[0], "45");
        f.backspace();
        assert_eq!(f.values[0], "4");
    }
}
