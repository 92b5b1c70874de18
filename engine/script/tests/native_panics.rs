//! Regression: native functions panicked on inputs a script can give them. `clamp(v, 1.0, -1.0)`,
//! a NaN bound and `sat(v, -1.0)` reached `f64::clamp`'s assertion (pid.rhai with
//! `--set integral_limit_n=-1`), and Rhai's own `sort` panicked on floats with NaN or on a comparator
//! that is not a total order. Each is now a script error with file:line:column and the time, or a
//! defined result; and no registered function panics on edge inputs.

mod common;

use common::{observation, plan, script_message, start, step_error, step_once, with_step};
use sim_control::Controller;
use sim_script::{Script, ScriptController};

#[test]
fn clamp_with_reversed_or_nan_bounds_is_a_script_error() {
    for (body, words) in [
        (
            "  clamp(zeros(), 1.0, -1.0)",
            &["clamp", "lo = 1", "hi = -1"][..],
        ),
        ("  clamp(zeros(), 0.0 / 0.0, 1.0)", &["clamp", "NaN"]),
        ("  clamp(fill(2.0), -1.0, 0.0 / 0.0)", &["clamp", "NaN"]),
        ("  sat(zeros(), -1.0)", &["sat", "-1"]),
        ("  sat(zeros(), 0.0 / 0.0)", &["sat", "NaN"]),
        ("  fill(sat(0.5, -2.0))", &["sat", "-2"]),
        ("  fill(sat(0.5, 0.0 / 0.0))", &["sat", "NaN"]),
    ] {
        let err = step_error(body, 0.25);
        let message = script_message(&err, "law.rhai:4:", Some(0.25));
        for w in words {
            assert!(message.contains(w), "{body}: `{w}` missing from {err}");
        }
    }
    // Equal bounds, infinite bounds and a zero limit are fine, and give the same numbers as before.
    let cmd = step_once("  clamp(fill(3.0), 1.0, 1.0) + sat(fill(-3.0), 0.0)", 0.0).expect("valid");
    assert_eq!(cmd.feedback_n, nalgebra::Vector6::repeat(1.0));
    let cmd = step_once("  clamp(fill(3.0), -1.0 / 0.0, 1.0 / 0.0)", 0.0).expect("valid");
    assert_eq!(cmd.feedback_n, nalgebra::Vector6::repeat(3.0));
}

#[test]
fn pid_with_a_negative_integral_limit_stops_at_its_clamp() {
    let script = Script::builtin("pid").expect("shipped").expect("compiles");
    let mut params = script.defaults().expect("defaults");
    params
        .apply(&["integral_limit_n=-1".into()])
        .expect("a number");
    let plan = plan();
    let mut c = ScriptController::new(&script, &params, plan.clone()).expect("starts");
    let err = c.step(&observation(&plan, 0.5)).expect_err("lo > hi");
    let text = err.to_string();
    let clamp_line = include_str!("../../../scripts/pid.rhai")
        .lines()
        .position(|l| l.contains("clamp("))
        .expect("pid.rhai clamps its integral")
        + 1;
    assert!(
        text.starts_with(&format!("scripts/pid.rhai (built in):{clamp_line}:"))
            && text.contains("clamp")
            && text.contains("t = 0.5000 s"),
        "{text}"
    );
}

#[test]
fn sorting_never_panics() {
    // Floats with NaN: Rhai's sort panicked (not a total order) from 40 elements on.
    let nan_floats = "let a = []; for i in 0..40 { if i % 3 == 0 { a.push(0.0 / 0.0) } else { \
                      a.push(((i * 7919) % 101).to_float()) } }";
    for sort in ["a.sort()", "a.sort_desc()"] {
        step_once(&format!("  {nan_floats}\n  {sort};\n  zeros()"), 0.0)
            .unwrap_or_else(|e| panic!("{sort}: {e}"));
    }
    // A comparator that is not an order gives some order, not a panic or an error.
    let body = "  let a = []; for i in 0..50 { a.push(i) }\n  \
                a.sort(|x, y| if (x + y) % 3 == 0 { 1 } else { -1 });\n  \
                if a.len() != 50 { throw \"lost elements\"; }\n  zeros()";
    step_once(body, 0.0).expect("any order");
    // Numbers still sort the way they did.
    let body =
        "  let a = [3.0, -1.0, 2.5, 0.0];\n  a.sort();\n  vec6(a[0], a[1], a[2], a[3], 0.0, 0.0)";
    let cmd = step_once(body, 0.0).expect("sorted");
    assert_eq!(cmd.feedback_n.as_slice(), &[-1.0, 0.0, 2.5, 3.0, 0.0, 0.0]);
    let body = "  let a = [3, 1, 2];\n  a.sort(|x, y| y - x);\n  vec6(a.map(|x| x.to_float()) + [0.0, 0.0, 0.0])";
    let cmd = step_once(body, 0.0).expect("sorted");
    assert_eq!(cmd.feedback_n.as_slice(), &[3.0, 2.0, 1.0, 0.0, 0.0, 0.0]);
}

