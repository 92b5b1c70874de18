//! The Rhai host: compiles a controller script once, sandboxes it, and runs its `init` and `step`.
//!
//! A controller script defines three functions (scripts/README.md walks through one):
//! - `fn params()` returns a map of parameter defaults (numbers, booleans, text, or
//!   `choice(default, [allowed, ...])` for text with a fixed set of values);
//! - `fn init(p)` returns the controller's state (any value, usually a map), given the parameters
//!   with overrides applied; `servo_period_s()` is the period the run will tick at;
//! - `fn step(obs, p)` is called every servo tick with the [`Observation`] and the parameters; the
//!   state is `this`; it returns a `command(feedback_n, feedforward_n)`, a Vec6 or an array of six
//!   forces (feedback only), or a map `#{ feedback_n, feedforward_n }` (feedforward_n optional).
//!
//! The script's top level runs once, when the controller starts; it is never re-run per tick, and
//! its variables are not visible inside functions. Every call runs in the sandbox (`crate::sandbox`): no
//! clock, files, network or modules, strict variables, a per-call budget of operations (callbacks
//! included) and wall-clock time, bounded data, and a panic caught as an error, so that a runaway
//! stops with an error naming the script, the line and the simulated time.

use rhai::{AST, CallFnOptions, Dynamic, Map, Position, Scope};
use sim_control::{Command, ControlError, Controller, Observation, Params, Plan};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use crate::api::{ServoPeriod, register_run};
use crate::command::command;
use crate::errors::{Known, held_error, parse_error, script_error, stop_error};
use crate::params::{Declared, params_to_map};
use crate::sandbox::held::{MAX_HELD_BYTES, held_bytes};
use crate::sandbox::{Sandbox, Stop};

/// The controllers shipped in `scripts/`, built in so that `--controller pid` works anywhere.
pub const BUILTIN_SCRIPTS: [(&str, &str); 5] = [
    ("pid", include_str!("../../../scripts/pid.rhai")),
    (
        "feedforward",
        include_str!("../../../scripts/feedforward.rhai"),
    ),
    ("fuzzy_smc", include_str!("../../../scripts/fuzzy_smc.rhai")),
    (
        "computed_torque",
        include_str!("../../../scripts/computed_torque.rhai"),
    ),
    ("pmac", include_str!("../../../scripts/pmac.rhai")),
];

/// A compiled controller script.
#[derive(Clone, Debug)]
pub struct Script {
    /// The name in messages: the file as given, or `scripts/pid.rhai (built in)`.
    pub name: String,
    ast: Arc<AST>,
    /// The source, to name what a failing expression reads from.
    source: Arc<str>,
}

impl Script {
    /// Compiles `source`; `name` is used in every message.
    pub fn compile(name: &str, source: &str) -> Result<Script, ControlError> {
        let sandbox = Sandbox::new(name);
        let ast = sandbox
            .engine
            .compile(source)
            .map_err(|e| parse_error(name, source, &e))?;
        for (f, args) in [("params", 0), ("init", 1), ("step", 2)] {
            if !ast
                .iter_functions()
                .any(|m| m.name == f && m.params.len() == args)
            {
                let shape = ["fn params()", "fn init(p)", "fn step(obs, p)"][args];
                return Err(script_error(
                    name,
                    Position::NONE,
                    format!("a controller script must define `{shape}`"),
                    None,
                ));
            }
        }
        Ok(Script {
            name: name.to_string(),
            ast: Arc::new(ast),
            source: source.into(),
        })
    }

    /// Loads and compiles a script file.
    pub fn load(path: &Path) -> Result<Script, ControlError> {
        let name = path.display().to_string();
        let source = sim_model::files::read_bounded(path, sim_model::files::MAX_SCRIPT_BYTES)
            .map_err(|e| script_error(&name, Position::NONE, format!("cannot read: {e}"), None))?;
        Script::compile(&name, &source)
    }

