//! A deterministic fake fleet: N quadrupeds that stand, fall, lie and recover on a schedule and answer operator
//! commands the way the agent does (e-stop latch, refusals, sim-only disturbances). Time is a parameter, so the
//! same `t` always gives the same samples; `FixtureLink` drives it from a clock.

use std::f32::consts::PI;

use crate::disturb_form::validate;
use crate::link::messages::{
    Disturbance, LogEntry, LoopStats, Mode, OperatorCommand, Reply, RobotEvent, StateSample,
    Update, NUM_JOINTS,
};

const STAND_HEIGHT: f32 = 0.42;
const LYING_HEIGHT: f32 = 0.11;
const FALL_S: f64 = 0.6;
const RECOVER_S: f64 = 2.5;
/// A robot in `recover` mode falls on its own every this many seconds (staggered per robot).
const AUTO_FALL_PERIOD_S: f64 = 12.0;
const TAU_LIMIT: f32 = 20.0;
/// Size of each fake MCAP file.
pub const FIXTURE_LOG_BYTES: u64 = 300_000;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Pose {
    Upright,
    Falling { since: f64, roll_to: f32 },
    Down { roll: f32 },
    Recovering { since: f64, roll_from: f32 },
}

#[derive(Clone, Debug)]
struct FakeRobot {
    id: String,
    simulated: bool,
    mode: Mode,
    pose: Pose,
    policy_id: String,
    previous_policy: Option<String>,
    next_auto_fall: f64,
    missed: u64,
}

/// The animated fleet.
#[derive(Clone, Debug)]
pub struct FixtureFleet {
    robots: Vec<FakeRobot>,
}

impl FixtureFleet {
    /// `n` robots `r01`…; every fifth one is a "hardware" robot that refuses disturbances.
    pub fn new(n: usize) -> FixtureFleet {
        let robots = (0..n)
            .map(|i| FakeRobot {
                id: format!("r{:02}", i + 1),
                simulated: i % 5 != 4,
                mode: Mode::Recover,
                pose: Pose::Upright,
                policy_id: "ars-aidin8-v3".into(),
                previous_policy: Some("ars-aidin8-v2".into()),
                next_auto_fall: 3.0 + (i as f64 * 1.7) % AUTO_FALL_PERIOD_S,
                missed: 0,
            })
            .collect();
        FixtureFleet { robots }
    }

    pub fn ids(&self) -> Vec<String> {
        self.robots.iter().map(|r| r.id.clone()).collect()
    }

    pub fn contains(&self, id: &str) -> bool {
        self.robots.iter().any(|r| r.id == id)
    }

    /// Advances every robot to `t` (seconds) and appends one state sample each, plus any events, to `out`.
    pub fn tick(&mut self, t: f64, out: &mut Vec<Update>) {
        for (i, r) in self.robots.iter_mut().enumerate() {
            r.advance(t, out);
            out.push(Update::State(Box::new(r.sample(i, t))));
        }
    }

    /// Applies a command at time `t`; `None` when the robot does not exist.
    pub fn command(&mut self, id: &str, cmd: &OperatorCommand, t: f64) -> Option<Reply> {
        let r = self.robots.iter_mut().find(|r| r.id == id)?;
        Some(r.command(cmd, t))
    }

    /// Puts `policy_id` on a robot, keeping the old one for rollback.
    pub fn deploy(&mut self, id: &str, policy_id: &str) -> Option<Reply> {
        let r = self.robots.iter_mut().find(|r| r.id == id)?;
        if r.mode == Mode::Estop {
            return Some(Reply::Refused(
                "e-stop latched; rearm before deploying".into(),
            ));
        }
        let old = std::mem::replace(&mut r.policy_id, policy_id.to_string());
        r.previous_policy = Some(old);
        Some(Reply::Ack)
    }

    pub fn rollback(&mut self, id: &str) -> Option<Reply> {
        let r = self.robots.iter_mut().find(|r| r.id == id)?;
        Some(match r.previous_policy.take() {
            Some(prev) => {
                r.previous_policy = Some(std::mem::replace(&mut r.policy_id, prev));
                Reply::Ack
            }
            None => Reply::Refused("no previous policy to roll back to".into()),
        })
    }

    /// Three recordings per robot, with the checksum of `log_bytes`.
    pub fn logs(&self, id: &str) -> Option<Vec<LogEntry>> {
        self.contains(id).then(|| {
            (0..3)
                .map(|k| {
                    let name = format!("{id}-2026-12-13-{:02}.mcap", 10 + k);
                    let bytes = log_bytes(id, &name);
                    LogEntry {
                        sha256: agent::protocol::transfer::sha256_hex(&bytes),
                        bytes: bytes.len() as u64,
                        name,
                    }
                })
                .collect()
        })
    }
}

