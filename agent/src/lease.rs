//! The command lease: at most one operator may command a robot at a time. Acquire (when free, expired or already
//! ours), renew by heartbeat, release, or take over explicitly (the caller announces it with an event). Pure logic over
//! a caller-supplied clock (unix ms) so every rule is unit-tested without waiting.

use std::collections::hash_map::RandomState;
use std::hash::BuildHasher;

use crate::protocol::LeaseGrant;

/// Shortest and longest lease a request may ask for (ms).
pub const MIN_TTL_MS: u64 = 200;
pub const MAX_TTL_MS: u64 = 60_000;

/// Why a lease operation or a leased command is refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LeaseError {
    #[error(
        "lease held by {holder:?} for {remaining_ms} ms more; take over explicitly to override"
    )]
    Held { holder: String, remaining_ms: u64 },
    #[error("no lease is held on this robot; acquire one first")]
    NotHeld,
    #[error("lease token does not match the current lease of {holder:?}")]
    BadToken { holder: String },
    #[error("lease ttl {0} ms is outside {MIN_TTL_MS}..={MAX_TTL_MS} ms")]
    BadTtl(u64),
}

#[derive(Clone, Debug)]
struct Lease {
    holder: String,
    token: String,
    expires_at_ms: u64,
}

impl Lease {
    fn grant(&self) -> LeaseGrant {
        LeaseGrant {
            holder: self.holder.clone(),
            token: self.token.clone(),
            expires_at_ms: self.expires_at_ms,
        }
    }
}

/// The lease of one robot.
pub struct LeaseTable {
    current: Option<Lease>,
    keys: RandomState,
    issued: u64,
}

impl Default for LeaseTable {
    fn default() -> Self {
        LeaseTable::new()
    }
}

impl LeaseTable {
    pub fn new() -> LeaseTable {
        LeaseTable {
            current: None,
            keys: RandomState::new(),
            issued: 0,
        }
    }

    /// 128 unguessable-enough bits per token: the lease guards against mistakes, not attackers (Zenoh ACLs do that).
    fn token(&mut self) -> String {
        self.issued += 1;
        let a = self.keys.hash_one((self.issued, 0u8));
        let b = self.keys.hash_one((self.issued, 1u8));
        format!("{a:016x}{b:016x}")
    }

    fn live(&self, now_ms: u64) -> Option<&Lease> {
        self.current.as_ref().filter(|l| l.expires_at_ms > now_ms)
    }

    /// The current holder, if the lease has not run out.
    pub fn holder(&self, now_ms: u64) -> Option<LeaseGrant> {
        self.live(now_ms).map(Lease::grant)
    }

    fn ttl(ttl_ms: u64) -> Result<u64, LeaseError> {
        if (MIN_TTL_MS..=MAX_TTL_MS).contains(&ttl_ms) {
            Ok(ttl_ms)
        } else {
            Err(LeaseError::BadTtl(ttl_ms))
        }
    }

    /// Takes the lease if it is free or expired; the holder re-acquiring keeps its token and extends it.
    pub fn acquire(
        &mut self,
        operator: &str,
        ttl_ms: u64,
        now_ms: u64,
    ) -> Result<LeaseGrant, LeaseError> {
        let ttl = Self::ttl(ttl_ms)?;
        match self.live(now_ms) {
            Some(l) if l.holder != operator => Err(LeaseError::Held {
                holder: l.holder.clone(),
                remaining_ms: l.expires_at_ms - now_ms,
            }),
            Some(_) => self.extend(ttl, now_ms),
            None => Ok(self.install(operator, ttl, now_ms)),
        }
    }

    /// The heartbeat: extends the holder's lease to `now + ttl`.
    pub fn renew(
        &mut self,
        operator: &str,
        token: Option<&str>,
        ttl_ms: u64,
        now_ms: u64,
    ) -> Result<LeaseGrant, LeaseError> {
        let ttl = Self::ttl(ttl_ms)?;
        self.check(operator, token, now_ms)?;
        self.extend(ttl, now_ms)
    }

    /// Gives the lease up; only its holder can.
    pub fn release(
        &mut self,
        operator: &str,
        token: Option<&str>,
        now_ms: u64,
    ) -> Result<(), LeaseError> {
        self.check(operator, token, now_ms)?;
        self.current = None;
        Ok(())
    }

    /// Takes the lease whoever holds it. Returns the new grant and the operator it was taken from (if another one held a
    /// live lease), which the caller must announce.
    pub fn take_over(
        &mut self,
        operator: &str,
        ttl_ms: u64,
        now_ms: u64,
    ) -> Result<(LeaseGrant, Option<String>), LeaseError> {
        let ttl = Self::ttl(ttl_ms)?;
        let previous = self
            .live(now_ms)
            .map(|l| l.holder.clone())
            .filter(|h| h != operator);
        Ok((self.install(operator, ttl, now_ms), previous))
    }

