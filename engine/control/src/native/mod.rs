//! Native Rust twins of the shipped Rhai controllers in `scripts/`: the same law, the same parameter
//! names and defaults, so a test can hold a script to its twin (1e-9 N) and a benchmark can show
//! what the interpreter costs.

mod computed_torque;
mod feedforward;
mod fuzzy_smc;
mod pid;
mod pmac;

pub use computed_torque::{ComputedTorque, computed_torque_defaults};
pub use feedforward::{Feedforward, FeedforwardMode, ModelFeedforward, feedforward_defaults};
pub use fuzzy_smc::{FuzzySmc, fuzzy_smc_defaults};
pub use pid::{Pid, PidGains, pid_defaults};
pub use pmac::{Pmac, PmacGains, pmac_defaults};

use sim_model::Platform;

use crate::command::{ControlError, Controller};
use crate::model_errors::{ModelErrors, ModelErrorsError};
use crate::params::{ParamError, Params};
use crate::plan::Plan;

/// The model a native controller uses: the plan's platform with `errors` applied. An error of -1 or
/// below is refused as controller's parameter `model_mass_error`.
fn model_with(
    controller: &str,
    errors: ModelErrors,
    plan: &Plan,
) -> Result<Platform, ControlError> {
    // The controllers check their mass-error parameters first ([`check_mass_error`]): what
    // fails here is a body the parameters do not name, e.g. a payload error that a mass error
    // and a payload error combine to.
    errors
        .apply(&plan.platform)
        .map_err(|e| ControlError::Param {
            controller: controller.into(),
            reason: match e {
                ModelErrorsError::Factor { body, found } => ParamError::WrongKind {
                    name: format!("the model's {} mass", body.name()),
                    expected: "a relative error above -1",
                    found: found.to_string(),
                },
                ModelErrorsError::Platform(e) => ParamError::Model(e),
            },
        })
}

/// The controller's model with one relative error on every body's mass, its parameter
/// `model_mass_error` checked first.
fn model_with_mass_error(
    controller: &str,
    error: f64,
    plan: &Plan,
) -> Result<Platform, ControlError> {
    let error = check_mass_error(controller, "model_mass_error", error)?;
    model_with(controller, ModelErrors::uniform(error), plan)
}

/// Parameter `name` (a relative mass error of the controller's model), refused by its own name
/// unless it is above -1.
fn check_mass_error(controller: &str, name: &str, value: f64) -> Result<f64, ControlError> {
    if ModelErrors::is_valid(value) {
        Ok(value)
    } else {
        Err(ControlError::Param {
            controller: controller.into(),
            reason: ParamError::WrongKind {
                name: name.into(),
                expected: "a relative error above -1 (e.g. -0.2 for a model 20 % light)",
                found: value.to_string(),
            },
        })
    }
}

/// Names of the native controllers, as `native:<name>` on the command line.
pub const NATIVE_CONTROLLERS: [&str; 5] =
    ["pid", "feedforward", "fuzzy_smc", "computed_torque", "pmac"];

/// The default parameters of native controller `name`.
pub fn defaults(name: &str) -> Option<Params> {
    match name {
        "pid" => Some(pid_defaults()),
        "feedforward" => Some(feedforward_defaults()),
        "fuzzy_smc" => Some(fuzzy_smc_defaults()),
        "computed_torque" => Some(computed_torque_defaults()),
        "pmac" => Some(pmac_defaults()),
        _ => None,
    }
}

/// Builds native controller `name` with `params` (its defaults with any overrides) along `plan`.
pub fn build(
    name: &str,
    params: &Params,
    plan: &Plan,
    dt_s: f64,
) -> Result<Option<Box<dyn Controller + Send>>, ControlError> {
    Ok(match name {
        "pid" => Some(Box::new(Pid::new(params)?)),
        "feedforward" => Some(Box::new(Feedforward::new(params, plan, dt_s)?)),
        "fuzzy_smc" => Some(Box::new(FuzzySmc::new(params, plan)?)),
        "computed_torque" => Some(Box::new(ComputedTorque::new(params, plan)?)),
        "pmac" => Some(Box::new(Pmac::new(params, plan, dt_s)?)),
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::{Axis, Motion};

    /// A model mass error below -1 is refused by the parameter that carries it, for every
    /// controller with a model: the payload's by model_payload_error, not by the mass error.
    #[test]
    fn a_mass_error_below_minus_one_is_named_by_its_parameter() {
        let p = Platform::default_platform().expect("platform");
        let m = Motion::sine(p.home(), Axis::Z, 0.01, 0.5, 0.0);
        let plan = Plan::new(p, m, 0.0);
        for (controller, name) in [
            ("feedforward", "model_payload_error"),
            ("feedforward", "model_mass_error"),
            ("pmac", "model_payload_error"),
            ("fuzzy_smc", "model_mass_error"),
            ("computed_torque", "model_mass_error"),
        ] {
            let mut params = defaults(controller).expect("a native controller");
            let mut set = vec![format!("{name}=-1.5")];
            if controller == "pmac" {
                // Its model exists only with its feedforward on.
                set.push("feedforward=paper".into());
            }
            params.apply(&set).expect("a number is a number");
            let e = match build(controller, &params, &plan, 0.5e-3) {
                Ok(_) => panic!("{controller} {name}: accepted"),
                Err(e) => e.to_string(),
            };
            assert!(
                e.contains(&format!("parameter `{name}`")) && e.contains("-1.5"),
                "{controller}: {e}"
            );
        }
    }

    /// A PID gain of the wrong kind is refused under the name of the controller it was given to:
    /// feedforward's PID is its own, not `native:pid`.
    #[test]
    fn a_bad_pid_gain_is_named_by_the_controller_it_was_given_to() {
        let p = Platform::default_platform().expect("platform");
        let plan = Plan::new(
            p.clone(),
            Motion::sine(p.home(), Axis::Z, 0.01, 0.5, 0.0),
            0.0,
        );
        for controller in ["pid", "feedforward"] {
            let mut params = defaults(controller).expect("a native controller");
            params
                .0
                .insert("kp_n_per_m".into(), crate::Param::Text("stiff".into()));
            let e = match build(controller, &params, &plan, 0.5e-3) {
                Ok(_) => panic!("{controller}: accepted"),
                Err(e) => e.to_string(),
            };
            assert!(
                e.starts_with(&format!("native:{controller}: parameter `kp_n_per_m`")),
                "{controller}: {e}"
            );
        }
    }
}
