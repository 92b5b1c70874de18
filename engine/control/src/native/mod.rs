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
use crate::model_errors::ModelErrors;
use crate::params::{ParamError, Params};
use crate::plan::Plan;

/// The model a native controller uses: the plan's platform with `errors` applied. An error of -1 or
/// below is refused as controller's parameter `model_mass_error`.
fn model_with(
    controller: &str,
    errors: ModelErrors,
    plan: &Plan,
) -> Result<Platform, ControlError> {
    errors
        .apply(&plan.platform)
        .map_err(|found| ControlError::Param {
            controller: controller.into(),
            reason: ParamError::WrongKind {
                name: "model_mass_error".into(),
                expected: "a relative error above -1",
                found,
            },
        })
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
