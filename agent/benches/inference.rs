//! Benchmark of batch-1 policy inference on one core: µs per `Controller::act` (median over many runs after
//! warm-up) for the paper's 45-512-256-128-12 actor and for the hierarchical baseline (selector + one of 2 skills),
//! for each kernel this CPU has, against two floors measured in the same run with the kernel's own vector width
//! (AVX-512 for the AVX-512 kernel, AVX2 for the others): the arithmetic floor (MACs / peak FMA rate of a
//! register-only loop) and the weight-streaming floor (weight bytes / rate of a sequential read of a buffer the size
//! of the weights, from cache). Each network runs twice: with f32 weights and with the same weights rounded to bf16
//! (`actor_weights = "bf16"` in the trainer), which the AVX-512 and AVX2 kernels stream at 16 bits.
//!
//! `cargo bench -p agent --no-default-features --bench inference` (takes no arguments but `--help`).

use std::hint::black_box;
use std::time::Instant;

use clap::Parser;

use agent::policy::synth::{random_hierarchical, random_mlp, SplitMix64};
use agent::policy::{Controller, Kernel};

const WARMUP: usize = 3_000;
const RUNS: usize = 30_000;
const OBS: usize = 45;
const ACT: usize = 12;
const HIDDEN: [usize; 3] = [512, 256, 128];

