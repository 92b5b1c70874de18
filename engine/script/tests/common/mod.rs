//! Helpers shared by the host's integration tests: a plan on the default platform, an observation
//! on it, and a script built around one `step` body.
#![allow(dead_code)] // each test file uses its own subset

use sim_control::{Command, ControlError, Controller, Observation, Plan};
use sim_model::{Axis, Motion, Platform};
use sim_script::{Script, ScriptController};
use std::sync::Arc;

/// The servo period of the observations (s), the rig's 2.5 kHz.
pub const DT_S: f64 = 0.4e-3;

pub fn plan() -> Arc<Plan> {
    let p = Platform::default_platform().expect("platform");
    let m = Motion::sine(p.home(), Axis::Z, 0.01, 0.5, 0.0);
    Arc::new(Plan::new(p, m, 0.0))
}

pub fn observation(plan: &Plan, time_s: f64) -> Observation {
    let reference = plan.at(time_s).expect("reference");
    Observation {
        time_s,
        dt_s: DT_S,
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

/// A script with the given `step` body (and trivial params/init); the body starts on line 4.
pub fn with_step(body: &str) -> String {
    format!(
        "fn params() {{ #{{ gain: 1.0 }} }}\nfn init(p) {{ #{{ n: 0 }} }}\nfn step(obs, p) {{\n{body}\n}}\n"
    )
}

pub fn start(name: &str, source: &str) -> Result<ScriptController, ControlError> {
    let script = Script::compile(name, source)?;
    let params = script.defaults()?;
    ScriptController::new(&script, &params, plan())
}

/// The result of one step at `time_s` of a script whose `step` body is `body`.
pub fn step_once(body: &str, time_s: f64) -> Result<Command, ControlError> {
    let plan = plan();
    let mut c = start("law.rhai", &with_step(body)).expect("starts");
    c.step(&observation(&plan, time_s))
}

/// The error of one step of a script whose `step` body is `body`.
pub fn step_error(body: &str, time_s: f64) -> ControlError {
    step_once(body, time_s).expect_err("the step fails")
}

/// The message of `err`, asserting it is a script error at `time_s` whose location starts with
/// `location` (e.g. `law.rhai:4:`).
pub fn script_message(err: &ControlError, location: &str, time_s: Option<f64>) -> String {
    match err {
        ControlError::Script {
            location: l,
            message,
            time_s: t,
        } => {
            assert!(
                l.starts_with(location),
                "location {l}, expected {location}: {err}"
            );
            assert_eq!(*t, time_s, "{err}");
            message.clone()
        }
        other => panic!("expected a script error, found {other:?}"),
    }
}

/// Runs `f` on another thread and fails the test if it takes longer than `limit_s`: a hang is a
/// failure, not a test that never ends.
pub fn within<T: Send + 'static>(limit_s: f64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        // After a timeout the receiver is gone: the test has failed already.
        tx.send(f()).ok();
    });
    rx.recv_timeout(std::time::Duration::from_secs_f64(limit_s))
        .unwrap_or_else(|_| panic!("did not finish within {limit_s} s"))
}
