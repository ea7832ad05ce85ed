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
    let mut w = standing_world(robot(), 0.64);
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
    eprintln!("standing height {:.4}..{:.4}, start {:.4}", hmin, hmax, s0.height);
    assert!((0.60..=0.65).contains(&s0.height), "standing base height {}", s0.height);
    assert!(hmax - hmin < 0.02, "height varied by {} m", hmax - hmin);
    let drift = ((s1.base_pos[0] - s0.base_pos[0]).powi(2) + (s1.base_pos[1] - s0.base_pos[1]).powi(2)).sqrt();
    assert!(drift < 0.05, "drifted {drift} m");
    assert!(s1.foot_contact.iter().all(|&c| c), "all four feet on the ground: {:?}", s1.foot_contact);
}
