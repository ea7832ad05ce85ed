//! Training metadata carried in a policy file: conventional fields typed, anything else kept as free-form JSON.

use serde::{Deserialize, Serialize};

/// Where a policy came from. Every field is optional; unknown keys survive a load/save round trip in `extra`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingMeta {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_name: Option<String>,
    /// E.g. "ars", "stand_up", "self_righting", "selector".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// Evaluation success rate in [0, 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_success: Option<f64>,
    /// RFC 3339 time stamp, as written by the trainer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub created_at: Option<String>,
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}
