//! A PMAC-style PID per slider, the paper's baseline servo (twin of `scripts/pid.rhai`).
//!
//! F = kp e + ki I - kd v_f + kvff q_dot_ref + kaff q_ddot_ref, with e = q_ref - q, I the integral
//! of e (clamped so that |ki I| <= integral_limit_n, and frozen while the output is beyond the
//! drive chain's force limit, `obs.chain.force_limit_n`, in the direction e pushes it:
//! anti-windup), v_f the encoder velocity estimate through
//! an optional first-order low-pass at velocity_filter_hz (0: off). As on a PMAC, the derivative acts
//! on the measured velocity and the velocity feedforward on the commanded one; kvff = kd makes it a
//! derivative of the error.
//!
//! Default tuning (scripts/README.md derives it): a position loop of 40 Hz bandwidth on the
//! effective slider mass at home (about 3.6 kg: the slider plus its share of legs and platform),
//! kp = m w^2, kd = 2 zeta m w with zeta = 0.7, integral corner at w / 10 (ki = kp w / 10): about
//! 0.23 MN/m, 1.27 kN s/m and 5.7 MN/(m s).

use nalgebra::Vector6;
use std::f64::consts::PI;

use crate::command::{Command, ControlError, Controller, Observation};
use crate::params::Params;

/// The PID's gains, from its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    /// Proportional gain on the position error e = q_ref - q.
    pub kp_n_per_m: f64,
    /// Integral gain on the integral of e (N/(m s)); zero or below turns the integral off.
    pub ki_n_per_m_s: f64,
    /// Derivative gain on the measured, optionally filtered, velocity (N s/m), subtracted.
    pub kd_n_s_per_m: f64,
    /// Velocity feedforward gain on the reference slider speed (N s/m).
    pub kvff_n_s_per_m: f64,
    /// Acceleration feedforward gain on the reference slider acceleration (N s^2/m).
    pub kaff_n_s2_per_m: f64,
    /// The bound on the integral term's force |ki I| per slider.
    pub integral_limit_n: f64,
    /// Corner frequency of the first-order low-pass on the velocity estimate; 0 turns it off.
    pub velocity_filter_hz: f64,
}

/// Effective mass of one slider at home used for the default tuning (kg); see the module docs.
pub const TUNING_MASS_KG: f64 = 3.6;
/// Position-loop bandwidth of the default tuning (Hz).
pub const TUNING_BANDWIDTH_HZ: f64 = 40.0;
/// Damping ratio of the default tuning.
pub const TUNING_DAMPING: f64 = 0.7;

/// The PID's parameters and defaults (the same as scripts/pid.rhai's `params()`).
pub fn pid_defaults() -> Params {
    let w = 2.0 * PI * TUNING_BANDWIDTH_HZ;
    let kp = TUNING_MASS_KG * w * w;
    let kd = 2.0 * TUNING_DAMPING * TUNING_MASS_KG * w;
    Params::from_numbers(&[
        ("kp_n_per_m", kp),
        ("ki_n_per_m_s", kp * w / 10.0),
        ("kd_n_s_per_m", kd),
        ("kvff_n_s_per_m", kd),
        ("kaff_n_s2_per_m", 0.0),
        ("integral_limit_n", 50.0),
        ("velocity_filter_hz", 0.0),
    ])
}

impl PidGains {
    /// The gains from the parameters of the same names; the error names a missing one or one that
    /// is not a number.
    pub fn from_params(p: &Params) -> Result<PidGains, crate::params::ParamError> {
        Ok(PidGains {
            kp_n_per_m: p.number("kp_n_per_m")?,
            ki_n_per_m_s: p.number("ki_n_per_m_s")?,
            kd_n_s_per_m: p.number("kd_n_s_per_m")?,
            kvff_n_s_per_m: p.number("kvff_n_s_per_m")?,
            kaff_n_s2_per_m: p.number("kaff_n_s2_per_m")?,
            integral_limit_n: p.number("integral_limit_n")?,
            velocity_filter_hz: p.number("velocity_filter_hz")?,
        })
    }
}

