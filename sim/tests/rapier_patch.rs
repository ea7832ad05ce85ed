//! Guards the vendored, performance-patched rapier3d (vendor/rapier3d): a fixed 2 s scenario must end where the
//! unpatched rapier3d 0.36.1 put it, and where the patched crate put it when its figures were last recorded.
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
    let robot = Arc::new(Robot::aidin8().unwrap());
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
#[test]
fn two_second_drop_matches_unpatched_rapier() {
    let patched = Final {
        pos: [0.011676247, 0.06112066, 0.08697817],
        quat: [-0.025643615, 0.99898684, -0.036911435, 0.0010446184],
        q: [
            0.51695853,
            0.83414876,
            -0.8947879,
            0.34234476,
            0.9257096,
            -1.2359707,
            0.23552956,
            -0.46696997,
            1.2541163,
            0.48633915,
            -0.18643567,
            1.4312264,
        ],
        qd: [
            -1.7175585, 0.3853591, 0.18714574, -0.4279195, 1.294154, 0.3541837, 1.4640404,
            -4.3864512, -1.2880825, -2.9216137, -2.6582365, -0.5750199,
        ],
    };
    let unpatched = Final {
        pos: [0.011676349, 0.061120335, 0.086978085],
        quat: [-0.02564352, 0.9989867, -0.036911935, 0.0010446252],
        q: [
            0.5169585,
            0.83414876,
            -0.89478815,
            0.3423451,
            0.92570966,
            -1.2359709,
            0.2355301,
            -0.46697018,
            1.254116,
            0.48633888,
            -0.1864356,
            1.4312263,
        ],
        qd: [
            -1.7174833, 0.3853716, 0.18709993, -0.4278828, 1.2941469, 0.35417104, 1.4641042,
            -4.3864803, -1.2880741, -2.9215548, -2.6582468, -0.5750448,
        ],
    };
    let got = run(800, rapier_setup());
    check(&got, &patched, 1e-4, 1e-3);
    check(&got, &unpatched, 1e-3, 1e-2);
}

/// The sim's own defaults on the same 2 s scenario: any change to the dynamics (a new default, a rapier patch that
/// is not bitwise the same) moves these beyond the tolerances. With explicit Coriolis forces the scenario is more
/// sensitive to rounding than with rapier's implicit ones: patch 19 (symmetric factorisation, another rounding)
/// moved a joint velocity by 1.4e-2 rad/s after 2 s, so a change of rounding means re-recording these; the figures
/// are those of patches 1–19.
#[test]
fn sim_defaults_are_pinned() {
    let defaults = Final {
        pos: [0.009537343, 0.06141542, 0.08851394],
        quat: [-0.030116184, 0.99880767, -0.03834053, 0.0017501032],
        q: [
            0.5176454,
            0.8292285,
            -0.8937462,
            0.33921853,
            0.92678046,
            -1.2345058,
            0.2339606,
            -0.47002026,
            1.2518421,
            0.48394018,
            -0.18713458,
            1.4325596,
        ],
        qd: [
            -2.716797,
            0.30906498,
            0.86391634,
            -0.83708495,
            1.387033,
            0.5105587,
            0.6249171,
            -4.044724,
            -1.3738549,
            -3.830309,
            -2.5648031,
            -0.1997122,
        ],
    };
    let got = run(800, (Terrain::Flat, PhysicsParams::default()));
    check(&got, &defaults, 1e-4, 1e-3);
}
