//! What a caller can ask of the runtime, and the answers: an [`Applied`] naming the tick, or a [`Refusal`] a human
//! can read. Inside, requests and replies are `Copy`-sized messages with a request id and no heap data.

use super::mode::{Mode, ModeRefusal, ModeRequest};

/// An operator command.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Recover,
    Damp,
    Stand,
    /// Accepted in every mode; latched until `Rearm`.
    Estop,
    /// Leaves e-stop (to damp).
    Rearm,
    /// Simulator only: a hardware backend refuses with a reason.
    Disturb(sim::Disturbance),
}

/// Why a command was not applied. `Display` is a sentence for the operator.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    #[error("e-stop is latched: send rearm first")]
    Estopped,
    #[error("no policy loaded: deploy one before recover")]
    NoPolicy,
    #[error("rearm refused: the robot is not e-stopped")]
    NotEstopped,
    #[error("refused by a non-simulated robot: {0}")]
    NotSimulated(String),
    #[error("no previous policy to roll back to")]
    NoPrevious,
    #[error("not confirmed within the timeout (it may still be applied at a later tick)")]
    Timeout,
    #[error("invalid request: {0}")]
    Invalid(String),
    #[error("robot backend error: {0}")]
    Backend(String),
    #[error("the control loop has stopped")]
    ShutDown,
}

/// A request took effect at the start of `tick`; `mode` is the mode from that tick on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Applied {
    pub tick: u64,
    pub mode: Mode,
}

/// What travels to the control thread.
#[derive(Clone, Debug)]
pub(crate) enum RtRequest {
    Mode(ModeRequest),
    Disturb(sim::Disturbance),
    Rollback,
}

#[derive(Debug)]
pub(crate) struct RtCommand {
    pub id: u64,
    pub req: RtRequest,
}

/// The control thread's refusals: static reasons only.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RtRefusal {
    Mode(ModeRefusal),
    NotSimulated(&'static str),
    Backend(&'static str),
    NoPrevious,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RtReply {
    pub id: u64,
    pub result: Result<Applied, RtRefusal>,
}

impl From<RtRefusal> for Refusal {
    fn from(r: RtRefusal) -> Refusal {
        match r {
            RtRefusal::Mode(ModeRefusal::Estopped) => Refusal::Estopped,
            RtRefusal::Mode(ModeRefusal::NoPolicy) => Refusal::NoPolicy,
            RtRefusal::Mode(ModeRefusal::NotEstopped) => Refusal::NotEstopped,
            RtRefusal::NotSimulated(why) => Refusal::NotSimulated(why.to_string()),
            RtRefusal::Backend(why) => Refusal::Backend(why.to_string()),
            RtRefusal::NoPrevious => Refusal::NoPrevious,
        }
    }
}

impl Command {
    /// The control-thread request, after the checks that need no robot state (argument ranges).
    pub(crate) fn to_request(&self) -> Result<RtRequest, Refusal> {
        Ok(match self {
            Command::Recover => RtRequest::Mode(ModeRequest::Recover),
            Command::Damp => RtRequest::Mode(ModeRequest::Damp),
            Command::Stand => RtRequest::Mode(ModeRequest::Stand),
            Command::Estop => RtRequest::Mode(ModeRequest::Estop),
            Command::Rearm => RtRequest::Mode(ModeRequest::Rearm),
            Command::Disturb(d) => {
                d.validate().map_err(|e| Refusal::Invalid(e.0))?;
                RtRequest::Disturb(d.clone())
            }
        })
    }
}
