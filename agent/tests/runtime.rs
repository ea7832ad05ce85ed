//! The runtime end to end on the simulated robot (simulated clock) and a fake hardware backend: modes and e-stop
//! latching, safety on non-finite policy output, policy hot-swap with rollback and rejection, disturbances, a drop.

mod common;

use agent::policy::PolicyFile;
use agent::runtime::{Command, Event, Mode, ModeCause, Refusal, Runtime, RuntimeConfig};
use common::*;
use sim::Disturbance;

const DT: f64 = 1.0 / 400.0;

fn drop_on_back() -> Command {
    Command::Disturb(Disturbance::Drop {
        height: 0.5,
        rpy: [std::f32::consts::PI, 0.0, 0.0],
        q: None,
    })
}

#[test]
fn estop_latches_until_rearm() {
    let (rt, h) = Runtime::spawn(
        sim_backend(),
        Some(("a".into(), tame_policy(1))),
        RuntimeConfig::default(),
    )
    .unwrap();
    assert_eq!(h.command(Command::Stand, T).unwrap().mode, Mode::Stand);
    let stopped = h.command(Command::Estop, T).unwrap();
    assert_eq!(stopped.mode, Mode::Estop);
    for cmd in [Command::Recover, Command::Stand, Command::Damp] {
        let r = h.command(cmd.clone(), T);
        assert_eq!(r, Err(Refusal::Estopped), "{cmd:?}");
    }
    let why = h.command(Command::Recover, T).unwrap_err().to_string();
    assert!(why.contains("e-stop") && why.contains("rearm"), "{why}");
    // E-stop again is accepted; the robot stays stopped while ticks go on.
    assert_eq!(h.command(Command::Estop, T).unwrap().mode, Mode::Estop);
    let s = wait_for(&h, "ticks after estop", |s| s.tick > stopped.tick + 100);
    assert_eq!(s.mode, Mode::Estop);
    // Estop damps: the targets follow the joints, inside the soft limits (a knee folding under the collapsing
    // robot passes them, and its target stays at the bound).
    let info = agent::robot::RobotInfo::from_sim(&robot());
    let margin = RuntimeConfig::default().limits.position_margin;
    let followed: Vec<f32> = (0..s.state.q.len())
        .map(|j| s.state.q[j].clamp(info.lower[j] + margin, info.upper[j] - margin))
        .collect();
    assert_eq!(
        s.q_des.to_vec(),
        followed,
        "estop damps: targets follow the joints"
    );
    assert_eq!(h.command(Command::Rearm, T).unwrap().mode, Mode::Damp);
    assert_eq!(h.command(Command::Rearm, T), Err(Refusal::NotEstopped));
    assert_eq!(h.command(Command::Recover, T).unwrap().mode, Mode::Recover);
    let changes: Vec<_> = events(&h)
        .into_iter()
        .filter_map(|e| match e {
            Event::ModeChanged {
                from, to, cause, ..
            } => Some((from, to, cause)),
            _ => None,
        })
        .collect();
    use Mode::*;
    let c = ModeCause::Command;
    assert_eq!(
        changes,
        [
            (Damp, Stand, c),
            (Stand, Estop, c),
            (Estop, Damp, c),
            (Damp, Recover, c)
        ]
    );
    let report = rt.shutdown().unwrap();
    assert!(report.ticks > 100);
    assert_eq!(h.command(Command::Damp, T), Err(Refusal::ShutDown));
}

#[test]
fn recover_without_a_policy_is_refused() {
    let (_rt, h) = Runtime::spawn(sim_backend(), None, RuntimeConfig::default()).unwrap();
    let r = h.command(Command::Recover, T);
    assert_eq!(r, Err(Refusal::NoPolicy));
    assert!(r.unwrap_err().to_string().contains("no policy"));
    assert_eq!(h.policy_id(), "");
    assert_eq!(h.rollback_policy(T), Err(Refusal::NoPrevious));
}

