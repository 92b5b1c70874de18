//! 6-PSS kinematics: closed-form inverse kinematics per leg, the Jacobian and its time derivative,
//! forward kinematics by Newton-Raphson, and the single-pose workspace checks. Paper eqs. (1)-(4), (12).
//!
//! A pose is `[x, y, z, alpha, beta, gamma]` (m, rad) with R = Rz(gamma) Ry(beta) Rx(alpha); a twist is
//! `[v; omega]`, the platform-origin velocity and the angular velocity, both in the base frame.

use nalgebra::{Matrix3, Matrix6, RowVector6, Vector3, Vector6};

use crate::description::Platform;
use crate::error::{KinematicsError, LimitError, Quantity};

/// Newton-Raphson stops when the slider residual is below this (m): the 1e-12 m.
pub const FK_TOLERANCE_M: f64 = 1e-12;
/// Newton-Raphson gives up after this many iterations; from a start within the workspace it needs 3-6.
pub const FK_MAX_ITERATIONS: usize = 50;

/// Rotation matrix R = Rz(gamma) Ry(beta) Rx(alpha), platform frame to base frame. Eq. (1).
pub fn rotation(euler_rad: &Vector3<f64>) -> Matrix3<f64> {
    let (sa, ca) = euler_rad.x.sin_cos();
    let (sb, cb) = euler_rad.y.sin_cos();
    let (sg, cg) = euler_rad.z.sin_cos();
    Matrix3::new(
        cg * cb,
        cg * sb * sa - sg * ca,
        cg * sb * ca + sg * sa,
        sg * cb,
        sg * sb * sa + cg * ca,
        sg * sb * ca - cg * sa,
        -sb,
        cb * sa,
        cb * ca,
    )
}

/// Euler angles (alpha, beta, gamma) of a rotation matrix, with beta in [-pi/2, pi/2].
pub fn euler_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let beta = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let alpha = r[(2, 1)].atan2(r[(2, 2)]);
    let gamma = r[(1, 0)].atan2(r[(0, 0)]);
    Vector3::new(alpha, beta, gamma)
}

/// The matrix E with omega = E [alpha_dot, beta_dot, gamma_dot] (base-frame angular velocity).
pub fn euler_rate_matrix(euler_rad: &Vector3<f64>) -> Matrix3<f64> {
    let (sb, cb) = euler_rad.y.sin_cos();
    let (sg, cg) = euler_rad.z.sin_cos();
    // Columns: Rz Ry x, Rz y, z.
    Matrix3::new(cg * cb, -sg, 0.0, sg * cb, cg, 0.0, -sb, 0.0, 1.0)
}

/// d/dt of [`euler_rate_matrix`], so that omega_dot = E eta_ddot + E_dot eta_dot.
pub fn euler_rate_matrix_dot(euler_rad: &Vector3<f64>, euler_rate: &Vector3<f64>) -> Matrix3<f64> {
    let (sb, cb) = euler_rad.y.sin_cos();
    let (sg, cg) = euler_rad.z.sin_cos();
    let (bd, gd) = (euler_rate.y, euler_rate.z);
    Matrix3::new(
        -sg * gd * cb - cg * sb * bd,
        -cg * gd,
        0.0,
        cg * gd * cb - sg * sb * bd,
        -sg * gd,
        0.0,
        -cb * bd,
        0.0,
        0.0,
    )
}

/// Pose rates (x_dot, y_dot, z_dot, alpha_dot, beta_dot, gamma_dot) to the twist [v; omega].
pub fn twist_from_pose_rates(pose: &Vector6<f64>, pose_rate: &Vector6<f64>) -> Vector6<f64> {
    let e = euler_rate_matrix(&pose.fixed_rows::<3>(3).into_owned());
    let omega = e * pose_rate.fixed_rows::<3>(3);
    Vector6::new(
        pose_rate[0],
        pose_rate[1],
        pose_rate[2],
        omega.x,
        omega.y,
        omega.z,
    )
}

/// Pose accelerations to the twist derivative [a; omega_dot].
pub fn accel_from_pose_rates(
    pose: &Vector6<f64>,
    pose_rate: &Vector6<f64>,
    pose_acc: &Vector6<f64>,
) -> Vector6<f64> {
    let euler = pose.fixed_rows::<3>(3).into_owned();
    let eta_dot = pose_rate.fixed_rows::<3>(3).into_owned();
    let w_dot = euler_rate_matrix(&euler) * pose_acc.fixed_rows::<3>(3)
        + euler_rate_matrix_dot(&euler, &eta_dot) * eta_dot;
    Vector6::new(
        pose_acc[0],
        pose_acc[1],
        pose_acc[2],
        w_dot.x,
        w_dot.y,
        w_dot.z,
    )
}

