//! Stale-request protection: every command and policy operation carries a per-operator sequence number and an absolute
//! expiry. A request is refused if it has expired, if its expiry is implausibly far ahead (it would stay replayable), or
//! if its sequence number is not above the last one accepted from that operator. Pure logic over a caller-supplied
//! clock (unix ms).
//!
//! The table remembers at most `capacity` operators and forgets the least recently seen; a forgotten operator's old
//! requests can then only be replayed until their expiry, which is at most `max_ahead_ms` after they were sent.

use std::collections::HashMap;

use crate::protocol::Auth;

/// Longest operator name (bytes).
pub const MAX_OPERATOR_LEN: usize = 64;

/// Why a request was refused as stale.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StaleError {
    #[error("request expired {0} ms ago")]
    Expired(u64),
    #[error("expiry is {0} ms ahead; the limit is {1} ms")]
    TooFarAhead(u64, u64),
    #[error("sequence number {seq} is not above {last}, the last accepted from this operator")]
    StaleSeq { seq: u64, last: u64 },
    #[error("operator name must be 1..={MAX_OPERATOR_LEN} printable characters")]
    BadOperator,
}

/// Per-operator sequence numbers plus the expiry rule.
pub struct ReplayGuard {
    last: HashMap<String, (u64, u64)>,
    max_ahead_ms: u64,
    capacity: usize,
}

impl ReplayGuard {
    pub fn new(max_ahead_ms: u64, capacity: usize) -> ReplayGuard {
        ReplayGuard {
            last: HashMap::new(),
            max_ahead_ms,
            capacity: capacity.max(1),
        }
    }

    /// Accepts the request (recording its sequence number) or says why not.
    pub fn check(&mut self, auth: &Auth, now_ms: u64) -> Result<(), StaleError> {
        let op = &auth.operator;
        if op.is_empty() || op.len() > MAX_OPERATOR_LEN || op.chars().any(char::is_control) {
            return Err(StaleError::BadOperator);
        }
        if auth.expires_at_ms <= now_ms {
            return Err(StaleError::Expired(now_ms - auth.expires_at_ms));
        }
        let ahead = auth.expires_at_ms - now_ms;
        if ahead > self.max_ahead_ms {
            return Err(StaleError::TooFarAhead(ahead, self.max_ahead_ms));
        }
        if let Some(&(last, _)) = self.last.get(op) {
            if auth.seq <= last {
                return Err(StaleError::StaleSeq {
                    seq: auth.seq,
                    last,
                });
            }
        } else if self.last.len() >= self.capacity {
            if let Some(oldest) = self
                .last
                .iter()
                .min_by_key(|(_, (_, seen))| *seen)
                .map(|(k, _)| k.clone())
            {
                self.last.remove(&oldest);
            }
        }
        self.last.insert(op.clone(), (auth.seq, now_ms));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn auth(op: &str, seq: u64, expires_at_ms: u64) -> Auth {
        Auth {
            seq,
            expires_at_ms,
            operator: op.into(),
            lease: None,
        }
    }

    #[test]
    fn replayed_and_reordered_requests_are_refused_per_operator() {
        let mut g = ReplayGuard::new(10_000, 8);
        assert_eq!(g.check(&auth("ann", 5, 2000), 1000), Ok(()));
        assert_eq!(
            g.check(&auth("ann", 5, 2000), 1001),
            Err(StaleError::StaleSeq { seq: 5, last: 5 })
        );
        assert_eq!(
            g.check(&auth("ann", 4, 2000), 1001),
            Err(StaleError::StaleSeq { seq: 4, last: 5 })
        );
        // Another operator has its own sequence.
        assert_eq!(g.check(&auth("bob", 1, 2000), 1001), Ok(()));
        assert_eq!(g.check(&auth("ann", 6, 2000), 1002), Ok(()));
    }

    #[test]
    fn expired_and_far_future_requests_are_refused() {
        let mut g = ReplayGuard::new(10_000, 8);
        assert_eq!(
            g.check(&auth("ann", 1, 1000), 1500),
            Err(StaleError::Expired(500))
        );
        assert_eq!(
            g.check(&auth("ann", 1, 1500), 1500),
            Err(StaleError::Expired(0))
        );
        assert_eq!(
            g.check(&auth("ann", 1, 20_000), 1500),
            Err(StaleError::TooFarAhead(18_500, 10_000))
        );
        // Refused requests do not consume the sequence number.
        assert_eq!(g.check(&auth("ann", 1, 2000), 1500), Ok(()));
        assert_eq!(
            g.check(&auth("", 1, 2000), 1500),
            Err(StaleError::BadOperator)
        );
        assert_eq!(
            g.check(&auth("a\nb", 1, 2000), 1500),
            Err(StaleError::BadOperator)
        );
    }

    #[test]
    fn the_table_is_bounded_and_forgets_the_least_recent_operator() {
        let mut g = ReplayGuard::new(10_000, 2);
        assert_eq!(g.check(&auth("a", 1, 5000), 100), Ok(()));
        assert_eq!(g.check(&auth("b", 1, 5000), 200), Ok(()));
        assert_eq!(g.check(&auth("c", 1, 5000), 300), Ok(()));
        assert_eq!(g.last.len(), 2);
        assert!(!g.last.contains_key("a"));
        assert!(g.check(&auth("b", 1, 5000), 400).is_err());
    }
}
