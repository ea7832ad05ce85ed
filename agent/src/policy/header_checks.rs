//! The meaning checks of a policy file whose framing and checksum already passed: the header against the robot,
//! roles against the kind, tensor ranges against the widths and the blob; then the networks are read and built.

use super::controller::{Controller, Kind};
use super::error::PolicyError;
use super::file::{PolicyFile, RobotSpec};
use super::header::{Header, NetworkEntry, Role};
use super::mlp::{check_widths, Layer, Mlp, Normaliser};

/// Checks the header's meaning against the robot and the blob, then builds the controller.
pub(crate) fn build(
    header: Header,
    blob: &[u8],
    expect: &RobotSpec,
) -> Result<PolicyFile, PolicyError> {
    if header.robot != expect.name {
        return Err(PolicyError::RobotMismatch {
            expected: expect.name.clone(),
            found: header.robot,
        });
    }
    if header.obs_dim != expect.obs_dim {
        return Err(PolicyError::ObsDimMismatch {
            expected: expect.obs_dim,
            found: header.obs_dim,
        });
    }
    if header.act_dim != expect.act_dim {
        return Err(PolicyError::ActDimMismatch {
            expected: expect.act_dim,
            found: header.act_dim,
        });
    }
    check_roles(&header)?;
    check_layout(&header)?;
    let mut mlps = Vec::with_capacity(header.networks.len());
    for entry in &header.networks {
        let invalid = |reason: String| PolicyError::InvalidNetwork {
            network: entry.name.clone(),
            reason,
        };
        if entry.widths[0] != header.obs_dim {
            return Err(invalid(format!(
                "input width {} does not match obs_dim {}",
                entry.widths[0], header.obs_dim
            )));
        }
        let out = entry.widths[entry.widths.len() - 1];
        if entry.role != Role::Selector && out != header.act_dim {
            return Err(invalid(format!(
                "output width {out} does not match act_dim {}",
                header.act_dim
            )));
        }
        mlps.push(read_network(entry, blob)?);
    }
    let controller = match header.kind {
        Kind::Single => Controller::single(mlps.remove(0)),
        Kind::Hierarchical => {
            let selector = mlps.remove(0);
            Controller::hierarchical(selector, mlps)?
        }
    };
    PolicyFile::new(
        header.robot,
        header.joint_names,
        header.action_scale,
        controller,
        header.training,
    )
}

fn check_roles(header: &Header) -> Result<(), PolicyError> {
    let roles: Vec<Role> = header.networks.iter().map(|n| n.role).collect();
    let ok = match header.kind {
        Kind::Single => roles == [Role::Actor],
        Kind::Hierarchical => {
            roles.len() >= 2
                && roles[0] == Role::Selector
                && roles[1..].iter().all(|&r| r == Role::Skill)
        }
    };
    if !ok {
        let wanted = match header.kind {
            Kind::Single => "exactly one network with role \"actor\"",
            Kind::Hierarchical => {
                "one \"selector\" network followed by one or more \"skill\" networks"
            }
        };
        return Err(PolicyError::InvalidController {
            reason: format!(
                "kind {:?} needs {wanted}, found roles {roles:?}",
                header.kind
            ),
        });
    }
    for (i, a) in header.networks.iter().enumerate() {
        if header.networks[..i].iter().any(|b| b.name == a.name) {
            return Err(PolicyError::InvalidController {
                reason: format!("network name {:?} appears twice", a.name),
            });
        }
    }
    Ok(())
}

/// Every network's byte range matches its widths, is f32-aligned, inside the blob, and the ranges tile the blob.
fn check_layout(header: &Header) -> Result<(), PolicyError> {
    let mut ranges = Vec::with_capacity(header.networks.len());
    for entry in &header.networks {
        let layout = |reason: String| PolicyError::BlobLayout {
            network: entry.name.clone(),
            reason,
        };
        check_widths(&entry.name, &entry.widths)?;
        let needed = entry
            .needed_bytes()
            .ok_or_else(|| layout(format!("widths {:?} overflow a byte count", entry.widths)))?;
        if entry.length != needed {
            return Err(layout(format!(
                "widths {:?}{} need {needed} bytes, entry says length {}",
                entry.widths,
                if entry.normaliser.is_some() {
                    " with normaliser"
                } else {
                    ""
                },
                entry.length
            )));
        }
        if !entry.offset.is_multiple_of(4) {
            return Err(layout(format!(
                "offset {} is not a multiple of 4",
                entry.offset
            )));
        }
        let end = entry.offset.saturating_add(entry.length);
        if end > header.blob_bytes {
            return Err(layout(format!(
                "bytes {}..{end} lie outside the blob of {} bytes",
                entry.offset, header.blob_bytes
            )));
        }
        ranges.push((entry.offset, end, &entry.name));
    }
    ranges.sort();
    for pair in ranges.windows(2) {
        if pair[1].0 < pair[0].1 {
            return Err(PolicyError::BlobLayout {
                network: pair[1].2.clone(),
                reason: format!(
                    "bytes {}..{} overlap network {:?} at {}..{}",
                    pair[1].0, pair[1].1, pair[0].2, pair[0].0, pair[0].1
                ),
            });
        }
    }
    let needed: u64 = ranges.iter().map(|r| r.1 - r.0).sum();
    if needed != header.blob_bytes {
        return Err(PolicyError::BlobLength {
            declared: header.blob_bytes,
            needed,
        });
    }
    Ok(())
}

/// Reads one network's tensors (range already checked by `check_layout`).
fn read_network(entry: &NetworkEntry, blob: &[u8]) -> Result<Mlp, PolicyError> {
    let mut floats = blob[entry.offset as usize..(entry.offset + entry.length) as usize]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
    let mut take = |n: usize| -> Vec<f32> { floats.by_ref().take(n).collect() };
    let input = entry.widths[0];
    let normaliser = entry.normaliser.map(|norm| Normaliser {
        mean: take(input),
        std: take(input),
        clip: norm.clip,
    });
    let layers = entry
        .widths
        .windows(2)
        .map(|w| Layer {
            weights: take(w[0] * w[1]),
            bias: take(w[1]),
        })
        .collect();
    Mlp::new(
        entry.name.clone(),
        entry.widths.clone(),
        entry.activation,
        normaliser,
        layers,
    )
}