/// The content of a fake log file: deterministic bytes from the robot id and the file name.
pub fn log_bytes(robot: &str, name: &str) -> Vec<u8> {
    let mut x = robot
        .bytes()
        .chain(name.bytes())
        .fold(0x9E37_79B9_7F4A_7C15u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01B3)
        });
    (0..FIXTURE_LOG_BYTES)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect()
}

impl FakeRobot {
    fn event(&self, out: &mut Vec<Update>, text: String) {
        out.push(Update::Event(RobotEvent {
            robot: self.id.clone(),
            text,
        }));
    }

    fn fall(&mut self, t: f64, roll_to: f32) {
        if matches!(self.pose, Pose::Upright | Pose::Recovering { .. }) {
            self.pose = Pose::Falling { since: t, roll_to };
        }
    }

    fn advance(&mut self, t: f64, out: &mut Vec<Update>) {
        if self.mode == Mode::Recover && self.pose == Pose::Upright && t >= self.next_auto_fall {
            let roll_to = if (t as u64).is_multiple_of(2) {
                PI
            } else {
                1.3
            };
            self.fall(t, roll_to);
            self.next_auto_fall = t + AUTO_FALL_PERIOD_S;
        }
        match self.pose {
            Pose::Falling { since, roll_to } if t - since >= FALL_S => {
                self.pose = Pose::Down { roll: roll_to };
                self.event(
                    out,
                    format!("fall detected (roll {:.0}°)", roll_to.to_degrees()),
                );
                if self.mode == Mode::Recover {
                    self.pose = Pose::Recovering {
                        since: t,
                        roll_from: roll_to,
                    };
                }
            }
            Pose::Recovering { since, .. } if t - since >= RECOVER_S => {
                self.pose = Pose::Upright;
                self.event(out, format!("recovered in {RECOVER_S:.1} s"));
            }
            _ => {}
        }
        // About one missed deadline a minute.
        if (t * 50.0) as u64 % 3000 == 1499 {
            self.missed += 1;
        }
    }

    fn command(&mut self, cmd: &OperatorCommand, t: f64) -> Reply {
        let refuse = |why: &str| Reply::Refused(why.to_string());
        if self.mode == Mode::Estop
            && !matches!(cmd, OperatorCommand::Estop | OperatorCommand::Rearm)
        {
            return refuse("e-stop latched; rearm first");
        }
        match cmd {
            OperatorCommand::Estop => self.mode = Mode::Estop,
            OperatorCommand::Rearm if self.mode != Mode::Estop => return refuse("not in e-stop"),
            OperatorCommand::Rearm => self.mode = Mode::Damp,
            OperatorCommand::Damp => self.mode = Mode::Damp,
            OperatorCommand::Stand if !matches!(self.pose, Pose::Upright) => {
                return refuse("robot is not upright; recover first")
            }
            OperatorCommand::Stand => self.mode = Mode::Stand,
            OperatorCommand::Recover => {
                self.mode = Mode::Recover;
                if let Pose::Down { roll } = self.pose {
                    self.pose = Pose::Recovering {
                        since: t,
                        roll_from: roll,
                    };
                }
            }
            OperatorCommand::Disturb(_) if !self.simulated => {
                return refuse("hardware backend: disturbances are sim-only")
            }
            OperatorCommand::Disturb(d) => {
                if let Err(e) = validate(d) {
                    return Reply::Refused(e.to_string());
                }
                let roll_to = match d {
                    Disturbance::Flip { .. } => PI,
                    Disturbance::Drop { rpy, .. } => rpy[0],
                    _ => 1.3,
                };
                self.fall(t, roll_to);
            }
        }
        Reply::Ack
    }

    /// Height and roll for the current pose at `t`.
    fn pose_at(&self, t: f64) -> (f32, f32) {
        let lerp = |a: f32, b: f32, x: f64| a + (b - a) * x.clamp(0.0, 1.0) as f32;
        match self.pose {
            Pose::Upright if self.mode == Mode::Damp || self.mode == Mode::Estop => {
                (LYING_HEIGHT + 0.05, 0.0)
            }
            Pose::Upright => (STAND_HEIGHT, 0.0),
            Pose::Falling { since, roll_to } => {
                let x = (t - since) / FALL_S;
                (lerp(STAND_HEIGHT, LYING_HEIGHT, x), lerp(0.0, roll_to, x))
            }
            Pose::Down { roll } => (LYING_HEIGHT, roll),
            Pose::Recovering { since, roll_from } => {
                let x = (t - since) / RECOVER_S;
                (lerp(LYING_HEIGHT, STAND_HEIGHT, x), lerp(roll_from, 0.0, x))
            }
        }
    }

