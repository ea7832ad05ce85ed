//! Evaluation of a policy in the agent's own runtime (`agent::policy::Controller`): success rate, time to recover,
//! and the smoothness measures of the paper's Table 4 — σ of the action rate a_t − a_{t−1} and of the joint
//! acceleration, overall and per joint.
//!
//! Success is the paper's "within 5 s of the starting fall recovery" read strictly: the clock starts when the robot
//! is released, so the fall is part of the 5 s; the base must rise above the success height after the first
//! touchdown (a drop starts above it) at most 5 s after release and stay there for 0.5 s. An episode is therefore
//! 5.5 s long, and the time to recover is counted from release too. Sensor noise is on, as in training.

use crate::act::Act;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim::{
    Env, EnvConfig, InitConfig, InitKind, ObsNoise, Randomization, Robot, TerrainConfig,
    ACTION_DIM, NUM_JOINTS, OBS_DIM,
};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvalConfig {
    pub episodes: usize,
    pub init: InitKind,
    /// Window in which the robot must recover (s): 5 in the paper.
    pub window: f32,
    /// How long the height must stay above the success height to count (s).
    pub hold: f32,
    pub terrain: TerrainConfig,
    pub seed: u64,
    /// Drop heights, tilt bound and standing spread of the starts (the mix is replaced by `init`): a skill is
    /// evaluated on the starts it was trained for.
    #[serde(default)]
    pub starts: InitConfig,
    /// The kick test (paper Fig. 3): this disturbance at `at` seconds; `end_up_rate` is then the measure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kick: Option<KickTest>,
    /// Ground friction coefficient (the randomisation's range is 0.5–1.25; nominal 0.8).
    #[serde(default = "nominal_friction")]
    pub friction: f32,
}

fn nominal_friction() -> f32 {
    Randomization::none().friction[0]
}

/// A disturbance part-way through each episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KickTest {
    pub at: f32,
    pub disturbance: sim::Disturbance,
}

impl KickTest {
    /// A sideways impulse at the base, 1 s in: the paper's sideways kick scaled to `robot`: 90 N·s on the 60 kg robot standing at 0.607 m is a velocity
    /// change of 0.615 √(g·h); the same in those units on any robot.
    pub fn sideways_for(robot: &sim::Robot) -> Self {
        let dv = 0.615 * (9.81 * robot.pd_standing_height()).sqrt();
        Self::sideways(dv * robot.total_mass)
    }

    pub fn sideways(impulse: f32) -> Self {
        Self {
            at: 1.0,
            disturbance: sim::Disturbance::Impulse {
                impulse: [0.0, impulse, 0.0],
                point: [0.0, 0.0, 0.0],
                duration: 0.05,
            },
        }
    }
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            episodes: 200,
            init: InitKind::RandomDrop,
            window: 5.0,
            hold: 0.5,
            terrain: TerrainConfig::Flat,
            seed: 1_000_000,
            starts: InitConfig::default(),
            kick: None,
            friction: nominal_friction(),
        }
    }
}

/// Mean, median and 90th percentile of a sample.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    pub p50: f64,
    pub p90: f64,
}

