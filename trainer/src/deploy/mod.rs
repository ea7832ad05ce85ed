//! Getting a policy onto robots: operator keys and signatures, and (feature `net`) the gated push over Zenoh.

#[cfg(feature = "net")]
pub mod push;
pub mod signing;
