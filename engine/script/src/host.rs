//! The Rhai host: compiles a controller script once, sandboxes it, and runs its `init` and `step`.
//!
//! A controller script defines three functions (scripts/README.md walks through one):
//! - `fn params()` returns a map of parameter defaults (numbers, booleans, text);
//! - `fn init(p)` returns the controller's state (any value, usually a map), given the parameters
//!   with overrides applied;
//! - `fn step(obs, p)` is called every servo tick with the [`Observation`] and the parameters; the
//!   state is `this`; it returns a `command(feedback_n, feedforward_n)`, a Vec6 or an array of six
//!   forces (feedback only), or a map `#{ feedback_n, feedforward_n }`.
//!
//! The script's top level runs once, when the controller starts; it is never re-run per tick. Sandbox: no file, network
//! or module access (`import` finds nothing, `eval` is disabled), strict variables (an undeclared
//! name is a compile error), and per call a limit on operations, call depth and data sizes, so a
//! runaway loop stops with an error naming the script, the line and the simulated time.

use nalgebra::Vector6;
use rhai::{
    AST, Array, CallFnOptions, Dynamic, Engine, EvalAltResult, Map, ParseError, Position, Scope,
};
use sim_control::{Command, ControlError, Controller, Observation, Param, Params, Plan};
use std::path::Path;
use std::sync::Arc;

use crate::api::{register_core, register_run, vec6_from_array};
use crate::types::Vec6;

/// Operations one call of `init` or `step` may take before it is stopped: a shipped controller
/// needs under 2,000 per tick; a million is half a second of interpretation, unmistakably a runaway.
pub const MAX_OPERATIONS_PER_CALL: u64 = 1_000_000;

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
}

fn script_error(name: &str, pos: Position, message: String, time_s: Option<f64>) -> ControlError {
    let location = match (pos.line(), pos.position()) {
        (Some(l), Some(c)) => format!("{name}:{l}:{c}"),
        (Some(l), None) => format!("{name}:{l}"),
        _ => name.to_string(),
    };
    ControlError::Script {
        location,
        message,
        time_s,
    }
}

/// Rhai's error as `file:line:column: message (in fn ...)`, from the innermost error outwards;
/// `called` names the script function the host called.
fn runtime_error(
    name: &str,
    called: &str,
    err: &EvalAltResult,
    time_s: Option<f64>,
) -> ControlError {
    let mut chain = Vec::new();
    let mut inner = err;
    while let EvalAltResult::ErrorInFunctionCall(f, _, e, _) = inner {
        chain.push(f.clone());
        inner = e;
    }
    let mut message = match inner {
        // Rhai does not say where it stopped; the function called is all that is known.
        EvalAltResult::ErrorTooManyOperations(_) => format!(
            "{called} stopped after {MAX_OPERATIONS_PER_CALL} operations in one call: an endless loop?"
        ),
        other => {
            let text = other.to_string();
            // Rhai appends " (line l, position c)"; the location already says it.
            match text.rfind(" (line ") {
                Some(at) if text.ends_with(')') => text[..at].to_string(),
                _ => text,
            }
        }
    };
    if !chain.is_empty() {
        chain.reverse();
        message.push_str(&format!(" (in fn {})", chain.join(" <- ")));
    }
    script_error(name, inner.position(), message, time_s)
}

pub(crate) fn parse_error_for(name: &str, err: &ParseError) -> ControlError {
    parse_error(name, err)
}

/// An error about the whole script (no position).
pub(crate) fn script_location_error(name: &str, message: String) -> ControlError {
    script_error(name, Position::NONE, message, None)
}

/// A Rhai error from calling `called`, outside a tick.
pub(crate) fn runtime_error_for(name: &str, called: &str, err: &EvalAltResult) -> ControlError {
    runtime_error(name, called, err, None)
}

fn parse_error(name: &str, err: &ParseError) -> ControlError {
    script_error(name, err.1, format!("syntax error: {}", err.0), None)
}