    /// A shipped script by name (`pid`, `feedforward`, `fuzzy_smc`, `computed_torque`).
    pub fn builtin(name: &str) -> Option<Result<Script, ControlError>> {
        BUILTIN_SCRIPTS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, src)| Script::compile(&format!("scripts/{n}.rhai (built in)"), src))
    }

    /// The source text this script was compiled from, exactly.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The script's parameters and their defaults, from its `params()`.
    pub fn defaults(&self) -> Result<Params, ControlError> {
        self.declarations().map(|d| d.params)
    }

    /// The allowed values of each text parameter `params()` declares with `choice`.
    pub fn allowed_values(&self) -> Result<BTreeMap<String, Vec<String>>, ControlError> {
        let declared = self.declarations()?;
        Ok(declared
            .choices
            .into_iter()
            .map(|(k, c)| (k, c.allowed))
            .collect())
    }

    /// What `params()` declares (it runs without the top level, before any run exists).
    fn declarations(&self) -> Result<Declared, ControlError> {
        let sandbox = Sandbox::new(&self.name);
        let known = Known {
            name: &self.name,
            source: &self.source,
            engine: &sandbox.engine,
            params: None,
            state: None,
        };
        let options = CallFnOptions::new().eval_ast(false);
        let value: Dynamic = sandbox
            .call(|e| e.call_fn_with_options(options, &mut Scope::new(), &self.ast, "params", ()))
            .map_err(|stop| stop_error(&known, "params()", &stop, None))?;
        held_bytes([&value], MAX_HELD_BYTES)
            .map_err(|m| held_error(&self.name, "params() returned", m, None))?;
        let Some(map) = value.try_cast::<Map>() else {
            return Err(script_error(
                &self.name,
                Position::NONE,
                "params() must return a map of parameter defaults, e.g. #{ kp_n_per_m: 2e5 }"
                    .into(),
                None,
            ));
        };
        Declared::from_map(map)
            .map_err(|e| script_error(&self.name, Position::NONE, e.to_string(), None))
    }
}

/// A script running as a controller: its engine (with the run's model and plan), its parameters
/// and its state.
pub struct ScriptController {
    name: String,
    sandbox: Sandbox,
    ast: Arc<AST>,
    source: Arc<str>,
    /// The top level's variables: not visible to functions, kept for the run as Rhai keeps them.
    scope: Scope<'static>,
    params: Dynamic,
    /// The parameters the script declares, with their kinds and allowed values.
    declared: Declared,
    /// The names the script gives its parameters map (init's and step's argument), for messages.
    params_names: Vec<String>,
    /// The values `params` holds now.
    current: Params,
    state: Dynamic,
    period: ServoPeriod,
    /// After a panic, the error every later call returns: the state may be half-updated.
    failed: Option<ControlError>,
}

impl ScriptController {
    /// Starts `script` along `plan` with `params` (from [`Script::defaults`], overrides applied):
    /// runs its top level and `init(p)`. Every parameter must be one the script declares, and a
    /// text declared with `choice` one of its values. `servo_period_s()` is not known in `init`;
    /// prefer [`ScriptController::with_servo_period`].
    pub fn new(
        script: &Script,
        params: &Params,
        plan: Arc<Plan>,
    ) -> Result<ScriptController, ControlError> {
        ScriptController::start(script, params, plan, ServoPeriod::default())
    }

    /// As [`ScriptController::new`], for a run ticking every `dt_s` seconds: `servo_period_s()`
    /// gives it in `init` (to design a filter) as in `step`.
    pub fn with_servo_period(
        script: &Script,
        params: &Params,
        plan: Arc<Plan>,
        dt_s: f64,
    ) -> Result<ScriptController, ControlError> {
        ScriptController::start(script, params, plan, ServoPeriod::known(dt_s))
    }

