//! Helpers shared by the trainer's integration tests.

use std::path::Path;

/// One field of every line of a run's `metrics.jsonl`, in iteration order.
pub fn metric(run: &Path, key: &str) -> Vec<f64> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{key} missing in {l}"))
        })
        .collect()
}
