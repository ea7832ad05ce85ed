//! Every shipped robot, published URDFs included, loads as described and passes the fidelity checks: it stands under
//! PD and comes to rest after an inverted drop.

use sim::pd::ActuatorModel;
use sim::{
    BodyParams, OverlappingShapes, PhysicsParams, Pose, Robot, Rotation, Terrain, Vector, World,
    NUM_JOINTS,
};
use std::path::Path;
use std::sync::Arc;

const ROBOTS: [&str; 4] = ["aidin8", "mini12", "a1", "anymal_b"];

fn load(name: &str) -> Robot {
    Robot::load(Robot::shipped_dir().join(format!("{name}.toml"))).unwrap()
}

fn world(robot: &Arc<Robot>, pose: Pose) -> World {
    let q = *robot.standing();
    World::new(
        robot.clone(),
        Terrain::Flat,
        &PhysicsParams::default(),
        BodyParams::default(),
        pose,
        &q,
    )
}

#[test]
fn every_robot_stands_under_pd_and_holds() {
    for name in ROBOTS {
        let robot = Arc::new(load(name));
        let z = robot.standing_height() + 0.005;
        let mut w = world(&robot, Pose::from_translation(Vector::new(0.0, 0.0, z)));
        assert!(
            !w.self_penetrating(),
            "{name}: overlapping right after the build"
        );
        for _ in 0..400 {
            w.step().unwrap();
        }
        let s0 = w.state();
        let (mut lo, mut hi) = (f32::MAX, f32::MIN);
        for _ in 0..2000 {
            w.step().unwrap();
            lo = lo.min(w.state().height);
            hi = hi.max(w.state().height);
        }
        let s1 = w.state();
        assert!(hi - lo < 0.01, "{name}: height varied {lo}..{hi}");
        assert!(
            s0.height > robot.success_height(),
            "{name}: stands at {} under the success height {}",
            s0.height,
            robot.success_height()
        );
        assert!(
            (s0.height - robot.pd_standing_height()).abs() < 0.005,
            "{name}"
        );
        let drift = (s1.base_pos[0] - s0.base_pos[0]).hypot(s1.base_pos[1] - s0.base_pos[1]);
        assert!(drift < 0.05, "{name}: drifted {drift} m");
        assert!(
            s1.foot_contact.iter().all(|&c| c),
            "{name}: {:?}",
            s1.foot_contact
        );
        assert_eq!(s1.self_contacts, 0, "{name}");
    }
}

#[test]
fn every_robot_dropped_inverted_comes_to_rest() {
    for name in ROBOTS {
        let robot = Arc::new(load(name));
        let pose = Pose::from_parts(
            Vector::new(0.0, 0.0, 1.6 * robot.standing_height()),
            Rotation::from_rotation_x(std::f32::consts::PI),
        );
        let mut w = world(&robot, pose);
        for k in 0..1200 {
            w.step()
                .unwrap_or_else(|f| panic!("{name}: fault {f:?} at step {k}"));
            for (j, t) in w.torques().iter().enumerate() {
                assert!(
                    t.abs() <= robot.actuators().torque_limit[j] + 1e-4,
                    "{name}"
                );
            }
        }
        let s = w.state();
        let speed = s.lin_vel.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!(speed < 0.05, "{name}: still moving at {speed} m/s");
        assert!(s.projected_gravity[2] > 0.9, "{name}: not on its back");
    }
}

/// A hip and knee driven against each other (hip forward, knee back) ask the hip motor of the parallel drive for
/// τ_hip − τ_knee: the `motor` model holds that motor at its peak, the `ideal` one lets it through and counts it.
#[test]
fn the_motor_model_holds_the_hip_motor_at_its_peak() {
    let aidin8 = load("aidin8");
    // Its TOML keeps the model its policies were trained with.
    assert_eq!(aidin8.actuators().model, ActuatorModel::Ideal);
    let limit = aidin8.actuators().hip_torque_limit;
    let up = Pose::from_parts(Vector::new(0.0, 0.0, 1.0), Rotation::IDENTITY);
    let hip_motor = |model| {
        let robot = Arc::new(aidin8.clone().with_actuator_model(model).unwrap());
        let mut w = world(&robot, up);
        let mut q_des = *robot.standing();
        for leg in 0..4 {
            q_des[3 * leg + 1] += 0.45;
            q_des[3 * leg + 2] -= 0.45;
        }
        w.set_targets(&q_des);
        w.step().unwrap();
        let s = w.state();
        let motor = robot
            .actuators()
            .real_torques([s.tau[0], s.tau[1], s.tau[2]]);
        (motor[1].abs(), s.hip_overloads)
    };
    let (ideal, ideal_over) = hip_motor(ActuatorModel::Ideal);
    let (motor, motor_over) = hip_motor(ActuatorModel::Motor);
    assert!(ideal > 1.5 * limit, "ideal: {ideal} N·m");
    assert!((motor - limit).abs() < 1e-3 * limit, "motor: {motor} N·m");
    assert_eq!((ideal_over, motor_over), (4, 4));
    assert!(load("a1")
        .with_actuator_model(ActuatorModel::Motor)
        .is_err());
    // Without `model`, a torque map means the motor model; a singular map cannot be one.
    let with_map = |t: &str| {
        let dir = Robot::shipped_dir();
        let toml_text = std::fs::read_to_string(dir.join("a1.toml"))
            .unwrap()
            .replace("[actuators]", &format!("[actuators]\ntorque_map = {t}"));
        let config: sim::robot::RobotConfig = toml::from_str(&toml_text).unwrap();
        let urdf = std::fs::read_to_string(dir.join("a1/a1.urdf")).unwrap();
        Robot::from_parts(config, &urdf, Path::new("a1.urdf"))
    };
    let mapped = with_map("[[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]]").unwrap();
    assert_eq!(mapped.actuators().model, ActuatorModel::Motor);
    let Err(e) = with_map("[[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [0.0, 1.0, -1.0]]") else {
        panic!("a singular map cannot be the motor model's");
    };
    let e = e.to_string();
    assert!(e.contains("singular"), "{e}");
}

