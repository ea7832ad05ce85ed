//! Fidelity of the physics: standing, falling, torque and joint limits.

use sim::{BodyParams, PhysicsParams, Pose, Robot, Rotation, Terrain, Vector, World, NUM_JOINTS};
use std::sync::Arc;

fn robot() -> Arc<Robot> {
    Arc::new(Robot::aidin8().unwrap())
}

fn standing_world(robot: Arc<Robot>, z: f32) -> World {
    let q = *robot.standing();
    World::new(
        robot,
        Terrain::Flat,
        &PhysicsParams::default(),
        BodyParams::default(),
        Pose::from_translation(Vector::new(0.0, 0.0, z)),
        &q,
    )
}

#[test]
fn standing_under_pd_holds_height_and_place() {
    let robot = robot();
    let z = robot.standing_height() + 0.005;
    let mut w = standing_world(robot, z);
    // Settle for one second, then watch for ten.
    for _ in 0..400 {
        w.step().unwrap();
    }
    let s0 = w.state();
    let (mut hmin, mut hmax) = (f32::MAX, f32::MIN);
    for _ in 0..4000 {
        w.step().unwrap();
        let h = w.state().height;
        hmin = hmin.min(h);
        hmax = hmax.max(h);
    }
    let s1 = w.state();
    eprintln!(
        "standing height {:.4}..{:.4}, start {:.4}",
        hmin, hmax, s0.height
    );
    assert!(
        (0.60..=0.65).contains(&s0.height),
        "standing base height {}",
        s0.height
    );
    assert!(hmax - hmin < 0.02, "height varied by {} m", hmax - hmin);
    let drift = ((s1.base_pos[0] - s0.base_pos[0]).powi(2)
        + (s1.base_pos[1] - s0.base_pos[1]).powi(2))
    .sqrt();
    assert!(drift < 0.05, "drifted {drift} m");
    assert!(
        s1.foot_contact.iter().all(|&c| c),
        "all four feet on the ground: {:?}",
        s1.foot_contact
    );
}

#[test]
fn inverted_drop_from_one_metre_comes_to_rest_within_three_seconds() {
    let robot = robot();
    let q = *robot.standing();
    let pose = Pose::from_parts(
        Vector::new(0.0, 0.0, 1.0),
        Rotation::from_rotation_x(std::f32::consts::PI),
    );
    let mut w = World::new(
        robot.clone(),
        Terrain::Flat,
        &PhysicsParams::default(),
        BodyParams::default(),
        pose,
        &q,
    );
    let (mut max_tau, mut max_qd) = (0.0f32, 0.0f32);
    for _ in 0..1200 {
        w.step().expect("no blow-up");
        let clipped = robot.actuators().clipped_torques(w.torques());
        max_tau = clipped.iter().fold(max_tau, |m, t| m.max(t.abs()));
        max_qd = w.joints().1.iter().fold(max_qd, |m, v| m.max(v.abs()));
    }
    let s = w.state();
    let speed = s.lin_vel.iter().map(|v| v * v).sum::<f32>().sqrt();
    let spin = s.ang_vel.iter().map(|v| v * v).sum::<f32>().sqrt();
    assert!(
        speed < 0.05 && spin < 0.1,
        "still moving: {speed} m/s, {spin} rad/s"
    );
    assert!(
        s.projected_gravity[2] > 0.9,
        "lies on its back: {:?}",
        s.projected_gravity
    );
    let peak = robot
        .actuators()
        .clip_limits()
        .into_iter()
        .fold(0.0, f32::max);
    assert!(max_tau <= peak + 1e-4);
    assert!(max_qd < 60.0, "joint speeds stayed physical: {max_qd}");
}

