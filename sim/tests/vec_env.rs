//! The batched stepper: determinism, buffers, resets.

use sim::{Buffers, EnvConfig, Robot, VecEnv, ACTION_DIM, OBS_DIM};
use std::sync::Arc;

fn run(threads: usize, seed: u64, steps: usize) -> (Vec<f32>, Vec<f32>, u64) {
    let robot = Arc::new(Robot::aidin8().unwrap());
    let cfg = EnvConfig {
        episode_length: 0.3,
        ..Default::default()
    };
    let n = 6;
    let mut v = VecEnv::new(robot, cfg, n, seed, threads).unwrap();
    let mut b = Buffers::new(n);
    let mut trace = Vec::new();
    let mut heights = Vec::new();
    for k in 0..steps {
        // A deterministic, varied action pattern.
        let actions: Vec<f32> = (0..n * ACTION_DIM)
            .map(|i| ((i * 7 + k * 3) % 11) as f32 - 5.0)
            .collect();
        v.step(&actions, b.step_buffers(), |env, _| env.state().height);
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
    let mut v = VecEnv::new(robot, cfg, n, 1, 1).unwrap();
    let mut b = Buffers::new(n);
    let actions = vec![0.0; n * ACTION_DIM];
    let mut done_at = Vec::new();
    for k in 0..25 {
        v.step(&actions, b.step_buffers(), |_, _| 1.0);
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
    assert!(VecEnv::new(robot.clone(), bad, 2, 0, 1).is_err());
    assert!(VecEnv::new(robot, EnvConfig::default(), 0, 0, 1).is_err());
}