/// The twist [v; omega] back to pose rates; fails only at beta = +-90 deg (gimbal lock).
pub fn pose_rates_from_twist(pose: &Vector6<f64>, twist: &Vector6<f64>) -> Option<Vector6<f64>> {
    let e = euler_rate_matrix(&pose.fixed_rows::<3>(3).into_owned());
    let eta_dot = e.try_inverse()? * twist.fixed_rows::<3>(3);
    Some(Vector6::new(
        twist[0], twist[1], twist[2], eta_dot.x, eta_dot.y, eta_dot.z,
    ))
}

/// One leg at one pose, all vectors in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegConfiguration {
    /// Slider position along its rail (m).
    pub q_m: f64,
    /// Platform joint relative to the platform origin, R S_i (m).
    pub joint_offset_m: Vector3<f64>,
    /// Lower (slider) ball-joint centre b_i (m).
    pub lower_joint_m: Vector3<f64>,
    /// Unit leg vector n_i, lower to upper joint.
    pub n: Vector3<f64>,
    /// n_i . e_i.
    pub n_dot_e: f64,
}

/// The mechanism at one pose: rotation and the six legs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Configuration {
    /// The pose it was computed at (x, y, z in m; alpha, beta, gamma in rad).
    pub pose: Vector6<f64>,
    /// R, platform frame to base frame. Eq. (1).
    pub rotation: Matrix3<f64>,
    /// The legs, indexed 0 to 5 (legs 1 to 6).
    pub legs: [LegConfiguration; 6],
}

impl Configuration {
    /// The six slider positions (m).
    pub fn q_m(&self) -> Vector6<f64> {
        Vector6::from_fn(|i, _| self.legs[i].q_m)
    }
}

/// Closed-form inverse kinematics of all six legs on the description's branch. Eq. (2).
pub fn inverse_kinematics(
    p: &Platform,
    pose: &Vector6<f64>,
) -> Result<Configuration, KinematicsError> {
    let rotation = rotation(&pose.fixed_rows::<3>(3).into_owned());
    let position = pose.fixed_rows::<3>(0).into_owned();
    let mut legs = [LegConfiguration {
        q_m: 0.0,
        joint_offset_m: Vector3::zeros(),
        lower_joint_m: Vector3::zeros(),
        n: Vector3::zeros(),
        n_dot_e: 0.0,
    }; 6];
    for (i, (joint, leg)) in p.joints.iter().zip(legs.iter_mut()).enumerate() {
        let e = joint.rail_dir_in_base;
        let l = joint.leg_length_m;
        let r = rotation * joint.joint_in_platform_m;
        let d = position + r - joint.rail_origin_in_base_m;
        let de = d.dot(&e);
        let disc = de * de - d.norm_squared() + l * l;
        if disc < 0.0 {
            return Err(KinematicsError::LegCannotReach {
                leg: i + 1,
                discriminant_m2: disc,
            });
        }
        let q = de + p.ik_branch * disc.sqrt();
        let n = (d - e * q) / l;
        *leg = LegConfiguration {
            q_m: q,
            joint_offset_m: r,
            lower_joint_m: joint.rail_origin_in_base_m + e * q,
            n,
            n_dot_e: n.dot(&e),
        };
    }
    Ok(Configuration {
        pose: *pose,
        rotation,
        legs,
    })
}

/// Slider positions at a pose (m).
pub fn slider_positions(
    p: &Platform,
    pose: &Vector6<f64>,
) -> Result<Vector6<f64>, KinematicsError> {
    Ok(inverse_kinematics(p, pose)?.q_m())
}

/// Row i of J: [n_i^T, (R S_i x n_i)^T] / (n_i . e_i). Eq. (4).
fn jacobian_row(leg: &LegConfiguration) -> RowVector6<f64> {
    let m = leg.joint_offset_m.cross(&leg.n);
    RowVector6::new(leg.n.x, leg.n.y, leg.n.z, m.x, m.y, m.z) / leg.n_dot_e
}

/// The Jacobian J with q_dot = J [v; omega]. Eq. (4).
pub fn jacobian(cfg: &Configuration) -> Matrix6<f64> {
    let mut jac = Matrix6::zeros();
    for (i, leg) in cfg.legs.iter().enumerate() {
        jac.set_row(i, &jacobian_row(leg));
    }
    jac
}

/// Rate of the leg vector l = u - b (m/s) of one leg, given its slider speed.
fn leg_vector_rate(
    p: &Platform,
    i: usize,
    leg: &LegConfiguration,
    twist: &Vector6<f64>,
    q_dot: f64,
) -> Vector3<f64> {
    let v = twist.fixed_rows::<3>(0);
    let w = twist.fixed_rows::<3>(3);
    v + w.cross(&leg.joint_offset_m) - p.joints[i].rail_dir_in_base * q_dot
}

