//! The model is trusted when independent formulations agree: forward against inverse kinematics, the
//! Jacobians against finite differences, the virtual-work forces against an energy balance computed from
//! each body's own motion, the fast route against the assembled closed form, and statics against the
//! symmetry of the design.

use nalgebra::{Matrix3, Vector3, Vector6};
use proptest::prelude::*;
use sim_model::dynamics::{
    inverse_dynamics, inverse_dynamics_joint, static_forces, task_space_terms,
};
use sim_model::kinematics::{
    self, accel_from_pose_rates, euler_from_rotation, euler_rate_matrix, forward_kinematics,
    inverse_kinematics, jacobian, jacobian_dot, rotation, twist_from_pose_rates,
};
use sim_model::{Axis, MassProperties, Motion, Platform};

fn platform() -> Platform {
    Platform::default_platform().expect("default platform")
}

/// A platform whose payload sits off-centre, so no term hides behind the design's symmetry.
fn lopsided() -> Platform {
    let p = platform();
    let payload = MassProperties {
        mass_kg: 3.0,
        com_in_body_m: Vector3::new(0.03, -0.02, 0.08),
        inertia_about_com_kg_m2: Matrix3::new(
            0.010, 0.001, -0.0005, 0.001, 0.012, 0.0008, -0.0005, 0.0008, 0.015,
        ),
    };
    p.with_payload(payload).expect("lopsided payload")
}

/// A smooth six-axis motion well inside the workspace.
fn six_axis_motion(p: &Platform) -> Motion {
    let mut m = Motion::sine(p.home(), Axis::X, 0.020, 0.7, 0.3);
    for (axis, amp, f, ph) in [
        (Axis::Y, 0.015, 0.9, 1.1),
        (Axis::Z, 0.030, 0.5, 0.0),
        (Axis::Alpha, 3f64.to_radians(), 0.6, 0.4),
        (Axis::Beta, 2f64.to_radians(), 0.8, 2.0),
        (Axis::Gamma, 4f64.to_radians(), 0.45, 0.7),
    ] {
        m.sines.push(sim_model::motion::Sine {
            axis,
            amplitude: amp,
            freq_hz: f,
            phase_rad: ph,
        });
    }
    m
}

/// Fourth-order central difference of a vector-valued function of time.
fn d_dt<const N: usize>(
    f: impl Fn(f64) -> nalgebra::SVector<f64, N>,
    t: f64,
    h: f64,
) -> nalgebra::SVector<f64, N> {
    (f(t - 2.0 * h) - f(t - h) * 8.0 + f(t + h) * 8.0 - f(t + 2.0 * h)) / (12.0 * h)
}

fn d_dt_mat(f: impl Fn(f64) -> Matrix3<f64>, t: f64, h: f64) -> Matrix3<f64> {
    (f(t - 2.0 * h) - f(t - h) * 8.0 + f(t + h) * 8.0 - f(t + 2.0 * h)) / (12.0 * h)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Forward kinematics from home inverts inverse kinematics anywhere in the Table-1 workspace.
    #[test]
    fn forward_kinematics_inverts_inverse_kinematics(
        x in -0.12f64..0.12, y in -0.12f64..0.12, z in -0.09f64..0.12,
        a in -8f64..8.0, b in -8f64..8.0, g in -8f64..8.0,
    ) {
        let p = platform();
        let pose = p.home() + Vector6::new(x, y, z, a.to_radians(), b.to_radians(), g.to_radians());
        let cfg = inverse_kinematics(&p, &pose).expect("inside workspace");
        prop_assume!(kinematics::check_pose(&p, &cfg).is_ok());
        let found = forward_kinematics(&p, &cfg.q_m(), &p.home()).expect("converges");
        // Slider residual below 1e-12 m; with cond(J) ~ 3 the pose then agrees to ~1e-11 m / 1e-11 rad.
        prop_assert!((found - pose).amax() < 1e-10, "pose error {:e}", (found - pose).amax());
        let q_back = inverse_kinematics(&p, &found).expect("reachable").q_m();
        prop_assert!((q_back - cfg.q_m()).amax() < 1e-12);
    }
}

