//! A skill that is still learning when its iterations run out trains on: the pipeline's phase-1 stages are sized
//! for the robots the preset was tuned on, and a robot that learns a skill more slowly would otherwise hand a
//! half-learnt skill to the selector and every student after it. After its planned iterations the skill is scored by
//! its stage's own evaluation (stand-up: success; self-right: feet-down); under `target` it trains `block` more
//! iterations from its checkpoint, and again while each block still gains `min_gain`, up to `max_iterations`. The
//! stage keeps the best-scoring policy; every block is logged in the stage's `extension.json`, so the decision is
//! reproducible and a stopped run resumes inside the extension.

use crate::ars::eval::EvalReport;
use serde::{Deserialize, Serialize};

/// `[pipeline] skill_extension`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkillExtension {
    /// The skill's measure at which it is done (fraction of its evaluation's episodes).
    pub target: f64,
    /// Iterations per extension block.
    pub block: u64,
    /// A block that raised the measure by less than this ends the extension (fraction).
    pub min_gain: f64,
    /// The most iterations a skill trains in all, its planned ones included.
    pub max_iterations: u64,
}

impl SkillExtension {
    pub fn validate(&self, planned: &[(&str, u64)]) -> Result<(), String> {
        if !(self.target.is_finite() && self.target > 0.0 && self.target <= 1.0) {
            return Err(format!(
                "skill_extension.target must be in (0, 1], got {}",
                self.target
            ));
        }
        if !(self.min_gain.is_finite() && (0.0..=1.0).contains(&self.min_gain)) {
            return Err(format!(
                "skill_extension.min_gain must be in [0, 1], got {}",
                self.min_gain
            ));
        }
        if self.block == 0 {
            return Err("skill_extension.block must be at least 1 iteration".into());
        }
        for (name, iterations) in planned {
            if self.max_iterations < *iterations {
                return Err(format!(
                    "skill_extension.max_iterations ({}) is below {name}'s planned {iterations}",
                    self.max_iterations
                ));
            }
        }
        Ok(())
    }
}

/// The measure a skill stage is judged by: what its task trains for.
pub fn skill_score(task: &str, eval: &EvalReport) -> f64 {
    match task {
        "selfright" => eval.feet_down_rate,
        _ => eval.success_rate,
    }
}

/// One evaluated state of the skill.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Block {
    pub iterations: u64,
    pub score: f64,
    /// Wall time of the training that reached it (the planned iterations for the first).
    pub wall_s: f64,
}

/// `extension.json` in the skill's stage directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExtensionRecord {
    pub config: SkillExtension,
    /// Every evaluated state, in training order.
    pub blocks: Vec<Block>,
    /// The iterations the block being trained goes to; none before the first decision.
    pub training_to: Option<u64>,
    /// Why the extension ended; none while it goes on.
    pub done: Option<String>,
    /// Iterations of the policy the stage keeps (the best score; the later one on a tie).
    pub kept: Option<u64>,
}

/// What to do after the last block.
#[derive(Clone, Debug, PartialEq)]
pub enum Decision {
    /// Train on to this many iterations in all.
    Train(u64),
    /// Stop, keeping the policy of `kept` iterations; the text says why.
    Done { kept: u64, why: String },
}

impl ExtensionRecord {
    pub fn new(config: SkillExtension) -> Self {
        Self {
            config,
            blocks: Vec::new(),
            training_to: None,
            done: None,
            kept: None,
        }
    }

    /// The best block (the later one on a tie: it trained longer at the same score).
    pub fn best(&self) -> Option<&Block> {
        // `max_by` returns the last of equal elements.
        self.blocks
            .iter()
            .max_by(|a, b| a.score.total_cmp(&b.score))
    }

