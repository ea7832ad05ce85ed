//! Guards the vendored, performance-patched rapier3d (vendor/rapier3d): a fixed scenario must end, after 0.25 s, where
//! the unpatched rapier3d 0.36.1 put it, and after 0.25 s and 2 s where the patched crate put it when its figures
//! were last recorded (the 2 s figures left the crates.io ones with patch 21, see that test).
//!
//! Patches 1–5 (vendor/rapier3d/PATCHES.md) were bit-exact. Patches 6–10 (tree-sparse factorisation, composite
//! rigid-body mass matrices, summed Coriolis products) evaluate the same equations with other roundings, so the
//! figures were re-derived: `patched` is what patches 1–10 give, `unpatched` what the crates.io release gave.
//! Measured distance between the two: after 0.25 s 1.2e-7 in positions/quaternion and 1.6e-6 rad/s in joint
//! velocities, after 2 s 5.4e-7 and 7.5e-5 rad/s. So `patched` is checked to about ten times the rounding drift
//! (0.25 s: 1e-5 / 1e-4, 2 s: 1e-4 / 1e-3), which any change to the dynamics themselves exceeds, and `unpatched`
//! keeps the tolerances it had.
//!
//! Both are recorded with rapier's semi-implicit Coriolis forces on its half-space ground (`rapier_setup`); the sim's
//! defaults (explicit Coriolis forces, patch 11, on a slab) are other dynamics, pinned by `sim_defaults_are_pinned`.

use sim::{BodyParams, PhysicsParams, Pose, Robot, Rotation, Terrain, Vector, World, NUM_JOINTS};
use std::sync::Arc;

/// Final state of a scenario: base position, base quaternion (w, x, y, z), joint positions, joint velocities.
struct Final {
    pos: [f32; 3],
    quat: [f32; 4],
    q: [f32; NUM_JOINTS],
    qd: [f32; NUM_JOINTS],
}

/// Deterministic targets: standing plus offsets in ±0.5 rad from a small linear congruential generator.
fn targets(standing: &[f32; NUM_JOINTS], seed: &mut u64) -> [f32; NUM_JOINTS] {
    let mut t = *standing;
    for v in t.iter_mut() {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (*seed >> 40) as f32 / (1u64 << 24) as f32;
        *v += u - 0.5;
    }
    t
}

/// What the figures of the crates.io release were recorded with: its semi-implicit Coriolis forces, its half-space.
fn rapier_setup() -> (Terrain, PhysicsParams) {
    let physics = PhysicsParams {
        implicit_coriolis: true,
        ..PhysicsParams::default()
    };
    (Terrain::Plane, physics)
}

/// Drops the robot upside down from 0.7 m and drives it with fresh random targets every 0.25 s for `steps` steps.
fn run(steps: usize, (terrain, physics): (Terrain, PhysicsParams)) -> Final {
    // The pinned trajectories were recorded with every joint clipped on its own; they pin the physics, not the drive.
    let robot = Arc::new(
        Robot::aidin8()
            .unwrap()
            .with_actuator_model(sim::pd::ActuatorModel::Ideal)
            .unwrap(),
    );
    let standing = *robot.standing();
    let mut w = World::new(
        robot,
        terrain,
        &physics,
        BodyParams::default(),
        Pose::from_parts(
            Vector::new(0.0, 0.0, 0.7),
            Rotation::from_rotation_x(std::f32::consts::PI - 0.3),
        ),
        &standing,
    );
    let mut seed = 7;
    for i in 0..steps {
        if i % 100 == 0 {
            w.set_targets(&targets(&standing, &mut seed));
        }
        w.step().unwrap();
    }
    let s = w.state();
    Final {
        pos: s.base_pos,
        quat: s.base_quat,
        q: s.q,
        qd: s.qd,
    }
}

