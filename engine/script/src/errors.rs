//! A script's mistakes as [`ControlError`]s: `file:line:column: message (in fn ...)` with the
//! simulated time, and, where the host knows more than Rhai says, the names a student needs (the
//! parameters for a misspelt `p.name`, the state's keys for `this.name`, an Observation's fields).

use rhai::{Dynamic, Engine, EvalAltResult, Map, ParseError, ParseErrorType, Position};
use sim_control::{ControlError, Params};

use crate::sandbox::held::{MAX_HELD_BYTES, TooMuch};
use crate::sandbox::{Limit, MAX_OPERATIONS_PER_CALL, MAX_WALL_CLOCK_PER_CALL, Stop};

/// The functions Rhai has and the sandbox removed, with why.
const REMOVED: [(&str, &str); 5] = [
    ("sleep", "a control law must never block"),
    (
        "timestamp",
        "a run must not depend on the clock; obs.time_s is the simulated time",
    ),
    (
        "elapsed",
        "a run must not depend on the clock; obs.time_s is the simulated time",
    ),
    (
        "exit",
        "end a function with its value, or stop the run with `throw`",
    ),
    ("parse_json", "a control law reads no data"),
];

/// The functions that need a run, which params() (called before any run) does not have.
const RUN_ONLY: [&str; 8] = [
    "model",
    "reference_at",
    "servo_period_s",
    "inverse_dynamics",
    "forward_kinematics",
    "inverse_kinematics",
    "jacobian",
    "static_forces",
];

/// What the host knows when a call fails, to name the mistake.
pub struct Known<'a> {
    /// The script's name in messages.
    pub name: &'a str,
    /// Its source text, to see what a failing expression reads from.
    pub source: &'a str,
    /// The engine the call ran on (for the properties of the API's types).
    pub engine: &'a Engine,
    /// The declared parameters, and the names the script gives them (init's and step's argument).
    pub params: Option<(&'a Params, &'a [String])>,
    /// The controller's state (`this`).
    pub state: Option<&'a Dynamic>,
}

