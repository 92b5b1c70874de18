//! The rapier3d multibody of the 6-PSS: the ground truth every controller and metric is measured on.
//!
//! Arrangement (chosen by measurement, see ARCHITECTURE.md): six short multibodies, one per leg, each a
//! fixed ground body -> prismatic joint along the rail (stroke as limits) -> slider -> spherical joint
//! -> leg; the platform is a free rigid body, and six spherical impulse joints close the loops at the
//! platform joints. Hanging the platform on one leg's multibody instead breaks the symmetry of the
//! solve and runs about five times slower (issue 3's probe). Slider forces act on the slider bodies
//! along their rails. Rapier's default multibody angular damping (0.1) is zeroed. The legs keep their
//! axial inertia, so their free spin about their own axis is a real (decoupled) degree of freedom.

use nalgebra::{Matrix3, Vector3, Vector6};
use rapier3d_f64::prelude::*;
use sim_model::Platform;
use sim_model::kinematics::{
    Configuration, LegConfiguration, euler_from_rotation, inverse_kinematics, jacobian,
};

use crate::plant::{Plant, PlantError, PlantKind, PlantState, check_forces};

/// Solver settings of the rapier plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RapierSettings {
    /// Step length = servo period (s).
    pub dt_s: f64,
    /// Substeps per step (rapier's `num_solver_iterations`). Rapier integrates to first order: the
    /// open-loop deviation from the model halves with each doubling.
    pub substeps: usize,
    /// Constraint-solver sweeps per substep (`num_internal_pgs_iterations`). The loop-closing impulse
    /// joints get no warm start, so they need several sweeps to close to well below a micrometre.
    pub pgs_iterations: usize,
    /// Velocity-only sweeps per substep after the position update (`num_internal_stabilization_iterations`).
    pub stabilization_iterations: usize,
    /// Solver sweeps for the very first step. The loop-closing joints start with no impulse and get no
    /// warm start, so with the usual sweeps the first step leaves the joints under-loaded: at home with
    /// the static forces the bodies jerk at about 0.19 m/s^2, which seeds the unstable modes. 128 sweeps
    /// solve that first step to about 2e-9 m/s^2 (measured; see `sim validate`).
    pub first_step_pgs_iterations: usize,
}

impl Default for RapierSettings {
    /// Measured on this machine (sim validate; ARCHITECTURE.md has the table).
    fn default() -> Self {
        RapierSettings {
            dt_s: 4e-4,
            substeps: 2,
            pgs_iterations: 8,
            stabilization_iterations: 1,
            first_step_pgs_iterations: 128,
        }
    }
}