/// J against central differences of the inverse kinematics. With h = 1e-6 the truncation error is
/// ~h^2 |q'''| ~ 1e-12 and the round-off ~1e-16 / 1e-6 = 1e-10: a bound of 1e-8 leaves margin and still
/// catches any wrong term (they are of order 0.1-1).
#[test]
fn jacobian_matches_finite_differences() {
    let p = lopsided();
    let m = six_axis_motion(&p);
    for k in 0..20 {
        let s = m.sample(0.137 * k as f64);
        let cfg = inverse_kinematics(&p, &s.pose).expect("pose");
        let jac = jacobian(&cfg);
        let e = euler_rate_matrix(&s.pose.fixed_rows::<3>(3).into_owned());
        let h = 1e-6;
        for c in 0..6 {
            let mut dp = Vector6::zeros();
            dp[c] = h;
            let qp = inverse_kinematics(&p, &(s.pose + dp)).expect("pose").q_m();
            let qm = inverse_kinematics(&p, &(s.pose - dp)).expect("pose").q_m();
            let fd = (qp - qm) / (2.0 * h);
            // dq/d(pose coordinate): translation columns of J, or J_omega E for the Euler angles.
            let model = if c < 3 {
                jac.column(c).into_owned()
            } else {
                jac.fixed_columns::<3>(3) * e.column(c - 3)
            };
            assert!(
                (fd - model).amax() < 1e-8,
                "column {c}: {:e}",
                (fd - model).amax()
            );
        }
    }
}

/// J_dot against the time derivative of J along a motion, and J_dot X_dot against q_ddot - J X_ddot
/// with q_ddot from differences of the inverse kinematics (4th order, h = 1e-4: error ~1e-12).
#[test]
fn jacobian_dot_matches_finite_differences() {
    let p = lopsided();
    let m = six_axis_motion(&p);
    let jac_at = |t: f64| jacobian(&inverse_kinematics(&p, &m.sample(t).pose).expect("pose"));
    let q_at = |t: f64| {
        inverse_kinematics(&p, &m.sample(t).pose)
            .expect("pose")
            .q_m()
    };
    for k in 0..20 {
        let t = 0.161 * k as f64;
        let s = m.sample(t);
        let cfg = inverse_kinematics(&p, &s.pose).expect("pose");
        let h = 1e-4;
        let fd = (jac_at(t - 2.0 * h) - jac_at(t - h) * 8.0 + jac_at(t + h) * 8.0
            - jac_at(t + 2.0 * h))
            / (12.0 * h);
        let jd = jacobian_dot(&p, &cfg, &s.twist);
        assert!(
            (fd - jd).amax() < 1e-8,
            "J_dot at t = {t}: {:e}",
            (fd - jd).amax()
        );
        let bias = kinematics::bias_acceleration(&p, &cfg, &s.twist);
        assert!((jd * s.twist - bias).amax() < 1e-12);
        let h2 = 1e-3;
        let q_ddot = (-q_at(t - 2.0 * h2) + q_at(t - h2) * 16.0 - q_at(t) * 30.0
            + q_at(t + h2) * 16.0
            - q_at(t + 2.0 * h2))
            / (12.0 * h2 * h2);
        let model = jacobian(&cfg) * s.accel + bias;
        assert!(
            (q_ddot - model).amax() < 1e-6,
            "q_ddot at t = {t}: {:e}",
            (q_ddot - model).amax()
        );
    }
}

/// Total kinetic plus potential energy, computed from each body's own position and orientation as a
/// function of time (velocities by differences), never from M_X or the Jacobians.
fn energy(p: &Platform, m: &Motion, t: f64) -> f64 {
    let h = 1e-4;
    let g = p.gravity_m_per_s2();
    let cfg_at = |t: f64| inverse_kinematics(p, &m.sample(t).pose).expect("pose");
    let mut e = 0.0;
    // Platform with payload.
    let top = &p.top();
    let com = |t: f64| {
        let s = m.sample(t);
        s.pose.fixed_rows::<3>(0).into_owned()
            + rotation(&s.pose.fixed_rows::<3>(3).into_owned()) * top.com_in_body_m
    };
    let rot = |t: f64| rotation(&m.sample(t).pose.fixed_rows::<3>(3).into_owned());
    let w_hat = d_dt_mat(rot, t, h) * rot(t).transpose();
    let w = Vector3::new(w_hat[(2, 1)], w_hat[(0, 2)], w_hat[(1, 0)]);
    let inertia = rot(t) * top.inertia_about_com_kg_m2 * rot(t).transpose();
    e += 0.5 * top.mass_kg * d_dt(com, t, h).norm_squared() + 0.5 * w.dot(&(inertia * w))
        - top.mass_kg * g.dot(&com(t));
    for i in 0..6 {
        let lower = |t: f64| cfg_at(t).legs[i].lower_joint_m;
        let dir = |t: f64| cfg_at(t).legs[i].n;
        let leg_com = |t: f64| lower(t) + dir(t) * p.leg().com_from_lower_joint_m;
        // Slider.
        e += 0.5 * p.joints()[i].slider_mass_kg * d_dt(lower, t, h).norm_squared()
            - p.joints()[i].slider_mass_kg * g.dot(&lower(t));
        // Leg: an axisymmetric body turning without spin, omega = n x n_dot.
        let w_leg = dir(t).cross(&d_dt(dir, t, h));
        e += 0.5 * p.leg().mass_kg * d_dt(leg_com, t, h).norm_squared()
            + 0.5 * p.leg().inertia_transverse_kg_m2 * w_leg.norm_squared()
            - p.leg().mass_kg * g.dot(&leg_com(t));
    }
    e
}

