//! The stand-up reference tuned to the robot: a hill climb over [`Balance`]'s gains and crouch, each candidate scored
//! by [`crate::ars::eval`] on the same upright drops, so that a robot nobody tuned by hand gets a warm start that keeps it
//! on its feet. Seeded and logged: the same robot, start and seed give the same search.

use crate::reference::InvalidReference;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sim::{InitKind, Robot};

use crate::ars::eval::{evaluate, EvalConfig};
use crate::ars::task::TaskConfig;
use crate::reference::scripted::{balance_tracker, Balance};

/// How long the search runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneConfig {
    /// Candidates tried after the start.
    pub steps: usize,
    /// Upright drops each candidate is scored on (the same drops for all).
    pub episodes: usize,
    pub seed: u64,
}

impl Default for TuneConfig {
    fn default() -> Self {
        Self {
            steps: 30,
            episodes: 100,
            seed: 7,
        }
    }
}

impl TuneConfig {
    pub fn validate(&self) -> Result<(), InvalidReference> {
        if self.episodes == 0 {
            return Err(InvalidReference(
                "tune_reference.episodes must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// One scored candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub balance: Balance,
    pub success_rate: f64,
    pub accepted: bool,
}

/// The search's record: where it started, every candidate, and the best.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TuneRecord {
    pub robot: String,
    pub config: TuneConfig,
    /// The gains given to start from, scored.
    pub given: Candidate,
    /// The plain tracker (no gains, no crouch), scored: gains found on another robot can be worse than none.
    pub plain: Candidate,
    /// The better of the two, where the climb starts.
    pub start: Candidate,
    pub steps: Vec<Candidate>,
    pub best: Candidate,
}

/// The coordinates the search moves, each with its step size (gains are dimensionless; crouch offsets in rad).
const STEPS: [f32; 9] = [0.3, 0.3, 0.02, 0.05, 0.8, 0.08, 0.08, 0.08, 0.08];

fn coordinate(b: &mut Balance, i: usize) -> &mut f32 {
    match i {
        0 => &mut b.k_roll,
        1 => &mut b.k_pitch,
        2 => &mut b.d_roll,
        3 => &mut b.d_pitch,
        4 => &mut b.level,
        5 => &mut b.crouch_front[0],
        6 => &mut b.crouch_front[1],
        7 => &mut b.crouch_hind[0],
        _ => &mut b.crouch_hind[1],
    }
}

/// Success of the stand-up reference with `balance` on `cfg`'s drops.
pub fn score(robot: &Arc<Robot>, task: &TaskConfig, balance: Balance, cfg: &EvalConfig) -> f64 {
    let tracker = balance_tracker(
        "reference",
        &task.q_task(robot),
        10.0,
        balance,
        &robot.knee_bend(),
    );
    evaluate(&tracker, robot.clone(), cfg).success_rate
}

/// Climbs from the better of `start` and the plain tracker: each step moves one coordinate by ± its step (a random one, a random sign, a random length
/// up to twice the step) and keeps the move when it scores higher. `on_step` sees every candidate.
pub fn tune_balance(
    robot: &Arc<Robot>,
    task: &TaskConfig,
    start: Balance,
    cfg: &TuneConfig,
    mut on_step: impl FnMut(usize, &Candidate, &Candidate),
) -> Result<TuneRecord, InvalidReference> {
    cfg.validate()?;
    start.validate()?;
    let eval = EvalConfig {
        episodes: cfg.episodes,
        init: InitKind::UprightDrop,
        starts: task.init.clone(),
        seed: cfg.seed,
        ..EvalConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let scored = |balance: Balance| Candidate {
        balance,
        success_rate: score(robot, task, balance, &eval),
        accepted: true,
    };
    let given = scored(start);
    let plain = scored(Balance::default());
    let first = if plain.success_rate > given.success_rate {
        plain.clone()
    } else {
        given.clone()
    };
    let mut best = first.clone();
    let mut steps = Vec::with_capacity(cfg.steps);
    for i in 0..cfg.steps {
        let mut balance = best.balance;
        let c = rng.random_range(0..STEPS.len());
        let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
        let length = rng.random_range(0.25..2.0) * STEPS[c];
        let limit = if c < 5 {
            Balance::MAX_GAIN
        } else {
            Balance::MAX_CROUCH
        };
        let x = coordinate(&mut balance, c);
        *x = (*x + sign * length).clamp(-limit, limit);
        let success_rate = score(robot, task, balance, &eval);
        let candidate = Candidate {
            balance,
            success_rate,
            accepted: success_rate > best.success_rate,
        };
        if candidate.accepted {
            best = candidate.clone();
        }
        on_step(i, &candidate, &best);
        steps.push(candidate);
    }
    Ok(TuneRecord {
        robot: robot.name().to_string(),
        config: cfg.clone(),
        given,
        plain,
        start: first,
        steps,
        best,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_search_keeps_only_improvements_and_repeats_itself() {
        let robot = Arc::new(Robot::aidin8().unwrap());
        let task = TaskConfig::resolve("standup").unwrap();
        let cfg = TuneConfig {
            steps: 3,
            episodes: 4,
            seed: 3,
        };
        let mut seen = 0;
        let run = |seen: &mut usize| {
            tune_balance(&robot, &task, Balance::default(), &cfg, |_, _, _| {
                *seen += 1
            })
            .unwrap()
        };
        let a = run(&mut seen);
        assert_eq!((a.steps.len(), seen), (3, 3));
        let mut best = a.start.success_rate;
        for s in &a.steps {
            assert_eq!(s.accepted, s.success_rate > best, "{s:?}");
            best = best.max(s.success_rate);
            assert!(s.balance.validate().is_ok());
        }
        assert_eq!(a.best.success_rate, best);
        assert_eq!(a, run(&mut seen), "the same seed gives the same search");
    }

    #[test]
    fn gains_worse_than_none_are_not_where_the_climb_starts() {
        let robot = Arc::new(Robot::aidin8().unwrap());
        let task = TaskConfig::resolve("standup").unwrap();
        let cfg = TuneConfig {
            steps: 0,
            episodes: 6,
            seed: 5,
        };
        // Every tilt saturates the joints: the robot cannot stand on these.
        let wild = Balance {
            k_roll: -Balance::MAX_GAIN,
            k_pitch: Balance::MAX_GAIN,
            level: -Balance::MAX_GAIN,
            ..Balance::default()
        };
        let r = tune_balance(&robot, &task, wild, &cfg, |_, _, _| {}).unwrap();
        assert!(
            r.plain.success_rate > r.given.success_rate,
            "plain {} given {}",
            r.plain.success_rate,
            r.given.success_rate
        );
        assert_eq!(r.start, r.plain);
        assert_eq!(r.best, r.plain);
    }
}