#[test]
fn applied_torques_never_exceed_the_limit_and_joint_limits_hold() {
    let robot = robot();
    let q = *robot.standing();
    let mut w = World::new(
        robot.clone(),
        Terrain::Flat,
        &PhysicsParams::default(),
        BodyParams::default(),
        Pose::from_translation(Vector::new(0.0, 0.0, 0.8)),
        &q,
    );
    let act = robot.actuators();
    let lim = act.clip_limits();
    let mut saturated = false;
    // Bang-bang targets far outside the joint range drive every joint into its stops.
    for k in 0..1600 {
        let sign = if (k / 200) % 2 == 0 { 1.0 } else { -1.0 };
        w.set_targets(&[sign * 10.0; NUM_JOINTS]);
        w.step().unwrap();
        for (j, t) in act.clipped_torques(w.torques()).iter().enumerate() {
            assert!(t.abs() <= lim[j] + 1e-4, "joint {j} torque {t}");
            saturated |= t.abs() >= lim[j] - 1e-3;
        }
        let (q, _) = w.joints();
        for (j, &qj) in q.iter().enumerate() {
            // Rapier's limit is a soft constraint solved once per step: under full torque into the stop it
            // gives about 0.06 rad at one solver iteration.
            let slack = 0.1;
            assert!(
                qj >= robot.lower[j] - slack && qj <= robot.upper[j] + slack,
                "joint {j} at {qj} outside {}..{}",
                robot.lower[j],
                robot.upper[j]
            );
        }
    }
    assert!(saturated, "the targets drove the torques into the clip");
}

#[test]
fn rolled_ninety_degrees_gives_sideways_gravity() {
    let robot = robot();
    let q = *robot.standing();
    let roll = Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2);
    let w = World::new(
        robot,
        Terrain::Flat,
        &PhysicsParams::default(),
        BodyParams::default(),
        Pose::from_parts(Vector::new(0.0, 0.0, 2.0), roll),
        &q,
    );
    let g = w.state().projected_gravity;
    // Rolled +90° about x: the body's y axis points down, so gravity is (0, −1, 0) in the body frame.
    assert!(
        g[0].abs() < 1e-6 && (g[1] + 1.0).abs() < 1e-6 && g[2].abs() < 1e-6,
        "{g:?}"
    );
    let pitch = Rotation::from_rotation_y(-std::f32::consts::FRAC_PI_2);
    let mut w2 = w;
    w2.place(Pose::from_parts(Vector::new(0.0, 0.0, 2.0), pitch), &q);
    let g = w2.state().projected_gravity;
    assert!((g[0] + 1.0).abs() < 1e-6, "{g:?}");
}

#[test]
fn base_velocity_is_reported_in_the_body_frame() {
    let robot = robot();
    let q = *robot.standing();
    let yaw = Rotation::from_rotation_z(std::f32::consts::FRAC_PI_2);
    let mut w = World::new(
        robot,
        Terrain::Flat,
        &PhysicsParams::default(),
        BodyParams::default(),
        Pose::from_parts(Vector::new(0.0, 0.0, 5.0), yaw),
        &q,
    );
    w.push([1.0, 0.0, 0.0]);
    w.step().unwrap();
    let v = w.state().lin_vel;
    // Facing +y, a world +x velocity is the body's −y.
    assert!(v[0].abs() < 0.02 && (v[1] + 1.0).abs() < 0.02, "{v:?}");
}

#[test]
fn the_second_robot_stands() {
    let robot = Arc::new(Robot::load(Robot::shipped_dir().join("mini12.toml")).unwrap());
    let h0 = robot.standing_height();
    let mut w = standing_world(robot.clone(), h0 + 0.005);
    for _ in 0..2000 {
        w.step().unwrap();
    }
    let s = w.state();
    assert!(
        s.height > 0.9 * h0 && s.height > robot.success_height(),
        "height {} of {h0}",
        s.height
    );
    assert!(s.is_upright(0.1));
}

#[test]
fn base_mass_randomisation_changes_the_simulated_mass() {
    let robot = robot();
    let q = *robot.standing();
    let make = |delta| {
        World::new(
            robot.clone(),
            Terrain::Flat,
            &PhysicsParams::default(),
            BodyParams {
                friction: 0.8,
                base_mass_delta: delta,
            },
            Pose::from_translation(Vector::new(0.0, 0.0, 1.0)),
            &q,
        )
        .total_mass()
    };
    let m0 = make(0.0);
    assert!((m0 - 60.0).abs() < 1.0, "{m0}");
    assert!((make(5.0) - m0 - 5.0).abs() < 1e-3);
    assert!((make(-5.0) - m0 + 5.0).abs() < 1e-3);
}
