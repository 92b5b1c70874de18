//! Controllers written as Rhai scripts: the sandboxed host, the script API and its generated
//! definitions. The only crate that knows rhai.
//!
//! Owns compiling a script once ([`Script`]), running it as a [`sim_control::Controller`]
//! ([`ScriptController`]) and the functions scripts call ([`api`]). Knows the controller API and the
//! model; never the plant, the back ends or the command line.

pub mod api;
mod command;
mod definitions;
mod errors;
pub mod experiment;
pub mod host;
mod params;
mod sandbox;
pub mod types;

pub use experiment::{experiment_from_source, load_experiment};
pub use host::{BUILTIN_SCRIPTS, Script, ScriptController};
pub use sandbox::{
    MAX_HELD_BYTES, MAX_OPERATIONS_PER_CALL, MAX_PRINT_LINES, MAX_WALL_CLOCK_PER_CALL,
};
pub use types::{Choice, FuzzyTable, Mat6, Model, Vec6};

/// The script API's definitions (the text of `scripts/api.d.rhai`), generated from the registrations.
pub fn api_definitions() -> String {
    let mut engine = rhai::Engine::new_raw();
    api::register_core(&mut engine);
    let plan = default_plan();
    api::register_run(
        &mut engine,
        std::sync::Arc::new(plan),
        api::ServoPeriod::default(),
    );
    definitions::write_definitions(&engine)
}

/// A plan on the default platform holding home, for generating definitions.
fn default_plan() -> sim_control::Plan {
    let platform = match sim_model::Platform::default_platform() {
        Ok(p) => p,
        Err(e) => panic!("the built-in platform is valid (a test checks it): {e}"),
    };
    let motion = sim_model::Motion::sine(platform.home(), sim_model::Axis::Z, 0.0, 0.0, 0.0);
    sim_control::Plan::new(platform, motion, 0.0)
}
