//! The policy queryable's logic: a chunked upload (each chunk at the next offset with its own SHA-256), a commit that
//! checks size and overall SHA-256, validates with `PolicyFile::from_bytes` and stages it for a swap at a tick
//! boundary, abort and rollback. Any failure leaves the running policy as it was.
//!
//! With trusted keys configured (`NodeConfig::trusted_keys`) a `begin` must carry an ed25519 signature by one of them
//! (refused up front otherwise: `signature_required`, or `bad_signature` for an untrusted signer), and the commit checks
//! it over the received bytes before the file is even parsed (`bad_signature`). Without trusted keys, signatures are
//! neither required nor checked.

use sha2::{Digest, Sha256};

use crate::link::EventKind;
use crate::policy::{PolicyFile, PolicySignature, MAX_FILE_BYTES};
use crate::protocol::transfer::{decode_policy_request, sha256_hex};
use crate::protocol::{
    encode, PolicyOp, PolicyReply, PolicyRequest, PolicyResult, RefusalCode, MAX_CHUNK_BYTES,
    VERSION,
};

use super::commands::admit;
use super::shared::{lock, unix_ms, Shared};

/// Longest policy id (bytes).
pub const MAX_POLICY_ID_LEN: usize = 128;

/// An upload in progress.
pub(crate) struct Upload {
    id: u64,
    operator: String,
    policy_id: String,
    size: u64,
    sha256: String,
    signature: Option<PolicySignature>,
    bytes: Vec<u8>,
}

fn refused(code: RefusalCode, reason: impl ToString) -> PolicyResult {
    PolicyResult::Refused {
        code,
        reason: reason.to_string(),
        expected_offset: None,
    }
}