/// J_dot, the time derivative of J along the twist, so q_ddot = J X_ddot + J_dot X_dot. Eq. (12).
pub fn jacobian_dot(p: &Platform, cfg: &Configuration, twist: &Vector6<f64>) -> Matrix6<f64> {
    let w = twist.fixed_rows::<3>(3).into_owned();
    let mut jd = Matrix6::zeros();
    for (i, leg) in cfg.legs.iter().enumerate() {
        let row = jacobian_row(leg);
        let q_dot = row.dot(&twist.transpose());
        let n_dot = leg_vector_rate(p, i, leg, twist, q_dot) / p.joints[i].leg_length_m;
        let r_dot = w.cross(&leg.joint_offset_m);
        let m_dot = r_dot.cross(&leg.n) + leg.joint_offset_m.cross(&n_dot);
        let ne_dot = n_dot.dot(&p.joints[i].rail_dir_in_base);
        let top =
            RowVector6::new(n_dot.x, n_dot.y, n_dot.z, m_dot.x, m_dot.y, m_dot.z) / leg.n_dot_e;
        jd.set_row(i, &(top - row * (ne_dot / leg.n_dot_e)));
    }
    jd
}

/// The velocity-product part of the slider accelerations, J_dot X_dot, computed from the second
/// derivative of the leg-length constraint |u - b|^2 = L^2 without forming J_dot.
pub fn bias_acceleration(p: &Platform, cfg: &Configuration, twist: &Vector6<f64>) -> Vector6<f64> {
    let w = twist.fixed_rows::<3>(3).into_owned();
    Vector6::from_fn(|i, _| {
        let leg = &cfg.legs[i];
        let l = p.joints[i].leg_length_m;
        let q_dot = jacobian_row(leg).dot(&twist.transpose());
        let l_dot = leg_vector_rate(p, i, leg, twist, q_dot);
        let centripetal = w.cross(&w.cross(&leg.joint_offset_m));
        (leg.n.dot(&centripetal) + l_dot.norm_squared() / l) / leg.n_dot_e
    })
}

/// Condition number of J with its rotation columns divided by the characteristic length, so that
/// translations and rotations weigh alike (2-norm, from the singular values).
pub fn condition_number(p: &Platform, jac: &Matrix6<f64>) -> f64 {
    let mut scaled = *jac;
    for c in 3..6 {
        let col = scaled.column(c) / p.characteristic_length_m;
        scaled.set_column(c, &col);
    }
    let sv = scaled.singular_values();
    sv.max() / sv.min()
}

/// Forward kinematics: the pose whose sliders are at `q_m`, by Newton-Raphson from `start`.
/// Converges to a slider residual below [`FK_TOLERANCE_M`] or returns the iteration count and residual.
pub fn forward_kinematics(
    p: &Platform,
    q_m: &Vector6<f64>,
    start: &Vector6<f64>,
) -> Result<Vector6<f64>, KinematicsError> {
    let mut pose = *start;
    let mut residual = f64::INFINITY;
    for iteration in 0..FK_MAX_ITERATIONS {
        let cfg = inverse_kinematics(p, &pose)?;
        let err = cfg.q_m() - q_m;
        residual = err.amax();
        if residual < FK_TOLERANCE_M {
            return Ok(pose);
        }
        // dq/d(pose) = J [I 0; 0 E].
        let mut dq_dpose = jacobian(&cfg);
        let e = euler_rate_matrix(&pose.fixed_rows::<3>(3).into_owned());
        let rot_cols = dq_dpose.fixed_columns::<3>(3) * e;
        dq_dpose.fixed_columns_mut::<3>(3).copy_from(&rot_cols);
        let Some(step) = dq_dpose.lu().solve(&err) else {
            return Err(KinematicsError::ForwardKinematicsDiverged {
                iterations: iteration + 1,
                residual_m: residual,
            });
        };
        pose -= step;
    }
    Err(KinematicsError::ForwardKinematicsDiverged {
        iterations: FK_MAX_ITERATIONS,
        residual_m: residual,
    })
}

/// Margins of one pose against the single-pose limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseMargins {
    /// The smallest |n.e| of the six legs.
    pub min_leg_rail_cos: f64,
    /// The scaled condition number of J ([`condition_number`]).
    pub condition_number: f64,
}

