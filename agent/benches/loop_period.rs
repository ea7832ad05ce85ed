//! Loop-period benchmark: the control thread on the sim backend paced to wall-clock time at 400 Hz (the physics
//! rate) and 1 kHz (physics dt = 1 ms), in recover with a 45-512-256-128-12 policy, and on a fake 1 kHz backend that
//! only waits for its deadline (the runtime's own cost without physics). Anchor, measured in the same run: a bare
//! pacing loop (the same sleep-then-spin wait, no work) at each rate. Prints p50 / p99 / max period and missed
//! deadlines (periods > 1.5 × nominal).
//!
//! `cargo bench -p agent --bench loop_period -- [SECONDS per case, default 5]`

use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Parser;

use agent::policy::synth::random_mlp;
use agent::policy::{Activation, Controller, Layer, Mlp, PolicyFile, TrainingMeta};
use agent::robot::{Backend, BackendError, Clock, RobotInfo, SimBackend, SimBackendConfig};
use agent::runtime::{Command, LoopStats, Runtime, RuntimeConfig};
use sim::{Disturbance, PhysicsParams, RobotState, NUM_JOINTS};

const SPIN: Duration = Duration::from_micros(150);

#[derive(Parser)]
#[command(
    about = "Loop-period benchmark: the control thread at 400 Hz and 1 kHz against a bare pacing loop"
)]
struct Args {
    /// Seconds per case, in (0, 600].
    #[arg(default_value_t = 5.0, value_parser = seconds)]
    seconds: f64,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() && v > 0.0 && v <= 600.0 {
        Ok(v)
    } else {
        Err(format!("must be in (0, 600], got {v}"))
    }
}

/// A full-size policy with a damped output layer, so that the robot moves but stays within the soft limits.
fn policy(robot: &sim::Robot) -> Result<PolicyFile, Box<dyn std::error::Error>> {
    let widths = vec![45, 512, 256, 128, 12];
    let mlp = random_mlp("actor", &widths, true, 1)?;
    let depth = mlp.depth();
    let mut layers = Vec::with_capacity(depth);
    for l in 0..depth {
        let layer = mlp.layer(l).ok_or("missing layer")?;
        let s = if l + 1 == depth { 0.02 } else { 1.0 };
        layers.push(Layer {
            weights: layer.weights.iter().map(|w| w * s).collect(),
            bias: layer.bias.iter().map(|b| b * s).collect(),
        });
    }
    let norm = mlp.normaliser().cloned();
    let mlp = Mlp::new("actor", widths, Activation::Elu, norm, layers)?;
    Ok(PolicyFile::new(
        robot.name(),
        robot.config.joints.clone(),
        sim::action::ACTION_SCALE,
        Controller::single(mlp),
        TrainingMeta::default(),
    )?)
}

