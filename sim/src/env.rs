//! One training or evaluation environment: a world plus its episode — start sampling, domain randomisation,
//! pushes, decimation (policy at 100 Hz over a 400 Hz world), observation noise and the action mapping.

use crate::action::{clip_action, joint_targets, ACTION_DIM};
use crate::error::InvalidConfig;
use crate::init_state::{InitConfig, InitKind};
use crate::observation::{build_observation, ObsNoise, OBS_DIM};
use crate::randomization::Randomization;
use crate::robot::{Robot, NUM_JOINTS};
use crate::state::RobotState;
use crate::terrain::{Terrain, TerrainConfig};
use crate::world::{Fault, PhysicsParams, World};
use rand::rngs::StdRng;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Everything that defines an environment besides the robot (a `[env]` table in a task or preset TOML).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    pub physics: PhysicsParams,
    /// Physics steps per policy step: 4 gives the paper's 100 Hz policy over 400 Hz physics.
    pub decimation: u32,
    /// Episode length (s); time is the only termination.
    pub episode_length: f32,
    pub terrain: TerrainConfig,
    pub init: InitConfig,
    pub randomization: Randomization,
    pub noise: ObsNoise,
    /// Retries for a drop whose random joint angles put two links inside each other.
    pub max_init_retries: u32,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            physics: PhysicsParams::default(),
            decimation: 4,
            episode_length: 6.0,
            terrain: TerrainConfig::Flat,
            init: InitConfig::default(),
            randomization: Randomization::default(),
            noise: ObsNoise::default(),
            max_init_retries: 8,
        }
    }
}

impl EnvConfig {
    pub fn validate(&self) -> Result<(), InvalidConfig> {
        self.physics.validate()?;
        self.terrain.validate()?;
        self.init.validate()?;
        self.randomization.validate()?;
        self.noise.validate()?;
        if !(1..=100).contains(&self.decimation) {
            return Err(InvalidConfig(format!(
                "env.decimation must be in 1..=100, got {}",
                self.decimation
            )));
        }
        if !(self.episode_length.is_finite()
            && self.episode_length > 0.0
            && self.episode_length <= 3600.0)
        {
            return Err(InvalidConfig(format!(
                "env.episode_length must be in (0, 3600] s, got {}",
                self.episode_length
            )));
        }
        Ok(())
    }

    /// Policy period (s).
    pub fn policy_dt(&self) -> f32 {
        self.physics.dt * self.decimation as f32
    }

    pub fn episode_steps(&self) -> u32 {
        (self.episode_length / self.policy_dt()).round().max(1.0) as u32
    }
}

/// What one policy step did to the episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepOutcome {
    /// The episode reached its time limit (the caller resets).
    pub time_out: bool,
    /// The physics failed; the episode must be reset.
    pub fault: Option<Fault>,
}

pub struct Env {
    config: Arc<EnvConfig>,
    world: World,
    rng: StdRng,
    seed: u64,
    episode: u64,
    init_kind: InitKind,
    step_in_episode: u32,
    /// Physics steps since the last push, across episodes (as legged_gym counts it).
    since_push: u64,
    prev_action: [f32; ACTION_DIM],
    state: RobotState,
    qd_at_last_step: [f32; NUM_JOINTS],
}

impl Env {
    /// An environment with its own seed; `reset` is called once here.
    pub fn new(robot: Arc<Robot>, config: Arc<EnvConfig>, seed: u64) -> Self {
        let terrain = Terrain::new(&config.terrain, seed);
        let q = *robot.standing();
        let world = World::new(
            robot,
            terrain,
            &config.physics,
            Default::default(),
            crate::Pose::IDENTITY,
            &q,
        );
        let mut env = Self {
            config,
            world,
            rng: StdRng::seed_from_u64(seed),
            seed,
            episode: 0,
            init_kind: InitKind::Standing,
            step_in_episode: 0,
            since_push: 0,
            prev_action: [0.0; ACTION_DIM],
            state: RobotState::default(),
            qd_at_last_step: [0.0; NUM_JOINTS],
        };
        env.reset();
        env
    }

