//! The controller a policy file holds: one actor network (ARS, ImitationNet, SingleNet) or the hierarchical baseline
//! (a selector choosing which of K skill networks acts each step), and its allocation-free `act`.

use super::error::PolicyError;
use super::kernel::Kernel;
use super::mlp::Mlp;

/// What a policy file contains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Single,
    Hierarchical,
}

/// Which network produced an action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// The single actor network acted.
    Single,
    /// Skill `index` (position in [`Controller::skills`], = selector output index) acted.
    Skill(usize),
}

#[derive(Clone, Debug)]
enum Topology {
    Single(Mlp),
    Hierarchical { selector: Mlp, skills: Vec<Mlp> },
}

/// A validated controller plus the kernel its inference uses.
#[derive(Clone, Debug)]
pub struct Controller {
    topology: Topology,
    kernel: Kernel,
}

/// Buffers for one `act` call, made once by [`Controller::scratch`] so that `act` never allocates.
#[derive(Clone, Debug)]
pub struct Scratch {
    input: Vec<f32>,
    a: Vec<f32>,
    b: Vec<f32>,
}

impl Controller {
    /// One actor network: `act` returns its output.
    pub fn single(actor: Mlp) -> Controller {
        Controller {
            topology: Topology::Single(actor),
            kernel: Kernel::detect(),
        }
    }

    /// A selector with K outputs and K skills, all on the same observation, all skills with the same action size.
    pub fn hierarchical(selector: Mlp, skills: Vec<Mlp>) -> Result<Controller, PolicyError> {
        let invalid = |reason: String| Err(PolicyError::InvalidController { reason });
        if skills.is_empty() {
            return invalid(
                "a hierarchical controller needs at least one skill, found none".into(),
            );
        }
        if selector.output_dim() != skills.len() {
            return invalid(format!(
                "selector {:?} has {} outputs, one per skill expected, found {} skills",
                selector.name(),
                selector.output_dim(),
                skills.len()
            ));
        }
        let act_dim = skills[0].output_dim();
        for skill in &skills {
            if skill.input_dim() != selector.input_dim() {
                return invalid(format!(
                    "skill {:?} takes {} inputs, selector {:?} takes {}",
                    skill.name(),
                    skill.input_dim(),
                    selector.name(),
                    selector.input_dim()
                ));
            }
            if skill.output_dim() != act_dim {
                return invalid(format!(
                    "skill {:?} has {} outputs, skill {:?} has {}",
                    skill.name(),
                    skill.output_dim(),
                    skills[0].name(),
                    act_dim
                ));
            }
        }
        Ok(Controller {
            topology: Topology::Hierarchical { selector, skills },
            kernel: Kernel::detect(),
        })
    }

    /// The same controller with every network's weights rounded to bf16 ([`Mlp::rounded_to_bf16`]), same kernel.
    pub fn rounded_to_bf16(&self) -> Result<Controller, PolicyError> {
        let mut rounded = match &self.topology {
            Topology::Single(actor) => Controller::single(actor.rounded_to_bf16()?),
            Topology::Hierarchical { selector, skills } => Controller::hierarchical(
                selector.rounded_to_bf16()?,
                skills
                    .iter()
                    .map(Mlp::rounded_to_bf16)
                    .collect::<Result<_, _>>()?,
            )?,
        };
        rounded.kernel = self.kernel;
        Ok(rounded)
    }

    /// Whether every network's weights are bf16 numbers, streamed at 16 bits by the AVX-512 and AVX2 kernels.
    pub fn has_bf16_weights(&self) -> bool {
        self.networks().all(Mlp::has_bf16_weights)
    }

    pub fn kind(&self) -> Kind {
        match self.topology {
            Topology::Single(_) => Kind::Single,
            Topology::Hierarchical { .. } => Kind::Hierarchical,
        }
    }

    pub fn obs_dim(&self) -> usize {
        self.first().input_dim()
    }

    pub fn act_dim(&self) -> usize {
        match &self.topology {
            Topology::Single(actor) => actor.output_dim(),
            Topology::Hierarchical { skills, .. } => skills[0].output_dim(),
        }
    }

