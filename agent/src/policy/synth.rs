//! Deterministic pseudo-random networks for tests, benchmarks and demos (never for a robot: they are untrained).
//! Weights are uniform with variance 1/fan_in so that activations stay O(1) through deep stacks.

use super::controller::Controller;
use super::error::PolicyError;
use super::mlp::{Activation, Layer, Mlp, Normaliser};

/// SplitMix64: tiny, seedable, good enough for test data, and no dependency.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    pub fn next_signed(&mut self) -> f32 {
        ((self.next_u64() >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

/// A random ELU MLP with the given widths; with a normaliser if `normalise` (means in ±0.5, stds in 0.5..1.5, clip 5).
pub fn random_mlp(
    name: &str,
    widths: &[usize],
    normalise: bool,
    seed: u64,
) -> Result<Mlp, PolicyError> {
    let mut rng = SplitMix64::new(seed);
    let input = widths.first().copied().unwrap_or(0);
    let normaliser = normalise.then(|| Normaliser {
        mean: (0..input).map(|_| 0.5 * rng.next_signed()).collect(),
        std: (0..input).map(|_| 1.0 + 0.5 * rng.next_signed()).collect(),
        clip: 5.0,
    });
    let layers = widths
        .windows(2)
        .map(|w| {
            let bound = (3.0 / w[0] as f32).sqrt();
            Layer {
                weights: (0..w[0] * w[1])
                    .map(|_| bound * rng.next_signed())
                    .collect(),
                bias: (0..w[1]).map(|_| 0.1 * rng.next_signed()).collect(),
            }
        })
        .collect();
    Mlp::new(name, widths.to_vec(), Activation::Elu, normaliser, layers)
}

/// The bytes of a valid aidin8 policy file (joints `j0`…`j11`, action scale 0.1) over a random single network of
/// `widths` (45 in, 12 out) from `seed`: what deploy and transfer tests send.
pub fn policy_file_bytes(widths: &[usize], seed: u64) -> Result<Vec<u8>, PolicyError> {
    let joints = (0..12).map(|i| format!("j{i}")).collect();
    let actor = random_mlp("actor", widths, true, seed)?;
    super::PolicyFile::new(
        "aidin8",
        joints,
        0.1,
        Controller::single(actor),
        super::TrainingMeta::default(),
    )?
    .to_bytes()
}

/// An ELU MLP whose every output is zero: as a policy, q_des = q, a robot that goes limp and never gets up.
pub fn zero_mlp(name: &str, widths: &[usize]) -> Result<Mlp, PolicyError> {
    let layers = widths
        .windows(2)
        .map(|w| Layer {
            weights: vec![0.0; w[0] * w[1]],
            bias: vec![0.0; w[1]],
        })
        .collect();
    Mlp::new(name, widths.to_vec(), Activation::Elu, None, layers)
}

/// A random hierarchical controller: a selector `obs -> hidden -> k` and `k` skills `obs -> hidden -> act`.
pub fn random_hierarchical(
    obs_dim: usize,
    hidden: &[usize],
    act_dim: usize,
    k: usize,
    seed: u64,
) -> Result<Controller, PolicyError> {
    let widths = |out: usize| [&[obs_dim][..], hidden, &[out]].concat();
    let selector = random_mlp("selector", &widths(k), true, seed)?;
    let skills = (0..k)
        .map(|i| {
            random_mlp(
                &format!("skill{i}"),
                &widths(act_dim),
                true,
                seed.wrapping_add(1 + i as u64),
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    Controller::hierarchical(selector, skills)
}
