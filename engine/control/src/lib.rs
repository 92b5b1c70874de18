//! The controller API of the 6-PSS, shared by every controller and every back end.
//!
//! Owns what a controller sees and returns ([`Observation`], [`Command`]), its parameters
//! ([`Params`]), the planned motion it follows ([`Plan`]), the controller's own model of the platform
//! ([`ModelErrors`]), the [`Backend`] interface a plant or a physical rig implements (modelled on
//! ros2_control's hardware interface), the native reference controllers ([`native`]) and the closed
//! loop that ties them together ([`run`]). It knows the model crate; it never sees rapier, rhai or the
//! command line.
//!
//! One servo tick, as [`run::ClosedLoop::tick`] runs it (and [`run::run_closed_loop`] for a whole run):
//! `backend.read()` -> observation (encoders + reference at that time + previous command) ->
//! `controller.step()` -> command checked (six finite forces) -> `backend.write()` (the period passes).

pub mod backend;
pub mod command;
pub mod fuzzy;
pub mod model_errors;
pub mod native;
pub mod params;
pub mod plan;
pub mod run;

pub use backend::{Backend, BackendError, BackendState, ChainLimits, Lifecycle};
pub use command::{Command, ControlError, Controller, Observation};
pub use model_errors::{Body, ModelErrors, ModelErrorsError};
pub use params::{Override, OverrideValue, Param, ParamError, Params};
pub use plan::{Plan, Reference};