/// A sandboxed engine with the core API (no run-specific functions).
pub(crate) fn sandboxed_engine(name: &str) -> Engine {
    let mut engine = Engine::new();
    engine
        .set_strict_variables(true)
        .set_max_operations(MAX_OPERATIONS_PER_CALL)
        .set_max_call_levels(64)
        .set_max_expr_depths(64, 32)
        .set_max_string_size(10_000)
        .set_max_array_size(10_000)
        .set_max_map_size(1_000)
        .set_module_resolver(rhai::module_resolvers::DummyModuleResolver::new())
        .disable_symbol("eval");
    let tag = name.to_string();
    engine.on_print(move |text| eprintln!("{tag}: {text}"));
    let tag = name.to_string();
    engine.on_debug(move |text, _, pos| eprintln!("{tag}:{pos}: {text}"));
    register_core(&mut engine);
    engine
}

impl Script {
    /// Compiles `source`; `name` is used in every message.
    pub fn compile(name: &str, source: &str) -> Result<Script, ControlError> {
        let engine = sandboxed_engine(name);
        let ast = engine.compile(source).map_err(|e| parse_error(name, &e))?;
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
        })
    }

    /// Loads and compiles a script file.
    pub fn load(path: &Path) -> Result<Script, ControlError> {
        let name = path.display().to_string();
        let source = std::fs::read_to_string(path)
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

    /// The script's parameters and their defaults, from its `params()`.
    pub fn defaults(&self) -> Result<Params, ControlError> {
        let engine = sandboxed_engine(&self.name);
        let options = CallFnOptions::new().eval_ast(false);
        let map: Dynamic = engine
            .call_fn_with_options(options, &mut Scope::new(), &self.ast, "params", ())
            .map_err(|e| runtime_error(&self.name, "params()", &e, None))?;
        let Some(map) = map.try_cast::<Map>() else {
            return Err(script_error(
                &self.name,
                Position::NONE,
                "params() must return a map of parameter defaults, e.g. #{ kp_n_per_m: 2e5 }"
                    .into(),
                None,
            ));
        };
        let mut params = Params::default();
        for (k, v) in map {
            let p = if let Ok(f) = v.as_float() {
                Param::Number(f)
            } else if let Ok(i) = v.as_int() {
                Param::Number(i as f64)
            } else if let Ok(b) = v.as_bool() {
                Param::Bool(b)
            } else if let Ok(s) = v.clone().into_string() {
                Param::Text(s)
            } else {
                return Err(script_error(
                    &self.name,
                    Position::NONE,
                    format!(
                        "params(): `{k}` is {}; a parameter is a number, true/false or text",
                        v.type_name()
                    ),
                    None,
                ));
            };
            params.0.insert(k.to_string(), p);
        }
        Ok(params)
    }
}

/// Every name of `params` is one `declared` has, with the kind it was declared with.
fn check_declared(declared: &Params, params: &Params) -> Result<(), sim_control::ParamError> {
    for (k, v) in &params.0 {
        match declared.0.get(k) {
            None => {
                let mut check = declared.clone();
                return Err(check.set(k, "").expect_err("an undeclared name is refused"));
            }
            Some(d) if std::mem::discriminant(d) != std::mem::discriminant(v) => {
                return Err(sim_control::ParamError::WrongKind {
                    name: k.clone(),
                    expected: d.kind(),
                    found: v.to_string(),
                });
            }
            Some(_) => {}
        }
    }
    Ok(())
}

fn params_to_map(params: &Params) -> Map {
    params
        .0
        .iter()
        .map(|(k, v)| {
            let d = match v {
                Param::Number(x) => Dynamic::from_float(*x),
                Param::Bool(b) => Dynamic::from_bool(*b),
                Param::Text(s) => Dynamic::from(s.clone()),
            };
            (k.as_str().into(), d)
        })
        .collect()
}

/// A script running as a controller: its engine (with the run's model and plan), its parameters
/// and its state.
pub struct ScriptController {
    name: String,
    engine: Engine,
    ast: Arc<AST>,
    scope: Scope<'static>,
    params: Dynamic,
    /// The parameters the script declares, with their kinds (for [`Controller::set_params`]).
    declared: Params,
    /// The values `params` holds now.
    current: Params,
    state: Dynamic,
}