    fn start(
        script: &Script,
        params: &Params,
        plan: Arc<Plan>,
        period: ServoPeriod,
    ) -> Result<ScriptController, ControlError> {
        let declared = script.declarations()?;
        check(&script.name, &declared, params)?;
        let mut sandbox = Sandbox::new(&script.name);
        register_run(&mut sandbox.engine, plan, period.clone());
        let params_names = script
            .ast
            .iter_functions()
            .filter_map(|f| match (f.name, f.params.as_slice()) {
                ("init", [p]) | ("step", [_, p]) => Some(p.to_string()),
                _ => None,
            })
            .collect();
        let mut c = ScriptController {
            name: script.name.clone(),
            sandbox,
            ast: script.ast.clone(),
            source: script.source.clone(),
            scope: Scope::new(),
            params: Dynamic::from_map(params_to_map(params)),
            declared,
            params_names,
            current: params.clone(),
            state: Dynamic::UNIT,
            period,
            failed: None,
        };
        // The top level runs once, here (an `import` fails here, for one); never per tick.
        let (scope, ast) = (&mut c.scope, &c.ast);
        let top = c.sandbox.call(|e| e.run_ast_with_scope(scope, ast));
        c.stopped(top, "the top level", None)?;
        let kept = held_bytes(c.scope.iter_raw().map(|(_, _, v)| v), MAX_HELD_BYTES);
        kept.map_err(|m| held_error(&c.name, "the top level's variables hold", m, None))?;
        let options = CallFnOptions::new().eval_ast(false);
        let (scope, ast, p) = (&mut c.scope, &c.ast, c.params.clone());
        let state = c
            .sandbox
            .call(|e| e.call_fn_with_options::<Dynamic>(options, scope, ast, "init", (p,)));
        c.state = c.stopped(state, "init()", None)?;
        held_bytes([&c.state], MAX_HELD_BYTES)
            .map_err(|m| held_error(&c.name, "init() returned a state that holds", m, None))?;
        Ok(c)
    }

    /// The controller's state as the script left it (for tests and the viewer).
    pub fn state(&self) -> &Dynamic {
        &self.state
    }

    fn known(&self) -> Known<'_> {
        Known {
            name: &self.name,
            source: &self.source,
            engine: &self.sandbox.engine,
            params: Some((&self.declared.params, &self.params_names)),
            state: Some(&self.state),
        }
    }

    /// The value of a call, or the error that stopped it; after a panic every later call fails.
    fn stopped<T>(
        &mut self,
        result: Result<T, Stop>,
        called: &str,
        time_s: Option<f64>,
    ) -> Result<T, ControlError> {
        result.map_err(|stop| {
            let err = stop_error(&self.known(), called, &stop, time_s);
            if matches!(stop, Stop::Panic(_)) {
                self.failed = Some(err.clone());
            }
            err
        })
    }
}

/// `params` against the declaration: names and kinds, then the allowed values.
fn check(name: &str, declared: &Declared, params: &Params) -> Result<(), ControlError> {
    declared
        .check_kinds(params)
        .map_err(|reason| ControlError::Param {
            controller: name.to_string(),
            reason,
        })?;
    declared
        .check_choices(params)
        .map_err(|reason| ControlError::Param {
            controller: name.to_string(),
            reason,
        })
}

impl Controller for ScriptController {
    fn name(&self) -> &str {
        &self.name
    }

    /// Scripts read `p` on every `step`, so new values take effect at the next tick with the
    /// state kept; names not given keep their values. Every name must be declared, with the kind
    /// it was declared with, and a choice one of its values.
    fn set_params(&mut self, params: &Params) -> Result<(), ControlError> {
        check(&self.name, &self.declared, params)?;
        let mut current = self.current.clone();
        for (k, v) in &params.0 {
            current.0.insert(k.clone(), v.clone());
        }
        let map = Sandbox::guarded(|| Dynamic::from_map(params_to_map(&current)))
            .map_err(|m| stop_error(&self.known(), "set_params", &Stop::Panic(m), None))?;
        self.params = map;
        self.current = current;
        Ok(())
    }

