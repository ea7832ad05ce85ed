//! The batched stepper: determinism, buffers, resets.

use sim::{Buffers, EnvBatch, EnvConfig, Robot, ACTION_DIM, OBS_DIM};
use std::sync::Arc;

fn run(threads: usize, seed: u64, steps: usize) -> (Vec<f32>, Vec<f32>, u64) {
    let robot = Arc::new(Robot::aidin8().unwrap());
    let cfg = EnvConfig {
        episode_length: 0.3,
        ..Default::default()
    };
    let n = 6;
    let mut v = EnvBatch::new(robot, cfg, n, seed, threads).unwrap();
    let mut b = Buffers::new(n, 0);
    let mut trace = Vec::new();
    let mut heights = Vec::new();
    for k in 0..steps {
        // A deterministic, varied action pattern.
        let actions: Vec<f32> = (0..n * ACTION_DIM)
            .map(|i| ((i * 7 + k * 3) % 11) as f32 - 5.0)
            .collect();
        v.step(&actions, b.step_buffers(), |env, _, _| env.state().height);
        assert!(
            b.obs.iter().chain(&b.rewards).all(|x| x.is_finite()),
            "no NaN ever leaves the stepper"
        );
        trace.extend_from_slice(&b.obs);
        heights.extend_from_slice(&b.rewards);
    }
    (trace, heights, v.faults())
}

#[test]
fn same_seed_same_trajectories_whatever_the_thread_count() {
    let (a, ha, _) = run(1, 42, 60);
    let (b, hb, _) = run(2, 42, 60);
    assert!(a == b && ha == hb, "1 and 2 threads differ");
    let (c, _, _) = run(2, 43, 60);
    assert_ne!(a, c, "another seed gives another run");
}

#[test]
fn episodes_end_on_time_and_reset() {
    let robot = Arc::new(Robot::aidin8().unwrap());
    let cfg = EnvConfig {
        episode_length: 0.1,
        ..Default::default()
    };
    let n = 2;
    let mut v = EnvBatch::new(robot, cfg, n, 1, 1).unwrap();
    let mut b = Buffers::new(n, 0);
    let actions = vec![0.0; n * ACTION_DIM];
    let mut done_at = Vec::new();
    for k in 0..25 {
        v.step(&actions, b.step_buffers(), |_, _, _| 1.0);
        if b.dones[0] {
            done_at.push(k);
            assert_ne!(
                &b.terminal_obs[..OBS_DIM],
                &b.obs[..OBS_DIM],
                "the terminal observation is the pre-reset one"
            );
        }
    }
    assert_eq!(
        done_at,
        vec![9, 19],
        "10 policy steps of 10 ms per 0.1 s episode"
    );
    assert!(v.envs().iter().all(|e| e.step_in_episode() == 5));
}

#[test]
fn bad_configurations_are_refused() {
    let robot = Arc::new(Robot::aidin8().unwrap());
    let bad = EnvConfig {
        decimation: 0,
        ..Default::default()
    };
    assert!(EnvBatch::new(robot.clone(), bad, 2, 0, 1).is_err());
    assert!(EnvBatch::new(robot, EnvConfig::default(), 0, 0, 1).is_err());
}

#[test]
fn a_blown_up_environment_is_reset_and_counted() {
    let robot = Arc::new(Robot::aidin8().unwrap());
    let n = 3;
    let mut v = EnvBatch::new(robot, EnvConfig::default(), n, 9, 1).unwrap();
    let mut b = Buffers::new(n, 0);
    let actions = vec![0.0; n * ACTION_DIM];
    // An absurd force on env 1 makes its physics diverge.
    v.envs_mut()[1]
        .world_mut()
        .kick([1e30, 0.0, 1e30], [0.3, 0.1, 0.0], 0.1);
    v.step(&actions, b.step_buffers(), |_, _, _| 1.0);
    assert_eq!(v.faults(), 1);
    assert_eq!(b.dones, vec![false, true, false]);
    assert_eq!(b.rewards[1], 0.0);
    assert!(b.obs.iter().chain(&b.terminal_obs).all(|x| x.is_finite()));
    // The environment carries on after its reset.
    v.step(&actions, b.step_buffers(), |_, _, _| 1.0);
    assert_eq!(v.faults(), 1);
    assert_eq!(v.envs()[1].step_in_episode(), 1);
}

#[test]
fn a_non_finite_target_is_a_fault_not_a_torque() {
    let robot = Arc::new(Robot::aidin8().unwrap());
    let q = *robot.standing();
    let mut w = sim::World::new(
        robot,
        sim::Terrain::Flat,
        &sim::PhysicsParams::default(),
        sim::BodyParams::default(),
        sim::Pose::from_translation(sim::Vector::new(0.0, 0.0, 1.0)),
        &q,
    );
    let mut t = q;
    t[4] = f32::NAN;
    w.set_targets(&t);
    assert_eq!(w.step(), Err(sim::Fault::NonFinite));
    assert!(w.torques().iter().all(|t| *t == 0.0));
}

#[test]
fn staggered_episodes_time_out_at_different_steps() {
    let robot = Arc::new(Robot::aidin8().unwrap());
    let cfg = EnvConfig {
        episode_length: 0.1, // 10 policy steps
        ..Default::default()
    };
    let n = 5;
    let mut v = EnvBatch::new(robot, cfg, n, 1, 1).unwrap();
    v.stagger_episodes();
    let mut b = Buffers::new(n, 0);
    let actions = vec![0.0; n * ACTION_DIM];
    let mut first_done = vec![None; n];
    for k in 0..10 {
        v.step(&actions, b.step_buffers(), |_, _, _| 0.0);
        for (i, d) in b.dones.iter().enumerate() {
            if *d && first_done[i].is_none() {
                first_done[i] = Some(k);
            }
        }
    }
    // Offsets 0, 2, 4, 6, 8 steps: the first time-outs come after 10, 8, 6, 4, 2 steps.
    assert_eq!(
        first_done,
        vec![Some(9), Some(7), Some(5), Some(3), Some(1)]
    );
}