/// sum_i tau_i q_dot_i = dE/dt along smooth six-axis motions, to a relative 1e-6.
#[test]
fn virtual_work_forces_balance_energy() {
    for p in [platform(), lopsided()] {
        let m = six_axis_motion(&p);
        let mut worst: f64 = 0.0;
        let mut peak_power: f64 = 0.0;
        for k in 0..40 {
            let t = 0.1 + 0.0997 * k as f64;
            let s = m.sample(t);
            let tau = inverse_dynamics(&p, &s.pose, &s.twist, &s.accel).expect("forces");
            let q_dot = d_dt(
                |t| {
                    inverse_kinematics(&p, &m.sample(t).pose)
                        .expect("pose")
                        .q_m()
                },
                t,
                1e-4,
            );
            let power = tau.dot(&q_dot);
            let de_dt = d_dt(|t| nalgebra::Vector1::new(energy(&p, &m, t)), t, 1e-3)[0];
            worst = worst.max((power - de_dt).abs());
            peak_power = peak_power.max(power.abs());
        }
        assert!(
            peak_power > 0.1,
            "motion too gentle to test anything: {peak_power} W"
        );
        assert!(
            worst / peak_power < 1e-6,
            "energy mismatch {worst:e} W of {peak_power} W"
        );
    }
}

/// The fast route and the assembled closed form give the same forces: M_X X_ddot + V_X X_dot + G_X = J^T tau.
#[test]
fn closed_form_matches_fast_route() {
    let p = lopsided();
    let m = six_axis_motion(&p);
    for k in 0..30 {
        let s = m.sample(0.113 * k as f64);
        let tau = inverse_dynamics(&p, &s.pose, &s.twist, &s.accel).expect("forces");
        let terms = task_space_terms(&p, &s.pose, &s.twist).expect("terms");
        let lhs = terms.mass_matrix_x * s.accel + terms.velocity_terms_x + terms.gravity_x;
        let rhs = terms.jacobian.transpose() * tau;
        assert!(
            (lhs - rhs).amax() < 1e-10 * rhs.amax().max(1.0),
            "mismatch {:e}",
            (lhs - rhs).amax()
        );
        let mx = terms.mass_matrix_x;
        assert!((mx - mx.transpose()).amax() < 1e-12, "M_X not symmetric");
        assert!(
            mx.symmetric_eigenvalues().min() > 0.0,
            "M_X not positive definite"
        );
    }
}

/// The joint-space form (q, q_dot, q_ddot of the sliders) gives the task-space forces.
#[test]
fn joint_space_form_matches_task_space() {
    let p = lopsided();
    let m = six_axis_motion(&p);
    for k in 0..10 {
        let s = m.sample(0.31 * k as f64);
        let cfg = inverse_kinematics(&p, &s.pose).expect("pose");
        let jac = jacobian(&cfg);
        let q_dot = jac * s.twist;
        let q_ddot = jac * s.accel + kinematics::bias_acceleration(&p, &cfg, &s.twist);
        let tau = inverse_dynamics(&p, &s.pose, &s.twist, &s.accel).expect("task");
        let tau_j =
            inverse_dynamics_joint(&p, &cfg.q_m(), &q_dot, &q_ddot, &p.home()).expect("joint");
        assert!((tau - tau_j).amax() < 1e-8, "{:e}", (tau - tau_j).amax());
    }
}

fn permuted(tau: &Vector6<f64>, to: [usize; 6]) -> Vector6<f64> {
    let mut out = Vector6::zeros();
    for i in 0..6 {
        out[to[i]] = tau[i];
    }
    out
}

