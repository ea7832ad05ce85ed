//! Benchmark: PPO update throughput against the machine's matrix-product bound.
//!
//! Runs the real `Ppo::update` (forward + backward + global clip + Adam over epochs x mini-batches)
//! on a rollout from a synthetic env of obs 45 / act 12 (the robot's sizes), and in the same
//! process the anchor `python3 ../shared/anchors/sgemm_bound.py` (numpy sgemm for the same MLP and
//! batch), and prints the ratio. The anchor times ONE network; an update runs two (actor and critic
//! of nearly the same size), so the FLOP-normalised ratio is printed beside the raw one.
//!
//! `cargo run --release -p trainer --bin bench_update -- [--mb 6144] [--reps 3] [--backend flex]
//!  [--hidden 512,256,128] [--activation elu|relu|tanh] [--reference] [--no-anchor]
//!  [--no-malloc-tuning]`
//! Thread count: `RAYON_NUM_THREADS`. Run from the repository root (the anchor path is relative).

use std::process::Command;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{activation, Distribution, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trainer::backend::BackendKind;
use trainer::{Activation, Ppo, PpoConfig, VecEnv};

const OBS: usize = 45;
const ACT: usize = 12;
const ANCHOR: &str = "../shared/anchors/sgemm_bound.py";

/// Random observations and rewards; the numbers do not matter, only the shapes and the work.
struct SyntheticEnv {
    num_envs: usize,
    rng: ChaCha8Rng,
    obs: Vec<f32>,
}

impl VecEnv for SyntheticEnv {
    fn num_envs(&self) -> usize {
        self.num_envs
    }
    fn obs_dim(&self) -> usize {
        OBS
    }
    fn act_dim(&self) -> usize {
        ACT
    }
    fn observations(&self, out: &mut [f32]) {
        out.copy_from_slice(&self.obs);
    }
    fn step(&mut self, _a: &[f32], rewards: &mut [f32], time_outs: &mut [bool], _t: &mut [f32]) {
        for v in self.obs.iter_mut() {
            *v = self.rng.random_range(-1.0..1.0);
        }
        rewards
            .iter_mut()
            .for_each(|r| *r = self.rng.random_range(-1.0..1.0));
        time_outs.fill(false);
    }
    fn drain_stats(&mut self) -> Vec<(String, f64)> {
        Vec::new()
    }
}

struct Args {
    mb: usize,
    reps: usize,
    backend: BackendKind,
    hidden: Vec<usize>,
    activation: Activation,
    reference: bool,
    anchor: bool,
    malloc_tuning: bool,
}

fn parse_args() -> Result<Args> {
    let mut a = Args {
        mb: 6144,
        reps: 3,
        backend: BackendKind::Flex,
        hidden: vec![512, 256, 128],
        activation: Activation::Elu,
        reference: false,
        anchor: true,
        malloc_tuning: true,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| anyhow!("{flag} needs a value"));
        match flag.as_str() {
            "--mb" => a.mb = value()?.parse().context("--mb")?,
            "--reps" => a.reps = value()?.parse().context("--reps")?,
            "--backend" => {
                let name = value()?;
                a.backend = BackendKind::compiled()
                    .into_iter()
                    .find(|b| b.name().starts_with(name.as_str()))
                    .ok_or_else(|| anyhow!("backend {name} is not compiled in (features ndarray/openblas/cuda/wgpu)"))?;
            }
            "--hidden" => {
                a.hidden = value()?
                    .split(',')
                    .map(|w| w.trim().parse::<usize>())
                    .collect::<Result<_, _>>()
                    .context("--hidden")?
            }
            "--activation" => {
                a.activation = match value()?.as_str() {
                    "elu" => Activation::Elu,
                    "relu" => Activation::Relu,
                    "tanh" => Activation::Tanh,
                    other => bail!("unknown activation {other}"),
                }
            }
            "--reference" => a.reference = true,
            "--no-anchor" => a.anchor = false,
            "--no-malloc-tuning" => a.malloc_tuning = false,
            other => bail!("unknown argument {other}"),
        }
    }
    if a.mb == 0 || a.reps == 0 {
        bail!("--mb and --reps must be positive");
    }
    Ok(a)
}

