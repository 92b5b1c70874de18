//! What `step` returns, read as a [`Command`]: a `command(feedback, feedforward)`, a Vec6 or an
//! array of six forces (feedback only), or a map with `feedback_n` and optionally `feedforward_n`.

use nalgebra::Vector6;
use rhai::{Array, Dynamic, Map, Position};
use sim_control::{Command, ControlError};

use crate::api::vec6_from_array;
use crate::errors::script_error;
use crate::types::Vec6;

/// The keys a map returned by `step` may have.
const COMMAND_KEYS: [&str; 2] = ["feedback_n", "feedforward_n"];

/// The command in what `step` of the script `name` returned at `time_s`.
pub fn command(name: &str, out: Dynamic, time_s: f64) -> Result<Command, ControlError> {
    if let Some(c) = out.clone().try_cast::<Command>() {
        return Ok(c);
    }
    if let Some(mut map) = out.clone().try_cast::<Map>() {
        return command_from_map(name, &mut map, time_s);
    }
    if out.is_unit() {
        return Err(script_error(
            name,
            Position::NONE,
            "step() returned nothing; end it with a command, e.g. command(feedback, zeros())"
                .into(),
            Some(time_s),
        ));
    }
    Ok(Command {
        feedback_n: forces(name, out, "feedback", time_s)?,
        feedforward_n: Vector6::zeros(),
    })
}

/// Six forces from a Vec6 or an array of six numbers.
fn forces(name: &str, v: Dynamic, part: &str, time_s: f64) -> Result<Vector6<f64>, ControlError> {
    if let Some(v) = v.clone().try_cast::<Vec6>() {
        return Ok(v.0);
    }
    let wrong = |message: String| script_error(name, Position::NONE, message, Some(time_s));
    match v.try_cast::<Array>() {
        Some(a) if a.len() != 6 => Err(ControlError::WrongLength {
            controller: name.to_string(),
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

/// `#{ feedback_n, feedforward_n }`: feedback_n required, feedforward_n optional, nothing else (a
/// missing or misspelt feedback_n used to command zero without a word).
fn command_from_map(name: &str, map: &mut Map, time_s: f64) -> Result<Command, ControlError> {
    let keys: Vec<&str> = map.keys().map(|k| k.as_str()).collect();
    let found = if keys.is_empty() {
        "no keys".to_string()
    } else {
        keys.join(", ")
    };
    let expected = "expected feedback_n (required) and feedforward_n (optional)";
    let wrong = |what: String| {
        let message = format!("step() returned a map {what}: {expected}, found {found}");
        script_error(name, Position::NONE, message, Some(time_s))
    };
    if let Some(k) = keys.iter().find(|k| !COMMAND_KEYS.contains(k)) {
        return Err(wrong(format!("with `{k}`")));
    }
    let Some(feedback) = map.remove("feedback_n") else {
        return Err(wrong("without feedback_n".into()));
    };
    Ok(Command {
        feedback_n: forces(name, feedback, "feedback", time_s)?,
        feedforward_n: match map.remove("feedforward_n") {
            Some(v) => forces(name, v, "feedforward", time_s)?,
            None => Vector6::zeros(),
        },
    })
}