fn gv(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn nv(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn gm(m: &Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        gv(&m.column(0).into_owned()),
        gv(&m.column(1).into_owned()),
        gv(&m.column(2).into_owned()),
    )
}

fn rot_to_nalgebra(q: &Rotation) -> Matrix3<f64> {
    let m = Matrix::from_quat(*q);
    Matrix3::from_columns(&[nv(m.x_axis), nv(m.y_axis), nv(m.z_axis)])
}

/// One leg's bodies and what is needed to read it back.
struct LegBodies {
    slider: RigidBodyHandle,
    leg: RigidBodyHandle,
    rail_dir: Vector3<f64>,
    /// Ground body position: the slider's starting ball-joint centre (m, base).
    rail_start: Vector3<f64>,
    q_start_m: f64,
    /// Upper joint in the leg body's frame, and platform joint in the platform frame.
    upper_in_leg: Vector3<f64>,
    joint_in_platform: Vector3<f64>,
}

/// The motion the multibody starts with: the platform origin's velocity (m/s) and the platform's
/// angular velocity (rad/s), both in the base frame, and the slider speeds along the rails (m/s).
struct StartMotion {
    v_origin: Vector3<f64>,
    omega: Vector3<f64>,
    q_dot: Vector6<f64>,
}

/// The rapier sets the multibody is built into: the bodies and both kinds of joint.
struct Sets {
    bodies: RigidBodySet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
}

impl Sets {
    /// Inserts the platform with its payload: a free body whose frame is the platform frame, at
    /// `pose` and moving with the platform's starting twist.
    fn insert_platform(
        &mut self,
        p: &Platform,
        cfg: &Configuration,
        pose: &Vector6<f64>,
        start: &StartMotion,
    ) -> RigidBodyHandle {
        let r = cfg.rotation;
        let top = &p.top();
        let com_world_offset = r * top.com_in_body_m;
        let (v_origin, omega) = (start.v_origin, start.omega);
        self.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(Pose::from_parts(
                    gv(&pose.fixed_rows::<3>(0).into_owned()),
                    Rotation::from_mat3(&gm(&r)),
                ))
                .additional_mass_properties(MassProperties::with_inertia_matrix(
                    gv(&top.com_in_body_m),
                    top.mass_kg,
                    gm(&top.inertia_about_com_kg_m2),
                ))
                // linvel is the centre of mass's velocity.
                .linvel(gv(&(v_origin + omega.cross(&com_world_offset))))
                .angvel(gv(&omega))
                .can_sleep(false)
                .allow_fast_rotation(true),
        )
    }

    /// Inserts leg `i` at its configuration `lc`: a fixed ground body at the slider's ball-joint
    /// centre, the slider on a prismatic joint along the rail (the stroke as limits), the leg on a
    /// spherical joint, and the spherical impulse joint that closes the loop at `platform`; then
    /// sets the leg's starting joint velocities.
    fn insert_leg(
        &mut self,
        p: &Platform,
        i: usize,
        lc: &LegConfiguration,
        platform: RigidBodyHandle,
        start: &StartMotion,
    ) -> Result<LegBodies, PlantError> {
        let leg = &p.leg();
        let joint = &p.joints()[i];
        let e = joint.rail_dir_in_base;
        let ground = self
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(gv(&lc.lower_joint_m)));
        let slider = self.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(gv(&lc.lower_joint_m))
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    joint.slider_mass_kg,
                    gv(&p.slider_inertia_kg_m2()),
                ))
                .can_sleep(false),
        );
        // Leg body: origin at the lower joint, axes of the base; its inertia tensor is the tube's,
        // turned so its axis lies along n_i.
        let n = lc.n;
        let inertia = Matrix3::identity() * leg.inertia_transverse_kg_m2
            + n * n.transpose() * (leg.inertia_axial_kg_m2 - leg.inertia_transverse_kg_m2);
        let leg_body = self.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(gv(&lc.lower_joint_m))
                .additional_mass_properties(MassProperties::with_inertia_matrix(
                    gv(&(n * leg.com_from_lower_joint_m)),
                    leg.mass_kg,
                    gm(&inertia),
                ))
                .can_sleep(false),
        );
        let stroke = joint.stroke_m;
        let prismatic =
            PrismaticJointBuilder::new(gv(&e)).limits([stroke[0] - lc.q_m, stroke[1] - lc.q_m]);
        let h = self
            .multibody_joints
            .insert(ground, slider, prismatic, true);
        let ball = SphericalJointBuilder::new();
        let h2 = self.multibody_joints.insert(slider, leg_body, ball, true);
        let (Some(_), Some(h2)) = (h, h2) else {
            return Err(PlantError::Build(format!(
                "leg {}: rapier refused the joint chain",
                i + 1
            )));
        };
        let upper_in_leg = n * joint.leg_length_m;
        self.impulse_joints.insert(
            leg_body,
            platform,
            SphericalJointBuilder::new()
                .local_anchor1(gv(&upper_in_leg))
                .local_anchor2(gv(&joint.joint_in_platform_m)),
            true,
        );
        // Initial joint velocities: the slider along its rail, the leg turning with omega_L = n x n_dot.
        let l_dot = start.v_origin + start.omega.cross(&lc.joint_offset_m) - e * start.q_dot[i];
        let omega_leg = n.cross(&(l_dot / joint.leg_length_m));
        self.set_leg_velocities(h2, slider, leg_body, start.q_dot[i], &omega_leg);
        Ok(LegBodies {
            slider,
            leg: leg_body,
            rail_dir: e,
            rail_start: lc.lower_joint_m,
            q_start_m: lc.q_m,
            upper_in_leg,
            joint_in_platform: joint.joint_in_platform_m,
        })
    }

    /// Sets the starting velocities of the leg multibody that holds joint `h2`, with its default
    /// damping zeroed: the slider at `q_dot_m_per_s` along its rail, the leg body turning at
    /// `omega_leg` (rad/s, base frame); then moves the rigid bodies to match.
    fn set_leg_velocities(
        &mut self,
        h2: MultibodyJointHandle,
        slider: RigidBodyHandle,
        leg_body: RigidBodyHandle,
        q_dot_m_per_s: f64,
        omega_leg: &Vector3<f64>,
    ) {
        if let Some((mb, _)) = self.multibody_joints.get_mut(h2) {
            mb.forward_kinematics(&self.bodies, true);
            mb.damping_mut().fill(0.0);
            let slider_link = mb
                .links()
                .find(|l| l.rigid_body_handle() == slider)
                .map(|l| l.assembly_id());
            let leg_link = mb
                .links()
                .find(|l| l.rigid_body_handle() == leg_body)
                .map(|l| l.assembly_id());
            let mut vel = mb.generalized_velocity_mut();
            if let (Some(s), Some(l)) = (slider_link, leg_link) {
                vel[s] = q_dot_m_per_s;
                vel[l] = omega_leg.x;
                vel[l + 1] = omega_leg.y;
                vel[l + 2] = omega_leg.z;
            }
            mb.update_rigid_bodies(&mut self.bodies, true);
        }
    }
}

