//! Experiment scripts: a Rhai file whose `fn experiment()` returns a map declaring what to run
//! (experiments/README.md documents the fields). It runs in the same sandbox as a controller; its
//! declaration is handed over as JSON for the runner to check field by field.

use rhai::{CallFnOptions, Dynamic, Scope};
use sim_control::ControlError;
use std::path::Path;

use crate::host::{runtime_error_for, sandboxed_engine, script_location_error};

/// Evaluates `experiment()` of the script at `path` and returns its declaration as JSON.
pub fn load_experiment(path: &Path) -> Result<serde_json::Value, ControlError> {
    let name = path.display().to_string();
    let source = std::fs::read_to_string(path)
        .map_err(|e| script_location_error(&name, format!("cannot read: {e}")))?;
    experiment_from_source(&name, &source)
}

/// Evaluates `experiment()` of `source`; `name` is used in messages.
pub fn experiment_from_source(name: &str, source: &str) -> Result<serde_json::Value, ControlError> {
    let engine = sandboxed_engine(name);
    let ast = engine
        .compile(source)
        .map_err(|e| crate::host::parse_error_for(name, &e))?;
    if !ast
        .iter_functions()
        .any(|f| f.name == "experiment" && f.params.is_empty())
    {
        return Err(script_location_error(
            name,
            "an experiment script must define `fn experiment()` returning a map".into(),
        ));
    }
    let mut scope = Scope::new();
    engine
        .run_ast_with_scope(&mut scope, &ast)
        .map_err(|e| runtime_error_for(name, "the top level", &e))?;
    let value: Dynamic = engine
        .call_fn_with_options(
            CallFnOptions::new().eval_ast(false),
            &mut scope,
            &ast,
            "experiment",
            (),
        )
        .map_err(|e| runtime_error_for(name, "experiment()", &e))?;
    if value.clone().try_cast::<rhai::Map>().is_none() {
        return Err(script_location_error(
            name,
            format!(
                "experiment() must return a map, found {}",
                value.type_name()
            ),
        ));
    }
    rhai::serde::from_dynamic::<serde_json::Value>(&value)
        .map_err(|e| script_location_error(name, format!("experiment(): {e}")))
}
