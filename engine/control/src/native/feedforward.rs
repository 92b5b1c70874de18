//! PID plus inverse-dynamics force feedforward (twin of `scripts/feedforward.rhai`), in two modes.
//!
//! - `paper`: as the paper's Turbo PMAC did it. The planned pose is sampled every `segment_s`
//!   (50 ms) at knots t_i = i T of run time (the hold before the motion is part of the move); the
//!   PVT SPLINE1 move through those points passes the knots at the uniform-spline waypoints WP_i = (P_(i-1) + 4 P_i + P_(i+1)) / 6 (eq. 26), with pose rate
//!   (P_(i+1) - P_(i-1)) / 2T and pose acceleration (P_(i+1) - 2 P_i + P_(i-1)) / T^2 (the uniform
//!   cubic B-spline's own derivatives at its knots). The host computes the inverse dynamics at each
//!   waypoint; the force is interpolated linearly to the servo rate and delayed by `delay_samples`
//!   servo periods (3 in the paper, to line it up with the slider positions).
//! - `full_rate`: the inverse dynamics of the reference at every servo period, no delay.
//!
//! The controller's model is the platform with relative mass errors: `model_mass_error` on every
//! body and `model_payload_error` on the payload on top of it ((1 + a)(1 + b)).

use nalgebra::Vector6;
use sim_model::Platform;
use sim_model::dynamics::inverse_dynamics;
use sim_model::kinematics::{accel_from_pose_rates, twist_from_pose_rates};

use super::pid::{Pid, pid_defaults};
use crate::command::{Command, ControlError, Controller, Observation};
use crate::model_errors::ModelErrors;
use crate::params::{Param, ParamError, Params};
use crate::plan::Plan;

/// How the feedforward is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeedforwardMode {
    /// `paper`: inverse dynamics at the spline waypoints every `segment_s`, interpolated linearly
    /// and delayed by `delay_samples` servo periods, as the paper's host did it.
    Paper,
    /// `full_rate`: inverse dynamics of the reference at every servo tick, no delay.
    FullRate,
}

/// The feedforward controller's parameters: the PID's and its own (same as the script's `params()`).
pub fn feedforward_defaults() -> Params {
    let mut p = pid_defaults();
    p.0.insert("mode".into(), Param::Text("paper".into()));
    for (k, v) in [
        ("segment_s", 0.05),
        ("delay_samples", 3.0),
        ("model_mass_error", 0.0),
        ("model_payload_error", 0.0),
    ] {
        p.0.insert(k.into(), Param::Number(v));
    }
    p
}

/// The model-based force feedforward alone, as the paper's host computes it (`paper`) or at every
/// servo tick (`full_rate`); used by [`Feedforward`] and by the PMAC servo.
pub struct ModelFeedforward {
    name: &'static str,
    mode: FeedforwardMode,
    model: Platform,
    plan: Plan,
    segment_s: f64,
    delay_s: f64,
    /// The knot index of `knots` and the waypoint forces at knots i and i + 1 (N).
    knots: Option<(i64, Vector6<f64>, Vector6<f64>)>,
}

/// The mode of a `mode` parameter.
pub fn feedforward_mode(name: &str, text: &str) -> Result<FeedforwardMode, ControlError> {
    match text {
        "paper" => Ok(FeedforwardMode::Paper),
        "full_rate" => Ok(FeedforwardMode::FullRate),
        other => Err(ControlError::Param {
            controller: name.into(),
            reason: ParamError::WrongKind {
                name: "mode".into(),
                expected: "\"paper\" or \"full_rate\"",
                found: other.into(),
            },
        }),
    }
}

