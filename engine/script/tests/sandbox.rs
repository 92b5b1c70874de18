//! Regression: scripts escaped the sandbox's limits. `sleep(1.0e9)` hung a run (in step, at the top
//! level, in params() or experiment()) and `timestamp()` made runs depend on the clock; a `sort`
//! comparator and every other callback (map, filter, reduce, ...) started with a fresh operation
//! budget, and a comparator's error was swallowed (a looping comparator left the array unsorted,
//! 2,000 elements took 13 s a tick); closures and curried functions capturing arrays were not
//! counted by the size limits (8,000 closures of 9,000 numbers reached 2.3 GB in three ticks).

mod common;

use common::{observation, plan, script_message, start, step_error, with_step, within};
use sim_control::{ControlError, Controller};
use sim_script::{MAX_HELD_BYTES, Script, experiment_from_source};

/// Every way a script could reach the clock, each in the four places a script runs.
#[test]
fn scripts_cannot_sleep_or_read_the_clock() {
    for call in [
        "sleep(1.0e9)",
        "sleep(1000000000)",
        "timestamp()",
        "Fn(\"sleep\").call(1.0e9)",
    ] {
        let places = [
            format!("{call};\n{}", with_step("  zeros()")),
            format!(
                "fn params() {{ {call}; #{{}} }}\nfn init(p) {{ #{{}} }}\nfn step(obs, p) {{ zeros() }}\n"
            ),
            format!(
                "fn params() {{ #{{}} }}\nfn init(p) {{ {call}; #{{}} }}\nfn step(obs, p) {{ zeros() }}\n"
            ),
            with_step(&format!("  {call};\n  zeros()")),
        ];
        for source in places {
            let outcome = within(10.0, move || {
                start("law.rhai", &source)
                    .and_then(|mut c| c.step(&observation(&plan(), 0.1)).map(|_| ()))
            });
            let err = outcome.expect_err(call);
            let name = call
                .split(['(', '"'])
                .find(|s| !s.is_empty() && *s != "Fn")
                .unwrap_or(call);
            assert!(
                err.to_string().starts_with("law.rhai:") && err.to_string().contains(name),
                "{call}: {err}"
            );
        }
        // An experiment script runs in the same sandbox.
        for source in [
            format!("{call};\nfn experiment() {{ #{{}} }}\n"),
            format!("fn experiment() {{ {call}; #{{}} }}\n"),
        ] {
            let err =
                within(10.0, move || experiment_from_source("exp.rhai", &source)).expect_err(call);
            assert!(err.to_string().starts_with("exp.rhai:"), "{call}: {err}");
        }
    }
}

fn assert_operation_limit(err: &ControlError, what: &str) {
    let message = script_message(err, "law.rhai", Some(0.1));
    assert!(message.contains("1000000 operations"), "{what}: {err}");
}

/// A comparator that never returns used to be stopped, swallowed, and the next comparison started
/// with a fresh budget: 2,000 elements took 13 s a tick and left the array unsorted.
#[test]
fn a_sort_comparator_counts_against_the_operation_limit() {
    for n in [10, 2000] {
        let body = format!(
            "  let a = []; for i in 0..{n} {{ a.push(i) }}\n  a.sort(|x, y| {{ loop {{ }} }});\n  zeros()"
        );
        let err = within(10.0, move || step_error(&body, 0.1));
        assert_operation_limit(&err, "looping comparator");
    }
    // An expensive but finite comparator: each call is under the limit, all of them are not.
    let body = "  let a = []; for i in 0..2000 { a.push(2000 - i) }\n  \
                a.sort(|x, y| { let n = 0; while n < 300 { n += 1; } x - y });\n  zeros()";
    let err = within(10.0, move || step_error(body, 0.1));
    assert_operation_limit(&err, "expensive comparator");
}