    /// The actor of a single controller.
    pub fn actor(&self) -> Option<&Mlp> {
        match &self.topology {
            Topology::Single(actor) => Some(actor),
            Topology::Hierarchical { .. } => None,
        }
    }

    /// The selector of a hierarchical controller.
    pub fn selector(&self) -> Option<&Mlp> {
        match &self.topology {
            Topology::Single(_) => None,
            Topology::Hierarchical { selector, .. } => Some(selector),
        }
    }

    /// The skills of a hierarchical controller (empty for a single one).
    pub fn skills(&self) -> &[Mlp] {
        match &self.topology {
            Topology::Single(_) => &[],
            Topology::Hierarchical { skills, .. } => skills,
        }
    }

    /// Every network, in file order: the actor, or the selector then the skills.
    pub fn networks(&self) -> impl Iterator<Item = &Mlp> {
        std::iter::once(self.first()).chain(self.skills())
    }

    /// Multiply-accumulates of the networks one `act` runs in the worst case.
    pub fn macs_per_act(&self) -> usize {
        match &self.topology {
            Topology::Single(actor) => actor.macs(),
            Topology::Hierarchical { selector, skills } => {
                selector.macs() + skills.iter().map(Mlp::macs).max().unwrap_or(0)
            }
        }
    }

    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Switches the inference kernel; refused (returns false, nothing changes) when the CPU lacks it.
    #[must_use]
    pub fn set_kernel(&mut self, kernel: Kernel) -> bool {
        let ok = kernel.is_available();
        if ok {
            self.kernel = kernel;
        }
        ok
    }

    /// Buffers sized for this controller; make once, reuse for every `act`.
    pub fn scratch(&self) -> Scratch {
        let width = self.networks().map(Mlp::scratch_width).max().unwrap_or(0);
        Scratch {
            input: vec![0.0; self.obs_dim()],
            a: vec![0.0; width],
            b: vec![0.0; width],
        }
    }

    /// Runs the policy on `obs` and writes the action into `action_out`, without heap allocation.
    /// Hierarchical: argmax of the selector's logits (= argmax of its softmax; ties go to the lower index), then that
    /// skill acts. NaN in `obs` gives NaN actions (NaN logits never win; all NaN picks skill 0): the caller's
    /// safety layer must check actions before use.
    ///
    /// # Panics
    /// If `obs.len() != obs_dim`, `action_out.len() != act_dim`, or `scratch` was made by a controller with a
    /// smaller shape (all programming errors, fixed for the controller's lifetime).
    pub fn act(&self, obs: &[f32], scratch: &mut Scratch, action_out: &mut [f32]) -> Choice {
        assert_eq!(obs.len(), self.obs_dim(), "observation length");
        assert_eq!(action_out.len(), self.act_dim(), "action length");
        let Scratch { input, a, b } = scratch;
        match &self.topology {
            Topology::Single(actor) => {
                action_out.copy_from_slice(actor.forward(self.kernel, obs, input, a, b));
                Choice::Single
            }
            Topology::Hierarchical { selector, skills } => {
                let logits = selector.forward(self.kernel, obs, input, a, b);
                let index = argmax(logits);
                action_out.copy_from_slice(skills[index].forward(self.kernel, obs, input, a, b));
                Choice::Skill(index)
            }
        }
    }

    fn first(&self) -> &Mlp {
        match &self.topology {
            Topology::Single(actor) => actor,
            Topology::Hierarchical { selector, .. } => selector,
        }
    }
}

/// Index of the largest value, first one on ties; NaNs never win.
fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate().skip(1) {
        if v > values[best] || values[best].is_nan() && !v.is_nan() {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::argmax;

    #[test]
    fn argmax_takes_first_maximum_and_skips_nan() {
        assert_eq!(argmax(&[1.0, 3.0, 2.0]), 1);
        assert_eq!(argmax(&[3.0, 3.0, 2.0]), 0);
        assert_eq!(argmax(&[f32::NAN, -5.0, -6.0]), 1);
        assert_eq!(argmax(&[-1.0, f32::NAN, 0.5]), 2);
        assert_eq!(argmax(&[f32::NAN, f32::NAN]), 0);
    }
}
