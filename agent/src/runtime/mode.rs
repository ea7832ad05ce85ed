//! Operating modes and the one table that says which command moves the robot from which mode to which.

/// What the control thread is doing with the joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// PD with zero stiffness: joints are only damped (`τ = −kd·q̇`). The safe default.
    Damp,
    /// Interpolate to the standing posture, then hold it.
    Stand,
    /// The fall-recovery policy (ARS) drives the joints.
    Recover,
    /// Latched stop (damping only); nothing but `rearm` leaves it.
    Estop,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Damp => "damp",
            Mode::Stand => "stand",
            Mode::Recover => "recover",
            Mode::Estop => "estop",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A request to change mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeRequest {
    Damp,
    Stand,
    Recover,
    Estop,
    Rearm,
}

/// Why a mode request was refused; `Copy` so that the control thread can answer without allocating.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeRefusal {
    /// The e-stop is latched; only `rearm` is accepted.
    Estopped,
    /// `recover` without a policy loaded.
    NoPolicy,
    /// `rearm` while not e-stopped.
    NotEstopped,
}

/// The transition table: the mode after `req` in `from`, or why not. `has_policy`: a recovery policy is loaded.
///
/// | from \ request | damp | stand | recover            | estop | rearm        |
/// |----------------|------|-------|--------------------|-------|--------------|
/// | damp           | damp | stand | recover (policy)   | estop | NotEstopped  |
/// | stand          | damp | stand | recover (policy)   | estop | NotEstopped  |
/// | recover        | damp | stand | recover            | estop | NotEstopped  |
/// | estop          | Estopped | Estopped | Estopped    | estop | damp         |
pub fn transition(from: Mode, req: ModeRequest, has_policy: bool) -> Result<Mode, ModeRefusal> {
    use ModeRequest as R;
    match (from, req) {
        // E-stop is accepted in every mode, and again while latched.
        (_, R::Estop) => Ok(Mode::Estop),
        (Mode::Estop, R::Rearm) => Ok(Mode::Damp),
        (Mode::Estop, _) => Err(ModeRefusal::Estopped),
        (_, R::Rearm) => Err(ModeRefusal::NotEstopped),
        (_, R::Damp) => Ok(Mode::Damp),
        (_, R::Stand) => Ok(Mode::Stand),
        (_, R::Recover) if has_policy => Ok(Mode::Recover),
        (_, R::Recover) => Err(ModeRefusal::NoPolicy),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODES: [Mode; 4] = [Mode::Damp, Mode::Stand, Mode::Recover, Mode::Estop];
    const REQS: [ModeRequest; 5] = [
        ModeRequest::Damp,
        ModeRequest::Stand,
        ModeRequest::Recover,
        ModeRequest::Estop,
        ModeRequest::Rearm,
    ];

    #[test]
    fn the_table() {
        use Mode::*;
        use ModeRefusal as X;
        // Rows: from; columns: damp, stand, recover, estop, rearm (with a policy loaded).
        let expected: [[Result<Mode, ModeRefusal>; 5]; 4] = [
            [
                Ok(Damp),
                Ok(Stand),
                Ok(Recover),
                Ok(Estop),
                Err(X::NotEstopped),
            ],
            [
                Ok(Damp),
                Ok(Stand),
                Ok(Recover),
                Ok(Estop),
                Err(X::NotEstopped),
            ],
            [
                Ok(Damp),
                Ok(Stand),
                Ok(Recover),
                Ok(Estop),
                Err(X::NotEstopped),
            ],
            [
                Err(X::Estopped),
                Err(X::Estopped),
                Err(X::Estopped),
                Ok(Estop),
                Ok(Damp),
            ],
        ];
        for (i, from) in MODES.into_iter().enumerate() {
            for (j, req) in REQS.into_iter().enumerate() {
                assert_eq!(
                    transition(from, req, true),
                    expected[i][j],
                    "{from:?} {req:?}"
                );
            }
        }
    }

    #[test]
    fn recover_needs_a_policy_but_estop_is_checked_first() {
        for from in [Mode::Damp, Mode::Stand] {
            assert_eq!(
                transition(from, ModeRequest::Recover, false),
                Err(ModeRefusal::NoPolicy)
            );
        }
        assert_eq!(
            transition(Mode::Estop, ModeRequest::Recover, false),
            Err(ModeRefusal::Estopped)
        );
    }

    #[test]
    fn only_rearm_leaves_estop() {
        for req in REQS {
            for has_policy in [false, true] {
                let to = transition(Mode::Estop, req, has_policy);
                let left = matches!(to, Ok(m) if m != Mode::Estop);
                assert_eq!(left, req == ModeRequest::Rearm, "{req:?}");
            }
        }
    }
}
