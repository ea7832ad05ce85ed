//! The simulated robot: one `sim::World` stepped once per PD period (the physics rate, 400 Hz by default), paced to
//! wall-clock time for a live robot or run as fast as possible on a simulated clock for tests.
//!
//! Not allocation-free: rapier's physics step allocates (≈ 13 allocations per step, see `agent/tests/
//! runtime_alloc.rs`), and flip / drop rebuild the world. Everything else on the control thread is; a hardware
//! backend has no physics step.

use std::sync::Arc;
use std::time::{Duration, Instant};

use sim::{Disturbance, PhysicsParams, Pose, RobotState, Terrain, World, NUM_JOINTS};

use super::{Backend, BackendError, RobotInfo};

/// How `tick_pd` relates to real time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Clock {
    /// Each PD period lasts its real duration: a live simulated robot.
    Wall,
    /// No waiting: simulated time runs as fast as the CPU allows (tests, batch evaluation).
    Simulated,
}

/// How to build a simulated robot.
#[derive(Clone, Debug)]
pub struct SimBackendConfig {
    pub physics: PhysicsParams,
    pub terrain: Terrain,
    pub clock: Clock,
    /// Base pose and joint positions at start; `None`: standing on the ground.
    pub start: Option<(Pose, [f32; NUM_JOINTS])>,
    /// With `Clock::Wall`, sleep until this long before a deadline, then spin: `sleep` alone overshoots by tens of µs.
    pub spin: Duration,
}

impl Default for SimBackendConfig {
    fn default() -> Self {
        Self {
            physics: PhysicsParams::default(),
            terrain: Terrain::Flat,
            clock: Clock::Simulated,
            start: None,
            spin: Duration::from_micros(150),
        }
    }
}

pub struct SimBackend {
    world: World,
    info: RobotInfo,
    clock: Clock,
    period: Duration,
    spin: Duration,
    /// End of the current PD period (wall clock); set by the first `tick_pd`.
    deadline: Option<Instant>,
}

impl SimBackend {
    pub fn new(
        robot: Arc<sim::Robot>,
        cfg: SimBackendConfig,
    ) -> Result<SimBackend, sim::InvalidConfig> {
        cfg.physics.validate()?;
        let info = RobotInfo::from_sim(&robot);
        let (pose, q) = cfg.start.unwrap_or_else(|| {
            // Feet just touching the ground, at the standing posture.
            let z = robot.standing_height() + cfg.terrain.height_at(0.0, 0.0);
            (
                Pose::from_translation(sim::Vector::new(0.0, 0.0, z)),
                *robot.standing(),
            )
        });
        let world = World::new(
            robot,
            cfg.terrain.clone(),
            &cfg.physics,
            Default::default(),
            pose,
            &q,
        );
        Ok(SimBackend {
            world,
            info,
            clock: cfg.clock,
            period: Duration::from_secs_f64(cfg.physics.dt as f64),
            spin: cfg.spin,
            deadline: None,
        })
    }

    /// The simulated world (read-only: tests and visualisation).
    pub fn world(&self) -> &World {
        &self.world
    }

    fn wait_for_deadline(&mut self) {
        let now = Instant::now();
        let deadline = match self.deadline {
            Some(d) => d,
            None => now + self.period,
        };
        // Far behind (a debugger, a suspended VM): start over instead of racing to catch up.
        if now > deadline + 10 * self.period {
            self.deadline = Some(now + self.period);
            return;
        }
        if let Some(sleep) = deadline.checked_duration_since(now + self.spin) {
            std::thread::sleep(sleep);
        }
        while Instant::now() < deadline {
            std::hint::spin_loop();
        }
        self.deadline = Some(deadline + self.period);
    }
}

impl Backend for SimBackend {
    fn info(&self) -> &RobotInfo {
        &self.info
    }

    fn read(&mut self, out: &mut RobotState) {
        *out = self.world.state();
    }

    fn write(&mut self, q_des: &[f32; NUM_JOINTS]) {
        self.world.set_targets(q_des);
    }

    fn pd_rate_hz(&self) -> f64 {
        1.0 / self.world.dt() as f64
    }

    fn tick_pd(&mut self) -> Result<(), BackendError> {
        let stepped = self.world.step().map_err(|f| BackendError::Fault {
            reason: match f {
                sim::Fault::NonFinite => "simulation produced a non-finite value",
                sim::Fault::JointBlowUp => "simulated joint velocity blew up",
                sim::Fault::Quarantine => "physics engine quarantined a body",
            },
        });
        if self.clock == Clock::Wall {
            self.wait_for_deadline();
        }
        stepped
    }

    fn is_paced(&self) -> bool {
        self.clock == Clock::Wall
    }

    /// Flip and drop rebuild the rapier world, which allocates: acceptable for a simulator-only test tool.
    fn disturb(&mut self, d: &Disturbance) -> Result<(), BackendError> {
        // The runtime validates before sending; checked again because this is a public entry point.
        if d.validate().is_err() {
            return Err(BackendError::Fault {
                reason: "disturbance arguments out of range",
            });
        }
        d.apply(&mut self.world);
        Ok(())
    }

    fn is_simulated(&self) -> bool {
        true
    }
}
