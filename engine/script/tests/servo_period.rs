//! Regression: `init(p)` did not know the servo period, so a filter designed in init had to
//! hard-code 0.4 ms. `servo_period_s()` gives it in init and step. Also pins down what the top
//! level is for: its variables and constants are not visible inside functions.

mod common;

use common::{DT_S, observation, plan, start, with_step};
use sim_control::{Controller, Params};
use sim_script::{Script, ScriptController};

const FILTER: &str = "fn params() { #{ cutoff_hz: 100.0 } }\n\
    fn init(p) { #{ alpha: lowpass_alpha(p.cutoff_hz, servo_period_s()) } }\n\
    fn step(obs, p) { fill(this.alpha) + fill(servo_period_s() - obs.dt_s) }\n";

#[test]
fn init_knows_the_servo_period() {
    let plan = plan();
    for dt_s in [0.4e-3, 0.25e-3] {
        let script = Script::compile("filter.rhai", FILTER).expect("compiles");
        let params = script.defaults().expect("defaults");
        let mut c = ScriptController::with_servo_period(&script, &params, plan.clone(), dt_s)
            .expect("starts");
        let mut obs = observation(&plan, 0.0);
        obs.dt_s = dt_s;
        let cmd = c.step(&obs).expect("step");
        let alpha = 1.0 - (-2.0 * std::f64::consts::PI * 100.0 * dt_s).exp();
        assert_eq!(cmd.feedback_n[0], alpha, "dt = {dt_s}");
    }
}

#[test]
fn step_knows_the_servo_period_however_the_controller_was_built() {
    let cmd = common::step_once("  fill(servo_period_s())", 0.0).expect("step");
    assert_eq!(cmd.feedback_n[0], DT_S);
}

#[test]
fn without_a_period_init_says_where_to_find_it() {
    let script = Script::compile("filter.rhai", FILTER).expect("compiles");
    let err = ScriptController::new(&script, &script.defaults().expect("p"), plan())
        .err()
        .expect("unknown period");
    let text = err.to_string();
    assert!(
        text.starts_with("filter.rhai:2:")
            && text.contains("servo_period_s")
            && text.contains("not known"),
        "{text}"
    );
    // params() runs before any run exists: there is no period to give.
    let source = "fn params() { #{ dt: servo_period_s() } }\nfn init(p) { #{} }\nfn step(obs, p) { zeros() }\n";
    let err = Script::compile("law.rhai", source)
        .and_then(|s| s.defaults())
        .expect_err("no period in params()");
    assert!(err.to_string().contains("servo_period_s"), "{err}");
    let _ = Params::default();
}

#[test]
fn the_top_level_is_not_visible_inside_functions() {
    for top in ["const GAIN = 2.0;", "let GAIN = 2.0;"] {
        let source = format!("{top}\n{}", with_step("  fill(GAIN)"));
        let err = start("law.rhai", &source).err().expect("not visible");
        let text = err.to_string();
        assert!(
            text.starts_with("law.rhai:5:") && text.contains("GAIN") && text.contains("top level"),
            "{text}"
        );
    }
    // What scripts/README.md recommends instead: a function.
    let source = format!("fn gain() {{ 2.0 }}\n{}", with_step("  fill(gain())"));
    let mut c = start("law.rhai", &source).expect("starts");
    let cmd = c.step(&observation(&plan(), 0.0)).expect("step");
    assert_eq!(cmd.feedback_n[0], 2.0);
}
