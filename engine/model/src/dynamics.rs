//! Inverse dynamics of the 6-PSS by the principle of virtual work. Paper eqs. (18)-(25).
//!
//! Every moving body counts: the platform with its payload, the six legs (mass, centre of mass along
//! the leg, transverse inertia; the axial spin of an S-S leg is free and decoupled) and the six sliders.
//! Two routes to the same forces:
//! - [`inverse_dynamics`]: the fast one. Each body's inertia-and-gravity wrench is mapped to generalised
//!   forces with its own velocity Jacobian (eq. 21), then tau = J^-T Q plus the terms acting on the
//!   sliders directly. No matrix is assembled but J.
//! - [`task_space_terms`]: the closed form M_X X_ddot + V_X X_dot + G_X = J^T tau (eqs. 22-25), with
//!   M_X, V_X X_dot and G_X assembled body by body. Used by the reduced plant and to check the fast route.

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};

use crate::description::Platform;
use crate::error::KinematicsError;
use crate::kinematics::{self, Configuration, forward_kinematics, inverse_kinematics, jacobian};

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

fn lin(x: &Vector6<f64>) -> Vector3<f64> {
    x.fixed_rows::<3>(0).into_owned()
}

fn ang(x: &Vector6<f64>) -> Vector3<f64> {
    x.fixed_rows::<3>(3).into_owned()
}

