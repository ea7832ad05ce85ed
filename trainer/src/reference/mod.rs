//! Scripted references and imitation: the controllers a learnt skill is warm-started on and must beat (pose
//! trackers, the balance tracker, the roll-over, the tilt rule), the search that tunes the stand-up reference to a
//! robot, and the bridge that makes any policy an imitation teacher.

pub mod roll_over;
pub mod scripted;
pub mod teacher;
pub mod tilt_switch;
pub mod tune;

/// A scripted reference's settings out of range, or a reference that cannot be built from them; the message names
/// the offending values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidReference(pub String);