impl Summary {
    fn of(mut v: Vec<f64>) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Self {
            n: v.len(),
            mean: v.iter().sum::<f64>() / v.len() as f64,
            p50: at(0.5),
            p90: at(0.9),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvalReport {
    pub config: EvalConfig,
    pub successes: usize,
    pub success_rate: f64,
    pub time_to_recover_s: Summary,
    pub sigma_action_rate: f64,
    pub sigma_joint_acceleration: f64,
    pub sigma_action_rate_per_joint: [f64; NUM_JOINTS],
    pub sigma_joint_acceleration_per_joint: [f64; NUM_JOINTS],
    /// Share of episodes whose base is above the success height for the last `hold` seconds.
    #[serde(default)]
    pub end_up_rate: f64,
    /// Share of (step, leg) pairs with |τ_hip − τ_knee| above the hip motor's limit (paper Fig. 9).
    #[serde(default)]
    pub hip_limit_exceeded: f64,
    /// Share of episodes that end feet-down — the base tilted at most [`FEET_DOWN_TILT`] from upright for the last
    /// `hold` seconds, whatever the height: the self-right skill's measure.
    #[serde(default)]
    pub feet_down_rate: f64,
    /// Share of episodes that end on the side: tilted more than [`FEET_DOWN_TILT`] and less than
    /// [`ON_BACK_TILT`] from upright.
    #[serde(default)]
    pub on_side_rate: f64,
    /// Share of episodes that end on the back: tilted more than [`ON_BACK_TILT`].
    #[serde(default)]
    pub on_back_rate: f64,
    /// Share of episodes that recovered and were down again at the end: the robot stood, then fell.
    #[serde(default)]
    pub fell_after_recovery_rate: f64,
    /// Where the robot stands at the end of the episodes that end up: base height (m), beside
    /// [`standing_height`](Self::standing_height).
    #[serde(default)]
    pub final_height: Summary,
    /// The robot's standing height under PD (m): what a recovery that ends in the standing posture reaches.
    #[serde(default)]
    pub standing_height: f64,
    /// Root-mean-square distance of q from the standing posture over the joints (rad) at the end of the episodes
    /// that end up: 0 is the standing posture, a crouched or splayed stance is larger.
    #[serde(default)]
    pub final_posture_rms: Summary,
    /// The actuator model the robot ran with (none in reports written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuators: Option<sim::pd::ActuatorModel>,
}

/// The largest tilt of the base's up axis from vertical (rad) that counts as feet-down: 30°.
pub const FEET_DOWN_TILT: f32 = std::f32::consts::FRAC_PI_6;

/// The smallest tilt (rad) that counts as lying on the back: 150°.
pub const ON_BACK_TILT: f32 = 5.0 * std::f32::consts::FRAC_PI_6;

/// Running first and second moments, per joint.
#[derive(Clone, Copy, Default)]
struct Moments {
    n: [f64; NUM_JOINTS],
    sum: [f64; NUM_JOINTS],
    sq: [f64; NUM_JOINTS],
}

impl Moments {
    fn add(&mut self, v: &[f32; NUM_JOINTS]) {
        for (j, &x) in v.iter().enumerate() {
            let x = x as f64;
            self.n[j] += 1.0;
            self.sum[j] += x;
            self.sq[j] += x * x;
        }
    }

    fn merge(mut self, o: Self) -> Self {
        for j in 0..NUM_JOINTS {
            self.n[j] += o.n[j];
            self.sum[j] += o.sum[j];
            self.sq[j] += o.sq[j];
        }
        self
    }

    fn sigma(n: f64, sum: f64, sq: f64) -> f64 {
        if n < 2.0 {
            return 0.0;
        }
        let mean = sum / n;
        ((sq / n - mean * mean).max(0.0) * n / (n - 1.0)).sqrt()
    }

    fn per_joint(&self) -> [f64; NUM_JOINTS] {
        std::array::from_fn(|j| Self::sigma(self.n[j], self.sum[j], self.sq[j]))
    }

    fn overall(&self) -> f64 {
        Self::sigma(
            self.n.iter().sum(),
            self.sum.iter().sum(),
            self.sq.iter().sum(),
        )
    }
}

struct Episode {
    recovered_at: Option<f32>,
    ended_up: bool,
    ended_feet_down: bool,
    /// The base's tilt from upright at the end (rad).
    end_tilt: f32,
    end_height: f32,
    /// RMS of q − the standing posture at the end (rad).
    end_posture_rms: f32,
    hip_exceeded: u64,
    leg_steps: u64,
    action_rate: Moments,
    qdd: Moments,
}

/// Which evaluation episodes [`evaluate_recording`] writes as logs.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    pub dir: PathBuf,
    /// Every episode, not only those that did not recover.
    pub all: bool,
}

/// The state rate of a recorded episode (Hz): the agent's.
pub const RECORD_HZ: f32 = 50.0;

/// A recorded episode that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct RecordError {
    pub path: PathBuf,
    #[source]
    pub source: Box<dyn std::error::Error + Send + Sync>,
}

