//! Measurement: does observation normalisation help PPO on the point-mass task?
//!
//! Trains the point-mass task with and without `normalize_obs` over several seeds and prints the
//! deterministic policy's mean reward per step (higher is better; 0 would be sitting on the target).
//! `--scaled` multiplies the observation by per-dimension factors spanning 1e-2..1e2, the way a
//! robot's joint velocities and gravity vector differ in scale.
//!
//! `cargo bench -p trainer --bench obs_norm_ablation -- [--seeds 5] [--iterations 60] [--scaled]`

use anyhow::Result;
use clap::Parser;
use trainer::rl::test_envs::point_mass::{PointMassEnv, ACT_DIM, EPISODE_STEPS, OBS_DIM};
use trainer::{Ppo, PpoConfig, VecEnv};

const ENVS: usize = 64;
const SCALE: [f32; OBS_DIM] = [100.0, 0.01, 10.0, 0.1, 1.0, 30.0];

#[derive(Parser)]
#[command(about = "PPO on the point-mass task with and without observation normalisation")]
struct Args {
    /// Seeds per setting (0, 1, …).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    seeds: u64,
    /// PPO iterations per seed.
    #[arg(long, default_value_t = 60)]
    iterations: usize,
    /// Scale the observation by per-dimension factors spanning 1e-2..1e2.
    #[arg(long)]
    scaled: bool,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

/// The point-mass env with its observations rescaled.
struct Scaled(PointMassEnv, [f32; OBS_DIM]);

impl VecEnv for Scaled {
    fn num_envs(&self) -> usize {
        self.0.num_envs()
    }
    fn obs_dim(&self) -> usize {
        OBS_DIM
    }
    fn act_dim(&self) -> usize {
        ACT_DIM
    }
    fn observations(&self, out: &mut [f32]) {
        self.0.observations(out);
        out.chunks_mut(OBS_DIM)
            .for_each(|o| o.iter_mut().zip(&self.1).for_each(|(v, s)| *v *= s));
    }
    fn step(&mut self, a: &[f32], r: &mut [f32], t: &mut [bool], term: &mut [f32]) {
        self.0.step(a, r, t, term);
        term.chunks_mut(OBS_DIM)
            .for_each(|o| o.iter_mut().zip(&self.1).for_each(|(v, s)| *v *= s));
    }
    fn drain_stats(&mut self) -> Vec<(String, f64)> {
        self.0.drain_stats()
    }
}

fn evaluate(ppo: &Ppo, scale: [f32; OBS_DIM]) -> Result<f64> {
    let mut env = Scaled(PointMassEnv::new(ENVS, 12345), scale);
    let (mut r, mut t, mut term) = (
        vec![0.0; ENVS],
        vec![false; ENVS],
        vec![0.0; ENVS * OBS_DIM],
    );
    let mut obs = vec![0.0; ENVS * OBS_DIM];
    let mut total = 0.0f64;
    for _ in 0..EPISODE_STEPS {
        env.observations(&mut obs);
        let a = ppo.act_deterministic(&obs)?;
        env.step(&a, &mut r, &mut t, &mut term);
        total += r.iter().map(|&v| v as f64).sum::<f64>();
    }
    Ok(total / (ENVS as f64 * EPISODE_STEPS as f64))
}

fn main() -> Result<()> {
    let Args {
        seeds,
        iterations,
        scaled,
        ..
    } = Args::parse();
    let scale = if scaled { SCALE } else { [1.0; OBS_DIM] };
    println!(
        "point mass, {ENVS} envs, 64-64, horizon 32, {iterations} iterations, scaled obs: {scaled}"
    );
    for normalize in [false, true] {
        let mut results = Vec::new();
        for seed in 0..seeds {
            let config = PpoConfig {
                actor_hidden: vec![64, 64],
                critic_hidden: vec![64, 64],
                horizon: 32,
                normalize_obs: normalize,
                ..PpoConfig::default()
            };
            let mut ppo = Ppo::new(config, OBS_DIM, ACT_DIM, seed)?;
            let mut env = Scaled(PointMassEnv::new(ENVS, 1000 + seed), scale);
            for _ in 0..iterations {
                ppo.collect(&mut env)?;
                ppo.update()?;
            }
            results.push(evaluate(&ppo, scale)?);
        }
        let mean = results.iter().sum::<f64>() / results.len() as f64;
        let std =
            (results.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / results.len() as f64).sqrt();
        let each: Vec<String> = results.iter().map(|r| format!("{r:.3}")).collect();
        println!(
            "normalize_obs = {normalize:5}: mean reward/step {mean:.3} +- {std:.3}  [{}]",
            each.join(", ")
        );
    }
    Ok(())
}
