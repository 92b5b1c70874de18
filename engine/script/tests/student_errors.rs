//! Regression: reading a misspelt property of a map gave `()` and then an unrelated error
//! (`p.kp_n_per_mm * e` said ``Function not found: * ((), Vec6)``). Reading a missing property is now
//! an error at its line and column that names the property, the map (the parameters `p`, the state
//! `this`, a map) and, where the host knows them, the keys it does have.

mod common;

use common::{script_message, start, step_error};
use sim_control::Controller;

#[test]
fn a_misspelt_parameter_names_the_parameters() {
    for (body, column) in [
        ("  p.kp_n_per_mm * zeros()", 5),
        ("  p[\"kp_n_per_mm\"] * zeros()", 5),
    ] {
        let err = step_error(body, 0.1);
        let message = script_message(&err, &format!("law.rhai:4:{column}"), Some(0.1));
        assert!(
            message.contains("`kp_n_per_mm`")
                && message.contains("parameters")
                && message.contains("gain"),
            "{err}"
        );
    }
    // In init too, whatever the argument is called.
    let source = "fn params() { #{ gain: 1.0 } }\nfn init(q) { #{ g: q.gian } }\nfn step(obs, p) { zeros() }\n";
    let err = start("law.rhai", source).err().expect("misspelt");
    let message = script_message(&err, "law.rhai:2:", None);
    assert!(
        message.contains("`gian`") && message.contains("gain"),
        "{err}"
    );
}

#[test]
fn a_misspelt_state_key_names_the_state_keys() {
    let err = step_error("  fill(this.gian)", 0.1);
    let message = script_message(&err, "law.rhai:4:", Some(0.1));
    assert!(
        message.contains("`gian`") && message.contains("state") && message.contains("n"),
        "{err}"
    );
    // A nested map of the state.
    let source = common::with_step("  fill(this.gains.kp + this.gains.kq)")
        .replace("#{ n: 0 }", "#{ gains: #{ kp: 1.0, kd: 2.0 } }");
    let mut c = start("law.rhai", &source).expect("starts");
    let err = c
        .step(&common::observation(&common::plan(), 0.1))
        .expect_err("kq");
    let message = script_message(&err, "law.rhai:4:", Some(0.1));
    assert!(
        message.contains("`kq`") && message.contains("this.gains") && message.contains("kd, kp"),
        "{err}"
    );
}

#[test]
fn a_missing_property_of_any_map_is_an_error() {
    let err = step_error("  let m = #{ a: 1.0 };\n  fill(m.b)", 0.1);
    let message = script_message(&err, "law.rhai:5:", Some(0.1));
    assert!(message.contains("`b`") && message.contains("`m`"), "{err}");
    // Setting a new key and testing for one still work.
    common::step_once(
        "  let m = #{};\n  m.b = 2.0;\n  if \"c\" in m { throw \"no\"; }\n  fill(m.b)",
        0.1,
    )
    .expect("valid");
}

#[test]
fn a_misspelt_observation_field_lists_the_fields() {
    let err = step_error("  obs.q_mm", 0.1);
    let message = script_message(&err, "law.rhai:4:", Some(0.1));
    assert!(
        message.contains("`q_mm`")
            && message.contains("Observation")
            && message.contains("q_dot_m_per_s"),
        "{err}"
    );
    let err = step_error("  obs.reference.pos", 0.1);
    let message = script_message(&err, "law.rhai:4:", Some(0.1));
    assert!(
        message.contains("`pos`") && message.contains("pose_rate"),
        "{err}"
    );
}
