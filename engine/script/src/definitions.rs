//! The script API's definitions (`scripts/api.d.rhai`): every registered function, operator,
//! property and indexer, written with the names a script uses, from the engine's own metadata.
//!
//! Rhai's own writer shows Rust's types where a registration did not spell its signature (an
//! indexer returning `Result<f64, Box<EvalAltResult>>` came out as `index$get$(...) ->
//! EvalAltResult>>`); this one maps every type to its Rhai name and writes indexers and properties
//! the way a script writes them.

use rhai::Engine;
use std::fmt::Write;

/// How to read the file, at its top.
const HEADER: &str = "\
// The script API: every function, operator, property and indexer a controller script can use.
// Generated from the engine's registrations (SIM_UPDATE_API=1 cargo test -p sim-script --test
// api_definitions); never edit it by hand. scripts/README.md walks through a controller.
//
//   fn f(a: A, b: B) -> R;        a function; a.f(b) is the same call as f(a, b)
//   op +(A, B) -> R;              an operator
//   property T.name: R;           read as value.name
//   index T[i: int] -> R;         read as value[i]
//   index T[i: int] = x: X;       written as value[i] = x
//
// Types: float, int, bool, string, array, map, and the API's own Vec6, Mat6, Observation,
// Reference, Command, Model, FuzzyTable and Choice. Rhai's standard functions on numbers, strings,
// arrays and maps (abs, floor, round, PI, len, push, ...) are there too and not listed here.
";

/// One declaration: the sort key (kind, then name) and its text with its doc comment.
struct Declaration {
    key: (u8, String),
    text: String,
}

/// The definitions of every function registered directly in `engine` (not its packages).
pub fn write_definitions(engine: &Engine) -> String {
    let mut declarations: Vec<Declaration> = engine.collect_fn_metadata(
        None,
        |info| {
            let m = info.metadata;
            let params: Vec<(String, String)> = m.params_info.iter().map(|p| param(p)).collect();
            let returns = rhai_type(&m.return_type);
            let (kind, line) = declaration(&m.name, &params, &returns);
            let mut text = String::new();
            for comment in &m.comments {
                text.push_str(comment);
                text.push('\n');
            }
            text.push_str(&line);
            Some(Declaration {
                key: (kind, line),
                text,
            })
        },
        false,
    );
    declarations.sort_by(|a, b| a.key.cmp(&b.key));
    let mut out = String::from(HEADER);
    for d in declarations {
        // Into a String: cannot fail.
        write!(out, "\n{}\n", d.text).ok();
    }
    out
}

/// The line declaring `name`, and its kind (operators, functions, properties, indexers).
fn declaration(name: &str, params: &[(String, String)], returns: &str) -> (u8, String) {
    let arrow = if returns.is_empty() {
        String::new()
    } else {
        format!(" -> {returns}")
    };
    let typed = |p: &(String, String)| format!("{}: {}", p.0, p.1);
    let receiver = params.first().map_or("", |p| p.1.as_str());
    if let Some(prop) = name.strip_prefix("get$") {
        return (2, format!("property {receiver}.{prop}: {returns};"));
    }
    if let Some(prop) = name.strip_prefix("set$") {
        let value = params.get(1).map(typed).unwrap_or_default();
        return (2, format!("property {receiver}.{prop} = {value};"));
    }
    let index = params.get(1).map(typed).unwrap_or_default();
    if name == "index$get$" {
        return (3, format!("index {receiver}[{index}]{arrow};"));
    }
    if name == "index$set$" {
        let value = params.get(2).map(typed).unwrap_or_default();
        return (3, format!("index {receiver}[{index}] = {value};"));
    }
    if name.starts_with(|c: char| c.is_alphabetic() || c == '_') {
        let list: Vec<String> = params.iter().map(typed).collect();
        (1, format!("fn {name}({}){arrow};", list.join(", ")))
    } else {
        let list: Vec<&str> = params.iter().map(|p| p.1.as_str()).collect();
        (0, format!("op {name}({}){arrow};", list.join(", ")))
    }
}

/// A parameter's `name: type` as (name, Rhai type); a missing name is `value`.
fn param(info: &str) -> (String, String) {
    let (name, ty) = info.split_once(':').unwrap_or(("", info));
    let name = name.trim();
    let name = if name.is_empty() || name == "_" {
        "value"
    } else {
        name
    };
    (name.to_string(), rhai_type(ty))
}

/// The Rhai name of a type written in Rust or in Rhai: `Result<T, ..>` is T, references and paths
/// dropped, `f64` is float, `()` is nothing.
fn rhai_type(ty: &str) -> String {
    let mut ty = ty.trim();
    while let Some(rest) = ty.strip_prefix('&') {
        ty = rest.trim_start().trim_start_matches("mut ").trim_start();
    }
    if let Some(inner) = ty
        .strip_prefix("Result<")
        .or(ty.strip_prefix("RhaiResultOf<"))
    {
        let inner = inner.strip_suffix('>').unwrap_or(inner);
        let ok = top_level_split(inner);
        return rhai_type(ok);
    }
    let last = ty.rsplit("::").next().unwrap_or(ty);
    match last {
        "" | "()" => "",
        "f64" | "f32" | "FLOAT" | "float" => "float",
        "i64" | "i32" | "INT" | "int" => "int",
        "bool" => "bool",
        "char" => "char",
        "Array" | "array" => "array",
        "Map" | "map" => "map",
        "Blob" | "blob" => "blob",
        "str" | "String" | "ImmutableString" | "string" => "string",
        "Dynamic" | "?" => "any",
        "FnPtr" => "Fn",
        other => other,
    }
    .to_string()
}

/// The first argument of a generic's argument list (`T` of `T, Box<E>`), splitting at depth 0.
fn top_level_split(args: &str) -> &str {
    let mut depth = 0;
    for (i, c) in args.char_indices() {
        match c {
            '<' | '(' => depth += 1,
            '>' | ')' => depth -= 1,
            ',' if depth == 0 => return &args[..i],
            _ => {}
        }
    }
    args
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rust_types_read_as_rhai_types() {
        assert_eq!(rhai_type("Result<f64, Box<EvalAltResult>>"), "float");
        assert_eq!(rhai_type("&mut Vec6"), "Vec6");
        assert_eq!(rhai_type("rhai::Array"), "array");
        assert_eq!(rhai_type("Result<(), Box<EvalAltResult>>"), "");
        assert_eq!(rhai_type("i64"), "int");
        let p = |s: &str, t: &str| (s.to_string(), t.to_string());
        assert_eq!(
            declaration("index$get$", &[p("v", "Vec6"), p("i", "int")], "float").1,
            "index Vec6[i: int] -> float;"
        );
        assert_eq!(
            declaration("get$q_m", &[p("obs", "Observation")], "Vec6").1,
            "property Observation.q_m: Vec6;"
        );
        assert_eq!(
            declaration("*", &[p("a", "Vec6"), p("k", "float")], "Vec6").1,
            "op *(Vec6, float) -> Vec6;"
        );
    }
}