/// The anchor's samples/s for one MLP of `dims` at `batch`.
fn anchor(dims: &[usize], batch: usize) -> Result<f64> {
    let mut cmd = Command::new("python3");
    cmd.arg(ANCHOR)
        .arg("--dims")
        .args(dims.iter().map(|d| d.to_string()))
        .arg("--batch")
        .arg(batch.to_string());
    let out = cmd
        .output()
        .with_context(|| format!("running python3 {ANCHOR} (run from the repository root)"))?;
    if !out.status.success() {
        bail!("{ANCHOR} failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("anchor output is not JSON")?;
    v["fwd_bwd_samples_per_s"]
        .as_f64()
        .ok_or_else(|| anyhow!("anchor output lacks fwd_bwd_samples_per_s"))
}

fn macs(dims: &[usize]) -> f64 {
    dims.windows(2).map(|w| (w[0] * w[1]) as f64).sum()
}

/// Best samples/s of `Ppo::update` over `reps` iterations (rollout collection not timed).
fn bench_ppo(a: &Args) -> Result<f64> {
    // horizon x envs / 4 mini-batches = mb: the paper's layout (4096 envs x 24 / 4 = 24576).
    let config = PpoConfig {
        actor_hidden: a.hidden.clone(),
        critic_hidden: a.hidden.clone(),
        activation: a.activation,
        ..PpoConfig::default()
    };
    let num_envs = (a.mb * config.minibatches).div_ceil(config.horizon);
    let mut env = SyntheticEnv {
        num_envs,
        rng: ChaCha8Rng::seed_from_u64(1),
        obs: vec![0.1; num_envs * OBS],
    };
    let mut ppo = Ppo::with_backend(config, OBS, ACT, 0, a.backend)?;
    let mut best = 0.0f64;
    for rep in 0..=a.reps {
        ppo.collect(&mut env)?;
        let s = ppo.update()?;
        let rate = s.samples as f64 / s.seconds;
        // The first update warms allocator and thread pool; it is not counted.
        if rep > 0 {
            println!(
                "  update {rep}: {:.0} samples/s ({} samples in {:.2} s)",
                rate, s.samples, s.seconds
            );
            best = best.max(rate);
        }
    }
    Ok(best)
}

#[derive(Module, Debug)]
struct PlainMlp {
    layers: Vec<Linear>,
}

/// The "before" figure: one plain burn MLP (burn's own `elu`) fwd+bwd+Adam on an MSE loss.
fn bench_reference(a: &Args, dims: &[usize]) -> f64 {
    let device = a.backend.training_device();
    let mut model = PlainMlp {
        layers: dims
            .windows(2)
            .map(|w| LinearConfig::new(w[0], w[1]).init(&device))
            .collect(),
    };
    let mut optim = AdamConfig::new().init();
    let x = Tensor::<2>::random([a.mb, dims[0]], Distribution::Normal(0.0, 1.0), &device);
    let y = Tensor::<2>::random(
        [a.mb, dims[dims.len() - 1]],
        Distribution::Normal(0.0, 1.0),
        &device,
    );
    let mut best = 0.0f64;
    for rep in 0..=a.reps {
        let t = Instant::now();
        let steps = 5;
        for _ in 0..steps {
            let mut h = x.clone();
            for (i, l) in model.layers.iter().enumerate() {
                h = l.forward(h);
                if i + 1 < model.layers.len() {
                    h = activation::elu(h, 1.0);
                }
            }
            let loss = (h - y.clone()).square().mean();
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(1e-4, model, grads);
        }
        let _ = model.layers[0].weight.val().sum().into_scalar::<f32>();
        let rate = (steps * a.mb) as f64 / t.elapsed().as_secs_f64();
        if rep > 0 {
            best = best.max(rate);
        }
    }
    best
}

fn main() -> Result<()> {
    let a = parse_args()?;
    let tuned = a.malloc_tuning && trainer::allocator::retain_freed_memory();
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into());
    let actor_dims = [&[OBS][..], &a.hidden, &[ACT]].concat();
    let critic_dims = [&[OBS][..], &a.hidden, &[1]].concat();
    println!(
        "bench_update: backend {}, mini-batch {}, actor {:?}, critic {:?}, {:?}, rayon threads {threads}, malloc tuned {tuned}",
        a.backend.name(),
        a.mb,
        actor_dims,
        critic_dims,
        a.activation
    );
    let mut anchor_best = 0.0f64;
    if a.anchor {
        anchor_best = anchor(&actor_dims, a.mb)?;
    }
    let ppo = bench_ppo(&a)?;
    let reference = a.reference.then(|| bench_reference(&a, &actor_dims));
    if a.anchor {
        anchor_best = anchor_best.max(anchor(&actor_dims, a.mb)?);
    }
    println!(
        "ppo update: {ppo:.0} samples/s (actor+critic fwd+bwd, global clip, Adam; best of {})",
        a.reps
    );
    if let Some(r) = reference {
        println!("reference (one plain burn MLP, burn's elu, fwd+bwd+Adam): {r:.0} samples/s");
    }
    if a.anchor {
        let per_net = macs(&actor_dims) + macs(&critic_dims);
        let flop_ratio = ppo * per_net / (anchor_best * macs(&actor_dims));
        println!("anchor numpy-sgemm (one MLP {actor_dims:?}, batch {}): {anchor_best:.0} samples/s (best of 2)", a.mb);
        println!(
            "ratio ppo/anchor: {:.3} raw, {:.3} FLOP-normalised (update runs actor + critic)",
            ppo / anchor_best,
            flop_ratio
        );
        if let Some(r) = reference {
            println!("ratio reference/anchor: {:.3}", r / anchor_best);
        }
    }
    Ok(())
}