fn stack(a: Vector3<f64>, b: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Everything one evaluation needs about a leg's motion, base frame.
struct LegMotion {
    q_dot: f64,
    q_ddot: f64,
    /// Second derivative of the unit leg vector.
    n_ddot: Vector3<f64>,
}

/// Leg motion from the platform twist and its derivative (second derivative of |u - b| = L).
fn leg_motion(
    p: &Platform,
    cfg: &Configuration,
    i: usize,
    twist: &Vector6<f64>,
    accel: &Vector6<f64>,
    q_dot: f64,
) -> LegMotion {
    let leg = &cfg.legs[i];
    let e = p.joints[i].rail_dir_in_base;
    let l = p.joints[i].leg_length_m;
    let (v, w) = (lin(twist), ang(twist));
    let (a, wd) = (lin(accel), ang(accel));
    let r = leg.joint_offset_m;
    let l_dot = v + w.cross(&r) - e * q_dot;
    let u_ddot = a + wd.cross(&r) + w.cross(&w.cross(&r));
    // l . l_ddot + |l_dot|^2 = 0 with l_ddot = u_ddot - q_ddot e.
    let q_ddot = (leg.n.dot(&u_ddot) + l_dot.norm_squared() / l) / leg.n_dot_e;
    LegMotion {
        q_dot,
        q_ddot,
        n_ddot: (u_ddot - e * q_ddot) / l,
    }
}

/// The six slider forces (N, along each rail) that move the platform along X, X_dot, X_ddot.
///
/// `pose` is [x, y, z, alpha, beta, gamma]; `twist` is [v; omega] and `accel` its time derivative
/// [a; omega_dot], base frame. Fixed-size types only: no heap allocation.
pub fn inverse_dynamics(
    p: &Platform,
    pose: &Vector6<f64>,
    twist: &Vector6<f64>,
    accel: &Vector6<f64>,
) -> Result<Vector6<f64>, KinematicsError> {
    let cfg = inverse_kinematics(p, pose)?;
    inverse_dynamics_at(p, &cfg, twist, accel)
}

/// [`inverse_dynamics`] at a configuration already computed.
pub fn inverse_dynamics_at(
    p: &Platform,
    cfg: &Configuration,
    twist: &Vector6<f64>,
    accel: &Vector6<f64>,
) -> Result<Vector6<f64>, KinematicsError> {
    let g = p.gravity_m_per_s2;
    let jac = jacobian(cfg);
    let q_dot = jac * twist;
    let (w, wd) = (ang(twist), ang(accel));

    // Platform with payload: Newton-Euler wrench about the platform origin, eq. (18).
    let top = &p.top;
    let rho = cfg.rotation * top.com_in_body_m;
    let inertia = cfg.rotation * top.inertia_about_com_kg_m2 * cfg.rotation.transpose();
    let a_com = lin(accel) + wd.cross(&rho) + w.cross(&w.cross(&rho));
    let force = (a_com - g) * top.mass_kg;
    let torque = inertia * wd + w.cross(&(inertia * w)) + rho.cross(&force);
    let mut q_gen = stack(force, torque);

    // Forces acting on the sliders directly (their own inertia, and the legs' share).
    let mut direct = Vector6::zeros();
    let (ml, lt) = (p.leg.mass_kg, p.leg.inertia_transverse_kg_m2);
    for (i, leg) in cfg.legs.iter().enumerate() {
        let chain = &p.joints[i];
        let (e, l) = (chain.rail_dir_in_base, chain.leg_length_m);
        let k = p.leg.com_from_lower_joint_m / l;
        let m = leg_motion(p, cfg, i, twist, accel, q_dot[i]);
        // Slider: translation along its rail, eq. (20).
        direct[i] +=
            chain.slider_mass_kg * (m.q_ddot - g.dot(&e)) + p.slider_viscous_n_s_per_m * m.q_dot;
        // Leg, eq. (19): centre-of-mass force and the moment of the transverse inertia (omega_L = n x n_dot
        // is perpendicular to the leg, so the gyroscopic term vanishes and omega_L_dot = n x n_ddot).
        let a_leg = e * m.q_ddot + m.n_ddot * p.leg.com_from_lower_joint_m;
        let f_leg = (a_leg - g) * ml;
        let moment = leg.n.cross(&m.n_ddot) * lt;
        // Map with the leg Jacobians: v_c = (1-k) e q_dot + k u_dot,  omega_L = n x (u_dot - e q_dot) / L.
        let w_arm = moment.cross(&leg.n) / l;
        let at_upper = f_leg * k + w_arm;
        q_gen += stack(at_upper, leg.joint_offset_m.cross(&at_upper));
        direct[i] += (1.0 - k) * e.dot(&f_leg) - e.dot(&w_arm);
    }
    let Some(tau) = jac.transpose().lu().solve(&q_gen) else {
        let (leg, c) = cfg
            .legs
            .iter()
            .enumerate()
            .map(|(i, l)| (i + 1, l.n_dot_e.abs()))
            .fold(
                (0, f64::INFINITY),
                |acc, x| if x.1 < acc.1 { x } else { acc },
            );
        return Err(KinematicsError::Singular {
            leg,
            min_leg_rail_cos: c,
        });
    };
    Ok(tau + direct)
}

/// Joint-space inverse dynamics: the force each slider needs for slider positions, speeds and
/// accelerations q, q_dot, q_ddot. The pose comes from forward kinematics started at `start_pose`.
pub fn inverse_dynamics_joint(
    p: &Platform,
    q_m: &Vector6<f64>,
    q_dot: &Vector6<f64>,
    q_ddot: &Vector6<f64>,
    start_pose: &Vector6<f64>,
) -> Result<Vector6<f64>, KinematicsError> {
    let pose = forward_kinematics(p, q_m, start_pose)?;
    let cfg = inverse_kinematics(p, &pose)?;
    let lu = jacobian(&cfg).lu();
    let singular = || KinematicsError::Singular {
        leg: 0,
        min_leg_rail_cos: 0.0,
    };
    let twist = lu.solve(q_dot).ok_or_else(singular)?;
    let bias = kinematics::bias_acceleration(p, &cfg, &twist);
    let accel = lu.solve(&(q_ddot - bias)).ok_or_else(singular)?;
    inverse_dynamics_at(p, &cfg, &twist, &accel)
}

/// The closed form of eqs. (22)-(25), at one pose and twist.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskSpaceTerms {
    /// The mechanism at the pose, from inverse kinematics.
    pub configuration: Configuration,
    /// J, q_dot = J X_dot.
    pub jacobian: Matrix6<f64>,
    /// M_X(X), symmetric positive definite (kg, kg m, kg m^2 blocks).
    pub mass_matrix_x: Matrix6<f64>,
    /// V_X(X, X_dot) X_dot, the velocity-product (Coriolis, centripetal, gyroscopic) forces.
    pub velocity_terms_x: Vector6<f64>,
    /// G_X(X), the gravity forces.
    pub gravity_x: Vector6<f64>,
}

impl TaskSpaceTerms {
    /// J^T tau - V_X X_dot - G_X, the right-hand side for X_ddot.
    pub fn residual_force(&self, tau: &Vector6<f64>) -> Vector6<f64> {
        self.jacobian.transpose() * tau - self.velocity_terms_x - self.gravity_x
    }
}

/// M_X, V_X X_dot and G_X summed body by body. Each body enters through the 3x6 Jacobians of its
/// centre-of-mass velocity and of its angular velocity, with the bias accelerations (the parts with
/// X_ddot = 0) mapped the same way.
struct Assembly {
    mass: Matrix6<f64>,
    velocity: Vector6<f64>,
    gravity: Vector6<f64>,
}

type Jac3x6 = SMatrix<f64, 3, 6>;

