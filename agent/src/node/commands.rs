//! The command queryable's logic: decode, replay/expiry check, lease check (e-stop exempt), lease operations, argument
//! checks for sim disturbances, and the runtime call. Every well-formed request gets an ack or a refusal with a reason.

use crate::lease::LeaseError;
use crate::link::Command;
use crate::mcap_recorder::Topic;
use crate::protocol::messages::MAX_COMMAND_BYTES;
use crate::protocol::{
    decode, encode, Auth, CommandReply, CommandRequest, CommandResult, LeaseGrant, RefusalCode,
    WireCommand, VERSION,
};
use crate::replay::StaleError;

use super::shared::{lock, unix_ms, Shared};

fn refused(code: RefusalCode, reason: impl ToString) -> CommandResult {
    CommandResult::Refused {
        code,
        reason: reason.to_string(),
    }
}

pub(crate) fn stale_code(e: &StaleError) -> RefusalCode {
    match e {
        StaleError::Expired(_) => RefusalCode::Expired,
        StaleError::TooFarAhead(..) => RefusalCode::ExpiryTooFar,
        StaleError::StaleSeq { .. } => RefusalCode::StaleSeq,
        StaleError::BadOperator => RefusalCode::InvalidArgument,
    }
}

pub(crate) fn lease_code(e: &LeaseError) -> RefusalCode {
    match e {
        LeaseError::Held { .. } => RefusalCode::LeaseHeld,
        LeaseError::NotHeld => RefusalCode::LeaseRequired,
        LeaseError::BadToken { .. } => RefusalCode::BadLease,
        LeaseError::BadTtl(_) => RefusalCode::InvalidArgument,
    }
}

/// Replay/expiry then lease check shared by commands and policy operations; `Err` is the refusal.
pub(crate) fn admit(
    sh: &Shared,
    auth: &Auth,
    needs_lease: bool,
    now: u64,
) -> Result<(), (RefusalCode, String)> {
    lock(&sh.guard)
        .check(auth, now)
        .map_err(|e| (stale_code(&e), e.to_string()))?;
    if needs_lease {
        lock(&sh.lease)
            .check(&auth.operator, auth.lease.as_deref(), now)
            .map_err(|e| (lease_code(&e), e.to_string()))?;
    }
    Ok(())
}

/// Handles one `cmd` query payload: `Ok` is a [`CommandReply`], `Err` an error reply for an undecodable payload.
pub(crate) fn handle(sh: &Shared, bytes: &[u8]) -> Result<Vec<u8>, Vec<u8>> {
    let req: CommandRequest = decode(bytes, MAX_COMMAND_BYTES).map_err(|e| sh.bad(&e))?;
    sh.record(Topic::Command, bytes);
    let result = execute(sh, &req);
    sh.counters
        .bump_refused(matches!(result, CommandResult::Refused { .. }));
    let reply = encode(&CommandReply {
        v: VERSION,
        seq: req.auth.seq,
        result,
    });
    sh.record(Topic::CommandReply, &reply);
    Ok(reply)
}

fn execute(sh: &Shared, req: &CommandRequest) -> CommandResult {
    let now = unix_ms();
    let auth = &req.auth;
    if let Err((code, reason)) = admit(sh, auth, !req.command.lease_free(), now) {
        return refused(code, reason);
    }
    let lease_ack = |grant: Result<LeaseGrant, LeaseError>| match grant {
        Ok(g) => {
            let s = sh.link.snapshot();
            CommandResult::Ack {
                tick: s.tick,
                mode: s.mode,
                lease: Some(g),
            }
        }
        Err(e) => refused(lease_code(&e), e),
    };
    let op = auth.operator.as_str();
    let cmd = match &req.command {
        WireCommand::LeaseAcquire { ttl_ms } => {
            return lease_ack(lock(&sh.lease).acquire(op, *ttl_ms, now))
        }
        WireCommand::LeaseRenew { ttl_ms } => {
            return lease_ack(lock(&sh.lease).renew(op, auth.lease.as_deref(), *ttl_ms, now))
        }
        WireCommand::LeaseRelease => {
            let released = lock(&sh.lease).release(op, auth.lease.as_deref(), now);
            return match released {
                Ok(()) => {
                    let s = sh.link.snapshot();
                    CommandResult::Ack {
                        tick: s.tick,
                        mode: s.mode,
                        lease: None,
                    }
                }
                Err(e) => refused(lease_code(&e), e),
            };
        }
        WireCommand::LeaseTakeOver { ttl_ms } => {
            let taken = lock(&sh.lease).take_over(op, *ttl_ms, now);
            if let Ok((_, Some(from))) = &taken {
                sh.event(crate::link::EventKind::LeaseTakenOver {
                    from: from.clone(),
                    to: op.to_string(),
                });
            }
            return lease_ack(taken.map(|(g, _)| g));
        }
        WireCommand::Recover => Command::Recover,
        WireCommand::Damp => Command::Damp,
        WireCommand::Stand => Command::Stand,
        WireCommand::Estop => Command::Estop,
        WireCommand::Rearm => Command::Rearm,
        WireCommand::Disturb { disturbance } => {
            if let Err(reason) = disturbance.validate() {
                return refused(RefusalCode::InvalidArgument, reason);
            }
            Command::Disturb(disturbance.clone())
        }
    };
    match sh.link.command(cmd, sh.link_timeout) {
        Ok(applied) => CommandResult::Ack {
            tick: applied.tick,
            mode: applied.mode,
            lease: None,
        },
        Err(r) => refused(RefusalCode::Runtime, r.reason),
    }
}
