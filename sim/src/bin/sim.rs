//! `sim drop`: drops the robot from a chosen posture and writes an animated GIF of what happens, and with `--mcap` a
//! log that Foxglove's 3D panel draws.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use sim::episode_log::EpisodeLog;
use sim::render::{overlay_text, render, Camera, GifWriter, TextStyle};
use sim::scene::scene_of;
use sim::{
    BodyParams, PhysicsParams, Pose, Robot, Rotation, Terrain, TerrainConfig, Vector, World,
};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Parser)]
#[command(about = "The ARS quadruped in rapier: drop it and watch")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Drop the robot with the PD servos holding a posture, and write a GIF.
    Drop {
        /// Robot TOML (the URDF is named inside it).
        #[arg(long, default_value_os_t = Robot::shipped_dir().join("aidin8.toml"))]
        robot: PathBuf,
        /// Initial roll (degrees): 180 drops it upside down.
        #[arg(long, default_value_t = 150.0)]
        roll: f32,
        #[arg(long, default_value_t = 20.0)]
        pitch: f32,
        /// Base height above the terrain at release (m).
        #[arg(long, default_value_t = 1.0)]
        height: f32,
        /// Posture the PD servos hold: standing or sitting.
        #[arg(long, default_value = "standing")]
        posture: String,
        /// Stairs rise (m); 0 is flat ground.
        #[arg(long, default_value_t = 0.0)]
        stairs: f32,
        #[arg(long, default_value_t = 3.0)]
        seconds: f32,
        #[arg(long, default_value = "drop.gif")]
        out: PathBuf,
        /// Also write the drop as an MCAP log at 50 Hz (state, frame transforms, scene, contacts) for Foxglove.
        #[arg(long)]
        mcap: Option<PathBuf>,
        /// Where torques are clipped: `ideal` (each joint) or `motor` (each motor through the torque map);
        /// default: the TOML's `actuators.model`, else `motor` where it has a torque map.
        #[arg(long)]
        actuators: Option<sim::pd::ActuatorModel>,
    },
    /// Draw an MCAP log's 3D channels (an agent's, `drop --mcap`'s, `trainer eval --record`'s) as a GIF: only
    /// what the log holds, as Foxglove's 3D panel gets it.
    View {
        log: PathBuf,
        #[arg(long, default_value = "view.gif")]
        out: PathBuf,
        /// Frames per second of the GIF (every transforms message at most).
        #[arg(long, default_value_t = 25.0)]
        fps: f32,
        /// Camera distance (m) from the robot's base.
        #[arg(long, default_value_t = 2.6)]
        distance: f32,
    },
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::View {
            log,
            out,
            fps,
            distance,
        } => view(&log, &out, fps, distance),
        drop @ Command::Drop { .. } => run_drop(drop),
    }
}

fn view(log: &std::path::Path, out: &std::path::Path, fps: f32, distance: f32) -> Result<()> {
    if !(fps.is_finite() && fps > 0.0 && fps <= 100.0) {
        bail!("--fps must be in (0, 100], got {fps}");
    }
    if !(distance.is_finite() && distance > 0.0) {
        bail!("--distance must be a positive number of metres, got {distance}");
    }
    let bytes = std::fs::read(log).with_context(|| format!("reading {}", log.display()))?;
    let frames =
        sim::log_view::frames(&bytes).with_context(|| format!("drawing {}", log.display()))?;
    let (w, h) = (320, 240);
    let mut gif =
        GifWriter::create(out, w, h, fps).with_context(|| format!("creating {}", out.display()))?;
    let t0 = frames[0].time_ns;
    let mut next = t0;
    for (i, f) in frames.iter().enumerate() {
        // A sample within a millisecond of its frame's time is that frame's (sim clocks are sums of floats).
        if f.time_ns + 1_000_000 < next {
            continue;
        }
        next += (1e9 / fps) as u64;
        let target = nalgebra::Point3::new(f.base.x, f.base.y, 0.48 * distance / 4.1);
        let cam = Camera::following(target, distance, -60.0 + i as f32 * 0.2, 18.0, w, h);
        let mut img = render(&f.scene, &cam);
        let caption = format!("t={:.2}s", (f.time_ns - t0) as f64 * 1e-9);
        overlay_text(&mut img, 6, 6, &caption, &TextStyle::default());
        gif.push(&img)?;
    }
    let n = gif.frame_count();
    gif.finish()?;
    println!(
        "wrote {} ({n} frames from {} transforms)",
        out.display(),
        frames.len()
    );
    Ok(())
}

