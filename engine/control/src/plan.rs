//! The planned motion a controller follows, in task space and in slider space.

use nalgebra::Vector6;
use sim_model::kinematics::{
    accel_from_pose_rates, bias_acceleration, inverse_kinematics, jacobian, twist_from_pose_rates,
};
use sim_model::{KinematicsError, Motion, MotionSample, Platform};
use std::sync::Arc;

/// The planned motion at one instant: the platform's pose and its rates, and the sliders'.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Reference {
    /// Time this reference belongs to (s, run time).
    pub time_s: f64,
    /// Pose [x, y, z (m); alpha, beta, gamma (rad)].
    pub pose: Vector6<f64>,
    /// Time derivative of the pose (m/s, rad/s of the Euler angles).
    pub pose_rate: Vector6<f64>,
    /// Second derivative of the pose.
    pub pose_acc: Vector6<f64>,
    /// Twist [v; omega] of the platform (m/s, rad/s), base frame.
    pub twist: Vector6<f64>,
    /// Its derivative [a; omega_dot] (m/s^2, rad/s^2), base frame.
    pub accel: Vector6<f64>,
    /// Slider positions (m), eq. (3)'s q.
    pub q_m: Vector6<f64>,
    /// Slider speeds J X_dot (m/s), eq. (3).
    pub q_dot_m_per_s: Vector6<f64>,
    /// Slider accelerations J X_ddot + J_dot X_dot (m/s^2), eq. (12).
    pub q_ddot_m_per_s2: Vector6<f64>,
}

/// How the servo's reference is made from the programmed motion.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Trajectory {
    /// The motion itself, exactly, at every servo tick.
    #[default]
    Exact,
    /// A Turbo PMAC SPLINE1 move: the motion's poses programmed every `segment_s` at knots
    /// t_k = k T of run time, and the uniform cubic B-spline through them computed in axis space
    /// (x, y, z and the Euler angles), as a PMAC coordinate system with kinematics does, with the
    /// inverse kinematics at every servo tick. At a knot it passes (P_(k-1) + 4 P_k + P_(k+1)) / 6,
    /// the paper's eq. (26); at 0.5 Hz and 50 ms it scales the amplitude by (2 + cos wT) / 3.
    Spline1 {
        /// The time T between programmed poses (s); the spline's knots are at k T.
        segment_s: f64,
    },
}

/// A motion to follow on a platform, preceded by a hold: for `hold_s` seconds the reference stays at
/// the motion's starting pose at rest (the servo settles its integrators and the gravity load), then
/// the motion runs with its own time `t - hold_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Shared, not copied: the plant's truth, the controller's model and the record read one.
    pub platform: Arc<Platform>,
    /// The programmed platform motion, in its own time (which starts after the hold).
    pub motion: Motion,
    /// How long the reference holds the motion's starting pose at rest before the motion starts (s).
    pub hold_s: f64,
    /// How the servo's reference is made from the motion: exactly, or as a PMAC SPLINE1 move.
    pub trajectory: Trajectory,
}

