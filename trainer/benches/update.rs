//! Benchmark: PPO update throughput against the machine's matrix-product bound.
//!
//! Runs the real `Ppo::update` (forward + backward + global clip + Adam over epochs x mini-batches)
//! on a rollout from a synthetic env of obs 45 / act 12 (the robot's sizes), and in the same
//! process the anchor `python3 shared/anchors/sgemm_bound.py` (numpy sgemm for the same MLP and
//! batch), and prints the ratio. The anchor times ONE network; an update runs two (actor and critic
//! of nearly the same size), so the FLOP-normalised ratio is printed beside the raw one.
//!
//! `cargo bench -p trainer --bench update -- [--mb 6144] [--reps 3] [--backend flex]
//!  [--hidden 512,256,128] [--activation elu|relu|tanh] [--reference] [--no-anchor]
//!  [--no-malloc-tuning]`
//! Thread count: `RAYON_NUM_THREADS`. The anchor is looked for in a directory above the checkout (`../shared` beside
//! it), as `cargo bench` runs the bench from the crate's directory.

use std::process::Command;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{activation, Distribution, Tensor};
use clap::builder::RangedU64ValueParser;
use clap::{Parser, ValueEnum};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trainer::rl::backend::BackendKind;
use trainer::{Activation, Ppo, PpoConfig, VecEnv};

const OBS: usize = 45;
const ACT: usize = 12;
const ANCHOR: &str = "shared/anchors/sgemm_bound.py";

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

#[derive(Parser)]
#[command(about = "PPO update throughput against numpy sgemm for the same MLP and batch")]
struct Cli {
    /// Mini-batch size (samples per gradient step).
    #[arg(long, default_value_t = 6144, value_parser = RangedU64ValueParser::<usize>::new().range(1..))]
    mb: usize,
    /// Timed updates (after one untimed warm-up); the best is reported.
    #[arg(long, default_value_t = 3, value_parser = RangedU64ValueParser::<usize>::new().range(1..))]
    reps: usize,
    /// Backend, by name or prefix; only those compiled in (features ndarray/openblas/cuda/wgpu).
    #[arg(long, default_value = "flex", value_parser = backend)]
    backend: BackendKind,
    /// Hidden-layer widths of both networks, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "512,256,128", value_parser = width)]
    hidden: Vec<usize>,
    /// Hidden-layer nonlinearity.
    #[arg(long, value_enum, default_value_t = ActivationArg::Elu)]
    activation: ActivationArg,
    /// Also time one plain burn MLP (burn's own elu): the "before" figure.
    #[arg(long)]
    reference: bool,
    /// Skip the numpy anchor (`shared/anchors/sgemm_bound.py` above the checkout).
    #[arg(long)]
    no_anchor: bool,
    /// Leave glibc malloc's settings alone (`trainer::rl::allocator`).
    #[arg(long)]
    no_malloc_tuning: bool,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

/// `--activation`: the trainer's `Activation`, which has no clap derive.
#[derive(Clone, Copy, ValueEnum)]
enum ActivationArg {
    Elu,
    Relu,
    Tanh,
}

fn backend(name: &str) -> Result<BackendKind, String> {
    let compiled = BackendKind::compiled();
    compiled
        .iter()
        .copied()
        .find(|b| b.name().starts_with(name))
        .ok_or_else(|| {
            let names: Vec<&str> = compiled.iter().map(|b| b.name()).collect();
            format!(
                "not compiled in (features ndarray/openblas/cuda/wgpu); this build has {}",
                names.join(", ")
            )
        })
}

fn width(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err("a layer width must be positive".into()),
        Ok(w) => Ok(w),
        Err(e) => Err(e.to_string()),
    }
}

fn parse_args() -> Args {
    let c = Cli::parse();
    Args {
        mb: c.mb,
        reps: c.reps,
        backend: c.backend,
        hidden: c.hidden,
        activation: match c.activation {
            ActivationArg::Elu => Activation::Elu,
            ActivationArg::Relu => Activation::Relu,
            ActivationArg::Tanh => Activation::Tanh,
        },
        reference: c.reference,
        anchor: !c.no_anchor,
        malloc_tuning: !c.no_malloc_tuning,
    }
}

/// The anchor's samples/s for one MLP of `dims` at `batch`.
fn anchor(dims: &[usize], batch: usize) -> Result<f64> {
    // `../shared` beside the checkout; a worktree may sit deeper, so look upward from the crate.
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .skip(2)
        .map(|d| d.join(ANCHOR))
        .find(|p| p.is_file())
        .with_context(|| format!("no {ANCHOR} above the checkout (--no-anchor skips it)"))?;
    let mut cmd = Command::new("python3");
    cmd.arg(&script)
        .arg("--dims")
        .args(dims.iter().map(|d| d.to_string()))
        .arg("--batch")
        .arg(batch.to_string());
    let out = cmd
        .output()
        .with_context(|| format!("running python3 {}", script.display()))?;
    if !out.status.success() {
        bail!(
            "{} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr)
        );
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
    let a = parse_args();
    let tuned = a.malloc_tuning && trainer::rl::allocator::retain_freed_memory();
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