    /// Starts a new episode: new body parameters and a new start, drawn from this environment's own stream so that
    /// the sequence does not depend on what other environments or threads do.
    pub fn reset(&mut self) {
        self.episode += 1;
        self.rng =
            StdRng::seed_from_u64(self.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ self.episode);
        let cfg = self.config.clone();
        let robot = self.world.robot().clone();
        let terrain = self.world.terrain().clone();
        let body = cfg.randomization.body(&robot, &mut self.rng);
        let kind = cfg.init.kind(&mut self.rng);
        let ground = terrain.height_at(0.0, 0.0);
        for attempt in 0..=cfg.max_init_retries {
            let (pose, q) = cfg.init.sample(kind, &robot, ground, &mut self.rng);
            self.world = World::new(robot.clone(), terrain.clone(), &cfg.physics, body, pose, &q);
            let clear = !self.world.self_penetrating() && !self.world.terrain_penetrating();
            if attempt == cfg.max_init_retries || clear {
                break;
            }
        }
        self.init_kind = kind;
        self.step_in_episode = 0;
        self.prev_action = [0.0; ACTION_DIM];
        self.state = self.world.state();
        self.qd_at_last_step = self.state.qd;
    }

    /// Puts the environment into a given start instead of a random one (evaluation, tests).
    pub fn reset_to(&mut self, pose: crate::Pose, q: &[f32; NUM_JOINTS]) {
        self.world.place(pose, q);
        self.step_in_episode = 0;
        self.prev_action = [0.0; ACTION_DIM];
        self.state = self.world.state();
        self.qd_at_last_step = self.state.qd;
    }

    /// Moves this episode's clock forward by `steps` (capped one short of the time limit), so that environments
    /// started together do not all time out together (legged_gym spreads the first episode the same way).
    pub fn advance_episode_clock(&mut self, steps: u32) {
        self.step_in_episode = steps.min(self.config.episode_steps().saturating_sub(1));
    }

    /// One policy step: map the action to joint targets, run `decimation` physics steps, refresh the state.
    pub fn step(&mut self, action: &[f32; ACTION_DIM]) -> StepOutcome {
        let a = clip_action(action);
        let q_des = joint_targets(&self.state.q, &a);
        self.world.set_targets(&q_des);
        let push_every =
            (self.config.randomization.push_interval / self.config.physics.dt).round() as u64;
        let mut outcome = StepOutcome::default();
        for _ in 0..self.config.decimation {
            self.since_push += 1;
            if push_every > 0 && self.since_push >= push_every {
                self.since_push = 0;
                let dv = self
                    .config
                    .randomization
                    .push(self.world.robot(), &mut self.rng);
                self.world.push(dv);
            }
            if let Err(f) = self.world.step() {
                outcome.fault = Some(f);
                return outcome;
            }
        }
        self.prev_action = a;
        self.state = self.world.state();
        // Joint acceleration over the policy period, as the reward and the evaluation use it.
        let inv = 1.0 / self.config.policy_dt();
        for j in 0..NUM_JOINTS {
            self.state.qdd[j] = (self.state.qd[j] - self.qd_at_last_step[j]) * inv;
        }
        self.qd_at_last_step = self.state.qd;
        self.step_in_episode += 1;
        outcome.time_out = self.step_in_episode >= self.config.episode_steps();
        outcome
    }

    /// The observation of the current state, with the configured noise.
    pub fn observe(&mut self, out: &mut [f32; OBS_DIM]) {
        build_observation(&self.state, &self.prev_action, out);
        self.config.noise.apply(out, &mut self.rng);
    }

    /// State after the last step; `qdd` is the finite difference over the policy period.
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    pub fn prev_action(&self) -> &[f32; ACTION_DIM] {
        &self.prev_action
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// Direct access for disturbances; the cached state refreshes at the next step.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    pub fn robot(&self) -> &Arc<Robot> {
        self.world.robot()
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    pub fn init_kind(&self) -> InitKind {
        self.init_kind
    }

    pub fn step_in_episode(&self) -> u32 {
        self.step_in_episode
    }
}