#[test]
fn non_finite_policy_output_damps_with_an_event() {
    let (_rt, h) = Runtime::spawn(
        sim_backend(),
        Some(("inf".into(), overflowing_policy())),
        RuntimeConfig::default(),
    )
    .unwrap();
    let applied = h.command(Command::Recover, T).unwrap();
    let s = wait_for(&h, "damp", |s| {
        s.mode == Mode::Damp && s.tick > applied.tick
    });
    // Damp holds the joints where they are, inside the soft position limits (a knee resting on its limit may sit
    // a few hundredths of a radian past it: rapier's limits are soft).
    let (r, m) = (robot(), RuntimeConfig::default().limits.position_margin);
    let held: Vec<f32> = (0..s.state.q.len())
        .map(|j| s.state.q[j].clamp(r.lower[j] + m, r.upper[j] - m))
        .collect();
    assert_eq!(s.q_des.to_vec(), held);
    let ev = events(&h);
    let nf = ev
        .iter()
        .find_map(|e| match e {
            Event::NonFiniteAction { tick } => Some(*tick),
            _ => None,
        })
        .expect("a NonFiniteAction event");
    assert_eq!(nf, applied.tick, "the first policy step is caught");
    assert!(ev.contains(&Event::ModeChanged {
        tick: nf,
        from: Mode::Recover,
        to: Mode::Damp,
        cause: ModeCause::NonFiniteAction
    }));
}

#[test]
fn hot_swap_under_load_rollback_and_a_rejected_policy() {
    let (rt, h) = Runtime::spawn(
        sim_backend(),
        Some(("a".into(), tame_policy(1))),
        RuntimeConfig::default(),
    )
    .unwrap();
    let rec = h.command(Command::Recover, T).unwrap();
    // Load: readers hammering snapshots and events while policies are swapped.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let readers: Vec<_> = (0..2)
        .map(|_| {
            let (h, stop) = (h.clone(), stop.clone());
            std::thread::spawn(move || {
                let mut last = 0;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    let s = h.snapshot();
                    assert!(s.tick >= last, "snapshots go forward");
                    last = s.tick;
                }
            })
        })
        .collect();
    let mut swaps = Vec::new();
    for (i, id) in ["b", "c", "d"].into_iter().enumerate() {
        wait_for(&h, "some ticks", |s| {
            s.tick > rec.tick + 50 * (i as u64 + 1)
        });
        swaps.push(
            h.stage_policy(id.into(), tame_policy(2 + i as u64), T)
                .unwrap(),
        );
        assert_eq!(h.policy_id(), id);
    }
    let back = h.rollback_policy(T).unwrap();
    assert_eq!(h.policy_id(), "c");
    // A corrupted upload never becomes a policy; one for another robot is refused at staging.
    let mut bytes = tame_policy(9).to_bytes().unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    let spec = tame_policy(9).spec();
    assert!(PolicyFile::from_bytes(&bytes, &spec).is_err());
    let other = {
        let p = tame_policy(9);
        PolicyFile::new(
            "mini12",
            p.joint_names().to_vec(),
            p.action_scale(),
            p.controller().clone(),
            Default::default(),
        )
        .unwrap()
    };
    let refused = h.stage_policy("wrong".into(), other, T).unwrap_err();
    assert!(
        matches!(&refused, Refusal::Invalid(why) if why.contains("mini12")),
        "{refused}"
    );
    let s = wait_for(&h, "ticks after the refusal", |s| s.tick > back.tick + 100);
    assert_eq!(h.policy_id(), "c", "the acting policy keeps running");
    assert_eq!(s.mode, Mode::Recover);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for r in readers {
        r.join().unwrap();
    }

    // No tick missed: robot time is exactly one physics step per tick, and the policy ran every 4th tick since
    // recover started, through every swap.
    assert!(
        (s.time - s.tick as f64 * DT).abs() < 1e-6 * s.tick as f64,
        "{s:?}"
    );
    assert_eq!(s.policy_steps, (s.tick - rec.tick) / 4 + 1);
    let swapped: Vec<_> = events(&h)
        .into_iter()
        .filter_map(|e| match e {
            Event::PolicySwapped {
                tick,
                from_slot,
                to_slot,
                rollback,
            } => Some((tick, from_slot, to_slot, rollback)),
            _ => None,
        })
        .collect();
    let ticks: Vec<u64> = swaps.iter().chain([&back]).map(|a| a.tick).collect();
    assert_eq!(swapped.iter().map(|e| e.0).collect::<Vec<_>>(), ticks);
    assert_eq!(
        swapped.iter().map(|e| (e.1, e.2, e.3)).collect::<Vec<_>>(),
        [(1, 2, false), (2, 3, false), (3, 4, false), (4, 3, true)]
    );
    assert_eq!(h.policy_id_of(4).as_deref(), Some("d"), "kept for rollback");
    assert_eq!(h.policy_id_of(1), None, "retired and freed");
    let report = rt.shutdown().unwrap();
    assert_eq!(report.final_mode, Mode::Recover);
}

