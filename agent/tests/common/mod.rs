//! Shared test fixtures: the shipped robot on a simulated clock, small policies for it, a fake hardware backend,
//! and waiting helpers; `net` holds the network tests' node start-up and endpoints, `mcap` the Python MCAP reader.
#![allow(dead_code)]

#[cfg(feature = "net")]
pub mod mcap;
#[cfg(feature = "net")]
pub mod net;

use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use agent::policy::synth::random_mlp;
use agent::policy::{Activation, Controller, Layer, Mlp, PolicyFile, TrainingMeta};
use agent::robot::{Backend, BackendError, RobotInfo, SimBackend, SimBackendConfig};
use agent::runtime::{Event, RuntimeHandle, Snapshot};
use sim::{Disturbance, RobotState, NUM_JOINTS};

pub const T: Duration = Duration::from_secs(20);

pub fn robot() -> Arc<sim::Robot> {
    static ROBOT: OnceLock<Arc<sim::Robot>> = OnceLock::new();
    ROBOT
        .get_or_init(|| Arc::new(sim::Robot::aidin8().expect("shipped robot loads")))
        .clone()
}

/// The shipped robot standing, stepped as fast as possible.
pub fn sim_backend() -> Box<dyn Backend> {
    Box::new(SimBackend::new(robot(), SimBackendConfig::default()).expect("valid config"))
}

fn file(controller: Controller) -> PolicyFile {
    let names = robot().config.joints.clone();
    PolicyFile::new(
        robot().name(),
        names,
        sim::action::ACTION_SCALE,
        controller,
        TrainingMeta::default(),
    )
    .expect("valid policy")
}

/// An untrained but tame policy: small random weights, so actions stay small and finite.
pub fn tame_policy(seed: u64) -> PolicyFile {
    let mut mlp = random_mlp("actor", &[45, 32, 12], false, seed).expect("valid");
    // Rebuild with the output layer scaled down: the robot twitches but nothing blows up.
    let layers: Vec<Layer> = (0..mlp.depth())
        .map(|l| {
            let layer = mlp.layer(l).expect("layer exists");
            let s = if l + 1 == mlp.depth() { 0.05 } else { 1.0 };
            Layer {
                weights: layer.weights.iter().map(|w| w * s).collect(),
                bias: layer.bias.iter().map(|b| b * s).collect(),
            }
        })
        .collect();
    mlp = Mlp::new("actor", vec![45, 32, 12], Activation::Elu, None, layers).expect("valid");
    file(Controller::single(mlp))
}

/// Finite weights whose products overflow: every action is ±inf or NaN.
pub fn overflowing_policy() -> PolicyFile {
    let hidden = 8;
    let l1 = Layer {
        weights: vec![1e30; 45 * hidden],
        bias: (0..hidden)
            .map(|j| if j % 2 == 0 { 1e35 } else { -1e35 })
            .collect(),
    };
    let l2 = Layer {
        weights: vec![1e30; hidden * 12],
        bias: vec![0.0; 12],
    };
    let mlp = Mlp::new(
        "actor",
        vec![45, hidden, 12],
        Activation::Elu,
        None,
        vec![l1, l2],
    )
    .expect("finite weights are valid");
    file(Controller::single(mlp))
}

/// A stand-in for real hardware: holds a standing state, runs at 1 kHz, refuses disturbances.
pub struct FakeHardware {
    info: RobotInfo,
    state: RobotState,
}

impl FakeHardware {
    pub fn new() -> FakeHardware {
        let info = RobotInfo::from_sim(&robot());
        let mut state = RobotState {
            height: 0.6,
            projected_gravity: [0.0, 0.0, -1.0],
            base_quat: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        state.q = info.standing;
        FakeHardware { info, state }
    }
}

impl Backend for FakeHardware {
    fn info(&self) -> &RobotInfo {
        &self.info
    }
    fn read(&mut self, out: &mut RobotState) {
        *out = self.state;
    }
    fn write(&mut self, _q_des: &[f32; NUM_JOINTS]) {}
    fn pd_rate_hz(&self) -> f64 {
        1000.0
    }
    fn tick_pd(&mut self) -> Result<(), BackendError> {
        self.state.time += 0.001;
        std::thread::sleep(Duration::from_micros(200));
        Ok(())
    }
    fn disturb(&mut self, _d: &Disturbance) -> Result<(), BackendError> {
        Err(BackendError::NotSimulated {
            reason: "fake hardware: real motors cannot be kicked from software",
        })
    }
    fn is_simulated(&self) -> bool {
        false
    }
}

/// Waits until `f(snapshot)` holds (panics after `T`).
pub fn wait_for(h: &RuntimeHandle, what: &str, f: impl Fn(&Snapshot) -> bool) -> Snapshot {
    let end = Instant::now() + T;
    loop {
        let s = h.snapshot();
        if f(&s) {
            return s;
        }
        assert!(Instant::now() < end, "timed out waiting for {what}: {s:?}");
        std::thread::sleep(Duration::from_millis(1));
    }
}

pub fn events(h: &RuntimeHandle) -> Vec<Event> {
    let mut out = Vec::new();
    h.drain_events(&mut out);
    out
}
