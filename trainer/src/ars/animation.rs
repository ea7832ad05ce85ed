//! One recovery, recorded: the policy runs in the agent's runtime from a given start while the software renderer
//! writes a GIF and the hip − knee torque of every leg is traced (the report's animation and its Fig. 9 traces).

use crate::act::Act;
use sim::render::{overlay_text, render, Camera, GifWriter, RenderError, TextStyle};
use sim::scene::scene_of;
use sim::{Env, EnvConfig, ObsNoise, Pose, Randomization, Robot, Rotation, Vector};
use sim::{ACTION_DIM, NUM_JOINTS, NUM_LEGS, OBS_DIM};
use std::path::Path;
use std::sync::Arc;

/// How the recorded episode starts.
#[derive(Clone, Debug)]
pub struct Start {
    /// Base height above the ground (m).
    pub height: f32,
    /// Roll, pitch (rad).
    pub roll: f32,
    pub pitch: f32,
    pub q: [f32; NUM_JOINTS],
}

impl Start {
    /// Upside down, legs in the standing posture, at the standing height: the hardest start of the paper's random
    /// drops.
    pub fn inverted(robot: &Robot) -> Self {
        Self {
            height: robot.standing_height(),
            roll: std::f32::consts::PI,
            pitch: 0.0,
            q: *robot.standing(),
        }
    }
}

/// What one recorded episode measured.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    pub time: Vec<f32>,
    pub height: Vec<f32>,
    /// The hip motor's torque magnitude per leg at every policy step (|τ_hip − τ_knee| on a parallel drive).
    pub hip_knee: Vec<[f32; NUM_LEGS]>,
    pub hip_limit: f32,
    /// First time the base was back above the success height, upright, after the fall (s).
    pub up_at: Option<f32>,
}

/// Runs `seconds` of `controller` from `start`; writes a `width`×`height` GIF at 25 frames/s when `gif` is given.
pub fn record<A: Act>(
    controller: &A,
    robot: Arc<Robot>,
    start: &Start,
    seconds: f32,
    gif: Option<(&Path, u32, u32)>,
) -> Result<Trace, RenderError> {
    let cfg = Arc::new(EnvConfig {
        episode_length: seconds + 1.0,
        randomization: Randomization::none(),
        noise: ObsNoise::default(),
        ..Default::default()
    });
    let dt = cfg.policy_dt();
    let mut env = Env::new(robot.clone(), cfg, 7);
    let rot = Rotation::from_rotation_x(start.roll) * Rotation::from_rotation_y(start.pitch);
    env.reset_to(
        Pose::from_parts(Vector::new(0.0, 0.0, start.height), rot),
        &start.q,
    );
    let fps = 25.0;
    let steps_per_frame = (1.0 / (fps * dt)).round().max(1.0) as usize;
    let mut writer = match gif {
        Some((path, w, h)) => Some((GifWriter::create(path, w, h, fps)?, w, h)),
        None => None,
    };
    let mut trace = Trace {
        hip_limit: robot.actuators().hip_torque_limit,
        ..Default::default()
    };
    let (mut scratch, mut obs, mut action) =
        (controller.scratch(), [0.0; OBS_DIM], [0.0; ACTION_DIM]);
    let steps = (seconds / dt).round() as usize;
    let mut fallen = false;
    for k in 0..steps {
        let s = env.state();
        if let Some((gif, w, h)) = writer.as_mut().filter(|_| k % steps_per_frame == 0) {
            let target = nalgebra::Point3::new(s.base_pos[0], s.base_pos[1], 0.3);
            let cam = Camera::following(target, 2.6, -60.0, 18.0, *w, *h);
            let mut img = render(&scene_of(env.world()), &cam);
            let caption = format!("t={:.2}s  h={:.2}m", k as f32 * dt, s.height);
            overlay_text(&mut img, 6, 6, &caption, &TextStyle::default());
            gif.push(&img)?;
        }
        env.observe(&mut obs);
        controller.act(&obs, &mut scratch, &mut action);
        if env.step(&sim::action::clip_action(&action)).fault.is_some() {
            break;
        }
        let s = env.state();
        trace.time.push((k + 1) as f32 * dt);
        trace.height.push(s.height);
        trace.hip_knee.push(std::array::from_fn(|l| {
            let act = robot.actuators();
            act.real_torques([s.tau[3 * l], s.tau[3 * l + 1], s.tau[3 * l + 2]])[1].abs()
        }));
        let up =
            s.height > robot.success_height() && s.is_upright(crate::ars::reward::UPRIGHT_TILT);
        fallen |= !up;
        if fallen && up && trace.up_at.is_none() {
            trace.up_at = Some((k + 1) as f32 * dt);
        }
    }
    if let Some((gif, _, _)) = writer {
        gif.finish()?;
    }
    Ok(trace)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_limp_robot_dropped_upside_down_stays_down_and_the_gif_is_written() {
        let robot = Arc::new(Robot::aidin8().unwrap());
        let path = std::env::temp_dir().join(format!("ars-anim-{}.gif", std::process::id()));
        let t = record(
            &crate::reference::scripted::limp(),
            robot.clone(),
            &Start::inverted(&robot),
            0.5,
            Some((&path, 64, 48)),
        )
        .unwrap();
        assert_eq!(t.time.len(), 50);
        assert_eq!(t.up_at, None, "a limp robot does not get up");
        assert!(
            t.height.last().unwrap() < &0.5,
            "an inverted limp robot ends low"
        );
        assert!(t.hip_knee.iter().all(|l| l.iter().all(|v| v.is_finite())));
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..3], b"GIF");
        std::fs::remove_file(&path).ok();
    }
}