#[test]
fn published_urdfs_load_as_vendors_write_them() {
    let a1 = load("a1");
    // The massless root link welded to the trunk is the base; the mass is the URDF's, IMU and feet included.
    assert!((a1.total_mass - 12.454).abs() < 1e-3, "{}", a1.total_mass);
    // Per-joint limits from the URDF: 20 N·m abduction, 55 thigh and calf; 52.4 vs 28.6 rad/s.
    let act = a1.actuators();
    assert_eq!(act.torque_limit[0], 20.0);
    assert_eq!(act.torque_limit[1], 55.0);
    assert_eq!(act.torque_limit[11], 55.0);
    assert_eq!(act.velocity_limit[3], 52.4);
    assert_eq!(act.velocity_limit[4], 28.6);
    // The TOML gives no gains: kp puts the 55 N·m within the policy's 0.5 rad reach, kd = kp / 40.
    assert_eq!((act.kp, act.kd), (110.0, 2.75));
    // No torque map: no hip motor to overload, every joint clipped on its own.
    assert_eq!(act.hip_overloads(&[1e3; NUM_JOINTS]), 0);
    assert_eq!(act.model, ActuatorModel::Ideal);
    // The success height derives from how the robot stands.
    assert!((a1.success_height() - 0.9 * a1.pd_standing_height()).abs() < 1e-6);

    let anymal = load("anymal_b");
    assert!(
        (anymal.total_mass - 30.62).abs() < 0.01,
        "{}",
        anymal.total_mass
    );
    assert_eq!(anymal.actuators().velocity_limit[0], 15.0);
    assert_eq!(anymal.actuators().velocity_limit[3], 20.0);
    assert_eq!((anymal.actuators().kp, anymal.actuators().kd), (160.0, 4.0));
}

fn a1_with(edit: impl Fn(String) -> String) -> Result<Robot, sim::SimError> {
    let dir = Robot::shipped_dir();
    let text = std::fs::read_to_string(dir.join("a1.toml")).unwrap();
    let config: sim::robot::RobotConfig = toml::from_str(&text).unwrap();
    let urdf = edit(std::fs::read_to_string(dir.join("a1/a1.urdf")).unwrap());
    Robot::from_parts(config, &urdf, Path::new("a1.urdf"))
}

#[test]
fn continuous_joints_work_in_one_turn() {
    let r = a1_with(|u| {
        u.replace(
            r#"<joint name="FR_hip_joint" type="revolute">"#,
            r#"<joint name="FR_hip_joint" type="continuous">"#,
        )
    })
    .unwrap();
    assert_eq!(r.lower[3], -std::f32::consts::PI);
    assert_eq!(r.upper[3], std::f32::consts::PI);
    assert_eq!(r.lower[0], -0.802_851_455_917_f64 as f32);
}

/// A shape of the thigh inside the trunk box (as a rotor housing would be) is a permanent self-contact: refused with
/// both shapes named, or dropped when the TOML says so.
#[test]
fn overlapping_shapes_are_refused_or_dropped_as_the_toml_says() {
    let nested = |u: String| {
        u.replacen(
            r#"<box size="0.2 0.0245 0.034"/>"#,
            r#"<box size="0.2 0.0245 0.034"/>
      </geometry>
    </collision>
    <collision>
      <origin rpy="0 0 0" xyz="-0.06 0.1 -0.06"/>
      <geometry>
        <sphere radius="0.03"/>"#,
            1,
        )
    };
    let e = a1_with(nested).unwrap_err().to_string();
    assert!(
        e.contains("FR_thigh") && e.contains("base") && e.contains("drop_smaller"),
        "{e}"
    );
    let dir = Robot::shipped_dir();
    let text = std::fs::read_to_string(dir.join("a1.toml")).unwrap();
    let mut config: sim::robot::RobotConfig = toml::from_str(&text).unwrap();
    config.overlapping_shapes = OverlappingShapes::DropSmaller;
    let urdf = nested(std::fs::read_to_string(dir.join("a1/a1.urdf")).unwrap());
    let r = Robot::from_parts(config, &urdf, Path::new("a1.urdf")).unwrap();
    let stock = load("a1");
    assert!((r.standing_height() - stock.standing_height()).abs() < 1e-6);
}

#[test]
fn what_a_urdf_cannot_give_is_named() {
    let e = a1_with(|u| u.replace(r#"effort="20""#, r#"effort="0""#))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("FL_hip_joint") && e.contains("effort") && e.contains("torque_limit"),
        "{e}"
    );
    let e = a1_with(|u| {
        u.replacen(
            r#"<sphere radius="0.02"/>"#,
            r#"<mesh filename="../meshes/foot.stl"/>"#,
            1,
        )
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("FR_foot") && e.contains("mesh"), "{e}");
    let e = a1_with(|u| {
        u.replace(r#"<mass value="4.713"/>"#, r#"<mass value="0"/>"#)
            .replace(r#"<mass value="0.001"/>"#, r#"<mass value="0"/>"#)
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("no mass"), "{e}");
}
