//! Regression: a map returned by `step` without `feedback_n` counted as zero feedback without a
//! word (a misspelt key commanded nothing). A map must have `feedback_n` and may have
//! `feedforward_n`; anything else is an error naming the keys found and the keys expected.

mod common;

use common::{script_message, step_error, step_once};
use nalgebra::Vector6;

#[test]
fn a_returned_map_must_have_feedback_n() {
    for (body, found) in [
        ("  #{ feedforward_n: fill(1.0) }", "feedforward_n"),
        ("  #{}", "no keys"),
        ("  #{ feedback: fill(1.0) }", "feedback"),
        (
            "  #{ feedbackn: fill(1.0), feedforward_n: zeros() }",
            "feedbackn, feedforward_n",
        ),
    ] {
        let err = step_error(body, 0.2);
        let message = script_message(&err, "law.rhai", Some(0.2));
        assert!(
            message.contains("feedback_n")
                && message.contains("feedforward_n")
                && message.contains(&format!("found {found}")),
            "{body}: {err}"
        );
    }
}

#[test]
fn a_returned_map_may_only_have_feedback_n_and_feedforward_n() {
    let err = step_error("  #{ feedback_n: zeros(), gain: 2.0 }", 0.2);
    let message = script_message(&err, "law.rhai", Some(0.2));
    assert!(
        message.contains("`gain`") && message.contains("found feedback_n, gain"),
        "{err}"
    );
}

#[test]
fn the_accepted_returns_are_unchanged() {
    let cmd = step_once("  #{ feedback_n: fill(2.0) }", 0.0).expect("feedback only");
    assert_eq!(
        (cmd.feedback_n, cmd.feedforward_n),
        (Vector6::repeat(2.0), Vector6::zeros())
    );
    let cmd = step_once(
        "  #{ feedback_n: fill(2.0), feedforward_n: [1, 2, 3, 4, 5, 6] }",
        0.0,
    )
    .expect("both");
    assert_eq!(
        cmd.feedforward_n,
        Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    );
    let cmd = step_once("  command(fill(1.0), fill(3.0))", 0.0).expect("a command");
    assert_eq!(cmd.total_n(), Vector6::repeat(4.0));
    let cmd = step_once("  [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]", 0.0).expect("an array");
    assert_eq!(cmd.feedback_n[5], 6.0);
}