#[test]
fn a_callback_error_propagates() {
    for call in [
        "a.sort(|x, y| { throw \"boom\"; })",
        "a.sort_by(|x, y| { throw \"boom\"; })",
        "a.dedup(|x, y| { throw \"boom\"; })",
        "a.map(|x| { throw \"boom\"; })",
        "a.retain(|x| { throw \"boom\"; })",
    ] {
        let body = format!("  let a = [3, 1, 2, 2];\n  {call};\n  zeros()");
        let err = step_error(&body, 0.1);
        assert!(err.to_string().contains("boom"), "{call}: {err}");
    }
}

/// Each callback of `map` & co. used to get its own budget: ten callbacks of 600,000 operations
/// passed a limit of a million.
#[test]
fn every_callback_counts_against_the_operation_limit() {
    // Each callback takes about 600,000 operations: under the limit alone, not ten of them.
    let work = "work(200000, x)";
    for call in [
        format!("a.map(|x| {work})"),
        format!("a.filter(|x| {work} > 0)"),
        format!("a.reduce(|sum, x| {work})"),
        format!("a.retain(|x| {work} > 0)"),
        format!("a.all(|x| {work} > 0)"),
        format!("a.some(|x| {work} < 0)"),
        format!("a.for_each(|x| {work})"),
        format!("let f = |x| {work}; for x in a {{ f.call(x); }}"),
        "let f = Fn(\"work\").curry(200000); for x in a { f.call(x); }".to_string(),
    ] {
        let source = format!(
            "fn work(k, x) {{ let n = 0; while n < k {{ n += 1; }} x }}\n{}",
            with_step(&format!(
                "  let a = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10];\n  {call};\n  zeros()"
            ))
        );
        let err = within(20.0, move || {
            let mut c = start("law.rhai", &source).expect("starts");
            c.step(&observation(&plan(), 0.1))
                .expect_err("over the limit")
        });
        assert_operation_limit(&err, &call);
    }
}

/// The size of what a script keeps between calls is measured after each call, closures' captured
/// values included.
#[test]
fn closures_cannot_hold_unbounded_memory() {
    let limit_mib = MAX_HELD_BYTES / (1024 * 1024);
    let bodies = [
        // The report's input: 8,000 closures, each holding its own 9,000 numbers (1.15 GB).
        "let fs = []; for i in 0..8000 { let a = []; a.pad(9000, 1.0); fs.push(|| a); }\n  this.fs = fs;",
        // Fewer, still past the limit; held in a map of the state.
        "let fs = #{}; for i in 0..300 { let a = []; a.pad(9000, 1.0); fs[`f${i}`] = || a.len(); }\n  this.fs = fs;",
        // Curried functions.
        "let fs = []; for i in 0..300 { let a = []; a.pad(9000, 1.0); fs.push(Fn(\"len\").curry(a)); }\n  this.fs = fs;",
        // Captured strings.
        "let fs = []; for i in 0..3000 { let s = \"\"; s.pad(9000, 'x'); fs.push(|| s); }\n  this.fs = fs;",
        // Captured BLOBs.
        "let fs = []; for i in 0..3000 { let b = blob(9000); fs.push(|| b); }\n  this.fs = fs;",
    ];
    for (k, body) in bodies.iter().enumerate() {
        let err = step_error(&format!("  {body}\n  zeros()"), 0.1);
        let message = script_message(&err, "law.rhai", Some(0.1));
        let held = message.contains("this") && message.contains(&format!("{limit_mib} MiB"));
        // The report's input allocates its 1.15 GB within one call, which Rhai does not bound;
        // on a slow or busy machine the wall-clock guard stops it before the call returns.
        let timed_out = k == 0 && message.contains("wall-clock");
        assert!(held || timed_out, "{body}: {err}");
    }
    // The state growing by one closure a tick is stopped when it passes the limit.
    let plan = plan();
    let grow = "  let a = []; a.pad(9000, 1.0);\n  this.fs.push(|| a);\n  zeros()";
    let source = with_step(grow).replace("#{ n: 0 }", "#{ fs: [] }");
    let mut c = start("law.rhai", &source).expect("starts");
    let ticks = (0..1000)
        .position(|k| c.step(&observation(&plan, k as f64 * 1e-3)).is_err())
        .expect("stopped");
    let per_tick = 9000 * 16;
    assert!(
        ticks + 1 >= MAX_HELD_BYTES / per_tick / 2 && ticks <= MAX_HELD_BYTES / per_tick + 1,
        "stopped after {ticks} ticks"
    );
}