    /// The rule of the module doc, on the blocks so far (at least one).
    pub fn decide(&self) -> Decision {
        let c = &self.config;
        let Some(last) = self.blocks.last() else {
            return Decision::Train(0);
        };
        let kept = self.best().map_or(last.iterations, |b| b.iterations);
        let pct = |x: f64| format!("{:.1} %", 100.0 * x);
        if last.score >= c.target {
            return Decision::Done {
                kept,
                why: format!("{} reached the target {}", pct(last.score), pct(c.target)),
            };
        }
        if let [.., before, _] = self.blocks.as_slice() {
            let gain = last.score - before.score;
            if gain < c.min_gain {
                return Decision::Done {
                    kept,
                    why: format!(
                        "the last {} iterations gained {:.1} points (< {})",
                        last.iterations - before.iterations,
                        100.0 * gain,
                        pct(c.min_gain)
                    ),
                };
            }
        }
        let next = (last.iterations + c.block).min(c.max_iterations);
        if next <= last.iterations {
            return Decision::Done {
                kept,
                why: format!(
                    "{} at the most iterations allowed ({})",
                    pct(last.score),
                    c.max_iterations
                ),
            };
        }
        Decision::Train(next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(scores: &[(u64, f64)]) -> ExtensionRecord {
        let mut r = ExtensionRecord::new(SkillExtension {
            target: 0.95,
            block: 1500,
            min_gain: 0.02,
            max_iterations: 9000,
        });
        r.blocks = scores
            .iter()
            .map(|&(iterations, score)| Block {
                iterations,
                score,
                wall_s: 1.0,
            })
            .collect();
        r
    }

    #[test]
    fn a_skill_at_its_target_is_done_after_its_planned_iterations() {
        let d = record(&[(6000, 0.975)]).decide();
        assert!(matches!(d, Decision::Done { kept: 6000, .. }), "{d:?}");
    }

    #[test]
    fn a_skill_under_its_target_trains_a_block_and_on_while_it_gains() {
        assert_eq!(record(&[(6000, 0.82)]).decide(), Decision::Train(7500));
        assert_eq!(
            record(&[(6000, 0.82), (7500, 0.88)]).decide(),
            Decision::Train(9000)
        );
    }

    #[test]
    fn a_block_that_gains_too_little_ends_it_and_the_best_is_kept() {
        let d = record(&[(6000, 0.82), (7500, 0.90), (9000, 0.89)]).decide();
        match d {
            Decision::Done { kept, why } => {
                assert_eq!(kept, 7500);
                assert!(why.contains("gained -1.0 points"), "{why}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn of_equal_scores_the_later_block_is_kept() {
        let r = record(&[(6000, 0.8), (7500, 0.9), (9000, 0.9)]);
        assert_eq!(r.best().map(|b| b.iterations), Some(9000));
    }

    #[test]
    fn the_extension_stops_at_its_most_iterations() {
        let d = record(&[(6000, 0.5), (7500, 0.6), (9000, 0.7)]).decide();
        assert!(matches!(d, Decision::Done { kept: 9000, .. }), "{d:?}");
        // A last block shorter than the others when the cap is not a whole number of blocks away.
        let mut r = record(&[(6000, 0.5)]);
        r.config.max_iterations = 7000;
        assert_eq!(r.decide(), Decision::Train(7000));
    }

    #[test]
    fn bad_settings_are_refused_with_the_field() {
        let ok = record(&[]).config;
        assert!(ok.validate(&[("selfright", 6000)]).is_ok());
        let e = ok.validate(&[("selfright", 12000)]).unwrap_err();
        assert!(
            e.contains("max_iterations") && e.contains("selfright"),
            "{e}"
        );
        let e = SkillExtension {
            target: 1.5,
            ..ok.clone()
        }
        .validate(&[])
        .unwrap_err();
        assert!(e.contains("target"), "{e}");
        let e = SkillExtension {
            block: 0,
            ..ok.clone()
        }
        .validate(&[])
        .unwrap_err();
        assert!(e.contains("block"), "{e}");
        let e = SkillExtension {
            min_gain: f64::NAN,
            ..ok
        }
        .validate(&[])
        .unwrap_err();
        assert!(e.contains("min_gain"), "{e}");
    }
}
