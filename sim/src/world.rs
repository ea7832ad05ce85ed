//! One robot in one rapier world: a reduced-coordinate multibody with a floating base, stepped at the physics rate
//! with explicit, torque-limited PD torques.

use crate::error::InvalidConfig;
use crate::robot::{Robot, NUM_JOINTS, NUM_LEGS};
use crate::state::RobotState;
use crate::terrain::Terrain;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Solver settings. The defaults are the cheapest with which the fidelity tests pass (see the bench).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsParams {
    /// Physics step (s): 1/400 as in the paper.
    pub dt: f32,
    pub solver_iterations: usize,
    pub pgs_iterations: usize,
    /// Contact prediction distance (m).
    pub prediction_distance: f32,
    /// Coriolis, centripetal and gyroscopic forces in the mass matrix of the free-motion solve (rapier's
    /// semi-implicit default) instead of as explicit forces (MuJoCo's Euler integrator; joint damping and
    /// armature stay implicit either way).
    pub implicit_coriolis: bool,
}

impl Default for PhysicsParams {
    fn default() -> Self {
        Self {
            dt: 1.0 / 400.0,
            solver_iterations: 1,
            pgs_iterations: 1,
            prediction_distance: 0.005,
            implicit_coriolis: false,
        }
    }
}

impl PhysicsParams {
    pub fn validate(&self) -> Result<(), InvalidConfig> {
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.02) {
            return Err(InvalidConfig(format!(
                "physics.dt must be in (0, 0.02] s, got {}",
                self.dt
            )));
        }
        if !(1..=50).contains(&self.solver_iterations) || !(1..=50).contains(&self.pgs_iterations) {
            return Err(InvalidConfig(
                "physics solver iterations must be in 1..=50".to_string(),
            ));
        }
        if !(self.prediction_distance.is_finite()
            && (0.0..=0.1).contains(&self.prediction_distance))
        {
            return Err(InvalidConfig(format!(
                "physics.prediction_distance must be in [0, 0.1] m, got {}",
                self.prediction_distance
            )));
        }
        Ok(())
    }
}

/// The per-episode physical properties (what domain randomisation draws).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyParams {
    /// Friction coefficient of every contact.
    pub friction: f32,
    /// Mass added to the base (kg), inertia scaled with it.
    pub base_mass_delta: f32,
}

impl Default for BodyParams {
    fn default() -> Self {
        Self {
            friction: 0.8,
            base_mass_delta: 0.0,
        }
    }
}

/// Why a step was refused: the world is no longer trustworthy and must be rebuilt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    NonFinite,
    JointBlowUp,
    Quarantine,
}

/// A force applied to the base for a while: a kick.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ActiveForce {
    /// World-frame force (N).
    force: Vector,
    /// Point of application in the base frame (m).
    point: Vector,
    /// Physics steps left.
    steps: u32,
}

/// A robot collider's `user_data`: this tag, its collider index in the link at bits 32.., its link index at bits
/// 8..32, and 1 + its leg if it is a foot in the low byte.
const TAG_ROBOT: u128 = 1 << 64;

fn tag_link(tag: u128) -> usize {
    ((tag >> 8) & 0xff_ffff) as usize
}

fn tag_collider(tag: u128) -> usize {
    ((tag >> 32) & 0xffff_ffff) as usize
}
/// A revolute joint's free axis in rapier's spatial layout (coordinate 3): its local AngX.
const JOINT_AXIS: usize = JointAxis::AngX as usize;

/// Velocity above which a joint is taken to have blown up (rad/s): far above any motor's reach.
const BLOW_UP_SPEED: f32 = 500.0;

