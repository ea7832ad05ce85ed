//! Policy file bytes, format version 1 (all integers and floats little-endian):
//!
//! | offset        | size | content                                                         |
//! |---------------|------|-----------------------------------------------------------------|
//! | 0             | 8    | magic `ARSPOLCY` (ASCII)                                        |
//! | 8             | 4    | u32 format version = 1                                          |
//! | 12            | 4    | u32 header length H (≤ 1 MiB)                                   |
//! | 16            | H    | UTF-8 JSON header (may end in spaces: padding to 8 bytes)       |
//! | 16 + H        | B    | f32 blob, B = header `blob_bytes`                               |
//! | 16 + H + B    | 32   | SHA-256 of bytes `0 .. 16 + H + B`                              |
//!
//! Each network's tensors lie in the blob at `offset .. offset + length` (bytes from the blob start), in this order:
//! normaliser mean and std (`widths[0]` floats each, only if `normaliser` is not null), then per layer `l` the weights
//! `W[out][in]` row-major (`widths[l+1] · widths[l]` floats; burn's `Linear` stores `[in][out]`, so the trainer
//! transposes) and the bias (`widths[l+1]` floats). Networks tile the blob without gaps or overlaps. Files over
//! 64 MiB are refused before reading. `agent/POLICY_FORMAT.md` has the header fields and a Python reader.
//!
//! Checks run cheapest and least trusting first: size, prefix, magic, version, header size, JSON, total length
//! (truncation / trailing bytes), checksum; only a file that passed the checksum is checked for meaning.

use sha2::{Digest, Sha256};

use super::controller::Kind;
use super::error::PolicyError;
use super::file::{PolicyFile, RobotSpec};
use super::header::{Header, NetworkEntry, NormaliserEntry, Role};
use super::header_checks;

/// First eight bytes of every policy file.
pub const MAGIC: [u8; 8] = *b"ARSPOLCY";
/// The format version this agent reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// Files larger than this are refused before they are read.
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Headers larger than this are refused before they are parsed.
pub const MAX_HEADER_BYTES: u64 = 1 << 20;

const PREFIX_LEN: usize = 16;
const CHECKSUM_LEN: usize = 32;
const HEADER_ALIGN: usize = 8;

pub(crate) fn encode(file: &PolicyFile) -> Result<Vec<u8>, PolicyError> {
    let controller = file.controller();
    let mut blob = Vec::new();
    let mut networks = Vec::new();
    for (n, mlp) in controller.networks().enumerate() {
        let offset = blob.len() as u64;
        if let Some(norm) = mlp.normaliser() {
            push_floats(&mut blob, &norm.mean);
            push_floats(&mut blob, &norm.std);
        }
        for l in 0..mlp.depth() {
            if let Some(layer) = mlp.layer(l) {
                push_floats(&mut blob, &layer.weights);
                push_floats(&mut blob, &layer.bias);
            }
        }
        networks.push(NetworkEntry {
            name: mlp.name().to_string(),
            role: match (controller.kind(), n) {
                (Kind::Single, _) => Role::Actor,
                (Kind::Hierarchical, 0) => Role::Selector,
                (Kind::Hierarchical, _) => Role::Skill,
            },
            widths: mlp.widths().to_vec(),
            activation: mlp.activation(),
            normaliser: mlp
                .normaliser()
                .map(|norm| NormaliserEntry { clip: norm.clip }),
            offset,
            length: blob.len() as u64 - offset,
        });
    }
    let header = Header {
        robot: file.robot().to_string(),
        obs_dim: controller.obs_dim(),
        act_dim: controller.act_dim(),
        joint_names: file.joint_names().to_vec(),
        action_scale: file.action_scale(),
        kind: controller.kind(),
        networks,
        blob_bytes: blob.len() as u64,
        training: file.training().clone(),
    };
    let mut json = serde_json::to_vec(&header).map_err(|e| PolicyError::HeaderJson {
        version: FORMAT_VERSION,
        reason: e.to_string(),
    })?;
    while !(PREFIX_LEN + json.len()).is_multiple_of(HEADER_ALIGN) {
        json.push(b' ');
    }
    if json.len() as u64 > MAX_HEADER_BYTES {
        return Err(PolicyError::HeaderTooLarge {
            limit: MAX_HEADER_BYTES,
            found: json.len() as u64,
        });
    }
    let total = (PREFIX_LEN + json.len() + blob.len() + CHECKSUM_LEN) as u64;
    if total > MAX_FILE_BYTES {
        return Err(PolicyError::FileTooLarge {
            limit: MAX_FILE_BYTES,
            found: total,
        });
    }
    let mut bytes = Vec::with_capacity(total as usize);
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(json.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&json);
    bytes.extend_from_slice(&blob);
    Ok(seal(bytes))
}