fn is_hex64(s: &str) -> bool {
    s.len() == 64
        && s.bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// Handles one `policy` query payload: `Ok` is a [`PolicyReply`], `Err` an error reply.
pub(crate) fn handle(sh: &Shared, bytes: &[u8]) -> Result<Vec<u8>, Vec<u8>> {
    let req: PolicyRequest = decode_policy_request(bytes).map_err(|e| sh.bad(&e))?;
    let result = match admit(sh, &req.auth, true, unix_ms()) {
        Ok(()) => execute(sh, &req),
        Err((code, reason)) => refused(code, reason),
    };
    sh.counters
        .bump_refused(matches!(result, PolicyResult::Refused { .. }));
    Ok(encode(&PolicyReply {
        v: VERSION,
        seq: req.auth.seq,
        result,
    }))
}

fn execute(sh: &Shared, req: &PolicyRequest) -> PolicyResult {
    let operator = &req.auth.operator;
    let mut slot = lock(&sh.upload);
    // Only the operator who began an upload may continue it.
    let mine = |id: u64, slot: &Option<Upload>| -> Result<(), PolicyResult> {
        match slot {
            Some(u) if u.id == id && &u.operator == operator => Ok(()),
            _ => Err(refused(
                RefusalCode::BadUpload,
                format!("no upload {id} in progress for {operator}"),
            )),
        }
    };
    match &req.op {
        PolicyOp::Begin {
            policy_id,
            size,
            sha256,
            signature,
        } => {
            if policy_id.is_empty()
                || policy_id.len() > MAX_POLICY_ID_LEN
                || policy_id.chars().any(char::is_control)
            {
                return refused(
                    RefusalCode::InvalidArgument,
                    format!("policy id must be 1..={MAX_POLICY_ID_LEN} printable characters"),
                );
            }
            if *size == 0 || *size > MAX_FILE_BYTES {
                return refused(
                    RefusalCode::InvalidArgument,
                    format!("size {size} is outside 1..={MAX_FILE_BYTES} bytes"),
                );
            }
            if !is_hex64(sha256) {
                return refused(
                    RefusalCode::InvalidArgument,
                    "sha256 must be 64 lowercase hex digits",
                );
            }
            let signature = match signature.as_ref().map(PolicySignature::try_from) {
                None => None,
                Some(Ok(sig)) => Some(sig),
                Some(Err(e)) => return refused(RefusalCode::InvalidArgument, e),
            };
            if let Some(trusted) = &sh.trusted_keys {
                match &signature {
                    None => {
                        return refused(
                            RefusalCode::SignatureRequired,
                            format!(
                                "this robot only runs signed policies (trusted keys: {}); sign it with `trainer sign` and send its .sig",
                                trusted.key_ids()
                            ),
                        )
                    }
                    Some(sig) if !trusted.trusts(&sig.key_id) => {
                        return refused(
                            RefusalCode::BadSignature,
                            format!(
                                "signed by key {}, which this robot does not trust (trusted: {})",
                                sig.key_id,
                                trusted.key_ids()
                            ),
                        )
                    }
                    Some(_) => {}
                }
            }
            let id = sh
                .next_upload
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            *slot = Some(Upload {
                id,
                operator: operator.clone(),
                policy_id: policy_id.clone(),
                size: *size,
                sha256: sha256.clone(),
                signature,
                bytes: Vec::new(),
            });
            PolicyResult::Started {
                upload: id,
                max_chunk: MAX_CHUNK_BYTES as u64,
            }
        }
        PolicyOp::Chunk {
            upload,
            offset,
            data,
            sha256,
        } => {
            if let Err(r) = mine(*upload, &slot) {
                return r;
            }
            let Some(up) = slot.as_mut() else {
                return refused(RefusalCode::BadUpload, "no upload in progress");
            };
            let received = up.bytes.len() as u64;
            if *offset != received {
                return PolicyResult::Refused {
                    code: RefusalCode::BadUpload,
                    reason: format!("chunk at offset {offset}, expected {received}"),
                    expected_offset: Some(received),
                };
            }
            let chunk = data;
            if chunk.is_empty() || chunk.len() > MAX_CHUNK_BYTES {
                return refused(
                    RefusalCode::InvalidArgument,
                    format!(
                        "chunk of {} bytes is outside 1..={MAX_CHUNK_BYTES}",
                        chunk.len()
                    ),
                );
            }
            if sha256_hex(chunk) != *sha256 {
                return PolicyResult::Refused {
                    code: RefusalCode::Checksum,
                    reason: format!("chunk at offset {offset} fails its SHA-256; resend it"),
                    expected_offset: Some(received),
                };
            }
            if received + chunk.len() as u64 > up.size {
                return refused(
                    RefusalCode::BadUpload,
                    format!("chunk would exceed the announced size of {} bytes", up.size),
                );
            }
            up.bytes.extend_from_slice(chunk);
            PolicyResult::Received {
                upload: *upload,
                received: up.bytes.len() as u64,
            }
        }
        PolicyOp::Commit { upload } => {
            if let Err(r) = mine(*upload, &slot) {
                return r;
            }
            let Some(up) = slot.as_ref() else {
                return refused(RefusalCode::BadUpload, "no upload in progress");
            };
            if up.bytes.len() as u64 != up.size {
                return PolicyResult::Refused {
                    code: RefusalCode::BadUpload,
                    reason: format!("upload incomplete: {} of {} bytes", up.bytes.len(), up.size),
                    expected_offset: Some(up.bytes.len() as u64),
                };
            }
            // From here the upload is consumed whatever happens: a bad file will not become good.
            let Some(up) = slot.take() else {
                return refused(RefusalCode::BadUpload, "no upload in progress");
            };
            drop(slot);
            commit(sh, up)
        }
        PolicyOp::Abort { upload } => {
            if let Err(r) = mine(*upload, &slot) {
                return r;
            }
            *slot = None;
            PolicyResult::Aborted { upload: *upload }
        }
        PolicyOp::Rollback => {
            drop(slot);
            match sh.link.rollback_policy(sh.link_timeout) {
                Ok(applied) => PolicyResult::RolledBack {
                    policy_id: sh.link.policy_id(),
                    tick: applied.tick,
                },
                Err(r) => refused(RefusalCode::Runtime, r.reason),
            }
        }
    }
}

fn commit(sh: &Shared, up: Upload) -> PolicyResult {
    let digest = hex::encode(Sha256::digest(&up.bytes));
    if digest != up.sha256 {
        return refused(
            RefusalCode::Checksum,
            format!(
                "file SHA-256 is {digest}, the upload announced {}",
                up.sha256
            ),
        );
    }
    // Authenticity before parsing: an unsigned file is not even read.
    if let Some(trusted) = &sh.trusted_keys {
        let checked = match &up.signature {
            // `begin` refuses unsigned uploads already; kept so that no path skips the check.
            None => Err((
                RefusalCode::SignatureRequired,
                "the upload is unsigned".to_string(),
            )),
            Some(sig) => trusted
                .verify(&up.bytes, sig)
                .map_err(|e| (RefusalCode::BadSignature, e.to_string())),
        };
        if let Err((code, reason)) = checked {
            sh.event(EventKind::PolicyRejected {
                policy_id: up.policy_id.clone(),
                reason: reason.clone(),
            });
            return refused(code, reason);
        }
    }
    let policy = match PolicyFile::from_bytes(&up.bytes, &sh.spec) {
        Ok(p) => p,
        Err(e) => {
            let reason = e.to_string();
            sh.event(EventKind::PolicyRejected {
                policy_id: up.policy_id.clone(),
                reason: reason.clone(),
            });
            return refused(RefusalCode::BadPolicy, reason);
        }
    };
    let previous = sh.link.policy_id();
    match sh
        .link
        .stage_policy(up.policy_id.clone(), policy, sh.link_timeout)
    {
        Ok(applied) => PolicyResult::Staged {
            policy_id: up.policy_id,
            previous,
            tick: applied.tick,
        },
        Err(r) => refused(RefusalCode::Runtime, r.reason),
    }
}