fn run_episode<A: Act>(
    controller: &A,
    robot: &Arc<Robot>,
    env_cfg: &Arc<EnvConfig>,
    cfg: &EvalConfig,
    i: usize,
    mut trace: Option<&mut Vec<sim::RobotState>>,
) -> Episode {
    let mut env = Env::new(
        robot.clone(),
        env_cfg.clone(),
        cfg.seed.wrapping_add(i as u64),
    );
    let mut scratch = controller.scratch();
    let mut obs = [0.0; OBS_DIM];
    let mut action = [0.0; ACTION_DIM];
    let mut prev = [0.0; ACTION_DIM];
    let dt = env_cfg.policy_dt();
    let steps = ((cfg.window + cfg.hold) / dt).round() as usize;
    let hold_steps = (cfg.hold / dt).round().max(1.0) as usize;
    let h = robot.success_height();
    let (mut above_since, mut recovered_at) = (None, None);
    let mut level_since = None;
    let mut landed = false;
    let level_gz = -FEET_DOWN_TILT.cos();
    let (mut action_rate, mut qdd) = (Moments::default(), Moments::default());
    let kick_step = cfg.kick.as_ref().map(|k| (k.at / dt).round() as usize);
    let (mut hip_exceeded, mut leg_steps, mut last_k) = (0u64, 0u64, 0usize);
    let trace_every = ((1.0 / (RECORD_HZ * dt)).round() as usize).max(1);
    for k in 0..steps {
        if let (Some(t), true) = (trace.as_deref_mut(), k % trace_every == 0) {
            t.push(*env.state());
        }
        if kick_step == Some(k) {
            if let Some(kick) = &cfg.kick {
                kick.disturbance.apply(env.world_mut());
            }
        }
        last_k = k;
        env.observe(&mut obs);
        controller.act(&obs, &mut scratch, &mut action);
        let a = sim::action::clip_action(&action);
        if k > 0 {
            action_rate.add(&std::array::from_fn(|j| a[j] - prev[j]));
        }
        prev = a;
        if env.step(&a).fault.is_some() {
            break;
        }
        qdd.add(&env.state().qdd);
        hip_exceeded += u64::from(env.state().hip_overloads);
        leg_steps += sim::NUM_LEGS as u64;
        // Recovery counts from touchdown: a drop starts above the success height, and half a second of falling
        // and landing on the feet is not a stand-up.
        landed |= env.state().terrain_contacts > 0;
        if landed && env.state().height > h {
            let since = *above_since.get_or_insert(k);
            if recovered_at.is_none()
                && k + 1 - since >= hold_steps
                && since as f32 * dt <= cfg.window
            {
                recovered_at = Some(since as f32 * dt);
            }
        } else {
            above_since = None;
        }
        if env.state().projected_gravity[2] <= level_gz {
            level_since.get_or_insert(k);
        } else {
            level_since = None;
        }
    }
    let ended_up = above_since.is_some_and(|since| last_k + 1 - since >= hold_steps);
    let ended_feet_down = level_since.is_some_and(|since| last_k + 1 - since >= hold_steps);
    Episode {
        recovered_at,
        ended_up,
        ended_feet_down,
        end_tilt: (-env.state().projected_gravity[2]).clamp(-1.0, 1.0).acos(),
        end_height: env.state().height,
        end_posture_rms: (env
            .state()
            .q
            .iter()
            .zip(robot.standing())
            .map(|(q, s)| (q - s) * (q - s))
            .sum::<f32>()
            / NUM_JOINTS as f32)
            .sqrt(),
        hip_exceeded,
        leg_steps,
        action_rate,
        qdd,
    }
}