/// Appends the SHA-256 of `body`.
pub(crate) fn seal(mut body: Vec<u8>) -> Vec<u8> {
    let digest = Sha256::digest(&body);
    body.extend_from_slice(&digest);
    body
}

fn push_floats(blob: &mut Vec<u8>, values: &[f32]) {
    blob.extend(values.iter().flat_map(|v| v.to_le_bytes()));
}

pub(crate) fn decode(bytes: &[u8], expect: &RobotSpec) -> Result<PolicyFile, PolicyError> {
    let len = bytes.len() as u64;
    if len > MAX_FILE_BYTES {
        return Err(PolicyError::FileTooLarge {
            limit: MAX_FILE_BYTES,
            found: len,
        });
    }
    let truncated = |what, expected: u64| PolicyError::Truncated {
        what,
        expected,
        found: len,
    };
    if bytes.len() < PREFIX_LEN {
        return Err(truncated(
            "magic, version and header length",
            PREFIX_LEN as u64,
        ));
    }
    let magic = &bytes[..8];
    if magic != MAGIC {
        return Err(PolicyError::BadMagic {
            expected: MAGIC.escape_ascii().to_string(),
            found: magic.escape_ascii().to_string(),
        });
    }
    let version = read_u32(bytes, 8);
    if version != FORMAT_VERSION {
        return Err(PolicyError::UnsupportedVersion {
            supported: FORMAT_VERSION,
            found: version,
        });
    }
    let header_len = u64::from(read_u32(bytes, 12));
    if header_len > MAX_HEADER_BYTES {
        return Err(PolicyError::HeaderTooLarge {
            limit: MAX_HEADER_BYTES,
            found: header_len,
        });
    }
    let header_end = PREFIX_LEN as u64 + header_len;
    if len < header_end {
        return Err(truncated("header", header_end));
    }
    let header_bytes = &bytes[PREFIX_LEN..header_end as usize];
    let text = std::str::from_utf8(header_bytes).map_err(|e| PolicyError::HeaderNotUtf8 {
        valid_up_to: e.valid_up_to(),
    })?;
    let header: Header = serde_json::from_str(text).map_err(|e| PolicyError::HeaderJson {
        version,
        reason: e.to_string(),
    })?;
    let total = header_end
        .saturating_add(header.blob_bytes)
        .saturating_add(CHECKSUM_LEN as u64);
    if total > MAX_FILE_BYTES {
        return Err(PolicyError::FileTooLarge {
            limit: MAX_FILE_BYTES,
            found: total,
        });
    }
    if len < total {
        return Err(truncated("header, blob and checksum", total));
    }
    if len > total {
        return Err(PolicyError::TrailingBytes {
            expected: total,
            found: len,
        });
    }
    let (body, stored) = bytes.split_at(bytes.len() - CHECKSUM_LEN);
    let computed = Sha256::digest(body);
    if computed.as_slice() != stored {
        return Err(PolicyError::ChecksumMismatch {
            stored: hex::encode(stored),
            computed: hex::encode(computed),
        });
    }
    header_checks::build(header, &body[header_end as usize..], expect)
}

fn read_u32(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}
