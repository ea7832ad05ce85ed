//! The JSON header of a policy file (format version 1), as serde types. Field names here are the on-disk names that
//! `POLICY_FORMAT.md` documents; unknown fields are refused so that a writer's typo cannot pass silently.

use serde::{Deserialize, Serialize};

use super::controller::Kind;
use super::meta::TrainingMeta;
use super::mlp::Activation;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Header {
    pub robot: String,
    pub obs_dim: usize,
    pub act_dim: usize,
    pub joint_names: Vec<String>,
    /// q_des = q + action_scale · a.
    pub action_scale: f32,
    pub kind: Kind,
    pub networks: Vec<NetworkEntry>,
    /// Length of the f32 blob between header and checksum.
    pub blob_bytes: u64,
    pub training: TrainingMeta,
}

/// What a network is for; `kind` fixes which roles must appear.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Role {
    Actor,
    Selector,
    Skill,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct NetworkEntry {
    pub name: String,
    pub role: Role,
    pub widths: Vec<usize>,
    pub activation: Activation,
    /// Present: the tensors start with mean and std of the input. Null: identity.
    pub normaliser: Option<NormaliserEntry>,
    /// Byte offset of this network's tensors from the start of the blob.
    pub offset: u64,
    /// Byte length of this network's tensors.
    pub length: u64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct NormaliserEntry {
    pub clip: f32,
}

/// One named f32 tensor inside a network's byte range, in storage order.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct TensorSpan {
    pub name: String,
    pub floats: usize,
}

impl NetworkEntry {
    /// The tensors in storage order: `normaliser.mean`, `normaliser.std` (if present), then per layer `l`
    /// `layers[l].weights` (`[out][in]` row-major) and `layers[l].bias`. `None` if widths are too large to count.
    pub fn tensors(&self) -> Option<Vec<TensorSpan>> {
        let mut spans = Vec::new();
        let input = *self.widths.first()?;
        if self.normaliser.is_some() {
            spans.push(TensorSpan {
                name: "normaliser.mean".into(),
                floats: input,
            });
            spans.push(TensorSpan {
                name: "normaliser.std".into(),
                floats: input,
            });
        }
        for (l, w) in self.widths.windows(2).enumerate() {
            spans.push(TensorSpan {
                name: format!("layers[{l}].weights"),
                floats: w[0].checked_mul(w[1])?,
            });
            spans.push(TensorSpan {
                name: format!("layers[{l}].bias"),
                floats: w[1],
            });
        }
        Some(spans)
    }

    /// Bytes the widths call for; `None` on overflow.
    pub fn needed_bytes(&self) -> Option<u64> {
        self.tensors()?.iter().try_fold(0_u64, |sum, t| {
            sum.checked_add(u64::try_from(t.floats).ok()?.checked_mul(4)?)
        })
    }
}
