//! Guards the vendored, performance-patched rapier3d (vendor/rapier3d): a fixed 2 s scenario must end where the
//! unpatched rapier3d 0.36.1 put it. The expected figures were recorded with the crates.io rapier3d before any patch;
//! the patches only reorder floating-point work, so the trajectories may differ by rounding alone.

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

/// Drops the robot upside down from 0.7 m and drives it with fresh random targets every 0.25 s for `steps` steps.
fn run(steps: usize) -> Final {
    let robot = Arc::new(Robot::aidin8().unwrap());
    let standing = *robot.standing();
    let mut w = World::new(
        robot,
        Terrain::Flat,
        &PhysicsParams::default(),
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
    let want = Final {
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
    check(&run(100), &want, 1e-4, 1e-3);
}

/// 2 s: landing on the back, kicking with random targets, rolling.
#[test]
fn two_second_drop_matches_unpatched_rapier() {
    let want = Final {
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
    check(&run(800), &want, 1e-3, 1e-2);
}