/// Sleep until `spin` before the deadline, then spin: the wait every paced backend here uses.
fn wait_until(deadline: Instant) {
    if let Some(d) = deadline.checked_duration_since(Instant::now() + SPIN) {
        std::thread::sleep(d);
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

/// A robot that does nothing but keep time: the runtime's cost alone.
struct PacedFake {
    info: RobotInfo,
    state: RobotState,
    period: Duration,
    deadline: Option<Instant>,
}

impl Backend for PacedFake {
    fn info(&self) -> &RobotInfo {
        &self.info
    }
    fn read(&mut self, out: &mut RobotState) {
        *out = self.state;
    }
    fn write(&mut self, _q_des: &[f32; NUM_JOINTS]) {}
    fn pd_rate_hz(&self) -> f64 {
        1.0 / self.period.as_secs_f64()
    }
    fn tick_pd(&mut self) -> Result<(), BackendError> {
        let d = self
            .deadline
            .unwrap_or_else(|| Instant::now() + self.period);
        wait_until(d);
        self.deadline = Some(d + self.period);
        self.state.time += self.period.as_secs_f64();
        Ok(())
    }
    fn disturb(&mut self, _d: &Disturbance) -> Result<(), BackendError> {
        Err(BackendError::NotSimulated {
            reason: "timing fake",
        })
    }
    fn is_simulated(&self) -> bool {
        false
    }
}

/// The anchor: the pacing loop alone, same histogram.
fn bare_pacing(period: Duration, seconds: f64) -> (f64, f64, f64, u64) {
    let n = (seconds / period.as_secs_f64()) as usize;
    let mut periods = Vec::with_capacity(n);
    let mut deadline = Instant::now() + period;
    let mut last = Instant::now();
    for _ in 0..n {
        wait_until(deadline);
        deadline += period;
        let now = Instant::now();
        periods.push((now - last).as_secs_f64() * 1e6);
        last = now;
    }
    periods.sort_by(f64::total_cmp);
    let q = |f: f64| periods[((f * n as f64) as usize).min(n - 1)];
    let nominal = period.as_secs_f64() * 1e6;
    let missed = periods.iter().filter(|&&p| p > 1.5 * nominal).count() as u64;
    (q(0.5), q(0.99), periods[n - 1], missed)
}

fn row(case: &str, s: &LoopStats, ticks: u64, end: &str) {
    println!(
        "{case:<34} {:>7.0} {:>8.1} {:>8.1} {:>8.1} {:>7} {:>8}   p99/nominal {:.3} {end}",
        s.nominal_us,
        s.p50_us,
        s.p99_us,
        s.max_us,
        s.missed_deadlines,
        ticks,
        s.p99_us / s.nominal_us
    );
}

fn run(
    case: &str,
    robot: Box<dyn Backend>,
    policy: Option<PolicyFile>,
    seconds: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    let recover = policy.is_some();
    let (rt, h) = Runtime::spawn(
        robot,
        policy.map(|p| ("bench".to_string(), p)),
        RuntimeConfig::default(),
    )?;
    if recover {
        h.command(Command::Recover, Duration::from_secs(5))?;
    }
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let report = rt.shutdown()?;
    let end = format!(
        "(ended in {}, {} policy steps)",
        report.final_mode, report.policy_steps
    );
    row(case, &report.stats, report.ticks, &end);
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds = Args::parse().seconds;
    let robot = Arc::new(sim::Robot::aidin8()?);
    let file = policy(&robot)?;
    println!("{seconds} s per case; periods in µs; missed = period > 1.5 × nominal");
    println!(
        "{:<34} {:>7} {:>8} {:>8} {:>8} {:>7} {:>8}",
        "case", "nominal", "p50", "p99", "max", "missed", "ticks"
    );
    for hz in [400.0, 1000.0] {
        let period = Duration::from_secs_f64(1.0 / hz);
        let (p50, p99, max, missed) = bare_pacing(period, seconds);
        let anchor = LoopStats {
            samples: 0,
            nominal_us: period.as_secs_f64() as f32 * 1e6,
            p50_us: p50 as f32,
            p99_us: p99 as f32,
            max_us: max as f32,
            missed_deadlines: missed,
        };
        row(
            &format!("anchor: bare pacing {hz} Hz"),
            &anchor,
            (seconds * hz) as u64,
            "",
        );
        let cfg = SimBackendConfig {
            physics: PhysicsParams {
                dt: (1.0 / hz) as f32,
                ..Default::default()
            },
            clock: Clock::Wall,
            spin: SPIN,
            ..Default::default()
        };
        let sim = SimBackend::new(robot.clone(), cfg)?;
        run(
            &format!("sim {hz} Hz, recover"),
            Box::new(sim),
            Some(file.clone()),
            seconds,
        )?;
    }
    let fake = PacedFake {
        info: RobotInfo::from_sim(&robot),
        state: RobotState {
            height: 0.6,
            projected_gravity: [0.0, 0.0, -1.0],
            q: *robot.standing(),
            ..Default::default()
        },
        period: Duration::from_millis(1),
        deadline: None,
    };
    run(
        "fake 1000 Hz (no physics), recover",
        Box::new(fake),
        Some(file),
        seconds,
    )?;
    Ok(())
}