fn assert_close(what: &str, got: &[f32], want: &[f32], tol: f32) {
    let worst = got
        .iter()
        .zip(want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(
        worst <= tol,
        "{what}: off by {worst} (tolerance {tol})\n got  {got:?}\n want {want:?}"
    );
}

fn check(f: &Final, want: &Final, tol_pos: f32, tol_vel: f32) {
    assert_close("base position", &f.pos, &want.pos, tol_pos);
    assert_close("base quaternion", &f.quat, &want.quat, tol_pos);
    assert_close("joint positions", &f.q, &want.q, tol_pos);
    assert_close("joint velocities", &f.qd, &want.qd, tol_vel);
}

/// 0.25 s: the fall with its first contacts and one target change.
#[test]
fn short_drop_matches_unpatched_rapier() {
    let patched = Final {
        pos: [0.0031824093, 0.00018673473, 0.3991314],
        quat: [0.15034339, 0.9886183, 0.005428579, 0.0010621359],
        q: [
            0.017120782,
            0.94312924,
            -0.71364367,
            -0.20855084,
            0.38747758,
            -1.4361293,
            -0.09995257,
            -0.7044514,
            1.585485,
            0.15216517,
            -0.5879703,
            1.1710318,
        ],
        qd: [
            -0.55959934,
            -2.9605553,
            -0.9834432,
            2.2806182,
            1.6734104,
            0.4218923,
            0.004039038,
            0.23623264,
            0.050913762,
            -1.3279788,
            -0.3275777,
            0.041440673,
        ],
    };
    let unpatched = Final {
        pos: [0.003182415, 0.00018673911, 0.3991315],
        quat: [0.15034339, 0.9886183, 0.0054285727, 0.0010621226],
        q: [
            0.017120732,
            0.9431291,
            -0.71364367,
            -0.20855081,
            0.38747758,
            -1.4361293,
            -0.099952556,
            -0.7044514,
            1.585485,
            0.15216517,
            -0.5879703,
            1.1710318,
        ],
        qd: [
            -0.5595989,
            -2.9605546,
            -0.9834448,
            2.280618,
            1.6734097,
            0.4218923,
            0.00403928,
            0.23623346,
            0.05091442,
            -1.3279793,
            -0.3275776,
            0.041440666,
        ],
    };
    let got = run(100, rapier_setup());
    check(&got, &patched, 1e-5, 1e-4);
    check(&got, &unpatched, 1e-4, 1e-3);
}

/// 2 s: landing on the back, kicking with random targets, rolling.
///
/// Pinned to what the patched crate gives, no longer to the crates.io release: since patch 21 the joint torques are
/// joint forces and no rigid body is modified between steps, so rapier keeps its solver contact graph from step to
/// step instead of rebuilding it (it rebuilds whenever the awake set may have changed, which any modified body
/// implies). The contacts then reach the one-iteration solver in another order. With the graph forced to rebuild
/// every step the scenario still ended within this test's old tolerances of the crates.io figures (1e-3 / 1e-2);
/// kept from step to step it ends 3.7e-4 m and 6.1e-2 rad/s from them. The 0.25 s test above still matches the
/// crates.io release.
#[test]
fn two_second_drop_in_rapier_setup_is_pinned() {
    let patched = Final {
        pos: [0.011484915, 0.061488237, 0.08680564],
        quat: [-0.025237901, 0.9990125, -0.03652626, 0.00095410843],
        q: [
            0.5159976,
            0.8341913,
            -0.89419895,
            0.3419768,
            0.9256454,
            -1.2356323,
            0.23481114,
            -0.4666464,
            1.2541224,
            0.4863639,
            -0.1865279,
            1.4314481,
        ],
        qd: [
            -1.7787765,
            0.38386387,
            0.22758487,
            -0.46438107,
            1.3176024,
            0.34009466,
            1.4034444,
            -4.353612,
            -1.3288519,
            -2.9817688,
            -2.6371546,
            -0.5803756,
        ],
    };
    let got = run(800, rapier_setup());
    check(&got, &patched, 1e-4, 1e-3);
}

/// The sim's own defaults on the same 2 s scenario: any change to the dynamics (a new default, a rapier patch that
/// is not bitwise the same) moves these beyond the tolerances. With explicit Coriolis forces the scenario is more
/// sensitive to rounding than with rapier's implicit ones: patch 19 (symmetric factorisation, another rounding)
/// moved a joint velocity by 1.4e-2 rad/s after 2 s, so a change of rounding means re-recording these. The figures
/// are those of patches 1–21: patch 21 (joint torques as joint forces, exact on their DoF where the two opposite
/// body torques left roundings on the others) moved them by 5.0e-4 m and 1.9e-2 rad/s.
#[test]
fn sim_defaults_are_pinned() {
    let defaults = Final {
        pos: [0.009621997, 0.061913934, 0.08837809],
        quat: [-0.029801449, 0.9988075, -0.038596258, 0.0016909237],
        q: [
            0.5174675, 0.8289722, -0.8938711, 0.33954045, 0.9268965, -1.2345326, 0.23467836,
            -0.4704739, 1.2518225, 0.4841764, -0.187146, 1.432527,
        ],
        qd: [
            -2.6988566,
            0.31053016,
            0.88216424,
            -0.8182182,
            1.3842314,
            0.50802505,
            0.6381082,
            -4.0417066,
            -1.3752487,
            -3.8189306,
            -2.5684187,
            -0.19417992,
        ],
    };
    let got = run(800, (Terrain::Flat, PhysicsParams::default()));
    check(&got, &defaults, 1e-4, 1e-3);
}