impl ScriptController {
    /// Starts `script` along `plan` with `params` (from [`Script::defaults`], overrides applied):
    /// calls its `init(p)`. Every parameter must be one the script declares.
    pub fn new(
        script: &Script,
        params: &Params,
        plan: Arc<Plan>,
    ) -> Result<ScriptController, ControlError> {
        let declared = script.defaults()?;
        check_declared(&declared, params).map_err(|reason| ControlError::Param {
            controller: script.name.clone(),
            reason,
        })?;
        let mut engine = sandboxed_engine(&script.name);
        register_run(&mut engine, plan);
        let current_params = params.clone();
        let params = Dynamic::from_map(params_to_map(params));
        let mut scope = Scope::new();
        // The top level runs once, here (an `import` fails here, for one); never per tick.
        engine
            .run_ast_with_scope(&mut scope, &script.ast)
            .map_err(|e| runtime_error(&script.name, "the top level", &e, None))?;
        let options = CallFnOptions::new().eval_ast(false);
        let state: Dynamic = engine
            .call_fn_with_options(options, &mut scope, &script.ast, "init", (params.clone(),))
            .map_err(|e| runtime_error(&script.name, "init()", &e, None))?;
        Ok(ScriptController {
            name: script.name.clone(),
            engine,
            ast: script.ast.clone(),
            scope,
            params,
            declared,
            current: current_params,
            state,
        })
    }

    /// The controller's state as the script left it (for tests and the viewer).
    pub fn state(&self) -> &Dynamic {
        &self.state
    }

    fn forces(&self, v: Dynamic, part: &str, time_s: f64) -> Result<Vector6<f64>, ControlError> {
        if let Some(v) = v.clone().try_cast::<Vec6>() {
            return Ok(v.0);
        }
        let wrong =
            |message: String| script_error(&self.name, Position::NONE, message, Some(time_s));
        match v.try_cast::<Array>() {
            Some(a) if a.len() != 6 => Err(ControlError::WrongLength {
                controller: self.name.clone(),
                part: part.to_string(),
                found: a.len(),
                time_s,
            }),
            Some(a) => vec6_from_array(&a, part)
                .map(|v| v.0)
                .map_err(|e| wrong(format!("step() returned {e}"))),
            None => Err(wrong(format!(
                "step(): the {part} forces must be a Vec6 or an array of 6 numbers"
            ))),
        }
    }

    fn command(&self, out: Dynamic, time_s: f64) -> Result<Command, ControlError> {
        if let Some(c) = out.clone().try_cast::<Command>() {
            return Ok(c);
        }
        if let Some(map) = out.clone().try_cast::<Map>() {
            let mut cmd = Command::default();
            for (k, v) in map {
                match k.as_str() {
                    "feedback_n" => cmd.feedback_n = self.forces(v, "feedback", time_s)?,
                    "feedforward_n" => cmd.feedforward_n = self.forces(v, "feedforward", time_s)?,
                    other => {
                        return Err(script_error(
                            &self.name,
                            Position::NONE,
                            format!(
                                "step() returned a map with `{other}`; expected feedback_n and feedforward_n"
                            ),
                            Some(time_s),
                        ));
                    }
                }
            }
            return Ok(cmd);
        }
        if out.is_unit() {
            return Err(script_error(
                &self.name,
                Position::NONE,
                "step() returned nothing; end it with a command, e.g. command(feedback, zeros())"
                    .into(),
                Some(time_s),
            ));
        }
        Ok(Command {
            feedback_n: self.forces(out, "feedback", time_s)?,
            feedforward_n: Vector6::zeros(),
        })
    }
}

impl Controller for ScriptController {
    fn name(&self) -> &str {
        &self.name
    }

    /// Scripts read `p` on every `step`, so new values take effect at the next tick with the
    /// state kept; names not given keep their values. Every name must be declared, with the kind
    /// it was declared with.
    fn set_params(&mut self, params: &Params) -> Result<(), ControlError> {
        check_declared(&self.declared, params).map_err(|reason| ControlError::Param {
            controller: self.name.clone(),
            reason,
        })?;
        for (k, v) in &params.0 {
            self.current.0.insert(k.clone(), v.clone());
        }
        self.params = Dynamic::from_map(params_to_map(&self.current));
        Ok(())
    }

    fn step(&mut self, obs: &Observation) -> Result<Command, ControlError> {
        let options = CallFnOptions::new()
            .eval_ast(false)
            .bind_this_ptr(&mut self.state);
        let out: Dynamic = self
            .engine
            .call_fn_with_options(
                options,
                &mut self.scope,
                &self.ast,
                "step",
                (obs.clone(), self.params.clone()),
            )
            .map_err(|e| runtime_error(&self.name, "step()", &e, Some(obs.time_s)))?;
        self.command(out, obs.time_s)
    }
}
