//! [`Runtime`]: builds the control loop, runs it on its own `std::thread`, and joins it on shutdown.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::thread::JoinHandle;

use sim::action::ACTION_DIM;
use sim::OBS_DIM;

use super::channels::Shared;
use super::config::{InvalidRuntimeConfig, RuntimeConfig};
use super::control::{ControlLoop, LoopReport};
use super::events::EventQueue;
use super::handle::RuntimeHandle;
use super::snapshot::{snapshot_channel, Snapshot};
use super::swap::{IncompatiblePolicy, LoadedPolicy, PolicySlots};
use crate::policy::{PolicyFile, RobotSpec};
use crate::robot::Backend;

#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error("invalid runtime configuration: {0}")]
    Config(#[from] InvalidRuntimeConfig),
    #[error("policy {id:?} refused: {reason}")]
    Policy {
        id: String,
        #[source]
        reason: IncompatiblePolicy,
    },
    #[error("robot backend unusable: {0}")]
    Robot(String),
    #[error("cannot start the control thread: {0}")]
    Spawn(#[source] std::io::Error),
    #[error("the control thread panicked")]
    Panicked,
}

/// Owns the control thread. Dropping it stops and joins the thread; `shutdown` also returns the loop's report.
pub struct Runtime {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<(LoopReport, PolicySlots)>>,
}

impl Runtime {
    /// Starts the control thread on `robot`, with `policy` (id, file) acting in recover if given.
    pub fn spawn(
        robot: Box<dyn Backend>,
        policy: Option<(String, PolicyFile)>,
        cfg: RuntimeConfig,
    ) -> Result<(Runtime, RuntimeHandle), RuntimeError> {
        Self::spawn_with_hook(robot, policy, cfg, || {})
    }

    /// As `spawn`; `on_start` runs first on the control thread (set its priority or CPU affinity there, or
    /// instrument it in tests).
    pub fn spawn_with_hook(
        robot: Box<dyn Backend>,
        policy: Option<(String, PolicyFile)>,
        cfg: RuntimeConfig,
        on_start: fn(),
    ) -> Result<(Runtime, RuntimeHandle), RuntimeError> {
        cfg.validate()?;
        let pd_rate = robot.pd_rate_hz();
        let decimation = cfg.decimation(pd_rate)?;
        let info = robot.info().clone();
        if !(info.kp.is_finite() && info.kp > 0.0 && info.kd.is_finite() && info.kd >= 0.0) {
            return Err(RuntimeError::Robot(format!(
                "PD gains must be kp > 0, kd >= 0, got kp {} kd {}",
                info.kp, info.kd
            )));
        }
        if info.lower.iter().zip(&info.upper).any(|(l, u)| {
            !(l.is_finite() && u.is_finite() && u - l > 2.0 * cfg.limits.position_margin)
        }) {
            return Err(RuntimeError::Robot(
                "joint limits must be finite and wider than twice the soft-limit margin".into(),
            ));
        }
        let spec = RobotSpec {
            name: info.name.clone(),
            obs_dim: OBS_DIM,
            act_dim: ACTION_DIM,
        };
        let (writer, reader) = snapshot_channel(Snapshot {
            mode: cfg.initial_mode,
            ..Default::default()
        });
        let shared = Arc::new(Shared::new(
            EventQueue::new(cfg.event_capacity),
            reader,
            spec,
            robot.is_simulated(),
            pd_rate,
        ));
        let loaded = match policy {
            None => None,
            Some((id, file)) => {
                let slot = shared.next_slot.fetch_add(1, Ordering::Relaxed);
                let p = LoadedPolicy::prepare(slot, file, &shared.spec).map_err(|reason| {
                    RuntimeError::Policy {
                        id: id.clone(),
                        reason,
                    }
                })?;
                shared
                    .policy_ids
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .insert(slot, id);
                Some(Box::new(p))
            }
        };
        let control = ControlLoop::new(robot, shared.clone(), writer, loaded, &cfg, decimation);
        let thread = std::thread::Builder::new()
            .name("ars-control".into())
            .spawn(move || {
                on_start();
                control.run()
            })
            .map_err(RuntimeError::Spawn)?;
        let handle = RuntimeHandle::new(shared.clone());
        Ok((
            Runtime {
                shared,
                thread: Some(thread),
            },
            handle,
        ))
    }

    /// Stops the loop after its current tick and joins it.
    pub fn shutdown(mut self) -> Result<LoopReport, RuntimeError> {
        self.stop_and_join()
    }

    fn stop_and_join(&mut self) -> Result<LoopReport, RuntimeError> {
        self.shared.stop.store(true, Ordering::Release);
        let Some(thread) = self.thread.take() else {
            return Err(RuntimeError::Panicked);
        };
        match thread.join() {
            // The policies are freed here, off the control thread.
            Ok((report, _policies)) => Ok(report),
            Err(_) => {
                self.shared.running.store(false, Ordering::Release);
                Err(RuntimeError::Panicked)
            }
        }
    }
}

impl Drop for Runtime {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.stop_and_join();
        }
    }
}