/// Checks one configuration against stroke, leg-to-rail angle and condition number.
pub fn check_pose(p: &Platform, cfg: &Configuration) -> Result<PoseMargins, LimitError> {
    let fail = |leg: Option<usize>, quantity, value, limit, unit| LimitError {
        time_s: None,
        leg,
        quantity,
        value,
        limit,
        unit,
    };
    let mut min_cos = f64::INFINITY;
    for (i, leg) in cfg.legs.iter().enumerate() {
        let [lo, hi] = p.joints[i].stroke_m;
        if leg.q_m < lo {
            return Err(fail(Some(i + 1), Quantity::Stroke, leg.q_m, lo, "m"));
        }
        if leg.q_m > hi {
            return Err(fail(Some(i + 1), Quantity::Stroke, leg.q_m, hi, "m"));
        }
        let c = leg.n_dot_e.abs();
        if c < p.limits.min_leg_rail_cos {
            return Err(fail(
                Some(i + 1),
                Quantity::LegRailAngle,
                c,
                p.limits.min_leg_rail_cos,
                "",
            ));
        }
        min_cos = min_cos.min(c);
    }
    let cond = condition_number(p, &jacobian(cfg));
    if cond.is_nan() || cond > p.limits.max_condition_number {
        return Err(fail(
            None,
            Quantity::ConditionNumber,
            cond,
            p.limits.max_condition_number,
            "",
        ));
    }
    Ok(PoseMargins {
        min_leg_rail_cos: min_cos,
        condition_number: cond,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn platform() -> Platform {
        Platform::default_platform().expect("default platform")
    }

    #[test]
    fn rotation_is_zyx_euler_and_round_trips() {
        let eul = Vector3::new(0.1, -0.2, 0.3);
        let expect = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3)
            * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), -0.2)
            * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 0.1);
        assert!((rotation(&eul) - expect.matrix()).amax() < 1e-15);
        assert!((euler_from_rotation(&rotation(&eul)) - eul).amax() < 1e-15);
    }

    #[test]
    fn home_matches_reference_checks() {
        // platform_checks.md: at home every leg has n.e = 0.742 and n_z = 0.667, condition number 2.115.
        let p = platform();
        let cfg = inverse_kinematics(&p, &p.home).expect("home");
        for leg in &cfg.legs {
            assert!((leg.n_dot_e - 0.742).abs() < 5e-4, "n.e = {}", leg.n_dot_e);
            assert!((leg.n.z - 0.667).abs() < 5e-4, "n_z = {}", leg.n.z);
            assert!((leg.n.norm() - 1.0).abs() < 1e-14);
        }
        let cond = condition_number(&p, &jacobian(&cfg));
        assert!((cond - 2.115).abs() < 5e-4, "cond = {cond}");
    }

    #[test]
    fn euler_rate_matrix_matches_finite_differences_of_rotation() {
        // omega^ = R_dot R^T; compare with E eta_dot. Central differences, h = 1e-6: error ~ h^2 = 1e-12.
        let eul = Vector3::new(0.15, -0.1, 0.25);
        let rate = Vector3::new(0.7, -0.4, 1.1);
        let h = 1e-6;
        let rd = (rotation(&(eul + rate * h)) - rotation(&(eul - rate * h))) / (2.0 * h);
        let w_hat = rd * rotation(&eul).transpose();
        let w = Vector3::new(w_hat[(2, 1)], w_hat[(0, 2)], w_hat[(1, 0)]);
        assert!((euler_rate_matrix(&eul) * rate - w).amax() < 1e-9);
        let ed = (euler_rate_matrix(&(eul + rate * h)) - euler_rate_matrix(&(eul - rate * h)))
            / (2.0 * h);
        assert!((euler_rate_matrix_dot(&eul, &rate) - ed).amax() < 1e-9);
    }

    #[test]
    fn fk_diverges_with_iterations_and_residual() {
        let p = platform();
        // Slider positions no pose can give: all sliders far out on their rails.
        let q = Vector6::repeat(5.0);
        match forward_kinematics(&p, &q, &p.home) {
            Err(KinematicsError::ForwardKinematicsDiverged {
                iterations,
                residual_m,
            }) => {
                assert!(iterations >= 1 && residual_m > 1e-3);
            }
            Err(KinematicsError::LegCannotReach { .. }) => {}
            other => panic!("expected divergence, got {other:?}"),
        }
    }

    #[test]
    fn check_pose_names_leg_and_quantity() {
        let p = platform();
        let mut pose = p.home;
        pose[0] = 0.3; // 300 mm in x: beyond the 200 mm stroke of legs 1 and 2.
        let cfg = inverse_kinematics(&p, &pose).expect("reachable geometrically");
        let e = check_pose(&p, &cfg).expect_err("beyond stroke");
        assert_eq!(e.quantity, Quantity::Stroke);
        assert!(e.leg.is_some());
    }
}
