//! What evaluation, recording and imitation need of a policy: an action for an observation. The agent's
//! `Controller` (a trained network, or π_base's selector and skills) provides it, and so do the scripted references
//! that are not networks (`roll_over::RollOver`).

use agent::policy::{Controller, Scratch};
use sim::{ACTION_DIM, OBS_DIM};

pub trait Act: Sync {
    /// Per-thread working memory, made once per episode or batch so that acting never allocates.
    type Scratch: Send;
    fn scratch(&self) -> Self::Scratch;
    /// The raw action (before the env's clip) for one observation.
    fn act(&self, obs: &[f32; OBS_DIM], scratch: &mut Self::Scratch, out: &mut [f32; ACTION_DIM]);
}

impl Act for Controller {
    type Scratch = Scratch;

    fn scratch(&self) -> Scratch {
        Controller::scratch(self)
    }

    fn act(&self, obs: &[f32; OBS_DIM], scratch: &mut Scratch, out: &mut [f32; ACTION_DIM]) {
        Controller::act(self, obs, scratch, out);
    }
}