    fn sample(&self, index: usize, t: f64) -> StateSample {
        let (height, roll) = self.pose_at(t);
        let phase = index as f32 * 0.37;
        let tf = t as f32;
        let pitch = 0.05 * (tf * 1.3 + phase).sin();
        let effort = match self.pose {
            Pose::Recovering { .. } | Pose::Falling { .. } => 14.0,
            _ if self.mode == Mode::Damp || self.mode == Mode::Estop => 1.0,
            _ => 6.0,
        };
        let mut q = [0.0; NUM_JOINTS];
        let mut tau = [0.0; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            let w = 2.0 + j as f32 * 0.4;
            q[j] = 0.6 * (tf * 0.8 + phase + j as f32).sin();
            tau[j] = (effort * (tf * w + phase).sin() * (1.0 + 0.3 * (j % 3) as f32))
                .clamp(-TAU_LIMIT, TAU_LIMIT);
        }
        StateSample {
            robot: self.id.clone(),
            mode: self.mode,
            policy_id: self.policy_id.clone(),
            base_height: height,
            roll,
            pitch,
            projected_gravity: [
                pitch.sin(),
                -roll.sin() * pitch.cos(),
                -roll.cos() * pitch.cos(),
            ],
            q,
            tau,
            tau_limit: [TAU_LIMIT; NUM_JOINTS],
            loop_stats: LoopStats {
                p50_us: 2500.0 + 3.0 * (index % 7) as f32,
                p99_us: 2540.0 + 5.0 * (index % 5) as f32,
                max_us: 2610.0 + 11.0 * (index % 3) as f32,
                missed: self.missed,
            },
            lease_holder: index.is_multiple_of(3).then(|| "ops-anna".to_string()),
            simulated: self.simulated,
            latency: Some(std::time::Duration::from_micros(800 + 37 * index as u64)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn states(out: &[Update]) -> Vec<&StateSample> {
        out.iter()
            .filter_map(|u| match u {
                Update::State(s) => Some(s.as_ref()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn same_time_same_samples() {
        let (mut a, mut b) = (FixtureFleet::new(4), FixtureFleet::new(4));
        let (mut oa, mut ob) = (Vec::new(), Vec::new());
        for k in 0..200 {
            a.tick(k as f64 * 0.02, &mut oa);
            b.tick(k as f64 * 0.02, &mut ob);
        }
        assert_eq!(oa, ob);
    }

    #[test]
    fn robots_fall_and_recover_on_their_own() {
        let mut f = FixtureFleet::new(1);
        let mut out = Vec::new();
        for k in 0..(10 * 50) {
            f.tick(k as f64 * 0.02, &mut out);
        }
        let texts: Vec<&str> = out
            .iter()
            .filter_map(|u| match u {
                Update::Event(e) => Some(e.text.as_str()),
                _ => None,
            })
            .collect();
        assert!(texts[0].starts_with("fall detected"), "{texts:?}");
        assert!(texts[1].starts_with("recovered"), "{texts:?}");
        assert!(states(&out).iter().any(|s| s.base_height < 0.2));
    }

    #[test]
    fn estop_latches_until_rearm() {
        let mut f = FixtureFleet::new(1);
        assert_eq!(
            f.command("r01", &OperatorCommand::Rearm, 0.0),
            Some(Reply::Refused("not in e-stop".into()))
        );
        assert_eq!(
            f.command("r01", &OperatorCommand::Estop, 0.0),
            Some(Reply::Ack)
        );
        let r = f.command("r01", &OperatorCommand::Recover, 0.0);
        assert!(matches!(r, Some(Reply::Refused(ref why)) if why.contains("e-stop")));
        assert_eq!(
            f.command("r01", &OperatorCommand::Rearm, 0.0),
            Some(Reply::Ack)
        );
        assert_eq!(f.command("nope", &OperatorCommand::Damp, 0.0), None);
    }

    #[test]
    fn hardware_robots_refuse_disturbances() {
        let mut f = FixtureFleet::new(5);
        let kick = OperatorCommand::Disturb(Disturbance::Push {
            delta_v: [1.0, 0.0, 0.0],
        });
        assert_eq!(f.command("r01", &kick, 0.0), Some(Reply::Ack));
        assert!(matches!(
            f.command("r05", &kick, 0.0),
            Some(Reply::Refused(_))
        ));
    }

    #[test]
    fn deploy_then_rollback_restores_policy() {
        let mut f = FixtureFleet::new(1);
        assert_eq!(f.deploy("r01", "new"), Some(Reply::Ack));
        let mut out = Vec::new();
        f.tick(0.0, &mut out);
        assert_eq!(states(&out)[0].policy_id, "new");
        assert_eq!(f.rollback("r01"), Some(Reply::Ack));
        out.clear();
        f.tick(0.0, &mut out);
        assert_eq!(states(&out)[0].policy_id, "ars-aidin8-v3");
    }
}
