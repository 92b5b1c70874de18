//! Experiment scripts: a Rhai file whose `fn experiment()` returns a map declaring what to run
//! (experiments/README.md documents the fields). It runs in the same sandbox as a controller, with
//! the same limits per call (its top level, then `experiment()`); its declaration is handed over as
//! JSON for the runner to check field by field.

use rhai::{CallFnOptions, Dynamic, Position, Scope};
use sim_control::ControlError;
use std::path::Path;

use crate::errors::{Known, held_error, parse_error, script_error, stop_error};
use crate::sandbox::Sandbox;
use crate::sandbox::held::{MAX_HELD_BYTES, held_bytes};

/// Evaluates `experiment()` of the script at `path` and returns its declaration as JSON.
pub fn load_experiment(path: &Path) -> Result<serde_json::Value, ControlError> {
    let name = path.display().to_string();
    let source = sim_model::files::read_bounded(path, sim_model::files::MAX_SCRIPT_BYTES)
        .map_err(|e| script_error(&name, Position::NONE, format!("cannot read: {e}"), None))?;
    experiment_from_source(&name, &source)
}

/// Evaluates `experiment()` of `source`; `name` is used in messages.
pub fn experiment_from_source(name: &str, source: &str) -> Result<serde_json::Value, ControlError> {
    let whole = |message: String| script_error(name, Position::NONE, message, None);
    let sandbox = Sandbox::new(name);
    let ast = sandbox
        .engine
        .compile(source)
        .map_err(|e| parse_error(name, source, &e))?;
    if !ast
        .iter_functions()
        .any(|f| f.name == "experiment" && f.params.is_empty())
    {
        return Err(whole(
            "an experiment script must define `fn experiment()` returning a map".into(),
        ));
    }
    let known = Known {
        name,
        source,
        engine: &sandbox.engine,
        params: None,
        state: None,
    };
    let mut scope = Scope::new();
    sandbox
        .call(|e| e.run_ast_with_scope(&mut scope, &ast))
        .map_err(|stop| stop_error(&known, "the top level", &stop, None))?;
    let options = CallFnOptions::new().eval_ast(false);
    let value: Dynamic = sandbox
        .call(|e| e.call_fn_with_options(options, &mut scope, &ast, "experiment", ()))
        .map_err(|stop| stop_error(&known, "experiment()", &stop, None))?;
    held_bytes([&value], MAX_HELD_BYTES)
        .map_err(|m| held_error(name, "experiment() returned", m, None))?;
    if value.clone().try_cast::<rhai::Map>().is_none() {
        return Err(whole(format!(
            "experiment() must return a map, found {}",
            value.type_name()
        )));
    }
    // JSON has no NaN or infinity: converted, they would be null and the field read as missing.
    if let Some((path, x)) = non_finite(&value, "") {
        return Err(whole(format!(
            "experiment(): `{path}` is {x}: expected a finite number"
        )));
    }
    Sandbox::guarded(|| rhai::serde::from_dynamic::<serde_json::Value>(&value))
        .map_err(|m| {
            whole(format!(
                "experiment(): converting the declaration panicked: {m}"
            ))
        })?
        .map_err(|e| whole(format!("experiment(): {e}")))
}

/// The first number in `value` that is NaN or infinite, with its dotted path (`[i]` for an
/// array's element).
fn non_finite(value: &Dynamic, path: &str) -> Option<(String, f64)> {
    if let Some(x) = value.clone().try_cast::<f64>() {
        return (!x.is_finite()).then(|| (path.to_string(), x));
    }
    if let Some(map) = value.read_lock::<rhai::Map>() {
        return map.iter().find_map(|(k, v)| {
            let inner = if path.is_empty() {
                k.to_string()
            } else {
                format!("{path}.{k}")
            };
            non_finite(v, &inner)
        });
    }
    if let Some(array) = value.read_lock::<rhai::Array>() {
        return array
            .iter()
            .enumerate()
            .find_map(|(i, v)| non_finite(v, &format!("{path}[{i}]")));
    }
    None
}
