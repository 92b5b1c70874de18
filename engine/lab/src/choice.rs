//! Which controller to run: a native twin (`native:pid`), a shipped script by name (`pid`) or a
//! script file (`scripts/my_law.rhai`).

use sim_control::native::{self, NATIVE_CONTROLLERS};
use sim_control::{ControlError, Controller, Params, Plan};
use sim_script::{BUILTIN_SCRIPTS, Script, ScriptController};
use std::path::Path;
use std::sync::Arc;

/// A controller, chosen and compiled but not started.
#[derive(Clone, Debug)]
pub enum ControllerChoice {
    /// A native twin from `sim_control::native`, by its name without the `native:` prefix
    /// (`pid`, `pmac`, ...).
    Native(String),
    /// A compiled Rhai script: a shipped one or a file.
    Script(Script),
}

impl ControllerChoice {
    /// Every shipped controller by name, each script followed by its native twin
    /// (`pid`, `native:pid`, ...): what a benchmark or a sweep over all of them takes.
    pub fn shipped_with_twins() -> Vec<String> {
        BUILTIN_SCRIPTS
            .iter()
            .flat_map(|(name, _)| {
                let twin = NATIVE_CONTROLLERS
                    .contains(name)
                    .then(|| format!("native:{name}"));
                std::iter::once(name.to_string()).chain(twin)
            })
            .collect()
    }

    /// `native:NAME`, a shipped script's name (`scripts/NAME.rhai` under the working directory
    /// when there, else the built-in copy: [`sim_model::files::local_copy`]), `builtin:NAME` (the
    /// built-in copy), or a path to a `.rhai` file.
    pub fn parse(spec: &str) -> Result<ControllerChoice, ControlError> {
        if let Some(name) = spec.strip_prefix("native:") {
            if NATIVE_CONTROLLERS.contains(&name) {
                return Ok(ControllerChoice::Native(name.to_string()));
            }
            return Err(ControlError::Script {
                location: spec.to_string(),
                message: format!(
                    "no native controller `{name}`; the native ones are: {}",
                    NATIVE_CONTROLLERS.join(", ")
                ),
                time_s: None,
            });
        }
        let names = || {
            let names: Vec<_> = BUILTIN_SCRIPTS.iter().map(|(n, _)| *n).collect();
            names.join(", ")
        };
        if let Some(name) = spec.strip_prefix(sim_model::files::BUILTIN_PREFIX) {
            return match Script::builtin(name) {
                Some(script) => script.map(ControllerChoice::Script),
                None => Err(ControlError::Script {
                    location: spec.to_string(),
                    message: format!("no built-in controller `{name}`; they are: {}", names()),
                    time_s: None,
                }),
            };
        }
        if let Some(script) = Script::builtin(spec) {
            // The shipped-file rule: scripts/NAME.rhai here, when there, is what runs.
            return match sim_model::files::local_copy(&format!("scripts/{spec}.rhai")) {
                Some(local) => Script::load(&local),
                None => script,
            }
            .map(ControllerChoice::Script);
        }
        let path = Path::new(spec);
        if !path.exists() {
            return Err(ControlError::Script {
                location: spec.to_string(),
                message: format!(
                    "no such file, and not a shipped controller ({}) or native:{}",
                    names(),
                    NATIVE_CONTROLLERS.join(", native:")
                ),
                time_s: None,
            });
        }
        Script::load(path).map(ControllerChoice::Script)
    }

    /// The name in messages and records.
    pub fn name(&self) -> String {
        match self {
            ControllerChoice::Native(n) => format!("native:{n}"),
            ControllerChoice::Script(s) => s.name.clone(),
        }
    }

    /// What the controller runs: a script's source text exactly as compiled, or a native
    /// controller's name (its code is the binary's).
    pub fn source(&self) -> String {
        match self {
            ControllerChoice::Native(n) => format!("native:{n}"),
            ControllerChoice::Script(s) => s.source().to_string(),
        }
    }

    /// The controller's parameters with their defaults.
    pub fn defaults(&self) -> Result<Params, ControlError> {
        match self {
            ControllerChoice::Native(n) => Ok(native::defaults(n).unwrap_or_default()),
            ControllerChoice::Script(s) => s.defaults(),
        }
    }

    /// Starts the controller along `plan` with `params` at servo period `dt_s`.
    pub fn build(
        &self,
        params: &Params,
        plan: &Arc<Plan>,
        dt_s: f64,
    ) -> Result<Box<dyn Controller + Send>, ControlError> {
        match self {
            ControllerChoice::Native(n) => {
                native::build(n, params, plan, dt_s)?.ok_or_else(|| ControlError::Script {
                    location: format!("native:{n}"),
                    message: "no such native controller".into(),
                    time_s: None,
                })
            }
            ControllerChoice::Script(s) => Ok(Box::new(ScriptController::with_servo_period(
                s,
                params,
                plan.clone(),
                dt_s,
            )?)),
        }
    }
}