/// Script expressions of each type of the API, at its edges: NaN, infinities, huge and negative
/// values, empty and ragged arrays, unknown keys.
fn edge_values(ty: &str) -> &'static [&'static str] {
    match ty {
        "float" => &[
            "0.0 / 0.0",
            "1.0 / 0.0",
            "-1.0 / 0.0",
            "-1.0",
            "0.0",
            "1.0e308",
        ],
        "int" => &[
            "-9223372036854775807 - 1",
            "-1",
            "0",
            "6",
            "9223372036854775807",
        ],
        "Vec6" => &[
            "zeros()",
            "fill(0.0 / 0.0)",
            "fill(1.0 / 0.0)",
            "fill(-1.0e308)",
        ],
        "Mat6" => &["identity6()", "jacobian(model(), fill(0.0 / 0.0))"],
        "array" => &[
            "[]",
            "[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]",
            "[0.0 / 0.0, 1, \"x\", (), [], #{}]",
            "[[1.0, 2.0, 3.0, 4.0, 5.0], [], [1, 2, 3, 4, 5], [\"a\", 1, 1, 1, 1], [1.0, 1.0, 1.0, 1.0, 1.0]]",
            "[[1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 2.0, 3.0, 4.0, 5.0]]",
        ],
        "map" => &[
            "#{}",
            "#{ payload: -1.0 }",
            "#{ plate: 0.0 / 0.0, leg: 1.0e308 }",
            "#{ slider: -0.999999999 }",
            "#{ x: 1 }",
        ],
        "Model" => &["model()", "model(#{ leg: 1.0e300 })"],
        "FuzzyTable" => &[
            "fuzzy_table([[0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0], \
             [0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0e308]])",
        ],
        "string" => &["\"\"", "\"paper\""],
        "Reference" => &["reference_at(0.0)", "obs.reference"],
        "Observation" => &["obs"],
        "Command" => &["command(zeros(), fill(0.0 / 0.0))"],
        _ => &["()"],
    }
}

/// `fn name(a: A, b: B) -> R;` as (name, [A, B]); None for any other line.
fn signature(line: &str) -> Option<(&str, Vec<&str>)> {
    let rest = line.strip_prefix("fn ")?;
    let (name, rest) = rest.split_once('(')?;
    if name.contains(' ') {
        return None; // `fn get x(...)`: a property
    }
    let (params, _) = rest.split_once(')')?;
    let types = params
        .split(',')
        .filter(|p| !p.trim().is_empty())
        .map(|p| p.rsplit(':').next().unwrap_or("").trim())
        .collect();
    Some((name, types))
}

/// Every function of the API, called with every combination of edge values (up to a cap), inside
/// `try`: a script error is fine, a panic is not.
#[test]
fn no_registered_function_panics_on_edge_inputs() {
    let definitions = sim_script::api_definitions();
    let mut checked = 0;
    for (name, types) in definitions.lines().filter_map(signature) {
        let mut calls = vec![String::new()];
        for ty in &types {
            calls = calls
                .iter()
                .flat_map(|c| {
                    edge_values(ty).iter().map(move |v| {
                        if c.is_empty() {
                            v.to_string()
                        } else {
                            format!("{c}, {v}")
                        }
                    })
                })
                .take(400)
                .collect();
        }
        let body: String = calls
            .iter()
            .map(|args| format!("  try {{ let r = {name}({args}); }} catch (e) {{ }}\n"))
            .collect();
        let mut c = start("edge.rhai", &with_step(&format!("{body}  zeros()")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        if let Err(e) = c.step(&observation(&plan(), 0.0)) {
            panic!("{name}: {e}");
        }
        checked += 1;
    }
    assert!(
        checked > 40,
        "only {checked} functions found in the definitions"
    );
}