    fn step(&mut self, obs: &Observation) -> Result<Command, ControlError> {
        if let Some(err) = &self.failed {
            return Err(err.clone());
        }
        self.period.set(obs.dt_s);
        let (scope, ast, state) = (&mut self.scope, &self.ast, &mut self.state);
        let args = (obs.clone(), self.params.clone());
        let out = self.sandbox.call(|e| {
            let options = CallFnOptions::new().eval_ast(false).bind_this_ptr(state);
            e.call_fn_with_options::<Dynamic>(options, scope, ast, "step", args)
        });
        let out = self.stopped(out, "step()", Some(obs.time_s))?;
        let time_s = Some(obs.time_s);
        held_bytes([&self.state], MAX_HELD_BYTES).map_err(|m| {
            held_error(
                &self.name,
                "step() left the state `this` holding",
                m,
                time_s,
            )
        })?;
        held_bytes([&out], MAX_HELD_BYTES)
            .map_err(|m| held_error(&self.name, "step() returned", m, time_s))?;
        command(&self.name, out, obs.time_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::{Axis, Motion, Platform};

    fn plan() -> Arc<Plan> {
        let p = Platform::default_platform().expect("platform");
        let m = Motion::sine(p.home(), Axis::Z, 0.01, 0.5, 0.0);
        Arc::new(Plan::new(p, m, 0.0))
    }

    fn observation(plan: &Plan, time_s: f64) -> Observation {
        let reference = plan.at(time_s).expect("reference");
        Observation {
            time_s,
            dt_s: 0.4e-3,
            chain: sim_control::ChainLimits {
                force_limit_n: 108.75,
                force_step_n: 108.75 / 32768.0,
            },
            q_m: reference.q_m,
            q_dot_m_per_s: reference.q_dot_m_per_s,
            reference,
            previous: Command::default(),
        }
    }

    /// The operation limit's comment and scripts/README.md hold: a shipped law's tick is far below
    /// the limit, and its state far below the memory limit.
    #[test]
    fn shipped_laws_need_under_2000_operations_and_2_kb_a_tick() {
        let plan = plan();
        for (name, _) in BUILTIN_SCRIPTS {
            let script = Script::builtin(name).expect("shipped").expect("compiles");
            let params = script.defaults().expect("defaults");
            let mut c = ScriptController::new(&script, &params, plan.clone()).expect("starts");
            let most = (0..300)
                .map(|k| {
                    c.step(&observation(&plan, k as f64 * 0.4e-3))
                        .expect("step");
                    c.sandbox.operations()
                })
                .max()
                .unwrap_or(0);
            assert!(most < 2000, "{name}: {most} operations in a tick");
            let held = held_bytes([&c.state], MAX_HELD_BYTES).expect("small");
            assert!(held < 2048, "{name}: the state holds {held} bytes");
        }
    }

    /// A panic in a native function stops the run as a script error at the tick's time, without
    /// unwinding into the closed loop, and every later tick reports the same error.
    #[test]
    fn a_panic_in_a_native_function_stops_the_run() {
        let source = "fn params() { #{} }\nfn init(p) { #{} }\nfn step(obs, p) { fill(boom()) }\n";
        let script = Script::compile("law.rhai", source).expect("compiles");
        let plan = plan();
        let mut c =
            ScriptController::new(&script, &Params::default(), plan.clone()).expect("starts");
        c.sandbox
            .engine
            .register_fn("boom", || -> f64 { panic!("slider {} has no rail", 7) });
        let err = c.step(&observation(&plan, 0.25)).expect_err("panicked");
        let text = err.to_string();
        assert!(
            text.starts_with("law.rhai: step(): a native function panicked: slider 7 has no rail")
                && text.contains("t = 0.2500 s"),
            "{text}"
        );
        assert_eq!(
            c.step(&observation(&plan, 0.5)).expect_err("still failed"),
            err
        );
    }
}