#[derive(Parser)]
#[command(
    about = "Batch-1 policy inference on one core, per kernel, against the arithmetic and weight-streaming floors"
)]
struct Args {
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

struct Stats {
    median_us: f64,
    p10_us: f64,
    p99_us: f64,
}

fn stats(mut samples_ns: Vec<f64>) -> Stats {
    samples_ns.sort_by(f64::total_cmp);
    let at = |q: f64| samples_ns[((samples_ns.len() - 1) as f64 * q) as usize] / 1e3;
    Stats {
        median_us: at(0.5),
        p10_us: at(0.1),
        p99_us: at(0.99),
    }
}

/// Times each `act` separately; `evict` (if any) is read between runs, outside the timed region.
fn time_act(controller: &Controller, evict: Option<&[f32]>) -> Stats {
    let mut rng = SplitMix64::new(1);
    let inputs: Vec<[f32; OBS]> = (0..64)
        .map(|_| std::array::from_fn(|_| 2.0 * rng.next_signed()))
        .collect();
    let mut scratch = controller.scratch();
    let mut action = [0.0_f32; ACT];
    let runs = if evict.is_some() { RUNS / 10 } else { RUNS };
    let mut samples = Vec::with_capacity(runs);
    for i in 0..WARMUP + runs {
        if let Some(buffer) = evict {
            black_box(buffer.iter().step_by(16).sum::<f32>());
        }
        let obs = &inputs[i % inputs.len()];
        let start = Instant::now();
        black_box(controller.act(black_box(obs), &mut scratch, &mut action));
        let elapsed = start.elapsed();
        if i >= WARMUP {
            samples.push(elapsed.as_nanos() as f64);
        }
    }
    black_box(action);
    stats(samples)
}

fn timer_overhead_ns() -> f64 {
    let mut samples: Vec<f64> = (0..RUNS)
        .map(|_| {
            let start = Instant::now();
            black_box(());
            start.elapsed().as_nanos() as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Best of many short runs: long runs on a shared machine get preempted, short ones mostly do not.
fn best_seconds(repeats: usize, mut f: impl FnMut()) -> f64 {
    (0..repeats)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The floors of one instruction set, so each kernel is compared with what its own vector width allows.
#[derive(Clone)]
struct Floors {
    /// Peak f32 multiply-accumulates per second on registers.
    peak_macs_per_s: f64,
    /// Sequential read rate (bytes/s) of a cached buffer of each size one act streams: (bytes, rate).
    read_bytes_per_s: Vec<(usize, f64)>,
    /// The same for a 16 KiB buffer (L1), printed to show the L2 rate is a cache limit, not a loop limit.
    l1_bytes_per_s: f64,
}

impl Floors {
    /// The read rate measured for a buffer of `bytes`.
    fn read_rate(&self, bytes: usize) -> f64 {
        self.read_bytes_per_s
            .iter()
            .find(|(b, _)| *b == bytes)
            .map_or(f64::NAN, |(_, r)| *r)
    }
}

/// Measures the floors with `fma` (iterations -> result; 12 chains of `lanes`-wide FMAs) and `read` (8 load-add
/// chains over a buffer).
fn measure_floors(
    lanes: usize,
    weight_bytes: &[usize],
    fma: impl Fn(u64) -> f32,
    read: impl Fn(&[f32]) -> f32,
) -> Floors {
    let iterations = 100_000;
    let seconds = best_seconds(200, || {
        black_box(fma(black_box(iterations)));
    });
    let rate = |bytes: usize| {
        let buffer = vec![1.0_f32; bytes / 4];
        bytes as f64
            / best_seconds(300, || {
                black_box(read(black_box(&buffer)));
            })
    };
    Floors {
        peak_macs_per_s: (iterations as usize * 12 * lanes) as f64 / seconds,
        read_bytes_per_s: weight_bytes.iter().map(|&b| (b, rate(b))).collect(),
        l1_bytes_per_s: rate(16 << 10),
    }
}

/// AVX2 floors: 12 independent FMA chains (2 FMA pipes × latency 4 need 8), 8 independent 32-byte load-add chains so
/// the read is bound by cache bandwidth, not by add latency.
#[cfg(target_arch = "x86_64")]
fn avx2_floors(weight_bytes: &[usize]) -> Option<Floors> {
    use std::arch::x86_64::*;
    #[target_feature(enable = "avx2,fma")]
    fn fma_loop(iterations: u64) -> f32 {
        let m = _mm256_set1_ps(black_box(0.999_9));
        let a = _mm256_set1_ps(black_box(1e-4));
        let mut acc = [_mm256_set1_ps(1.0); 12];
        for _ in 0..iterations {
            for v in &mut acc {
                *v = _mm256_fmadd_ps(*v, m, a);
            }
        }
        _mm256_cvtss_f32(
            acc.iter()
                .fold(_mm256_setzero_ps(), |s, &v| _mm256_add_ps(s, v)),
        )
    }
    #[target_feature(enable = "avx2")]
    fn read(buffer: &[f32]) -> f32 {
        let mut acc = [_mm256_setzero_ps(); 8];
        for chunk in buffer.chunks_exact(64) {
            for (k, v) in acc.iter_mut().enumerate() {
                // SAFETY: 8·k + 8 <= 64 = chunk length.
                *v = _mm256_add_ps(*v, unsafe { _mm256_loadu_ps(chunk.as_ptr().add(8 * k)) });
            }
        }
        _mm256_cvtss_f32(
            acc.iter()
                .fold(_mm256_setzero_ps(), |s, &v| _mm256_add_ps(s, v)),
        )
    }
    if !Kernel::Avx2Fma.is_available() {
        return None;
    }
    // SAFETY (both closures): AVX2 and FMA checked above.
    Some(measure_floors(
        8,
        weight_bytes,
        |n| unsafe { fma_loop(n) },
        |b| unsafe { read(b) },
    ))
}

/// AVX-512 floors: as the AVX2 ones with 16-lane FMAs and 64-byte loads (one cache line each).
#[cfg(target_arch = "x86_64")]
fn avx512_floors(weight_bytes: &[usize]) -> Option<Floors> {
    use std::arch::x86_64::*;
    #[target_feature(enable = "avx512f")]
    fn fma_loop(iterations: u64) -> f32 {
        let m = _mm512_set1_ps(black_box(0.999_9));
        let a = _mm512_set1_ps(black_box(1e-4));
        let mut acc = [_mm512_set1_ps(1.0); 12];
        for _ in 0..iterations {
            for v in &mut acc {
                *v = _mm512_fmadd_ps(*v, m, a);
            }
        }
        _mm512_reduce_add_ps(
            acc.iter()
                .fold(_mm512_setzero_ps(), |s, &v| _mm512_add_ps(s, v)),
        )
    }
    #[target_feature(enable = "avx512f")]
    fn read(buffer: &[f32]) -> f32 {
        let mut acc = [_mm512_setzero_ps(); 8];
        for chunk in buffer.chunks_exact(128) {
            for (k, v) in acc.iter_mut().enumerate() {
                // SAFETY: 16·k + 16 <= 128 = chunk length.
                *v = _mm512_add_ps(*v, unsafe { _mm512_loadu_ps(chunk.as_ptr().add(16 * k)) });
            }
        }
        _mm512_reduce_add_ps(
            acc.iter()
                .fold(_mm512_setzero_ps(), |s, &v| _mm512_add_ps(s, v)),
        )
    }
    if !Kernel::Avx512.is_available() {
        return None;
    }
    // SAFETY (both closures): AVX-512F checked above.
    Some(measure_floors(
        16,
        weight_bytes,
        |n| unsafe { fma_loop(n) },
        |b| unsafe { read(b) },
    ))
}

#[cfg(not(target_arch = "x86_64"))]
fn avx2_floors(_weight_bytes: &[usize]) -> Option<Floors> {
    None
}

#[cfg(not(target_arch = "x86_64"))]
fn avx512_floors(_weight_bytes: &[usize]) -> Option<Floors> {
    None
}

fn ratio(median_us: f64, floor_us: Option<f64>, what: &str) -> String {
    floor_us
        .map(|f| format!(" = {:.2}x {what}", median_us / f))
        .unwrap_or_default()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let _ = Args::parse();
    let widths = [&[OBS][..], &HIDDEN, &[ACT]].concat();
    let single = Controller::single(random_mlp("actor", &widths, true, 1)?);
    let hierarchical = random_hierarchical(OBS, &HIDDEN, ACT, 2, 2)?;
    let single_bf16 = single.rounded_to_bf16()?;
    let hierarchical_bf16 = hierarchical.rounded_to_bf16()?;
    // Weight and bias bytes one act reads: the actor, or the selector and one skill; `weight_size` bytes per weight.
    let bytes_at = |c: &Controller, nets: usize, weight_size: usize| {
        c.networks()
            .take(nets)
            .map(|m| weight_size * m.macs() + 4 * m.widths()[1..].iter().sum::<usize>())
            .sum::<usize>()
    };
    let networks = [
        ("single 45-512-256-128-12", &single, 1),
        ("single 45-512-256-128-12, bf16 weights", &single_bf16, 1),
        ("hierarchical, 2 skills", &hierarchical, 2),
        (
            "hierarchical, 2 skills, bf16 weights",
            &hierarchical_bf16,
            2,
        ),
    ];
    // Bytes one act streams with `kernel`: the portable kernel reads the f32 panels even of bf16 weights.
    let streamed = |c: &Controller, nets: usize, kernel: Kernel| {
        let half = c.has_bf16_weights() && kernel != Kernel::Portable;
        bytes_at(c, nets, if half { 2 } else { 4 })
    };
    let mut sizes: Vec<usize> = networks
        .iter()
        .flat_map(|&(_, c, nets)| Kernel::ALL.map(|k| streamed(c, nets, k)))
        .collect();
    sizes.sort_unstable();
    sizes.dedup();

    println!(
        "policy inference, batch 1, one thread: median of {RUNS} timed runs after {WARMUP} warm-up"
    );
    println!(
        "timer overhead (median of an empty timed region): {:.0} ns, included in the timings",
        timer_overhead_ns()
    );
    let isa_floors = [
        ("AVX-512", avx512_floors(&sizes)),
        ("AVX2", avx2_floors(&sizes)),
    ];
    for (isa, floors) in &isa_floors {
        match floors {
            Some(f) => println!(
                "{isa} floors: peak FMA (registers only) {:.1} G MAC/s; cached read 16 KiB (L1) {:.1} GB/s, {}",
                f.peak_macs_per_s / 1e9,
                f.l1_bytes_per_s / 1e9,
                f.read_bytes_per_s
                    .iter()
                    .map(|(b, r)| format!("{} KiB {:.1} GB/s", b / 1024, r / 1e9))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            None => println!("{isa} floors not measured: this CPU lacks {isa}"),
        }
    }
    // Each kernel against the floors of its own vector width; the portable one (SSE2 on baseline x86-64) is held to
    // the AVX2 floors, which are lower than its own.
    let floors_of = |kernel: Kernel| match kernel {
        Kernel::Avx512 => isa_floors[0].1.as_ref(),
        Kernel::Avx2Fma | Kernel::Portable => isa_floors[1].1.as_ref(),
    };
    let evict = vec![1.0_f32; 2 << 20]; // 8 MiB > L2: the weights come back from L3, as after a busy control tick

    for (name, controller, nets) in networks {
        let macs = controller.macs_per_act();
        println!();
        println!(
            "{name}: {macs} MACs and {} KiB of weights and biases per act ({} KiB for the portable kernel)",
            streamed(controller, nets, Kernel::Avx2Fma) / 1024,
            streamed(controller, nets, Kernel::Portable) / 1024,
        );
        for kernel in Kernel::ALL {
            let mut c = controller.clone();
            if !c.set_kernel(kernel) {
                println!("  {kernel:?}: not available on this CPU");
                continue;
            }
            let floors = floors_of(kernel);
            let compute_floor = floors.map(|f| macs as f64 / f.peak_macs_per_s * 1e6);
            let bytes = streamed(controller, nets, kernel);
            let stream_floor = floors.map(|f| bytes as f64 / f.read_rate(bytes) * 1e6);
            if let (Some(c), Some(m)) = (compute_floor, stream_floor) {
                println!("  {kernel:?} floors: arithmetic {c:.2} us (MACs / peak FMA), weight streaming {m:.2} us (bytes / read rate of that many bytes)");
            }
            for (label, evict) in [("warm", None), ("L2-cold", Some(&evict[..]))] {
                let s = time_act(&c, evict);
                println!(
                    "  {:<17} median {:6.2} us (p10 {:.2}, p99 {:.2}){}{}",
                    format!("{kernel:?} {label}:"),
                    s.median_us,
                    s.p10_us,
                    s.p99_us,
                    ratio(s.median_us, compute_floor, "arithmetic floor"),
                    ratio(s.median_us, stream_floor, "streaming floor"),
                );
            }
        }
    }
    Ok(())
}