#[test]
fn what_a_call_returns_or_keeps_is_measured_too() {
    let big = "let fs = []; for i in 0..300 { let a = []; a.pad(9000, 1.0); fs.push(|| a); }";
    // Returned by step.
    let err = step_error(&format!("  {big}\n  fs"), 0.1);
    assert!(err.to_string().contains("returned"), "{err}");
    // The state from init.
    let source = format!(
        "fn params() {{ #{{}} }}\nfn init(p) {{ {big} #{{ fs: fs }} }}\nfn step(obs, p) {{ zeros() }}\n"
    );
    let err = start("law.rhai", &source).err().expect("too big");
    assert!(err.to_string().contains("init()"), "{err}");
    // The top level's variables, kept for the whole run.
    let source = format!("{big}\n{}", with_step("  zeros()"));
    let err = start("law.rhai", &source).err().expect("too big");
    assert!(err.to_string().contains("top level"), "{err}");
    // An experiment's declaration.
    let source = format!("fn experiment() {{ {big} #{{ fs: fs }} }}\n");
    let err = experiment_from_source("exp.rhai", &source).expect_err("too big");
    assert!(err.to_string().contains("experiment()"), "{err}");
}

#[test]
fn size_limits_apply_inside_closures() {
    for body in [
        "let f = || { let a = []; a.pad(20000, 1.0); a }; f.call();",
        "let f = || { let s = \"\"; s.pad(20000, 'x'); s }; f.call();",
        // (Rhai does not check a map's size when `m[k] = v` adds a key, only when maps merge.)
        "let f = || { let m = #{}; for i in 0..2000 { let one = #{}; one[`k${i}`] = i; m += one; } m }; f.call();",
    ] {
        // Rhai reports no position for a size limit; the message says the limits.
        let err = step_error(&format!("  {body}\n  zeros()"), 0.1);
        let message = script_message(&err, "law.rhai", Some(0.1));
        assert!(
            message.contains("too large") && message.contains("10,000"),
            "{body}: {err}"
        );
    }
}

/// The shipped scripts stay far inside every limit.
#[test]
fn shipped_scripts_run_inside_the_limits() {
    let plan = plan();
    for (name, _) in sim_script::BUILTIN_SCRIPTS {
        let script = Script::builtin(name).expect("shipped").expect("compiles");
        let mut c = sim_script::ScriptController::new(
            &script,
            &script.defaults().expect("p"),
            plan.clone(),
        )
        .expect("starts");
        for k in 0..200 {
            c.step(&observation(&plan, k as f64 * 1e-3))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }
}

/// JSON has no NaN or infinity: a declaration holding one became `null` and the field read as
/// missing (a NaN amplitude was reported as "a translation takes amplitude_mm"). It is refused
/// with its path, in a map, deeper in an array, and as an infinity.
#[test]
fn a_non_finite_number_in_a_declaration_is_refused_with_its_path() {
    for (value, path, shown) in [
        (
            "#{ motion: #{ amplitude_mm: 0.0 / 0.0 } }",
            "motion.amplitude_mm",
            "NaN",
        ),
        (
            "#{ sweep: #{ \"motion.frequency_hz\": [1.0, 1.0e308 * 10.0] } }",
            "sweep.motion.frequency_hz[1]",
            "inf",
        ),
        ("#{ hold_s: -1.0 / 0.0 }", "hold_s", "-inf"),
    ] {
        let source = format!("fn experiment() {{ {value} }}\n");
        let err = experiment_from_source("exp.rhai", &source).expect_err(value);
        let text = err.to_string();
        assert!(
            text.contains(&format!("`{path}` is {shown}: expected a finite number")),
            "{value}: {text}"
        );
    }
    let fine = experiment_from_source("exp.rhai", "fn experiment() { #{ hold_s: 1.0 } }\n");
    assert!(fine.is_ok(), "{fine:?}");
}