/// The PID's state: the integral of the error (m s) and the filtered velocity (m/s).
#[derive(Clone, Debug)]
pub struct Pid {
    /// The gains, read from the parameters when built.
    pub gains: PidGains,
    integral_m_s: Vector6<f64>,
    velocity_m_per_s: Vector6<f64>,
}

impl Pid {
    /// A PID with the gains of `params`, its integral and filtered velocity zero. Fails, as
    /// `native:pid`, on a gain that is missing or not a number.
    pub fn new(params: &Params) -> Result<Pid, ControlError> {
        Pid::of("native:pid", params)
    }

    /// As [`Pid::new`], for the controller `controller` that the PID is part of: its name is
    /// the one a refused gain is reported under.
    pub fn of(controller: &str, params: &Params) -> Result<Pid, ControlError> {
        let gains = PidGains::from_params(params).map_err(|reason| ControlError::Param {
            controller: controller.into(),
            reason,
        })?;
        Ok(Pid {
            gains,
            integral_m_s: Vector6::zeros(),
            velocity_m_per_s: Vector6::zeros(),
        })
    }

    /// The servo law's force for this tick (N), updating the integral and the velocity filter.
    pub fn force(&mut self, obs: &Observation) -> Vector6<f64> {
        let g = &self.gains;
        let r = &obs.reference;
        let e = r.q_m - obs.q_m;
        self.velocity_m_per_s = if g.velocity_filter_hz > 0.0 {
            let alpha = 1.0 - (-2.0 * PI * g.velocity_filter_hz * obs.dt_s).exp();
            self.velocity_m_per_s + (obs.q_dot_m_per_s - self.velocity_m_per_s) * alpha
        } else {
            obs.q_dot_m_per_s
        };
        let i_max = if g.ki_n_per_m_s > 0.0 {
            g.integral_limit_n / g.ki_n_per_m_s
        } else {
            0.0
        };
        let mut force = Vector6::zeros();
        for k in 0..6 {
            let rest = g.kp_n_per_m * e[k] - g.kd_n_s_per_m * self.velocity_m_per_s[k]
                + g.kvff_n_s_per_m * r.q_dot_m_per_s[k]
                + g.kaff_n_s2_per_m * r.q_ddot_m_per_s2[k];
            let candidate = (self.integral_m_s[k] + e[k] * obs.dt_s).clamp(-i_max, i_max);
            let u = rest + g.ki_n_per_m_s * candidate;
            // Anti-windup: while the output is past the chain's limit, integrate only back from it.
            if u.abs() > obs.chain.force_limit_n && u * e[k] > 0.0 {
                force[k] = rest + g.ki_n_per_m_s * self.integral_m_s[k];
            } else {
                self.integral_m_s[k] = candidate;
                force[k] = u;
            }
        }
        force
    }
}

impl Controller for Pid {
    fn name(&self) -> &str {
        "native:pid"
    }

    fn step(&mut self, obs: &Observation) -> Result<Command, ControlError> {
        Ok(Command {
            feedback_n: self.force(obs),
            feedforward_n: Vector6::zeros(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::Platform;
    use sim_model::dynamics::task_space_terms;

    /// The tuning mass is the model's: the diagonal of the joint-space mass matrix
    /// J^-T M_X J^-1 at home. All six are 3.595 kg by symmetry; 2 % is the rounding of the constant.
    #[test]
    fn tuning_mass_is_the_effective_slider_mass_at_home() {
        let p = Platform::default_platform().expect("platform");
        let t = task_space_terms(&p, &p.home(), &Vector6::zeros()).expect("terms");
        let j_inv = t.jacobian.try_inverse().expect("regular at home");
        let m_q = j_inv.transpose() * t.mass_matrix_x * j_inv;
        for i in 0..6 {
            let m = m_q[(i, i)];
            assert!(
                (m - TUNING_MASS_KG).abs() < 0.02 * TUNING_MASS_KG,
                "slider {} effective mass {m} kg",
                i + 1
            );
        }
    }
}
