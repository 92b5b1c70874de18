//! The Rhai host's promises: a mistake in a script gets its file, line and column; a runaway loop,
//! a NaN or a wrong-length command stops with the time; the sandbox holds; parameters are checked.

use nalgebra::Vector6;
use sim_control::{Command, ControlError, Controller, Observation, Params, Plan};
use sim_model::{Axis, Motion, Platform};
use sim_script::{Script, ScriptController};
use std::sync::Arc;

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

/// A script with the given `step` body (and trivial params/init).
fn with_step(body: &str) -> String {
    format!(
        "fn params() {{ #{{ gain: 1.0 }} }}\nfn init(p) {{ #{{ n: 0 }} }}\nfn step(obs, p) {{\n{body}\n}}\n"
    )
}

fn start(name: &str, source: &str) -> Result<ScriptController, ControlError> {
    let script = Script::compile(name, source)?;
    let params = script.defaults()?;
    ScriptController::new(&script, &params, plan())
}

/// The error of one step of a script whose `step` body is `body`.
fn step_error(body: &str, time_s: f64) -> ControlError {
    let plan = plan();
    let mut c = start("law.rhai", &with_step(body)).expect("starts");
    c.step(&observation(&plan, time_s))
        .expect_err("the step fails")
}

#[test]
fn a_syntax_error_names_file_line_and_column() {
    let err = start("law.rhai", &with_step("  let x = ;\n  zeros()"))
        .err()
        .expect("syntax");
    let text = err.to_string();
    assert!(text.starts_with("law.rhai:4:11: syntax error"), "{text}");
}

#[test]
fn an_undeclared_variable_is_a_compile_error() {
    let err = start("law.rhai", &with_step("  command(gian * zeros(), zeros())"))
        .err()
        .expect("strict");
    let text = err.to_string();
    assert!(
        text.starts_with("law.rhai:4:11:") && text.contains("gian"),
        "{text}"
    );
}

#[test]
fn a_runaway_loop_stops_with_the_script_function_and_time() {
    let err = step_error("  loop { this.n += 1; }", 0.25);
    let text = err.to_string();
    assert!(
        text.starts_with("law.rhai: step() stopped after 1000000 operations")
            && text.contains("t = 0.2500 s"),
        "{text}"
    );
}

#[test]
fn a_nan_command_names_the_slider() {
    // The host returns the command; the closed loop's check names the slider and the time.
    let plan = plan();
    let mut c = start(
        "law.rhai",
        &with_step("  let f = zeros(); f[3] = 0.0 / 0.0; command(f, zeros())"),
    )
    .expect("starts");
    let cmd = c.step(&observation(&plan, 0.5)).expect("a NaN is a value");
    let err = sim_control::command::check_command(c.name(), &cmd, 0.5).expect_err("NaN");
    assert!(
        matches!(err, ControlError::NonFinite { slider: 4, ref part, .. } if part == "feedback"),
        "{err}"
    );
}

#[test]
fn a_wrong_length_command_is_refused() {
    let err = step_error("  [1.0, 2.0, 3.0, 4.0, 5.0]", 0.1);
    assert!(
        matches!(err, ControlError::WrongLength { found: 5, .. }),
        "{err}"
    );
    let err = step_error(
        "  #{ feedback_n: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0] }",
        0.1,
    );
    assert!(
        matches!(err, ControlError::WrongLength { found: 7, .. }),
        "{err}"
    );
    let err = step_error("  let x = 1;", 0.1);
    assert!(err.to_string().contains("returned nothing"), "{err}");
}

#[test]
fn a_runtime_error_carries_the_rhai_message_and_function() {
    let err = step_error("  let v = zeros();\n  v[6]", 0.1);
    let text = err.to_string();
    assert!(
        text.starts_with("law.rhai:5:") && text.contains("index 6 is out of range"),
        "{text}"
    );
    let err = step_error("  throw \"gain too high\";", 0.3);
    assert!(
        err.to_string().contains("gain too high") && err.to_string().contains("t = 0.3000 s"),
        "{err}"
    );
}

#[test]
fn the_sandbox_has_no_files_modules_or_eval() {
    let err = start(
        "law.rhai",
        &format!("import \"std\" as s;\n{}", with_step("  zeros()")),
    )
    .and_then(|mut c| c.step(&observation(&plan(), 0.0)).map(|_| c))
    .err()
    .expect("import refused");
    assert!(err.to_string().contains("law.rhai:1:"), "{err}");
    let err = start("law.rhai", &with_step("  eval(\"1\")"))
        .err()
        .expect("eval refused");
    assert!(err.to_string().contains("law.rhai:4:"), "{err}");
}