/// The uniform cubic B-spline's basis at u in [0, 1) for P_(k-1), P_k, P_(k+1), P_(k+2), and its
/// first and second derivatives in u.
fn bspline_weights(u: f64) -> [[f64; 4]; 3] {
    let (u2, u3) = (u * u, u * u * u);
    let v = 1.0 - u;
    [
        [
            v * v * v / 6.0,
            (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
            (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0,
            u3 / 6.0,
        ],
        [
            -v * v / 2.0,
            (3.0 * u2 - 4.0 * u) / 2.0,
            (-3.0 * u2 + 2.0 * u + 1.0) / 2.0,
            u2 / 2.0,
        ],
        [v, 3.0 * u - 2.0, -3.0 * u + 1.0, u],
    ]
}

impl Plan {
    /// A plan that follows `motion` exactly ([`Trajectory::Exact`]) on `platform`, after a hold of
    /// `hold_s` seconds.
    pub fn new(platform: impl Into<Arc<Platform>>, motion: Motion, hold_s: f64) -> Plan {
        Plan {
            platform: platform.into(),
            motion,
            hold_s,
            trajectory: Trajectory::Exact,
        }
    }

    /// The same plan with the reference made as `trajectory` makes it.
    pub fn with_trajectory(mut self, trajectory: Trajectory) -> Plan {
        self.trajectory = trajectory;
        self
    }

    /// The programmed pose at run time `time_s`: the motion's, held at its start during the hold.
    /// A host computes its feedforward from these points, not from the servo's spline.
    pub fn programmed_pose(&self, time_s: f64) -> Vector6<f64> {
        self.motion.pose((time_s - self.hold_s).max(0.0))
    }

    /// The reference's pose, its rates and the twist at run time `time_s`.
    fn sample_at(&self, time_s: f64) -> MotionSample {
        match self.trajectory {
            Trajectory::Exact => {
                let mut s = self.motion.sample((time_s - self.hold_s).max(0.0));
                if time_s < self.hold_s {
                    s.pose_rate = Vector6::zeros();
                    s.pose_acc = Vector6::zeros();
                    s.twist = Vector6::zeros();
                    s.accel = Vector6::zeros();
                }
                s
            }
            Trajectory::Spline1 { segment_s: t } => {
                let s = time_s / t;
                let k = s.floor();
                let w = bspline_weights(s - k);
                let mut out = [Vector6::zeros(); 3];
                for (j, offset) in [-1.0, 0.0, 1.0, 2.0].into_iter().enumerate() {
                    let p = self.programmed_pose((k + offset) * t);
                    for (d, o) in out.iter_mut().enumerate() {
                        *o += p * w[d][j];
                    }
                }
                let (pose, rate, acc) = (out[0], out[1] / t, out[2] / (t * t));
                MotionSample {
                    pose,
                    pose_rate: rate,
                    pose_acc: acc,
                    twist: twist_from_pose_rates(&pose, &rate),
                    accel: accel_from_pose_rates(&pose, &rate, &acc),
                }
            }
        }
    }

    /// The reference at run time `time_s`.
    pub fn at(&self, time_s: f64) -> Result<Reference, KinematicsError> {
        let s = self.sample_at(time_s);
        let (twist, accel) = (s.twist, s.accel);
        let cfg = inverse_kinematics(&self.platform, &s.pose)?;
        let jac = jacobian(&cfg);
        let q_dot = jac * twist;
        Ok(Reference {
            time_s,
            pose: s.pose,
            pose_rate: s.pose_rate,
            pose_acc: s.pose_acc,
            twist,
            accel,
            q_m: cfg.q_m(),
            q_dot_m_per_s: q_dot,
            q_ddot_m_per_s2: jac * accel + bias_acceleration(&self.platform, &cfg, &twist),
        })
    }

    /// The pose the run starts at (the motion's pose at its time 0).
    pub fn start_pose(&self) -> Vector6<f64> {
        self.motion.sample(0.0).pose
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::Axis;

    /// The slider reference is the derivative of itself: q_dot and q_ddot against central
    /// differences of q over h = 1e-4 s: truncation ~ 1e-9 m/s for the speed; for the acceleration
    /// rounding dominates, 4 eps |q| / h^2 ~ 4e-8 m/s^2 for |q| ~ 0.5 m.
    #[test]
    fn slider_rates_match_finite_differences() {
        let p = Platform::default_platform().expect("platform");
        let m = Motion::sine(p.home(), Axis::Alpha, 0.05, 1.0, 0.3);
        let plan = Plan::new(p, m, 0.2);
        let h = 1e-4;
        for t in [0.31, 0.57, 0.9] {
            let (a, b, c) = (
                plan.at(t - h).expect("ik"),
                plan.at(t).expect("ik"),
                plan.at(t + h).expect("ik"),
            );
            let v_fd = (c.q_m - a.q_m) / (2.0 * h);
            let a_fd = (c.q_m - 2.0 * b.q_m + a.q_m) / (h * h);
            assert!(
                (v_fd - b.q_dot_m_per_s).amax() < 1e-7,
                "{v_fd} {}",
                b.q_dot_m_per_s
            );
            assert!(
                (a_fd - b.q_ddot_m_per_s2).amax() < 1e-3,
                "{a_fd} {}",
                b.q_ddot_m_per_s2
            );
        }
        let held = plan.at(0.1).expect("ik");
        assert_eq!(held.q_dot_m_per_s, Vector6::zeros());
        assert_eq!(held.pose, plan.start_pose());
    }

    /// The SPLINE1 reference passes each knot at (P_(k-1) + 4 P_k + P_(k+1)) / 6 (eq. 26), its
    /// rates are the derivatives of its pose (central differences, h = 1e-5 s, truncation ~1e-9),
    /// and at 0.5 Hz with 50 ms segments it is the sine scaled by (2 + cos wT) / 3 (-0.41 %).
    #[test]
    fn spline1_passes_the_knots_at_the_waypoints_and_differentiates_itself() {
        let p = Platform::default_platform().expect("platform");
        let m = Motion::sine(p.home(), Axis::Z, 0.06, 0.5, 0.0);
        let t = 0.05;
        let plan = Plan::new(p, m, 0.2).with_trajectory(Trajectory::Spline1 { segment_s: t });
        for k in [7.0, 13.0, 40.0] {
            let at = plan.at(k * t).expect("ik").pose;
            let wp = (plan.programmed_pose((k - 1.0) * t)
                + plan.programmed_pose(k * t) * 4.0
                + plan.programmed_pose((k + 1.0) * t))
                / 6.0;
            assert!((at - wp).amax() < 1e-15, "knot {k}: {at} vs {wp}");
        }
        let h = 1e-5;
        for time in [0.33, 0.61, 1.27] {
            let (a, b, c) = (
                plan.at(time - h).expect("ik"),
                plan.at(time).expect("ik"),
                plan.at(time + h).expect("ik"),
            );
            assert!(((c.pose - a.pose) / (2.0 * h) - b.pose_rate).amax() < 1e-8);
            assert!(((c.pose - b.pose * 2.0 + a.pose) / (h * h) - b.pose_acc).amax() < 1e-3);
        }
        // Well after the hold the spline is the sine scaled by (2 + cos wT) / 3.
        let w = std::f64::consts::PI;
        let scale = (2.0 + (w * t).cos()) / 3.0;
        for k in 0..40 {
            let time = 1.0 + k as f64 * 0.0371;
            let z = plan.at(time).expect("ik").pose.z - plan.platform.home().z;
            let exact = 0.06 * (w * (time - 0.2)).cos() * scale;
            assert!((z - exact).abs() < 2e-7, "{time}: {z} vs {exact}");
        }
    }
}
