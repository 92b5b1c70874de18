//! Task-space computed torque (twin of `scripts/computed_torque.rhai`; the law is documented there).

use nalgebra::Vector6;
use sim_model::dynamics::inverse_dynamics;
use sim_model::kinematics::{
    forward_kinematics, inverse_kinematics, jacobian, twist_from_pose_rates,
};
use sim_model::{KinematicsError, Platform};
use std::f64::consts::PI;

use crate::command::{Command, ControlError, Controller, Observation};
use crate::params::{ParamError, Params};
use crate::plan::Plan;

const NAME: &str = "native:computed_torque";

/// The parameters and defaults of scripts/computed_torque.rhai.
pub fn computed_torque_defaults() -> Params {
    let w = 2.0 * PI * 25.0;
    Params::from_numbers(&[
        ("kp_per_s2", w * w),
        ("kd_per_s", 2.0 * 0.8 * w),
        ("model_mass_error", 0.0),
    ])
}

/// The computed-torque controller's state: its model and the last pose forward kinematics found.
pub struct ComputedTorque {
    kp: f64,
    kd: f64,
    model: Platform,
    pose: Vector6<f64>,
}

fn param_error(reason: ParamError) -> ControlError {
    ControlError::Param {
        controller: NAME.into(),
        reason,
    }
}

impl ComputedTorque {
    /// The controller with `params` (`kp_per_s2`, `kd_per_s`, `model_mass_error`), its model the
    /// plan's platform with that mass error, its pose estimate starting at the reference's at t = 0.
    /// Fails on a missing or invalid parameter, or a start pose out of reach.
    pub fn new(params: &Params, plan: &Plan) -> Result<ComputedTorque, ControlError> {
        let n = |k: &str| params.number(k).map_err(param_error);
        let model = super::model_with_mass_error(NAME, n("model_mass_error")?, plan)?;
        let start = plan.at(0.0).map_err(|reason| ControlError::Model {
            controller: NAME.into(),
            reason,
            time_s: 0.0,
        })?;
        Ok(ComputedTorque {
            kp: n("kp_per_s2")?,
            kd: n("kd_per_s")?,
            model,
            pose: start.pose,
        })
    }

    fn law(&mut self, obs: &Observation) -> Result<Command, KinematicsError> {
        let r = &obs.reference;
        let pose = forward_kinematics(&self.model, &obs.q_m, &self.pose)?;
        self.pose = pose;
        let cfg = inverse_kinematics(&self.model, &pose)?;
        let twist =
            jacobian(&cfg)
                .lu()
                .solve(&obs.q_dot_m_per_s)
                .ok_or(KinematicsError::Singular {
                    leg: 0,
                    min_leg_rail_cos: 0.0,
                })?;
        let e_x = twist_from_pose_rates(&pose, &(r.pose - pose));
        let a_cmd = r.accel + (r.twist - twist) * self.kd + e_x * self.kp;
        let total = inverse_dynamics(&self.model, &pose, &twist, &a_cmd)?;
        let feedforward = inverse_dynamics(&self.model, &pose, &twist, &r.accel)?;
        Ok(Command {
            feedback_n: total - feedforward,
            feedforward_n: feedforward,
        })
    }
}

impl Controller for ComputedTorque {
    fn name(&self) -> &str {
        NAME
    }

    fn step(&mut self, obs: &Observation) -> Result<Command, ControlError> {
        self.law(obs).map_err(|reason| ControlError::Model {
            controller: NAME.into(),
            reason,
            time_s: obs.time_s,
        })
    }
}