pub struct World {
    robot: Arc<Robot>,
    terrain: Terrain,
    physics: PhysicsParams,
    body: BodyParams,
    pw: PhysicsWorld,
    multibody: MultibodyJointHandle,
    base: RigidBodyHandle,
    /// Each joint's multibody-joint handle, for its torque.
    joint_handle: [MultibodyJointHandle; NUM_JOINTS],
    /// Multibody link id (q) and generalised-velocity index (q̇) of each joint.
    joint_link: [usize; NUM_JOINTS],
    joint_dof: [usize; NUM_JOINTS],
    bodies: Vec<RigidBodyHandle>,
    q_des: [f32; NUM_JOINTS],
    tau: [f32; NUM_JOINTS],
    /// Legs whose hip motor was asked for more than its peak in the last step.
    hip_overloads: u32,
    qd_prev: [f32; NUM_JOINTS],
    qdd: [f32; NUM_JOINTS],
    force: Option<ActiveForce>,
    /// Whether the base still carries the force of a kick (cleared the step after the kick ends).
    base_forced: bool,
    time: f64,
}

impl World {
    /// Builds the world with the base at `base_pose` and the joints at `q`, at rest; the targets start at `q`.
    pub fn new(
        robot: Arc<Robot>,
        terrain: Terrain,
        physics: &PhysicsParams,
        body: BodyParams,
        base_pose: Pose,
        q: &[f32; NUM_JOINTS],
    ) -> Self {
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vector::new(0.0, 0.0, -9.81);
        let ip = &mut pw.integration_parameters;
        ip.dt = physics.dt;
        ip.num_solver_iterations = physics.solver_iterations;
        ip.num_internal_pgs_iterations = physics.pgs_iterations;
        ip.normalized_prediction_distance = physics.prediction_distance;
        // No CCD: at 400 Hz a 3 cm foot would have to move faster than ~12 m/s to skip through the ground in one
        // step, far beyond a fall or a kick (and a joint that fast is a fault). Rapier otherwise runs its
        // fast-body test on every link after every solve.
        ip.max_ccd_substeps = 0;
        terrain.insert(&mut pw.colliders, body.friction);

        let mut urdf = robot.template.clone();
        let base = &mut urdf.links[robot.base_link].body;
        if body.base_mass_delta != 0.0 {
            // Before insertion the URDF's inertial is held as additional mass properties: scale it whole.
            if let Some(RigidBodyAdditionalMassProps::MassProps(props)) = base
                .mass_properties()
                .additional_local_mprops
                .as_deref()
                .cloned()
            {
                let m = props.mass();
                let scale = if m > 0.0 {
                    (m + body.base_mass_delta).max(0.1 * m) / m
                } else {
                    1.0
                };
                let scaled = MassProperties::with_principal_inertia_frame(
                    props.local_com,
                    m * scale,
                    props.principal_inertia() * scale,
                    props.principal_inertia_local_frame,
                );
                base.set_additional_mass_properties(scaled, false);
            }
        }
        for (li, link) in urdf.links.iter_mut().enumerate() {
            for (ci, c) in link.colliders.iter_mut().enumerate() {
                c.collider.set_friction(body.friction);
                let leg = robot.feet.iter().position(|&f| f == (li, ci));
                c.collider.user_data = TAG_ROBOT
                    | ((ci as u128) << 32)
                    | ((li as u128) << 8)
                    | leg.map_or(0, |l| l as u128 + 1);
            }
        }
        urdf.append_transform(&base_pose);
        let handles = urdf.insert_using_multibody_joints(
            &mut pw.bodies,
            &mut pw.colliders,
            &mut pw.multibody_joints,
            rapier3d_urdf::UrdfMultibodyOptions::empty(),
        );
        let base = handles.links[robot.base_link].body;
        let bodies: Vec<_> = handles.links.iter().map(|l| l.body).collect();
        let first_joint = handles
            .joints
            .iter()
            .find_map(|j| j.joint)
            .expect("a validated robot has 12 revolute joints");
        let (mb, _) = pw
            .multibody_joints
            .get_mut(first_joint)
            .expect("the handle was just inserted");
        mb.set_implicit_coriolis(physics.implicit_coriolis);
        // Take the root pose from the base body; this also settles the free root's 6 DoFs in the dof vectors.
        mb.forward_kinematics(&pw.bodies, true);
        let mut joint_link = [0; NUM_JOINTS];
        let mut joint_dof = [0; NUM_JOINTS];
        let mut joint_handle = [first_joint; NUM_JOINTS];
        let mut disp = vec![0.0; mb.ndofs()];
        for j in 0..NUM_JOINTS {
            let child = handles.links[robot.joint_links[j]].body;
            let link = mb
                .links()
                .find(|l| l.rigid_body_handle() == child)
                .expect("every joint child is a multibody link");
            joint_link[j] = link.link_id();
            joint_dof[j] = link.assembly_id();
            // rapier names a multibody joint by its child body.
            joint_handle[j] = MultibodyJointHandle(child.0);
            disp[link.assembly_id()] = q[j];
        }
        let act = robot.actuators();
        for &dof in &joint_dof {
            mb.damping_mut()[dof] = act.damping;
            mb.armature_mut()[dof] = act.armature;
        }
        // The free root gets no artificial damping: a falling body must fall.
        for dof in 0..6 {
            mb.damping_mut()[dof] = 0.0;
        }
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&pw.bodies, false);
        mb.update_rigid_bodies(&mut pw.bodies, true);
        // Move the colliders to the posed links and find the initial contacts.
        pw.detect_collisions(&(), &());
        let multibody = first_joint;
        Self {
            robot,
            terrain,
            physics: physics.clone(),
            body,
            pw,
            multibody,
            base,
            joint_handle,
            joint_link,
            joint_dof,
            bodies,
            q_des: *q,
            tau: [0.0; NUM_JOINTS],
            hip_overloads: 0,
            qd_prev: [0.0; NUM_JOINTS],
            qdd: [0.0; NUM_JOINTS],
            force: None,
            base_forced: false,
            time: 0.0,
        }
    }

    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    pub fn dt(&self) -> f32 {
        self.physics.dt
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets the joint position targets the PD servo tracks from the next step on.
    pub fn set_targets(&mut self, q_des: &[f32; NUM_JOINTS]) {
        self.q_des = *q_des;
    }

    pub fn targets(&self) -> &[f32; NUM_JOINTS] {
        &self.q_des
    }

    fn multibody(&self) -> &Multibody {
        self.pw
            .multibody_joints
            .get(self.multibody)
            .expect("own multibody")
            .0
    }

    /// Joint positions and velocities.
    pub fn joints(&self) -> ([f32; NUM_JOINTS], [f32; NUM_JOINTS]) {
        let mb = self.multibody();
        let v = mb.generalized_velocity();
        let mut q = [0.0; NUM_JOINTS];
        let mut qd = [0.0; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            q[j] = mb
                .link(self.joint_link[j])
                .map_or(0.0, |l| l.joint().coords()[JOINT_AXIS]);
            qd[j] = v[self.joint_dof[j]];
        }
        (q, qd)
    }

    /// Torques applied in the last step (N·m), joint order.
    pub fn torques(&self) -> &[f32; NUM_JOINTS] {
        &self.tau
    }

    /// Advances one physics step.
    pub fn step(&mut self) -> Result<(), Fault> {
        let (q, qd) = self.joints();
        let act = self.robot.actuators();
        self.hip_overloads = 0;
        for leg in 0..NUM_LEGS {
            let at = |v: &[f32; NUM_JOINTS]| [v[3 * leg], v[3 * leg + 1], v[3 * leg + 2]];
            let (tau, over) = act.leg_torques(leg, at(&self.q_des), at(&q), at(&qd));
            self.tau[3 * leg..3 * leg + 3].copy_from_slice(&tau);
            self.hip_overloads += u32::from(over);
        }
        if self.tau.iter().any(|t| !t.is_finite()) {
            // A non-finite target must never reach the physics.
            self.tau = [0.0; NUM_JOINTS];
            return Err(Fault::NonFinite);
        }
        // The torque is the joint's generalised force (on its free axis, AngX), applied exactly to that DoF. It
        // touches no rigid body, so rapier has no user change to process and its kinematics stay current.
        for j in 0..NUM_JOINTS {
            self.pw
                .multibody_joints
                .set_joint_force(self.joint_handle[j], JOINT_AXIS, self.tau[j]);
        }

        if let Some(f) = &mut self.force {
            let rb = &mut self.pw.bodies[self.base];
            rb.reset_forces(false);
            rb.reset_torques(false);
            let point = rb.position() * f.point;
            rb.add_force_at_point(f.force, point, false);
            self.base_forced = true;
            f.steps -= 1;
            if f.steps == 0 {
                self.force = None;
            }
        } else if self.base_forced {
            let rb = &mut self.pw.bodies[self.base];
            rb.reset_forces(false);
            rb.reset_torques(false);
            self.base_forced = false;
        }
        self.pw.step();
        self.time += self.physics.dt as f64;
        if !self.pw.quarantine().is_empty() {
            return Err(Fault::Quarantine);
        }
        let (q, qd) = self.joints();
        let inv_dt = 1.0 / self.physics.dt;
        for j in 0..NUM_JOINTS {
            if !(q[j].is_finite() && qd[j].is_finite()) {
                return Err(Fault::NonFinite);
            }
            if qd[j].abs() > BLOW_UP_SPEED {
                return Err(Fault::JointBlowUp);
            }
            self.qdd[j] = (qd[j] - self.qd_prev[j]) * inv_dt;
            self.qd_prev[j] = qd[j];
        }
        let rb = &self.pw.bodies[self.base];
        let finite =
            rb.translation().is_finite() && rb.linvel().is_finite() && rb.angvel().is_finite();
        if !finite {
            return Err(Fault::NonFinite);
        }
        Ok(())
    }

    /// The full state, contacts included (costs a pass over the contact pairs: call at the control rate).
    pub fn state(&self) -> RobotState {
        let rb = &self.pw.bodies[self.base];
        let p = rb.translation();
        let r = *rb.rotation();
        let inv = r.inverse();
        let lin = inv * rb.linvel();
        let ang = inv * rb.angvel();
        let g = inv * Vector::new(0.0, 0.0, -1.0);
        let (q, qd) = self.joints();
        let mut foot_contact = [false; NUM_LEGS];
        let (mut terrain_contacts, mut self_contacts) = (0, 0);
        for pair in self.pw.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (Some(c1), Some(c2)) = (
                self.pw.colliders.get(pair.collider1),
                self.pw.colliders.get(pair.collider2),
            ) else {
                continue;
            };
            let (a, b) = (c1.user_data, c2.user_data);
            match (a & TAG_ROBOT != 0, b & TAG_ROBOT != 0) {
                (true, true) => {
                    if !self.robot.joined(tag_link(a), tag_link(b)) {
                        self_contacts += 1;
                    }
                }
                (true, false) | (false, true) => {
                    terrain_contacts += 1;
                    let robot_tag = if a & TAG_ROBOT != 0 { a } else { b };
                    let leg = (robot_tag & 0xff) as usize;
                    if leg > 0 {
                        foot_contact[leg - 1] = true;
                    }
                }
                (false, false) => {}
            }
        }
        RobotState {
            time: self.time,
            base_pos: [p.x, p.y, p.z],
            base_quat: [r.w, r.x, r.y, r.z],
            lin_vel: lin.into(),
            ang_vel: ang.into(),
            projected_gravity: g.into(),
            q,
            qd,
            qdd: self.qdd,
            tau: self.tau,
            hip_overloads: self.hip_overloads,
            height: p.z - self.terrain.height_at(p.x, p.y),
            foot_contact,
            terrain_contacts,
            self_contacts,
        }
    }

    /// Total mass of the robot as simulated (kg), randomisation included.
    pub fn total_mass(&self) -> f32 {
        self.bodies.iter().map(|&h| self.pw.bodies[h].mass()).sum()
    }

    /// Base pose in the world.
    pub fn base_pose(&self) -> Pose {
        *self.pw.bodies[self.base].position()
    }

    /// Pushes the whole robot: adds `dv` (m/s, world frame) to the base's linear velocity.
    pub fn push(&mut self, dv: [f32; 3]) {
        let h = self.multibody;
        if let Some((mb, _)) = self.pw.multibody_joints.get_mut(h) {
            let mut v = mb.generalized_velocity_mut();
            for (i, d) in dv.iter().enumerate() {
                v[i] += d;
            }
            mb.update_rigid_bodies(&mut self.pw.bodies, false);
        }
    }

    /// Applies `force` (N, world frame) at `point` (m, base frame) for `duration` (s, at least one step).
    pub fn kick(&mut self, force: [f32; 3], point: [f32; 3], duration: f32) {
        let steps = (duration / self.physics.dt).round().max(1.0) as u32;
        self.force = Some(ActiveForce {
            force: force.into(),
            point: point.into(),
            steps,
        });
    }

    /// Puts the robot at rest at a new base pose with joint positions `q`, keeping the terrain, body parameters
    /// and clock: what `flip` and `drop` do.
    pub fn place(&mut self, base_pose: Pose, q: &[f32; NUM_JOINTS]) {
        let time = self.time;
        *self = World::new(
            self.robot.clone(),
            self.terrain.clone(),
            &self.physics,
            self.body,
            base_pose,
            q,
        );
        self.time = time;
    }

    /// True if two links of the robot overlap (e.g. random joint angles folded one leg into another).
    pub fn self_penetrating(&self) -> bool {
        self.overlapping_shapes().next().is_some()
    }

    /// True if a shape of the robot starts inside the terrain (random joint angles can put a foot below the floor
    /// of a drop).
    pub fn terrain_penetrating(&self) -> bool {
        self.pw.narrow_phase.contact_pairs().any(|p| {
            let tag = |h| self.pw.colliders.get(h).map_or(0, |c| c.user_data);
            let robot = (tag(p.collider1) & TAG_ROBOT != 0) as u8
                + (tag(p.collider2) & TAG_ROBOT != 0) as u8;
            robot == 1
                && p.manifolds()
                    .iter()
                    .any(|m| m.points.iter().any(|pt| pt.dist < 0.0))
        })
    }

    /// Pairs of robot shapes in contact that belong to links not joined to each other, as (link, collider index,
    /// volume) each. Right after a build the contact pass does not know the joints, so joined links are skipped here.
    pub(crate) fn overlapping_shapes(
        &self,
    ) -> impl Iterator<Item = ((usize, usize, f32), (usize, usize, f32))> + '_ {
        self.pw.narrow_phase.contact_pairs().filter_map(|p| {
            let c1 = self.pw.colliders.get(p.collider1)?;
            let c2 = self.pw.colliders.get(p.collider2)?;
            let (a, b) = (c1.user_data, c2.user_data);
            let robot = a & TAG_ROBOT != 0 && b & TAG_ROBOT != 0;
            if !robot || !p.has_any_active_contact() || self.robot.joined(tag_link(a), tag_link(b))
            {
                return None;
            }
            let volume = |c: &Collider| c.shape().compute_local_aabb().volume();
            Some((
                (tag_link(a), tag_collider(a), volume(c1)),
                (tag_link(b), tag_collider(b), volume(c2)),
            ))
        })
    }

    /// Every collider of the robot with its world pose, for drawing.
    pub fn robot_colliders(&self) -> impl Iterator<Item = (&Collider, bool)> {
        self.pw
            .colliders
            .iter()
            .filter(|(_, c)| c.user_data & TAG_ROBOT != 0)
            .map(|(_, c)| (c, c.user_data & 0xff != 0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Linear momentum, angular momentum about the centre of mass, and the sums of their magnitudes over the links
    /// (the scale against which the totals must vanish).
    fn momentum(w: &World) -> (Vector, Vector, f32, f32) {
        let rbs: Vec<_> = w.bodies.iter().map(|&h| &w.pw.bodies[h]).collect();
        let mass: f32 = rbs.iter().map(|rb| rb.mass()).sum();
        let com = rbs
            .iter()
            .map(|rb| rb.center_of_mass() * rb.mass())
            .sum::<Vector>()
            / mass;
        let (mut p, mut l, mut p_scale, mut l_scale) = (Vector::ZERO, Vector::ZERO, 0.0, 0.0);
        for rb in rbs {
            let mp = &rb.mass_properties().local_mprops;
            let frame = *rb.rotation() * mp.principal_inertia_local_frame;
            let spin = frame * (mp.principal_inertia() * (frame.inverse() * rb.angvel()));
            let pi = rb.linvel() * rb.mass();
            let li = (rb.center_of_mass() - com).cross(pi) + spin;
            p += pi;
            l += li;
            p_scale += pi.length();
            l_scale += li.length();
        }
        (p, l, p_scale, l_scale)
    }

    /// `robot` standing 50 m up in zero gravity: nothing but its own forces acts on it.
    fn floating(robot: Robot) -> World {
        let robot = Arc::new(robot);
        let q = *robot.standing();
        let mut w = World::new(
            robot,
            Terrain::Flat,
            &PhysicsParams::default(),
            BodyParams::default(),
            Pose::from_translation(Vector::new(0.0, 0.0, 50.0)),
            &q,
        );
        w.pw.gravity = Vector::ZERO;
        w
    }

    #[test]
    fn joint_torques_are_internal_forces() {
        let mut r = Robot::aidin8().unwrap();
        // Rotor inertia (armature) carries momentum that no link body shows; leave it out of this balance.
        r.actuators.armature = 0.0;
        let mut w = floating(r);
        let q = *w.robot.standing();
        let mut t = q;
        for (j, v) in t.iter_mut().enumerate() {
            *v += if j % 2 == 0 { 0.3 } else { -0.25 };
        }
        w.set_targets(&t);
        let (mut worst_p, mut worst_l) = (0.0f32, 0.0f32);
        for _ in 0..100 {
            w.step().unwrap();
            let (p, l, ps, ls) = momentum(&w);
            worst_p = worst_p.max(p.length() / ps.max(1e-3));
            worst_l = worst_l.max(l.length() / ls.max(1e-3));
        }
        let moved = w
            .joints()
            .0
            .iter()
            .zip(&q)
            .all(|(a, b)| (a - b).abs() > 0.1);
        assert!(moved, "every joint moved toward its target");
        // Rapier's semi-implicit Coriolis terms are not exactly momentum-conserving; a misplaced reaction torque
        // would make the totals as large as the parts.
        assert!(
            worst_p < 0.05 && worst_l < 0.05,
            "relative momentum {worst_p}, angular {worst_l}"
        );
    }

    /// A kick pushes for its duration and then stops: the impulse it leaves is force × duration, and nothing more
    /// is added once it is over (the base's force is cleared the step after).
    #[test]
    fn a_kick_gives_its_impulse_and_ends() {
        let mut w = floating(Robot::aidin8().unwrap());
        w.kick([100.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.1);
        // 40 steps of kick, and one more: the link bodies' velocities are written from the multibody's at the start
        // of the next step.
        for _ in 0..41 {
            w.step().unwrap();
        }
        let after_kick = momentum(&w).0;
        for _ in 0..40 {
            w.step().unwrap();
        }
        let later = momentum(&w).0;
        assert!(
            (after_kick.x - 10.0).abs() < 0.1
                && after_kick.y.abs() < 0.1
                && after_kick.z.abs() < 0.1,
            "impulse {after_kick:?}, want (10, 0, 0) N·s"
        );
        assert!(
            (later - after_kick).length() < 1e-2,
            "the kick went on: {after_kick:?} then {later:?}"
        );
    }
}