/// Runs `cfg.episodes` episodes in parallel (each its own seed, no randomisation or pushes, sensor noise on).
pub fn evaluate<A: Act>(controller: &A, robot: Arc<Robot>, cfg: &EvalConfig) -> EvalReport {
    match evaluate_recording(controller, robot, cfg, None) {
        Ok((report, _)) => report,
        // Nothing is written without a recording.
        Err(e) => unreachable!("{e}"),
    }
}

/// [`evaluate`], and with `recording` each episode that did not recover (or every one) written as an MCAP log
/// Foxglove draws (`sim::episode_log`: state, transforms, scene, contacts at [`RECORD_HZ`]), named
/// `episode-<i>-seed-<seed>.mcap`. Returns the report and the files written.
pub fn evaluate_recording<A: Act>(
    controller: &A,
    robot: Arc<Robot>,
    cfg: &EvalConfig,
    recording: Option<&Recording>,
) -> Result<(EvalReport, Vec<PathBuf>), RecordError> {
    if let Some(r) = recording {
        std::fs::create_dir_all(&r.dir).map_err(|e| RecordError {
            path: r.dir.clone(),
            source: Box::new(e),
        })?;
    }
    let one_hot = |k: InitKind| if cfg.init == k { 1.0 } else { 0.0 };
    let env_cfg = Arc::new(EnvConfig {
        // The loop below runs window + hold; the environment's own time limit is the same, so nothing is cut.
        episode_length: cfg.window + cfg.hold,
        terrain: cfg.terrain.clone(),
        init: InitConfig {
            p_random_drop: one_hot(InitKind::RandomDrop),
            p_upright_drop: one_hot(InitKind::UprightDrop),
            p_standing: one_hot(InitKind::Standing),
            p_inverted_drop: one_hot(InitKind::InvertedDrop),
            ..cfg.starts.clone()
        },
        randomization: Randomization {
            friction: [cfg.friction; 2],
            ..Randomization::none()
        },
        noise: ObsNoise::default(),
        ..Default::default()
    });
    let terrain_seed = |i: usize| cfg.seed.wrapping_add(i as u64);
    let run: Vec<(Episode, Option<Result<PathBuf, RecordError>>)> = (0..cfg.episodes)
        .into_par_iter()
        .map(|i| {
            let mut trace = recording.map(|_| Vec::new());
            let e = run_episode(controller, &robot, &env_cfg, cfg, i, trace.as_mut());
            let file = match (recording, trace) {
                (Some(r), Some(t)) if r.all || e.recovered_at.is_none() => {
                    let path = r
                        .dir
                        .join(format!("episode-{i}-seed-{}.mcap", terrain_seed(i)));
                    Some(write_episode(&path, &robot, &env_cfg, terrain_seed(i), &t).map(|_| path))
                }
                _ => None,
            };
            (e, file)
        })
        .collect();
    let mut files = Vec::new();
    let mut episodes = Vec::with_capacity(run.len());
    for (e, file) in run {
        if let Some(f) = file {
            files.push(f?);
        }
        episodes.push(e);
    }
    let times: Vec<f64> = episodes
        .iter()
        .filter_map(|e| e.recovered_at.map(f64::from))
        .collect();
    let successes = times.len();
    let share = |f: &dyn Fn(&Episode) -> bool| {
        episodes.iter().filter(|e| f(e)).count() as f64 / cfg.episodes.max(1) as f64
    };
    let (ar, qdd) = episodes
        .iter()
        .fold((Moments::default(), Moments::default()), |(a, q), e| {
            (a.merge(e.action_rate), q.merge(e.qdd))
        });
    let up: Vec<&Episode> = episodes.iter().filter(|e| e.ended_up).collect();
    let report = EvalReport {
        config: cfg.clone(),
        successes,
        success_rate: successes as f64 / cfg.episodes.max(1) as f64,
        time_to_recover_s: Summary::of(times),
        sigma_action_rate: ar.overall(),
        sigma_joint_acceleration: qdd.overall(),
        sigma_action_rate_per_joint: ar.per_joint(),
        sigma_joint_acceleration_per_joint: qdd.per_joint(),
        end_up_rate: share(&|e| e.ended_up),
        hip_limit_exceeded: episodes.iter().map(|e| e.hip_exceeded).sum::<u64>() as f64
            / episodes.iter().map(|e| e.leg_steps).sum::<u64>().max(1) as f64,
        feet_down_rate: share(&|e| e.ended_feet_down),
        on_side_rate: share(&|e| (FEET_DOWN_TILT..ON_BACK_TILT).contains(&e.end_tilt)),
        on_back_rate: share(&|e| e.end_tilt >= ON_BACK_TILT),
        fell_after_recovery_rate: share(&|e| e.recovered_at.is_some() && !e.ended_up),
        final_height: Summary::of(up.iter().map(|e| f64::from(e.end_height)).collect()),
        standing_height: f64::from(robot.pd_standing_height()),
        final_posture_rms: Summary::of(up.iter().map(|e| f64::from(e.end_posture_rms)).collect()),
        actuators: Some(robot.actuators().model),
    };
    Ok((report, files))
}