impl ModelFeedforward {
    /// The feedforward of controller `name` in `mode`, its model the plan's platform with the
    /// mass errors of `params` (`model_mass_error`, `model_payload_error`), its paper-mode timing
    /// `segment_s` and `delay_samples` servo periods of `dt_s`.
    pub fn new(
        name: &'static str,
        mode: FeedforwardMode,
        params: &Params,
        plan: &Plan,
        dt_s: f64,
    ) -> Result<ModelFeedforward, ControlError> {
        let param_error = |reason| ControlError::Param {
            controller: name.into(),
            reason,
        };
        let number = |n| params.number(n).map_err(param_error);
        let a = super::check_mass_error(name, "model_mass_error", number("model_mass_error")?)?;
        let b =
            super::check_mass_error(name, "model_payload_error", number("model_payload_error")?)?;
        let mut errors = ModelErrors::uniform(a);
        errors.payload = (1.0 + a) * (1.0 + b) - 1.0;
        let model = super::model_with(name, errors, plan)?;
        let segment_s = number("segment_s")?;
        if segment_s <= 0.0 {
            return Err(param_error(ParamError::WrongKind {
                name: "segment_s".into(),
                expected: "a positive time",
                found: segment_s.to_string(),
            }));
        }
        Ok(ModelFeedforward {
            name,
            mode,
            model,
            plan: plan.clone(),
            segment_s,
            delay_s: number("delay_samples")?.round() * dt_s,
            knots: None,
        })
    }

    /// The inverse-dynamics force at the spline waypoint of knot `i` (N), from the programmed
    /// poses (what the host sends, not the servo's spline through them).
    fn knot_force(&self, i: i64, time_s: f64) -> Result<Vector6<f64>, ControlError> {
        let t = self.segment_s;
        let at = |k: i64| self.plan.programmed_pose(k as f64 * t);
        let (pm, p0, pp) = (at(i - 1), at(i), at(i + 1));
        let wp = (pm + p0 * 4.0 + pp) / 6.0;
        let rate = (pp - pm) / (2.0 * t);
        let acc = (pp - p0 * 2.0 + pm) / (t * t);
        let twist = twist_from_pose_rates(&wp, &rate);
        let accel = accel_from_pose_rates(&wp, &rate, &acc);
        inverse_dynamics(&self.model, &wp, &twist, &accel).map_err(|e| self.model_error(e, time_s))
    }

    fn model_error(&self, reason: sim_model::KinematicsError, time_s: f64) -> ControlError {
        ControlError::Model {
            controller: self.name.into(),
            reason,
            time_s,
        }
    }

    /// The feedforward force at this tick (N).
    pub fn force(&mut self, obs: &Observation) -> Result<Vector6<f64>, ControlError> {
        let r = &obs.reference;
        match self.mode {
            FeedforwardMode::FullRate => inverse_dynamics(&self.model, &r.pose, &r.twist, &r.accel)
                .map_err(|e| self.model_error(e, obs.time_s)),
            FeedforwardMode::Paper => {
                let s = (obs.time_s - self.delay_s) / self.segment_s;
                let i = s.floor() as i64;
                let u = s - i as f64;
                let (lo, hi) = match self.knots {
                    Some((k, lo, hi)) if k == i => (lo, hi),
                    Some((k, _, hi)) if k + 1 == i => (hi, self.knot_force(i + 1, obs.time_s)?),
                    _ => (
                        self.knot_force(i, obs.time_s)?,
                        self.knot_force(i + 1, obs.time_s)?,
                    ),
                };
                self.knots = Some((i, lo, hi));
                Ok(lo * (1.0 - u) + hi * u)
            }
        }
    }
}

/// PID plus force feedforward; see the module docs.
pub struct Feedforward {
    pid: Pid,
    feedforward: ModelFeedforward,
}

const NAME: &str = "native:feedforward";

impl Feedforward {
    /// The controller with `params` (the PID's, `mode`, `segment_s`, `delay_samples`,
    /// `model_mass_error`, `model_payload_error`) along `plan` at servo period `dt_s` (s). Fails on a
    /// missing or invalid parameter.
    pub fn new(params: &Params, plan: &Plan, dt_s: f64) -> Result<Feedforward, ControlError> {
        let text = params.text("mode").map_err(|reason| ControlError::Param {
            controller: NAME.into(),
            reason,
        })?;
        let mode = feedforward_mode(NAME, text)?;
        Ok(Feedforward {
            pid: Pid::of(NAME, params)?,
            feedforward: ModelFeedforward::new(NAME, mode, params, plan, dt_s)?,
        })
    }
}

impl Controller for Feedforward {
    fn name(&self) -> &str {
        NAME
    }

    fn step(&mut self, obs: &Observation) -> Result<Command, ControlError> {
        Ok(Command {
            feedback_n: self.pid.force(obs),
            feedforward_n: self.feedforward.force(obs)?,
        })
    }
}