    /// Whether `operator` with `token` holds the live lease now.
    pub fn check(
        &self,
        operator: &str,
        token: Option<&str>,
        now_ms: u64,
    ) -> Result<(), LeaseError> {
        let lease = self.live(now_ms).ok_or(LeaseError::NotHeld)?;
        if lease.holder != operator {
            return Err(LeaseError::Held {
                holder: lease.holder.clone(),
                remaining_ms: lease.expires_at_ms - now_ms,
            });
        }
        if token != Some(lease.token.as_str()) {
            return Err(LeaseError::BadToken {
                holder: lease.holder.clone(),
            });
        }
        Ok(())
    }

    fn install(&mut self, operator: &str, ttl: u64, now_ms: u64) -> LeaseGrant {
        let lease = Lease {
            holder: operator.to_string(),
            token: self.token(),
            expires_at_ms: now_ms + ttl,
        };
        let grant = lease.grant();
        self.current = Some(lease);
        grant
    }

    fn extend(&mut self, ttl: u64, now_ms: u64) -> Result<LeaseGrant, LeaseError> {
        let lease = self.current.as_mut().ok_or(LeaseError::NotHeld)?;
        lease.expires_at_ms = now_ms + ttl;
        Ok(lease.grant())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_lease_refuses_others_until_it_expires() {
        let mut t = LeaseTable::new();
        let ann = t.acquire("ann", 1000, 0).expect("free lease");
        assert_eq!(ann.expires_at_ms, 1000);
        assert_eq!(
            t.acquire("bob", 1000, 400),
            Err(LeaseError::Held {
                holder: "ann".into(),
                remaining_ms: 600
            })
        );
        assert!(matches!(
            t.check("bob", Some(&ann.token), 400),
            Err(LeaseError::Held { .. })
        ));
        // Expired: bob gets it with a different token, ann's token stops working.
        let bob = t.acquire("bob", 1000, 1000).expect("expired lease is free");
        assert_ne!(bob.token, ann.token);
        assert!(t.check("ann", Some(&ann.token), 1001).is_err());
        assert_eq!(t.check("bob", Some(&bob.token), 1001), Ok(()));
    }

    #[test]
    fn renewing_extends_and_needs_the_token() {
        let mut t = LeaseTable::new();
        let g = t.acquire("ann", 1000, 0).expect("free lease");
        assert!(matches!(
            t.renew("ann", Some("wrong"), 1000, 500),
            Err(LeaseError::BadToken { .. })
        ));
        assert_eq!(
            t.renew("ann", None, 1000, 500).map(|_| ()),
            Err(LeaseError::BadToken {
                holder: "ann".into()
            })
        );
        let r = t
            .renew("ann", Some(&g.token), 1000, 900)
            .expect("holder renews");
        assert_eq!(
            (r.token.as_str(), r.expires_at_ms),
            (g.token.as_str(), 1900)
        );
        assert_eq!(t.check("ann", Some(&g.token), 1500), Ok(()));
        assert_eq!(
            t.renew("ann", Some(&g.token), 1000, 1900).map(|_| ()),
            Err(LeaseError::NotHeld)
        );
        assert_eq!(
            t.acquire("ann", 10, 0).map(|_| ()),
            Err(LeaseError::BadTtl(10))
        );
        assert_eq!(
            t.acquire("ann", 60_001, 0).map(|_| ()),
            Err(LeaseError::BadTtl(60_001))
        );
    }

    #[test]
    fn release_frees_the_lease_for_others() {
        let mut t = LeaseTable::new();
        let g = t.acquire("ann", 5000, 0).expect("free lease");
        assert!(t.release("bob", Some(&g.token), 10).is_err());
        assert_eq!(t.release("ann", Some(&g.token), 10), Ok(()));
        assert_eq!(t.holder(10), None);
        assert!(t.acquire("bob", 5000, 20).is_ok());
    }

    #[test]
    fn take_over_reports_whom_it_took_the_lease_from() {
        let mut t = LeaseTable::new();
        let ann = t.acquire("ann", 5000, 0).expect("free lease");
        let (bob, from) = t.take_over("bob", 5000, 100).expect("take over");
        assert_eq!(from.as_deref(), Some("ann"));
        assert_eq!(t.holder(100).map(|g| g.holder), Some("bob".into()));
        assert!(t.check("ann", Some(&ann.token), 200).is_err());
        assert_eq!(t.check("bob", Some(&bob.token), 200), Ok(()));
        // Taking over a free or own lease takes it from nobody.
        assert_eq!(t.take_over("bob", 5000, 200).map(|(_, f)| f), Ok(None));
        assert_eq!(t.take_over("cy", 5000, 99_999).map(|(_, f)| f), Ok(None));
    }
}