#[test]
fn a_script_must_define_params_init_and_step() {
    let err = Script::compile("law.rhai", "fn params() { #{} }\nfn init(p) { 0 }\n")
        .expect_err("no step");
    assert!(err.to_string().contains("fn step(obs, p)"), "{err}");
}

#[test]
fn parameters_are_declared_by_the_script_and_overrides_checked() {
    let script = Script::builtin("pid").expect("shipped").expect("compiles");
    let mut params = script.defaults().expect("defaults");
    assert!(params.number("kp_n_per_m").expect("kp") > 1e5);
    let err = params.apply(&["kp=1".into()]).expect_err("unknown");
    assert!(err.to_string().contains("kp_n_per_m"), "{err}");
    // A parameter the script did not declare is refused at start, even when built in code.
    let mut extra = params.clone();
    extra.0.insert("kq".into(), sim_control::Param::Number(1.0));
    let err = ScriptController::new(&script, &extra, plan())
        .err()
        .expect("refused");
    assert!(err.to_string().contains("unknown parameter `kq`"), "{err}");
    // An override reaches the law: a zero-gain PID commands nothing.
    let zero = [
        "kp_n_per_m",
        "ki_n_per_m_s",
        "kd_n_s_per_m",
        "kvff_n_s_per_m",
    ]
    .map(|k| format!("{k}=0"));
    params.apply(&zero).expect("valid");
    let mut c = ScriptController::new(&script, &params, plan()).expect("starts");
    let mut obs = observation(&plan(), 0.1);
    obs.q_m += Vector6::repeat(1e-3);
    assert_eq!(c.step(&obs).expect("step").total_n(), Vector6::zeros());
    let _ = Params::default();
}

/// Every shipped script's state survives between ticks (`this`), and the top level is not re-run:
/// a counter in the state counts the ticks.
#[test]
fn state_persists_between_ticks() {
    let plan = plan();
    let mut c = start(
        "law.rhai",
        &with_step("  this.n += 1;\n  fill(this.n * 1.0)"),
    )
    .expect("starts");
    for _ in 0..4 {
        c.step(&observation(&plan, 0.0)).expect("step");
    }
    let cmd = c.step(&observation(&plan, 0.0)).expect("step");
    assert_eq!(cmd.feedback_n, Vector6::repeat(5.0));
}

#[test]
fn parameters_change_while_running_with_the_state_kept() {
    let plan = plan();
    // The command is gain times the number of ticks so far: the state counts on across a change.
    let src = "fn params() { #{ gain: 1.0, on: true } }\nfn init(p) { #{ n: 0 } }\n\
               fn step(obs, p) {\n  this.n += 1;\n  let f = if p.on { p.gain * this.n } else { 0.0 };\n  \
               command(fill(f), zeros())\n}\n";
    let mut c = start("law.rhai", src).expect("starts");
    let obs = observation(&plan, 0.0);
    assert_eq!(c.step(&obs).expect("step").feedback_n[0], 1.0);
    let mut p = Params::default();
    p.0.insert("gain".into(), sim_control::Param::Number(10.0));
    c.set_params(&p).expect("accepted");
    assert_eq!(
        c.step(&obs).expect("step").feedback_n[0],
        20.0,
        "tick 2 at gain 10"
    );
    // Names not given keep their values; a wrong kind or an unknown name is refused.
    let mut off = Params::default();
    off.0.insert("on".into(), sim_control::Param::Bool(false));
    c.set_params(&off).expect("accepted");
    assert_eq!(c.step(&obs).expect("step").feedback_n[0], 0.0);
    let mut bad = Params::default();
    bad.0
        .insert("gain".into(), sim_control::Param::Text("high".into()));
    let e = c
        .set_params(&bad)
        .expect_err("a text for a number")
        .to_string();
    assert!(e.contains("gain") && e.contains("a number"), "{e}");
    let mut unknown = Params::default();
    unknown
        .0
        .insert("gian".into(), sim_control::Param::Number(1.0));
    let e = c.set_params(&unknown).expect_err("undeclared").to_string();
    assert!(e.contains("gian"), "{e}");
    // The refused changes left the values as they were.
    let mut on = Params::default();
    on.0.insert("on".into(), sim_control::Param::Bool(true));
    c.set_params(&on).expect("accepted");
    assert_eq!(
        c.step(&obs).expect("step").feedback_n[0],
        40.0,
        "tick 4 at gain 10"
    );
}