impl Assembly {
    /// A point mass moving with v = jv X_dot, bias acceleration `bias`, weight m g.
    fn add_linear(&mut self, jv: &Jac3x6, mass: f64, bias: &Vector3<f64>, g: &Vector3<f64>) {
        let jt = jv.transpose();
        self.mass += jt * jv * mass;
        self.velocity += jt * (bias * mass);
        self.gravity -= jt * (g * mass);
    }
    /// A rotational inertia turning with omega = jw X_dot, bias angular acceleration `bias`, and the
    /// gyroscopic moment omega x I omega.
    fn add_angular(
        &mut self,
        jw: &Jac3x6,
        inertia: &Matrix3<f64>,
        bias: &Vector3<f64>,
        gyro: &Vector3<f64>,
    ) {
        let jt = jw.transpose();
        self.mass += jt * (inertia * jw);
        self.velocity += jt * (inertia * bias + gyro);
    }
}

/// [I, -[r]x]: the velocity of a point at offset r from the platform origin.
fn point_map(r: &Vector3<f64>) -> Jac3x6 {
    let mut u = Jac3x6::zeros();
    u.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&Matrix3::identity());
    u.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(r)));
    u
}

/// M_X, V_X X_dot and G_X at a pose and twist, assembled body by body (eqs. 22-25).
pub fn task_space_terms(
    p: &Platform,
    pose: &Vector6<f64>,
    twist: &Vector6<f64>,
) -> Result<TaskSpaceTerms, KinematicsError> {
    let cfg = inverse_kinematics(p, pose)?;
    let g = p.gravity_m_per_s2;
    let jac = jacobian(&cfg);
    let jdot_xdot = kinematics::bias_acceleration(p, &cfg, twist);
    let w = ang(twist);
    let mut asm = Assembly {
        mass: Matrix6::zeros(),
        velocity: Vector6::zeros(),
        gravity: Vector6::zeros(),
    };

    // Platform with payload: v_c = [I, -[rho]x] X_dot, omega = [0, I] X_dot.
    let top = &p.top;
    let rho = cfg.rotation * top.com_in_body_m;
    let inertia = cfg.rotation * top.inertia_about_com_kg_m2 * cfg.rotation.transpose();
    asm.add_linear(&point_map(&rho), top.mass_kg, &w.cross(&w.cross(&rho)), &g);
    let mut jw_top = Jac3x6::zeros();
    jw_top
        .fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&Matrix3::identity());
    asm.add_angular(
        &jw_top,
        &inertia,
        &Vector3::zeros(),
        &w.cross(&(inertia * w)),
    );

    let leg_inertia = Matrix3::identity() * p.leg.inertia_transverse_kg_m2;
    for (i, leg) in cfg.legs.iter().enumerate() {
        let chain = &p.joints[i];
        let (e, l, ms) = (
            chain.rail_dir_in_base,
            chain.leg_length_m,
            chain.slider_mass_kg,
        );
        let kl = p.leg.com_from_lower_joint_m / l;
        let row = jac.row(i).into_owned();
        let q_dot = row.dot(&twist.transpose());
        // Slider: speed q_dot = J_i X_dot along e; inertia, weight along the rail, viscous friction.
        let rt = row.transpose();
        asm.mass += rt * row * ms;
        asm.velocity += rt * (ms * jdot_xdot[i] + p.slider_viscous_n_s_per_m * q_dot);
        asm.gravity -= rt * (ms * g.dot(&e));

        // Leg: u_dot = U X_dot, l_dot = (U - e J_i) X_dot; v_c = (1-k) e J_i + k U; omega_L = [n]x l_dot / L.
        let u = point_map(&leg.joint_offset_m);
        let js = e * row;
        let ldot_map = u - js;
        let jv = js * (1.0 - kl) + u * kl;
        let jw = skew(&leg.n) * ldot_map / l;
        // Bias accelerations with X_ddot = 0 (omega_L is perpendicular to the leg: no gyroscopic term).
        let u_ddot_bias = w.cross(&w.cross(&leg.joint_offset_m));
        let n_ddot_bias = (u_ddot_bias - e * jdot_xdot[i]) / l;
        let a_bias = e * jdot_xdot[i] + n_ddot_bias * p.leg.com_from_lower_joint_m;
        asm.add_linear(&jv, p.leg.mass_kg, &a_bias, &g);
        asm.add_angular(
            &jw,
            &leg_inertia,
            &leg.n.cross(&n_ddot_bias),
            &Vector3::zeros(),
        );
    }
    Ok(TaskSpaceTerms {
        configuration: cfg,
        jacobian: jac,
        mass_matrix_x: asm.mass,
        velocity_terms_x: asm.velocity,
        gravity_x: asm.gravity,
    })
}

/// The forces that hold the platform still at a pose: J^-T G_X.
pub fn static_forces(p: &Platform, pose: &Vector6<f64>) -> Result<Vector6<f64>, KinematicsError> {
    inverse_dynamics(p, pose, &Vector6::zeros(), &Vector6::zeros())
}