fn run_drop(command: Command) -> Result<()> {
    let Command::Drop {
        robot,
        roll,
        pitch,
        height,
        posture,
        stairs,
        seconds,
        out,
        mcap,
        actuators,
    } = command
    else {
        unreachable!("run_drop is given the drop command");
    };
    let mut robot = Robot::load(&robot)?;
    if let Some(model) = actuators {
        robot = robot.with_actuator_model(model)?;
    }
    let robot = Arc::new(robot);
    // The camera frames the robot at its own scale: 4.1 standing heights away, aimed at half of one
    // (2.6 m and 0.3 m on the 0.63 m aidin8).
    let scale = robot.standing_height();
    if !(height.is_finite() && (0.0..=5.0).contains(&height)) {
        bail!("--height must be in [0, 5] m, got {height}");
    }
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 60.0) {
        bail!("--seconds must be in (0, 60], got {seconds}");
    }
    if !(roll.is_finite() && pitch.is_finite()) {
        bail!("--roll and --pitch must be finite");
    }
    let q = match posture.as_str() {
        "standing" => *robot.standing(),
        "sitting" => *robot.sitting(),
        other => bail!("--posture must be standing or sitting, got {other:?}"),
    };
    let terrain_cfg = if stairs > 0.0 {
        TerrainConfig::Stairs {
            rise: stairs,
            tread: 0.3,
        }
    } else {
        TerrainConfig::Flat
    };
    terrain_cfg.validate().map_err(anyhow::Error::msg)?;
    let terrain = Terrain::new(&terrain_cfg, 1);
    let rot = Rotation::from_rotation_x(roll.to_radians())
        * Rotation::from_rotation_y(pitch.to_radians());
    let pose = Pose::from_parts(
        Vector::new(0.0, 0.0, terrain.height_at(0.0, 0.0) + height),
        rot,
    );
    let mut log = match &mcap {
        Some(path) => {
            let file = std::fs::File::create(path)
                .with_context(|| format!("creating {}", path.display()))?;
            Some(EpisodeLog::create(
                std::io::BufWriter::new(file),
                &robot,
                "drop",
                &terrain,
                0,
            )?)
        }
        None => None,
    };
    let mut world = World::new(
        robot,
        terrain,
        &PhysicsParams::default(),
        BodyParams::default(),
        pose,
        &q,
    );

    let (w, h, fps) = (320, 240, 25.0);
    let mut gif = GifWriter::create(&out, w, h, fps)
        .with_context(|| format!("creating {}", out.display()))?;
    let steps_per_frame = (1.0 / (fps * world.dt())).round() as usize;
    let frames = (seconds * fps).round() as usize;
    // The log at 50 Hz, the agent's state rate.
    let log_every = ((1.0 / (50.0 * world.dt())).round() as usize).max(1);
    for frame in 0..frames {
        let s = world.state();
        let target = nalgebra::Point3::new(s.base_pos[0], s.base_pos[1], 0.48 * scale);
        let cam = Camera::following(target, 4.1 * scale, -60.0 + frame as f32 * 0.4, 18.0, w, h);
        let mut img = render(&scene_of(&world), &cam);
        let caption = format!(
            "t={:.2}s  h={:.2}m  self-contacts={}",
            s.time, s.height, s.self_contacts
        );
        overlay_text(&mut img, 6, 6, &caption, &TextStyle::default());
        gif.push(&img)?;
        for step in 0..steps_per_frame {
            if let (Some(log), true) = (log.as_mut(), step % log_every == 0) {
                log.record((world.time() * 1e9) as u64, &world.state())?;
            }
            if let Err(f) = world.step() {
                bail!("physics fault {f:?} at t={:.3}s", world.time());
            }
        }
    }
    gif.finish()?;
    if let (Some(log), Some(path)) = (log, &mcap) {
        log.finish()?;
        println!("wrote {}", path.display());
    }
    let s = world.state();
    println!(
        "wrote {} ({frames} frames); final base height {:.3} m, upright {}",
        out.display(),
        s.height,
        s.is_upright(0.5)
    );
    Ok(())
}