/// The rapier plant. Build with [`RapierPlant::new`] at an initial pose and twist.
pub struct RapierPlant {
    settings: RapierSettings,
    gravity: Vector,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    platform: RigidBodyHandle,
    platform_com: Vector3<f64>,
    legs: Vec<LegBodies>,
    forces_n: Vector6<f64>,
    time_s: f64,
    /// Twists of the last two steps, for the acceleration estimate.
    prev_twist: [Vector6<f64>; 2],
}

impl RapierPlant {
    /// Builds the multibody at `pose` moving with `twist` ([v; omega] of the platform origin).
    pub fn new(
        p: &Platform,
        settings: RapierSettings,
        pose: &Vector6<f64>,
        twist: &Vector6<f64>,
    ) -> Result<Self, PlantError> {
        let at_start = |reason| PlantError::Kinematics {
            time_s: 0.0,
            reason,
        };
        let cfg = inverse_kinematics(p, pose).map_err(at_start)?;
        let q_dot = jacobian(&cfg) * twist;
        let mut sets = Sets {
            bodies: RigidBodySet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
        };
        let start = StartMotion {
            v_origin: twist.fixed_rows::<3>(0).into_owned(),
            omega: twist.fixed_rows::<3>(3).into_owned(),
            q_dot,
        };
        let platform = sets.insert_platform(p, &cfg, pose, &start);
        let mut legs = Vec::with_capacity(6);
        for (i, lc) in cfg.legs.iter().enumerate() {
            legs.push(sets.insert_leg(p, i, lc, platform, &start)?);
        }

        let params = IntegrationParameters {
            dt: settings.dt_s,
            num_solver_iterations: settings.substeps,
            num_internal_pgs_iterations: settings.pgs_iterations,
            num_internal_stabilization_iterations: settings.stabilization_iterations,
            ..IntegrationParameters::default()
        };
        let Sets {
            bodies,
            impulse_joints,
            multibody_joints,
        } = sets;
        let mut plant = RapierPlant {
            settings,
            gravity: gv(&p.gravity_m_per_s2()),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::new(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders: ColliderSet::new(),
            impulse_joints,
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            platform,
            platform_com: p.top().com_in_body_m,
            legs,
            forces_n: Vector6::zeros(),
            time_s: 0.0,
            prev_twist: [*twist; 2],
        };
        let t0 = plant.twist();
        plant.prev_twist = [t0; 2];
        Ok(plant)
    }

    /// Twist [v; omega] of the platform origin from the body's centre-of-mass velocity.
    fn twist(&self) -> Vector6<f64> {
        let b = &self.bodies[self.platform];
        let r = rot_to_nalgebra(b.rotation());
        let w = nv(b.angvel());
        let v = nv(b.linvel()) - w.cross(&(r * self.platform_com));
        Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    fn pose(&self) -> Vector6<f64> {
        let b = &self.bodies[self.platform];
        let e = euler_from_rotation(&rot_to_nalgebra(b.rotation()));
        let t = b.translation();
        Vector6::new(t.x, t.y, t.z, e.x, e.y, e.z)
    }

    /// The solver settings in use.
    pub fn settings(&self) -> RapierSettings {
        self.settings
    }
}

impl Plant for RapierPlant {
    fn dt_s(&self) -> f64 {
        self.settings.dt_s
    }

    fn set_forces(&mut self, forces_n: &Vector6<f64>) -> Result<(), PlantError> {
        check_forces(forces_n, self.time_s)?;
        self.forces_n = *forces_n;
        Ok(())
    }

    fn step(&mut self) -> Result<(), PlantError> {
        for (i, leg) in self.legs.iter().enumerate() {
            let body = &mut self.bodies[leg.slider];
            body.reset_forces(false);
            body.add_force(gv(&(leg.rail_dir * self.forces_n[i])), true);
        }
        let first = self.time_s == 0.0;
        if first {
            self.params.num_internal_pgs_iterations = self.settings.first_step_pgs_iterations;
        }
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
        if first {
            self.params.num_internal_pgs_iterations = self.settings.pgs_iterations;
        }
        self.time_s += self.settings.dt_s;
        let twist = self.twist();
        if !twist.iter().all(|v| v.is_finite()) || !self.pose().iter().all(|v| v.is_finite()) {
            return Err(PlantError::Diverged {
                time_s: self.time_s,
            });
        }
        // [before the last step, after it].
        self.prev_twist = [self.prev_twist[1], twist];
        Ok(())
    }

    fn state(&self) -> PlantState {
        let mut q = Vector6::zeros();
        let mut q_dot = Vector6::zeros();
        for (i, leg) in self.legs.iter().enumerate() {
            let b = &self.bodies[leg.slider];
            q[i] = leg.q_start_m + (nv(b.translation()) - leg.rail_start).dot(&leg.rail_dir);
            q_dot[i] = nv(b.linvel()).dot(&leg.rail_dir);
        }
        let dt = self.settings.dt_s;
        // Backward difference of the twist over the last step: the mean acceleration of that step.
        let accel = (self.prev_twist[1] - self.prev_twist[0]) / dt;
        PlantState {
            time_s: self.time_s,
            q_m: q,
            q_dot_m_per_s: q_dot,
            pose: self.pose(),
            // The twist after the last step, kept by `step` (and by `new` before the first).
            twist: self.prev_twist[1],
            accel,
        }
    }

    fn closure_gap_m(&self) -> f64 {
        let pb = &self.bodies[self.platform];
        let pr = rot_to_nalgebra(pb.rotation());
        let pt = nv(pb.translation());
        self.legs
            .iter()
            .map(|leg| {
                let lb = &self.bodies[leg.leg];
                let upper =
                    nv(lb.translation()) + rot_to_nalgebra(lb.rotation()) * leg.upper_in_leg;
                let joint = pt + pr * leg.joint_in_platform;
                (upper - joint).norm()
            })
            .fold(0.0, f64::max)
    }

    fn kind(&self) -> PlantKind {
        PlantKind::Rapier
    }
}