/// `name:line:column` (as much as is known) with `message` at `time_s`.
pub fn script_error(
    name: &str,
    pos: Position,
    message: String,
    time_s: Option<f64>,
) -> ControlError {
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

/// A syntax error; an undefined name that the top level declares gets the reason.
pub fn parse_error(name: &str, source: &str, err: &ParseError) -> ControlError {
    let mut message = format!("syntax error: {}", err.0);
    if let ParseErrorType::VariableUndefined(var) = &*err.0 {
        let declared_on_top = source.lines().any(|l| {
            ["const ", "let "].iter().any(|kw| {
                l.strip_prefix(kw)
                    .is_some_and(|rest| rest.trim_start().starts_with(var.as_str()))
            })
        });
        if declared_on_top {
            message.push_str(&format!(
                " (the top level's `{var}` is not visible inside functions: a function sees only \
                 its arguments and `this`; make it a function, `fn {var}() {{ ... }}`, or a parameter)"
            ));
        }
    }
    script_error(name, err.1, message, None)
}

/// Why `called` stopped, as an error.
pub fn stop_error(known: &Known, called: &str, stop: &Stop, time_s: Option<f64>) -> ControlError {
    let name = known.name;
    match stop {
        Stop::Script(e) => runtime_error(known, called, e, time_s),
        Stop::Limit(Limit::Operations) => operations_error(name, called, time_s),
        Stop::Limit(Limit::WallClock) => script_error(
            name,
            Position::NONE,
            format!(
                "{called} ran for more than {} s of wall-clock time and was stopped (the wall-clock \
                 guard, a last resort behind the operation limit)",
                MAX_WALL_CLOCK_PER_CALL.as_secs_f64()
            ),
            time_s,
        ),
        Stop::Panic(message) => script_error(
            name,
            Position::NONE,
            format!(
                "{called}: a native function panicked: {message}. This is a bug in the simulator, \
                 not in the script; the run is stopped"
            ),
            time_s,
        ),
    }
}

fn operations_error(name: &str, called: &str, time_s: Option<f64>) -> ControlError {
    // Rhai does not say where a limit stopped a call; the function called is what is known.
    script_error(
        name,
        Position::NONE,
        format!(
            "{called} stopped after {MAX_OPERATIONS_PER_CALL} operations in one call (callbacks \
             such as a sort comparator included): an endless loop?"
        ),
        time_s,
    )
}

/// What `what` holds is past [`MAX_HELD_BYTES`] (counting stops there, so the limit is the number).
pub fn held_error(name: &str, what: &str, too_much: TooMuch, time_s: Option<f64>) -> ControlError {
    let limit = MAX_HELD_BYTES / (1024 * 1024);
    let message = match too_much {
        TooMuch::Bytes => format!(
            "{what} more than the {limit} MiB a script may keep between calls or return (a \
             closure or a curried function keeps everything it captured)"
        ),
        TooMuch::Nesting => format!(
            "{what} values nested more than 64 deep (does a value contain itself, such as a closure \
             stored in the array it captured?); the {limit} MiB limit cannot be checked"
        ),
    };
    script_error(name, Position::NONE, message, time_s)
}

/// Rhai's error as `file:line:column: message (in fn ...)`, from the innermost error outwards.
pub fn runtime_error(
    known: &Known,
    called: &str,
    err: &EvalAltResult,
    time_s: Option<f64>,
) -> ControlError {
    let mut chain = Vec::new();
    let mut inner = err;
    let mut pos = err.position();
    while let EvalAltResult::ErrorInFunctionCall(f, _, e, at) = inner {
        chain.push(if f.starts_with("anon$") {
            "a closure".to_string()
        } else {
            f.clone()
        });
        if !at.is_none() {
            pos = *at;
        }
        inner = e;
    }
    if !inner.position().is_none() {
        pos = inner.position();
    }
    let mut message = match inner {
        EvalAltResult::ErrorTooManyOperations(_) => {
            return operations_error(known.name, called, time_s);
        }
        EvalAltResult::ErrorPropertyNotFound(prop, at) => missing_key(known, prop, *at),
        EvalAltResult::ErrorDotExpr(text, _) => unknown_property(known.engine, text),
        EvalAltResult::ErrorFunctionNotFound(signature, _) => missing_function(signature, called),
        // A native function's error or a `throw`: its text is the message.
        EvalAltResult::ErrorRuntime(value, _) => match value.clone().into_string() {
            Ok(text) => text,
            Err(_) => rhai_text(inner),
        },
        EvalAltResult::ErrorDataTooLarge(what, _) => format!(
            "{what} too large: a script's strings hold at most 10,000 characters, its arrays \
             10,000 values (nested arrays counted), its maps 1,000 entries"
        ),
        other => rhai_text(other),
    };
    if !chain.is_empty() {
        chain.reverse();
        message.push_str(&format!(" (in fn {})", chain.join(" <- ")));
    }
    script_error(known.name, pos, message, time_s)
}

/// Rhai's message without the " (line l, position c)" it appends: the location says it.
fn rhai_text(err: &EvalAltResult) -> String {
    let text = err.to_string();
    match text.rfind(" (line ") {
        Some(at) if text.ends_with(')') => text[..at].to_string(),
        _ => text,
    }
}

fn missing_function(signature: &str, called: &str) -> String {
    let name = signature.split([' ', '(']).next().unwrap_or(signature);
    if let Some((_, why)) = REMOVED.iter().find(|(f, _)| *f == name) {
        format!("`{name}` is not available to scripts: {why}")
    } else if called == "params()" && RUN_ONLY.contains(&name) {
        format!(
            "`{name}` is not available in params(): it runs before any run exists; call it in \
             init or step"
        )
    } else {
        format!("Function not found: {signature}")
    }
}

/// A missing key read from a map: which map it is, and its keys when the host knows them.
fn missing_key(known: &Known, prop: &str, at: Position) -> String {
    let receiver = receiver_at(known.source, at).unwrap_or_default();
    if let Some((params, names)) = known.params
        && names.contains(&receiver)
    {
        let list: Vec<&str> = params.0.keys().map(String::as_str).collect();
        return format!(
            "no parameter `{prop}` in `{receiver}`; the parameters are: {}",
            list.join(", ")
        );
    }
    if receiver == "this" || receiver.starts_with("this.") {
        if let Some(keys) = known.state.and_then(|s| keys_at(s, &receiver)) {
            let what = if receiver == "this" {
                "the state `this`".to_string()
            } else {
                format!("`{receiver}` (in the state)")
            };
            return format!(
                "no key `{prop}` in {what}; its keys are: {}",
                keys.join(", ")
            );
        }
        return format!("no key `{prop}` in `{receiver}` (the state)");
    }
    if receiver.is_empty() {
        format!("no key `{prop}` in this map")
    } else {
        format!(
            "no key `{prop}` in the map `{receiver}` (to test for one: `\"{prop}\" in {receiver}`)"
        )
    }
}

/// The keys of the map at `path` (`this` or `this.a.b`) in the state.
fn keys_at(state: &Dynamic, path: &str) -> Option<Vec<String>> {
    let mut parts = path.split('.');
    parts.next()?;
    let mut map: Map = state.read_lock::<Map>()?.clone();
    for part in parts {
        let next = map.get(part)?.read_lock::<Map>()?.clone();
        map = next;
    }
    Some(map.keys().map(|k| k.to_string()).collect())
}

/// The expression whose property or index starts at `at`: the identifiers and dots before the `.`
/// or `[` there (`p`, `this.gains`); None when it is not a plain path (a call, an index).
fn receiver_at(source: &str, at: Position) -> Option<String> {
    let line: Vec<char> = source
        .lines()
        .nth(at.line()?.checked_sub(1)?)?
        .chars()
        .collect();
    let mut i = at.position()?.checked_sub(1)?;
    let is_path = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
    // Back over the separator (`.`, `[`, `?.`, `?[`) and any spaces before it.
    i = i.checked_sub(1)?;
    if !matches!(line.get(i), Some('.' | '[')) {
        return None;
    }
    let mut end = i;
    while end > 0 && matches!(line.get(end - 1), Some(' ' | '?')) {
        end -= 1;
    }
    let mut start = end;
    while start > 0 && line.get(start - 1).is_some_and(|c| is_path(*c)) {
        start -= 1;
    }
    let path: String = line.get(start..end)?.iter().collect();
    (!path.is_empty() && !path.starts_with('.') && !path.ends_with('.')).then_some(path)
}

/// Rhai's "Unknown property 'x' - a getter is not registered for type 'T'", with T's properties.
fn unknown_property(engine: &Engine, text: &str) -> String {
    let quoted: Vec<&str> = text.split('\'').collect();
    let (Some(prop), Some(ty)) = (quoted.get(1), quoted.get(3)) else {
        return text.to_string();
    };
    let mut props = engine.collect_fn_metadata(
        None,
        |info| {
            let m = info.metadata;
            let name = m.name.strip_prefix("get$")?;
            let receiver = m.params_info.first()?;
            let receiver_type = receiver.rsplit(':').next()?.trim();
            (receiver_type == *ty).then(|| name.to_string())
        },
        true,
    );
    if props.is_empty() {
        return format!("no property `{prop}` on {ty}");
    }
    props.sort();
    props.dedup();
    format!(
        "no property `{prop}` on {ty}; its properties are: {}",
        props.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_receiver_of_a_property_is_read_from_the_source() {
        let line = "  p.kp_n_per_mm * e + this.gains.kq + m[\"b\"] + f().x + a [ 0 ].y";
        let src = format!("fn step(obs, p) {{\n{line}\n}}");
        let at = |text: &str| {
            let col = line.find(text).expect("in the line") + 1;
            Position::new(2, u16::try_from(col).expect("short"))
        };
        assert_eq!(receiver_at(&src, at("kp_n")).as_deref(), Some("p"));
        assert_eq!(receiver_at(&src, at("kq")).as_deref(), Some("this.gains"));
        assert_eq!(receiver_at(&src, at("\"b\"")).as_deref(), Some("m"));
        assert_eq!(receiver_at(&src, at("x +")), None);
        assert_eq!(receiver_at(&src, at("y")), None);
        assert_eq!(receiver_at(&src, Position::new(2, 1)), None);
        assert_eq!(receiver_at(&src, Position::NONE), None);
    }
}
