//! Policy hot-swap. A policy is prepared off the control thread (validated, its scratch buffers allocated) and
//! arrives boxed through a lock-free queue; the control thread installs it between two ticks. The replaced policy is
//! kept for rollback, and the one it displaces goes back out through another queue, so the control thread never
//! frees memory.

use crossbeam_queue::ArrayQueue;

use crate::policy::{Controller, PolicyFile, RobotSpec, Scratch};

/// A policy ready to act: controller, its own buffers and the slot that names it.
pub struct LoadedPolicy {
    pub slot: u32,
    pub controller: Controller,
    pub scratch: Scratch,
}

/// Why a policy file that loaded cannot act on this robot; the message names both sides.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IncompatiblePolicy {
    #[error("policy is for robot {found:?}, this robot is {expected:?}")]
    Robot { found: String, expected: String },
    #[error(
        "policy maps {found_obs} observations to {found_act} actions, this robot needs {obs} to {act}"
    )]
    Dims {
        found_obs: usize,
        found_act: usize,
        obs: usize,
        act: usize,
    },
    #[error("policy action_scale is {found}, the action mapping uses {expected}")]
    ActionScale { found: f32, expected: f32 },
}

impl LoadedPolicy {
    /// Checks that `file` fits this robot and the shared action mapping, then allocates its buffers.
    pub fn prepare(
        slot: u32,
        file: PolicyFile,
        spec: &RobotSpec,
    ) -> Result<LoadedPolicy, IncompatiblePolicy> {
        let found = file.spec();
        if found.name != spec.name {
            return Err(IncompatiblePolicy::Robot {
                found: found.name,
                expected: spec.name.clone(),
            });
        }
        if found.obs_dim != spec.obs_dim || found.act_dim != spec.act_dim {
            return Err(IncompatiblePolicy::Dims {
                found_obs: found.obs_dim,
                found_act: found.act_dim,
                obs: spec.obs_dim,
                act: spec.act_dim,
            });
        }
        // The runtime maps actions with the one shared mapping (sim::action); a policy trained with another
        // scale would be driven wrongly.
        if (file.action_scale() - sim::action::ACTION_SCALE).abs() > 1e-6 {
            return Err(IncompatiblePolicy::ActionScale {
                found: file.action_scale(),
                expected: sim::action::ACTION_SCALE,
            });
        }
        let controller = file.into_controller();
        let scratch = controller.scratch();
        Ok(LoadedPolicy {
            slot,
            controller,
            scratch,
        })
    }
}

/// A staged policy with the id of the request that waits for its reply.
pub(crate) struct Staged {
    pub id: u64,
    pub policy: Box<LoadedPolicy>,
}

/// Where the retired policies go: room for this many between two drains by the handles.
pub(crate) const RETIRED_CAPACITY: usize = 16;
pub(crate) const STAGED_CAPACITY: usize = 4;

/// The control thread's acting and previous policies.
#[derive(Default)]
pub struct PolicySlots {
    current: Option<Box<LoadedPolicy>>,
    previous: Option<Box<LoadedPolicy>>,
}

impl PolicySlots {
    pub fn new(current: Option<Box<LoadedPolicy>>) -> PolicySlots {
        PolicySlots {
            current,
            previous: None,
        }
    }

    pub fn current(&mut self) -> Option<&mut LoadedPolicy> {
        self.current.as_deref_mut()
    }

    pub fn has_current(&self) -> bool {
        self.current.is_some()
    }

    pub fn current_slot(&self) -> u32 {
        self.current.as_ref().map_or(0, |p| p.slot)
    }

    /// Whether `install` can run now without freeing: the retired queue has room for what it pushes out.
    pub(crate) fn can_install(&self, retired: &ArrayQueue<Box<LoadedPolicy>>) -> bool {
        // Only the control thread pushes to `retired`, so free room seen here cannot shrink before the push.
        self.previous.is_none() || retired.len() < retired.capacity()
    }

    /// Makes `new` the acting policy; the acting one becomes the previous; the old previous is retired.
    /// Returns the slots (from, to). Call only after `can_install` said yes.
    pub(crate) fn install(
        &mut self,
        new: Box<LoadedPolicy>,
        retired: &ArrayQueue<Box<LoadedPolicy>>,
    ) -> (u32, u32) {
        let from = self.current_slot();
        let to = new.slot;
        let old = self.current.replace(new);
        if let Some(displaced) = std::mem::replace(&mut self.previous, old) {
            if let Err(back) = retired.push(displaced) {
                // Unreachable after `can_install`; keep it rather than free on this thread.
                self.previous = Some(back);
            }
        }
        (from, to)
    }

    /// Swaps the acting and the previous policy; `None` when there is no previous.
    pub fn rollback(&mut self) -> Option<(u32, u32)> {
        self.previous.as_ref()?;
        let from = self.current_slot();
        std::mem::swap(&mut self.current, &mut self.previous);
        Some((from, self.current_slot()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::synth::random_mlp;

    fn loaded(slot: u32) -> Box<LoadedPolicy> {
        let controller =
            Controller::single(random_mlp("actor", &[45, 8, 12], false, slot as u64).unwrap());
        let scratch = controller.scratch();
        Box::new(LoadedPolicy {
            slot,
            controller,
            scratch,
        })
    }

    #[test]
    fn a_policy_for_another_robot_or_scale_is_refused_by_name() {
        let spec = RobotSpec {
            name: "aidin8".into(),
            obs_dim: 45,
            act_dim: 12,
        };
        let file = |robot: &str, scale: f32| {
            let joints = (0..12).map(|j| format!("j{j}")).collect();
            let net = random_mlp("actor", &[45, 8, 12], false, 1).unwrap();
            PolicyFile::new(
                robot,
                joints,
                scale,
                Controller::single(net),
                Default::default(),
            )
            .unwrap()
        };
        let e = LoadedPolicy::prepare(1, file("mini12", sim::action::ACTION_SCALE), &spec)
            .err()
            .unwrap();
        assert!(matches!(e, IncompatiblePolicy::Robot { .. }), "{e}");
        assert!(e.to_string().contains("\"mini12\""), "{e}");
        let e = LoadedPolicy::prepare(1, file("aidin8", 0.5), &spec)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("action_scale is 0.5"), "{e}");
        let narrow = RobotSpec {
            obs_dim: 48,
            ..spec.clone()
        };
        let e = LoadedPolicy::prepare(1, file("aidin8", sim::action::ACTION_SCALE), &narrow)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("maps 45 observations") && e.contains("needs 48"),
            "{e}"
        );
        assert!(LoadedPolicy::prepare(1, file("aidin8", sim::action::ACTION_SCALE), &spec).is_ok());
    }

    #[test]
    fn install_keeps_one_previous_and_retires_the_rest() {
        let retired = ArrayQueue::new(1);
        let mut slots = PolicySlots::new(Some(loaded(1)));
        assert!(slots.can_install(&retired));
        assert_eq!(slots.install(loaded(2), &retired), (1, 2));
        assert!(retired.is_empty(), "policy 1 is kept for rollback");
        assert_eq!(slots.install(loaded(3), &retired), (2, 3));
        assert_eq!(retired.pop().map(|p| p.slot), Some(1));
        assert_eq!(slots.rollback(), Some((3, 2)));
        assert_eq!(slots.rollback(), Some((2, 3)));
        retired.push(loaded(9)).ok();
        assert!(
            !slots.can_install(&retired),
            "no room for the displaced policy"
        );
        assert_eq!(PolicySlots::new(None).rollback(), None);
    }
}
