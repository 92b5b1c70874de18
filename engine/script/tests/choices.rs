//! Regression: a text parameter with a typo (`--set mode=ful`) was accepted unless the script
//! checked it. `params()` can declare a text parameter's allowed values with
//! `choice(default, [allowed, ...])`; the host checks the default, every override and every change
//! against them, with an error listing the allowed values.

mod common;

use common::{observation, plan};
use sim_control::{Controller, Param, Params};
use sim_script::{Script, ScriptController};

const LAW: &str = "fn params() { #{ mode: choice(\"slow\", [\"slow\", \"fast\"]), gain: 1.0 } }\n\
    fn init(p) { #{} }\n\
    fn step(obs, p) { if p.mode == \"fast\" { fill(2.0) } else { fill(1.0) } }\n";

#[test]
fn a_declared_choice_refuses_other_values() {
    let script = Script::compile("law.rhai", LAW).expect("compiles");
    let mut params = script.defaults().expect("defaults");
    assert_eq!(params.text("mode"), Ok("slow"), "the default is plain text");
    assert_eq!(
        script.allowed_values().expect("declared").get("mode"),
        Some(&vec!["slow".to_string(), "fast".to_string()])
    );
    params.apply(&["mode=fsat".into()]).expect("text is text");
    let err = ScriptController::new(&script, &params, plan())
        .err()
        .expect("refused");
    assert!(
        err.to_string()
            .contains("parameter `mode`: expected one of \"slow\", \"fast\"; found \"fsat\""),
        "{err}"
    );
    params.apply(&["mode=fast".into()]).expect("valid");
    let mut c = ScriptController::new(&script, &params, plan()).expect("starts");
    assert_eq!(
        c.step(&observation(&plan(), 0.0)).expect("step").feedback_n[0],
        2.0
    );
    // A change while running is checked the same way, and a refused change changes nothing.
    let mut change = Params::default();
    change.0.insert("mode".into(), Param::Text("medium".into()));
    let err = c.set_params(&change).expect_err("refused");
    assert!(err.to_string().contains("\"slow\", \"fast\""), "{err}");
    assert_eq!(
        c.step(&observation(&plan(), 0.0)).expect("step").feedback_n[0],
        2.0
    );
}

#[test]
fn a_choice_must_be_well_formed() {
    for (call, words) in [
        (
            "choice(\"medium\", [\"slow\", \"fast\"])",
            &["medium", "\"slow\", \"fast\""][..],
        ),
        ("choice(\"slow\", [])", &["empty"]),
        ("choice(\"slow\", [\"slow\", 2])", &["text"]),
    ] {
        let source = format!(
            "fn params() {{ #{{ mode: {call} }} }}\nfn init(p) {{ #{{}} }}\nfn step(obs, p) {{ zeros() }}\n"
        );
        let err = Script::compile("law.rhai", &source)
            .and_then(|s| s.defaults())
            .expect_err(call);
        let text = err.to_string();
        assert!(text.starts_with("law.rhai:1:"), "{call}: {text}");
        for w in words {
            assert!(text.contains(w), "{call}: `{w}` missing from {text}");
        }
    }
}

#[test]
fn the_shipped_scripts_declare_their_modes() {
    for (name, param, bad, allowed) in [
        ("feedforward", "mode", "ful", "\"paper\", \"full_rate\""),
        ("fuzzy_smc", "switching", "sing", "\"fuzzy\", \"sign\""),
    ] {
        let script = Script::builtin(name).expect("shipped").expect("compiles");
        let mut params = script.defaults().expect("defaults");
        params.apply(&[format!("{param}={bad}")]).expect("text");
        let err = ScriptController::new(&script, &params, plan())
            .err()
            .expect("typo refused");
        assert!(
            err.to_string().contains(&format!(
                "parameter `{param}`: expected one of {allowed}; found \"{bad}\""
            )),
            "{err}"
        );
    }
}