/// At rest the forces are J^-T G_X, equal on all legs at home (platform_checks.md: 9.463 N, 18.562 N with
/// the rated payload), they permute under the design's 120-degree symmetry and its mirror plane, and they
/// change sign with gravity.
#[test]
fn statics_follow_the_symmetry_of_the_design() {
    let p = platform();
    let home = static_forces(&p, &p.home()).expect("home");
    for f in home.iter() {
        assert!((f - 9.463).abs() < 5e-4, "home force {f}");
    }
    let rated = p.with_payload(p.rated_payload_scaled(5.0)).expect("rated");
    for f in static_forces(&rated, &rated.home()).expect("home").iter() {
        assert!((f - 18.562).abs() < 5e-4, "home force with 5 kg {f}");
    }
    let pose = p.home() + Vector6::new(0.04, -0.03, 0.05, 0.05, -0.03, 0.08);
    let tau = static_forces(&p, &pose).expect("pose");
    let terms = task_space_terms(&p, &pose, &Vector6::zeros()).expect("terms");
    let via_g = terms
        .jacobian
        .transpose()
        .lu()
        .solve(&terms.gravity_x)
        .expect("J regular");
    assert!((tau - via_g).amax() < 1e-10);
    assert!(
        tau.amax() - tau.amin() > 1.0,
        "an asymmetric pose must load the legs unevenly: {tau:?}"
    );

    // 120 degrees about z: rail i becomes rail i + 2.
    let rz = rotation(&Vector3::new(0.0, 0.0, 120f64.to_radians()));
    let r = rotation(&pose.fixed_rows::<3>(3).into_owned());
    let p_rot = rz * (pose.fixed_rows::<3>(0).into_owned());
    let e_rot = euler_from_rotation(&(rz * r * rz.transpose()));
    let pose_rot = Vector6::new(p_rot.x, p_rot.y, p_rot.z, e_rot.x, e_rot.y, e_rot.z);
    let tau_rot = static_forces(&p, &pose_rot).expect("rotated pose");
    assert!(
        (tau_rot - permuted(&tau, [2, 3, 4, 5, 0, 1])).amax() < 1e-10,
        "{tau:?} vs {tau_rot:?}"
    );

    // Mirror in the x-z plane: y, alpha and gamma change sign; legs 1<->2, 3<->6, 4<->5.
    let pose_mir = Vector6::new(pose[0], -pose[1], pose[2], -pose[3], pose[4], -pose[5]);
    let tau_mir = static_forces(&p, &pose_mir).expect("mirror pose");
    assert!(
        (tau_mir - permuted(&tau, [1, 0, 5, 4, 3, 2])).amax() < 1e-10,
        "{tau:?} vs {tau_mir:?}"
    );

    // The same machine with gravity pointing up: a description of its own (a platform is
    // sealed), with the same payload mounted.
    let up_toml = sim_model::description::DEFAULT_PLATFORM_TOML.replace(
        "gravity_m_per_s2 = [0.0, 0.0, -9.81]",
        "gravity_m_per_s2 = [0.0, 0.0, 9.81]",
    );
    assert_ne!(up_toml, sim_model::description::DEFAULT_PLATFORM_TOML);
    let up = Platform::from_toml_str(&up_toml, "gravity up")
        .expect("gravity up")
        .with_payload(p.payload().clone())
        .expect("payload");
    assert_eq!(up.gravity_m_per_s2(), -p.gravity_m_per_s2());
    assert!((static_forces(&up, &pose).expect("pose") + tau).amax() < 1e-12);
}

/// The same path at two speeds: same gravity part, inertial part scaling with the square of the speed.
#[test]
fn forces_do_not_depend_on_how_the_path_is_parameterised() {
    let p = lopsided();
    // X(s) = home + s * d + s^2 * c for s in [0, 1], with s = k t.
    let d = Vector6::new(0.03, -0.02, 0.04, 0.05, -0.04, 0.06);
    let c = Vector6::new(-0.01, 0.02, -0.03, -0.02, 0.03, -0.05);
    for s in [0.0, 0.3, 0.7, 1.0] {
        let pose = p.home() + d * s + c * (s * s);
        let dx_ds = d + c * (2.0 * s);
        let d2x_ds2 = c * 2.0;
        let forces = |k: f64| {
            let (rate, acc) = (dx_ds * k, d2x_ds2 * (k * k));
            let twist = twist_from_pose_rates(&pose, &rate);
            inverse_dynamics(
                &p,
                &pose,
                &twist,
                &accel_from_pose_rates(&pose, &rate, &acc),
            )
            .expect("forces")
        };
        let gravity = static_forces(&p, &pose).expect("statics");
        let (slow, fast) = (forces(1.0) - gravity, forces(2.0) - gravity);
        assert!(slow.amax() > 1e-3, "inertial part too small to compare");
        assert!(
            (fast - slow * 4.0).amax() < 1e-10 * fast.amax(),
            "{slow:?} x4 != {fast:?}"
        );
    }
}
