//! The planned motion a controller follows, in task space and in slider space.

use nalgebra::Vector6;
use sim_model::kinematics::{bias_acceleration, inverse_kinematics, jacobian};
use sim_model::{KinematicsError, Motion, Platform};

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

/// A motion to follow on a platform, preceded by a hold: for `hold_s` seconds the reference stays at
/// the motion's starting pose at rest (the servo settles its integrators and the gravity load), then
/// the motion runs with its own time `t - hold_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub platform: Platform,
    pub motion: Motion,
    pub hold_s: f64,
}

impl Plan {
    pub fn new(platform: Platform, motion: Motion, hold_s: f64) -> Plan {
        Plan {
            platform,
            motion,
            hold_s,
        }
    }

    /// The reference at run time `time_s`.
    pub fn at(&self, time_s: f64) -> Result<Reference, KinematicsError> {
        let s = self.motion.sample((time_s - self.hold_s).max(0.0));
        let moving = time_s >= self.hold_s;
        let keep = |v: Vector6<f64>| if moving { v } else { Vector6::zeros() };
        let (pose_rate, pose_acc, twist, accel) = (
            keep(s.pose_rate),
            keep(s.pose_acc),
            keep(s.twist),
            keep(s.accel),
        );
        let cfg = inverse_kinematics(&self.platform, &s.pose)?;
        let jac = jacobian(&cfg);
        let q_dot = jac * twist;
        Ok(Reference {
            time_s,
            pose: s.pose,
            pose_rate,
            pose_acc,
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
        let m = Motion::sine(p.home, Axis::Alpha, 0.05, 1.0, 0.3);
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
}