#[test]
fn the_acting_policy_is_named_as_soon_as_a_swap_returns() {
    // The control thread replies to a swap before it publishes that tick's snapshot, which names the acting slot:
    // asked at once, the handle must not name the policy it just left (a canary's rollback once reported it).
    let (rt, h) = Runtime::spawn(
        sim_backend(),
        Some(("a".into(), tame_policy(1))),
        RuntimeConfig::default(),
    )
    .unwrap();
    // Busy threads beside it, so that the control thread is preempted between its reply and its snapshot.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let spinners: Vec<_> = (0..4)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    std::hint::spin_loop();
                }
            })
        })
        .collect();
    for i in 0..200u64 {
        let id = format!("p{i}");
        h.stage_policy(id.clone(), tame_policy(2 + i), T).unwrap();
        assert_eq!(h.policy_id(), id, "right after staging {id}");
        h.rollback_policy(T).unwrap();
        assert_eq!(h.policy_id(), "a", "right after rolling {id} back");
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for s in spinners {
        s.join().unwrap();
    }
    rt.shutdown().unwrap();
}

#[test]
fn disturbances_need_a_simulator() {
    let (_rt, h) = Runtime::spawn(
        Box::new(FakeHardware::new()),
        None,
        RuntimeConfig::default(),
    )
    .unwrap();
    assert!(!h.is_simulated());
    let push = Command::Disturb(Disturbance::Push {
        delta_v: [1.0, 0.0, 0.0],
    });
    match h.command(push, T) {
        Err(Refusal::NotSimulated(why)) => assert!(why.contains("real motors"), "{why}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
    let err = h.command(drop_on_back(), T).unwrap_err().to_string();
    assert!(err.contains("non-simulated"), "{err}");
    // Out-of-range arguments are refused before reaching any backend.
    let (_rt2, sim) = Runtime::spawn(sim_backend(), None, RuntimeConfig::default()).unwrap();
    let kick = Command::Disturb(Disturbance::Push {
        delta_v: [100.0, 0.0, 0.0],
    });
    assert!(matches!(sim.command(kick, T), Err(Refusal::Invalid(why)) if why.contains("delta_v")));
}

#[test]
fn stand_interpolates_to_the_standing_posture() {
    let (_rt, h) = Runtime::spawn(sim_backend(), None, RuntimeConfig::default()).unwrap();
    // Damped for a second the robot sags away from the posture; stand brings it back over 2 s (800 ticks).
    let sagged = wait_for(&h, "sagged", |s| s.tick >= 400);
    let a = h.command(Command::Stand, T).unwrap();
    let standing = *robot().standing();
    let q0 = h.snapshot().state.q;
    let j = (0..12)
        .max_by(|&x, &y| {
            let d = |k: usize| (standing[k] - q0[k]).abs();
            d(x).total_cmp(&d(y))
        })
        .unwrap();
    assert!(
        (standing[j] - sagged.state.q[j]).abs() > 0.1,
        "damp let it sag"
    );
    let half = wait_for(&h, "half way", |s| s.tick >= a.tick + 400);
    let expect = q0[j] + (half.tick - a.tick) as f32 / 800.0 * (standing[j] - q0[j]);
    assert!(
        (half.q_des[j] - expect).abs() < 0.05,
        "joint {j}: {} vs {expect}",
        half.q_des[j]
    );
    let done = wait_for(&h, "stood", |s| s.tick >= a.tick + 1200);
    // The targets end at the posture (inside the soft limits) and the joints follow them.
    for (j, want) in standing.iter().enumerate() {
        assert!((done.q_des[j] - want).abs() < 0.03, "joint {j}: {done:?}");
        assert!((done.state.q[j] - want).abs() < 0.15, "joint {j}: {done:?}");
    }
    assert!(done.state.height > 0.5, "{}", done.state.height);
    // The wire's snapshot carries the commanded angles beside the measured ones, and the base's velocities.
    let wire = agent::link::RobotLink::snapshot(&h);
    for (j, want) in standing.iter().enumerate() {
        assert!((wire.q_des[j] - want).abs() < 0.03, "joint {j}: {wire:?}");
    }
    assert!(
        wire.lin_vel
            .iter()
            .chain(&wire.ang_vel)
            .all(|v| v.is_finite() && v.abs() < 1.0),
        "standing still: {wire:?}"
    );
}

/// Sim in the loop: the mode and timing behaviour of a drop onto the back and a recovery attempt with an untrained
/// policy (that the robot gets up is the next test's, with the shipped stand-up skill).
#[test]
fn sim_drop_detects_the_fall_and_auto_recovers_at_the_policy_rate() {
    let cfg = RuntimeConfig {
        auto_recover: true,
        ..Default::default()
    };
    // Paced to the wall clock (≈ 2 s): on the free-running simulated clock a damped robot sags to the ground — a
    // fall before the drop — whenever this thread is descheduled for a few milliseconds.
    let paced = agent::robot::SimBackendConfig {
        clock: agent::robot::Clock::Wall,
        ..Default::default()
    };
    let backend = Box::new(agent::robot::SimBackend::new(robot(), paced).expect("valid config"));
    let (rt, h) = Runtime::spawn(backend, Some(("a".into(), tame_policy(4))), cfg).unwrap();
    wait_for(&h, "settled", |s| s.tick > 40);
    assert!(!h.snapshot().fallen);
    let dropped = h.command(drop_on_back(), T).unwrap();
    let s = wait_for(&h, "recover", |s| s.mode == Mode::Recover && s.fallen);
    let ev = events(&h);
    let fell = ev
        .iter()
        .find_map(|e| match e {
            Event::FallDetected { tick } => Some(*tick),
            _ => None,
        })
        .expect("fall detected");
    assert!(fell >= dropped.tick && fell <= s.tick);
    assert!(ev.contains(&Event::ModeChanged {
        tick: fell,
        from: Mode::Damp,
        to: Mode::Recover,
        cause: ModeCause::AutoRecover
    }));
    let later = wait_for(&h, "a second of recovery", |s| s.tick >= fell + 400);
    assert_eq!(later.policy_steps, (later.tick - fell) / 4 + 1);
    assert!((later.time - later.tick as f64 * DT).abs() < 1e-6 * later.tick as f64);
    let report = rt.shutdown().unwrap();
    assert!(report.ticks >= later.tick);
}

/// `policies/<id>.arspol`, the file a fresh clone ships.
fn shipped_policy(id: &str) -> PolicyFile {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../policies")
        .join(format!("{id}.arspol"));
    let spec = agent::policy::RobotSpec {
        name: robot().name().to_string(),
        obs_dim: sim::OBS_DIM,
        act_dim: sim::ACTION_DIM,
    };
    PolicyFile::load(&path, &spec)
        .unwrap_or_else(|e| panic!("{} ships with the repository: {e}", path.display()))
}

/// Sim in the loop with a shipped policy (`policies/<id>.arspol`): in recover mode it first stands, then `drop` puts
/// the robot down, and the runtime must report the fall and the recovery — tilt and height held — within 5 s of
/// simulated time.
fn the_shipped_policy_recovers(id: &str, drop: Disturbance) {
    let policy = shipped_policy(id);
    let (rt, h) = Runtime::spawn(
        sim_backend(),
        Some((id.into(), policy)),
        RuntimeConfig::default(),
    )
    .unwrap();
    // The policy acts through the fall and the landing, as in training (auto-recover would hand over only once the
    // fall is detected, after a limp landing: a start it never saw).
    // The free-running simulated clock may let the robot sag while damped before the command lands: wait until
    // it stands, then start from a clean event queue.
    h.command(Command::Recover, T).unwrap();
    let h_ok = robot().success_height();
    wait_for(&h, "the policy stands", |s| {
        !s.fallen && s.state.height > h_ok
    });
    events(&h);
    let dropped = h.command(Command::Disturb(drop), T).unwrap();
    let window = (5.0 / DT) as u64;
    let end = wait_for(&h, "5 s after the drop", |s| {
        s.tick >= dropped.tick + window
    });
    let ev = events(&h);
    let fell = ev.iter().find_map(|e| match e {
        Event::FallDetected { tick } if *tick >= dropped.tick => Some(*tick),
        _ => None,
    });
    let recovered = ev.iter().find_map(|e| match e {
        Event::Recovered { tick, duration_s } if *tick >= dropped.tick => {
            Some((*tick, *duration_s))
        }
        _ => None,
    });
    assert!(fell.is_some(), "the drop is detected as a fall: {ev:?}");
    let (tick, duration_s) =
        recovered.unwrap_or_else(|| panic!("no recovery within 5 s: {end:?}\n{ev:?}"));
    assert!(tick <= dropped.tick + window && duration_s > 0.0 && duration_s < 5.0);
    assert!(
        end.state.height > h_ok,
        "still standing: {}",
        end.state.height
    );
    rt.shutdown().unwrap();
}

/// The stand-up skill, put down sitting (legs folded under the body, the base below the fall height of 0.3 m).
#[test]
fn the_shipped_standup_skill_stands_up_from_sitting() {
    the_shipped_policy_recovers(
        "standup",
        Disturbance::Drop {
            height: 0.29,
            rpy: [0.12, -0.08, 0.3],
            q: Some(*robot().sitting()),
        },
    );
}

/// The agent's default, the single-network ARS controller, dropped again and again in the agent's runtime: from its
/// sides, its back and pitched over, from 0.8 m, it must stand up within 5 s of most drops (93.5 % of 200 random drops
/// in the trainer's evaluation), and the safety layer must never cut a recovery off.
#[test]
fn the_shipped_ars_policy_recovers_from_repeated_drops() {
    let policy = shipped_policy("ars");
    let (rt, h) = Runtime::spawn(
        sim_backend(),
        Some(("ars".into(), policy)),
        RuntimeConfig::default(),
    )
    .unwrap();
    h.command(Command::Recover, T).unwrap();
    events(&h);
    let starts: [[f32; 3]; 10] = [
        [1.6, 0.2, 0.0],
        [-1.6, -0.3, 1.0],
        [1.2, 0.0, 2.0],
        [-1.2, 0.4, -1.0],
        [0.3, 1.3, 0.0],
        [-0.2, -1.3, 0.5],
        [2.6, 0.3, 0.0],
        [-2.4, -0.2, 1.5],
        [0.8, 0.8, 0.0],
        [std::f32::consts::PI, 0.0, 0.0],
    ];
    let window = (5.0 / DT) as u64;
    // 99 % of these drops recover in the runtime (8 runs of 30: 29–30 each; the ARS shipped before, 84 %); 30 drops
    // with at least 18 keep a chance failure far below 1e-4 while a policy that stands half as often fails.
    let (mut recovered, drops) = (0, 3 * starts.len());
    for rpy in starts.into_iter().cycle().take(drops) {
        let dropped = h
            .command(
                Command::Disturb(Disturbance::Drop {
                    height: 0.8,
                    rpy,
                    q: None,
                }),
                T,
            )
            .unwrap();
        wait_for(&h, "5 s after the drop", |s| {
            s.tick >= dropped.tick + window
        });
        let ev = events(&h);
        assert!(
            !ev.iter()
                .any(|e| matches!(e, Event::LimitExceeded { .. } | Event::ModeChanged { .. })),
            "the recovery runs in recover mode to the end: {rpy:?} {ev:?}"
        );
        let up = ev
            .iter()
            .any(|e| matches!(e, Event::Recovered { tick, .. } if *tick <= dropped.tick + window));
        recovered += up as usize;
    }
    assert!(
        recovered >= 18,
        "recovered from {recovered} of {drops} drops"
    );
    rt.shutdown().unwrap();
}

/// Fake hardware whose bus fails from the 50th period on.
struct FailingBus {
    inner: FakeHardware,
    periods: u32,
}

impl agent::robot::Backend for FailingBus {
    fn info(&self) -> &agent::robot::RobotInfo {
        self.inner.info()
    }
    fn read(&mut self, out: &mut sim::RobotState) {
        self.inner.read(out)
    }
    fn write(&mut self, q_des: &[f32; 12]) {
        self.inner.write(q_des)
    }
    fn pd_rate_hz(&self) -> f64 {
        self.inner.pd_rate_hz()
    }
    fn tick_pd(&mut self) -> Result<(), agent::robot::BackendError> {
        self.periods += 1;
        self.inner.tick_pd()?;
        if self.periods >= 50 {
            return Err(agent::robot::BackendError::Fault {
                reason: "drive bus timeout",
            });
        }
        Ok(())
    }
    fn disturb(&mut self, d: &Disturbance) -> Result<(), agent::robot::BackendError> {
        self.inner.disturb(d)
    }
    fn is_simulated(&self) -> bool {
        false
    }
}

#[test]
fn a_backend_fault_estops_once_with_its_reason() {
    let bus = FailingBus {
        inner: FakeHardware::new(),
        periods: 0,
    };
    let (_rt, h) = Runtime::spawn(Box::new(bus), None, RuntimeConfig::default()).unwrap();
    assert_eq!(h.command(Command::Stand, T).unwrap().mode, Mode::Stand);
    let s = wait_for(&h, "estop", |s| s.mode == Mode::Estop);
    wait_for(&h, "more failing periods", |x| x.tick > s.tick + 20);
    let faults: Vec<_> = events(&h)
        .into_iter()
        .filter(|e| matches!(e, Event::Fault { .. }))
        .collect();
    assert_eq!(
        faults,
        [Event::Fault {
            tick: 49,
            reason: "drive bus timeout"
        }],
        "reported once while the fault lasts"
    );
    assert_eq!(h.command(Command::Stand, T), Err(Refusal::Estopped));
}

#[test]
fn a_joint_over_the_speed_limit_damps_with_an_event() {
    let mut cfg = RuntimeConfig::default();
    cfg.limits.velocity = Some(0.05);
    let (_rt, h) = Runtime::spawn(sim_backend(), None, cfg).unwrap();
    // Dropped from 0.9 m, the legs swing faster than 0.05 rad/s on landing while standing.
    h.command(Command::Stand, T).unwrap();
    h.command(
        Command::Disturb(Disturbance::Drop {
            height: 0.9,
            rpy: [0.0; 3],
            q: None,
        }),
        T,
    )
    .unwrap();
    wait_for(&h, "damp", |s| s.mode == Mode::Damp);
    let ev = events(&h);
    let limit = ev
        .iter()
        .find_map(|e| match e {
            Event::LimitExceeded {
                tick, joint, value, ..
            } => Some((*tick, *joint, *value)),
            _ => None,
        })
        .expect("a LimitExceeded event");
    assert!(limit.1 < 12 && limit.2.abs() > 0.05, "{limit:?}");
    assert!(ev.contains(&Event::ModeChanged {
        tick: limit.0,
        from: Mode::Stand,
        to: Mode::Damp,
        cause: ModeCause::LimitExceeded
    }));
}