/// One episode's states as a log, on the terrain its environment built from `seed`.
fn write_episode(
    path: &Path,
    robot: &Robot,
    env_cfg: &EnvConfig,
    seed: u64,
    trace: &[sim::RobotState],
) -> Result<(), RecordError> {
    let err = |e: Box<dyn std::error::Error + Send + Sync>| RecordError {
        path: path.to_path_buf(),
        source: e,
    };
    let file = std::fs::File::create(path).map_err(|e| err(Box::new(e)))?;
    let terrain = sim::Terrain::new(&env_cfg.terrain, seed);
    let mut log = sim::episode_log::EpisodeLog::create(
        std::io::BufWriter::new(file),
        robot,
        "eval",
        &terrain,
        0,
    )
    .map_err(|e| err(Box::new(e)))?;
    for s in trace {
        log.record((s.time * 1e9) as u64, s)
            .map_err(|e| err(Box::new(e)))?;
    }
    log.finish().map_err(|e| err(Box::new(e)))
}

impl EvalReport {
    /// A readable table.
    pub fn table(&self) -> String {
        let t = &self.time_to_recover_s;
        format!(
            "episodes             {} (seeds {}…)\n\
             init                 {:?}, {} actuators\n\
             success (>{:.2} s hold within {:.1} s)  {}/{} = {:.1} %\n\
             time to recover (s)  mean {:.2}  p50 {:.2}  p90 {:.2}\n\
             up at the end        {:.1} %\n\
             feet-down at the end {:.1} %\n\
             on side / back at the end {:.1} / {:.1} %\n\
             stood, then fell     {:.1} %\n\
             final height (up)    p50 {:.3} m (standing {:.3} m), posture RMS p50 {:.3} rad\n\
             σ action rate        {:.4}\n\
             σ joint accel        {:.2} rad/s²\n\
             hip limit exceeded   {:.2} % of leg-steps\n",
            self.config.episodes,
            self.config.seed,
            self.config.init,
            self.actuators.map_or("-", |m| m.name()),
            self.config.hold,
            self.config.window,
            self.successes,
            self.config.episodes,
            100.0 * self.success_rate,
            t.mean,
            t.p50,
            t.p90,
            100.0 * self.end_up_rate,
            100.0 * self.feet_down_rate,
            100.0 * self.on_side_rate,
            100.0 * self.on_back_rate,
            100.0 * self.fell_after_recovery_rate,
            self.final_height.p50,
            self.standing_height,
            self.final_posture_rms.p50,
            self.sigma_action_rate,
            self.sigma_joint_acceleration,
            100.0 * self.hip_limit_exceeded
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_standing_controller_succeeds_and_a_limp_one_fails() {
        let robot = Arc::new(Robot::aidin8().unwrap());
        let cfg = EvalConfig {
            episodes: 6,
            init: InitKind::Standing,
            window: 1.0,
            hold: 0.5,
            ..Default::default()
        };
        let good = evaluate(
            &crate::reference::scripted::pose_tracker("stand", robot.standing(), 10.0),
            robot.clone(),
            &cfg,
        );
        assert_eq!(good.successes, 6, "{}", good.table());
        assert_eq!(good.end_up_rate, 1.0);
        assert_eq!(good.feet_down_rate, 1.0);
        assert_eq!(good.on_side_rate + good.on_back_rate, 0.0);
        assert_eq!(good.fell_after_recovery_rate, 0.0);
        assert!(good.time_to_recover_s.p90 < 0.1);
        // The tracker holds the standing posture: it ends at the standing height, q within the PD sag of it.
        assert_eq!(good.final_height.n, 6);
        assert!(
            (good.final_height.p50 - good.standing_height).abs() < 0.02,
            "{}",
            good.table()
        );
        assert!(good.final_posture_rms.p90 < 0.1, "{}", good.table());
        // A hard sideways kick knocks the stiff posture tracker over: it ends down.
        let kicked = evaluate(
            &crate::reference::scripted::pose_tracker("stand", robot.standing(), 10.0),
            robot.clone(),
            &EvalConfig {
                window: 3.0,
                kick: Some(KickTest::sideways(400.0)),
                ..cfg.clone()
            },
        );
        assert!(kicked.end_up_rate < 0.5, "{}", kicked.table());
        assert!(
            kicked.feet_down_rate < 0.5,
            "it cannot right itself: {}",
            kicked.table()
        );
        // It stood before the kick, and the episodes it does not get up from end lying down.
        assert!(kicked.fell_after_recovery_rate > 0.5, "{}", kicked.table());
        assert!(
            kicked.on_side_rate + kicked.on_back_rate >= 1.0 - kicked.feet_down_rate - 1e-9,
            "{}",
            kicked.table()
        );
        let drops = EvalConfig {
            init: InitKind::RandomDrop,
            ..cfg
        };
        let bad = evaluate(&crate::reference::scripted::limp(), robot, &drops);
        assert_eq!(bad.successes, 0, "{}", bad.table());
        assert_eq!(bad.end_up_rate, 0.0);
        assert_eq!(bad.final_height.n, 0, "no episode ends up");
        // Limp, only the servos' damping acts: it overloads the hip motor at most at an impact.
        assert!(bad.hip_limit_exceeded < 0.005, "{}", bad.hip_limit_exceeded);
        assert_eq!(
            bad.sigma_action_rate, 0.0,
            "a constant policy has no action rate"
        );
    }

    /// The seed decides the drops: the same seed gives the same report, another seed other episodes.
    #[test]
    fn the_seed_picks_the_drops() {
        let robot = Arc::new(Robot::aidin8().unwrap());
        let tracker = crate::reference::scripted::pose_tracker("stand", robot.standing(), 10.0);
        let cfg = |seed| EvalConfig {
            episodes: 3,
            window: 1.0,
            hold: 0.5,
            seed,
            ..Default::default()
        };
        let a = evaluate(&tracker, robot.clone(), &cfg(7));
        let again = evaluate(&tracker, robot.clone(), &cfg(7));
        let other = evaluate(&tracker, robot, &cfg(8));
        let json = |r: &EvalReport| serde_json::to_string(r).unwrap();
        assert_eq!(json(&a), json(&again));
        assert!(a.table().contains("seeds 7"), "{}", a.table());
        assert_ne!(
            a.sigma_joint_acceleration_per_joint, other.sigma_joint_acceleration_per_joint,
            "seed 8 dropped the robot the same way as seed 7"
        );
    }

    #[test]
    fn moments_give_the_sample_standard_deviation() {
        let mut m = Moments::default();
        for v in [1.0f32, 2.0, 3.0, 4.0] {
            m.add(&[v; NUM_JOINTS]);
        }
        // Per joint: 4 samples, variance 5/3. Overall: the same values 12 times each, 48 samples.
        assert!((m.per_joint()[0] - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((m.overall() - (1.25f64 * 48.0 / 47.0).sqrt()).abs() < 1e-12);
    }
}
