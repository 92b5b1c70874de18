//! Runs controllers on the simulated rig and keeps what happened.
//!
//! Owns the simulation back end ([`SimBackend`]: the plant, drives and instruments of `sim-plant`
//! behind `sim-control`'s [`sim_control::Backend`]), choosing a controller by name or file
//! ([`ControllerChoice`]), running one motion ([`run_motion`]) and its record: the time series, the
//! summary (peak and RMS following error, eq. 28; current limit hits) and their files, whose columns
//! [`schema`] declares; and the experiment runner (sweeps, metrics, reports). It knows every engine crate below the
//! command line; it parses no command line.

pub mod backend;
pub mod calibration;
pub mod choice;
pub mod emulated;
pub mod experiment;
pub mod gate;
pub mod lock;
pub mod machine;
pub mod metrics;
pub mod record;
pub mod rig;
pub mod run;
pub mod schema;

pub use backend::SimBackend;
pub use choice::ControllerChoice;
pub use record::{RunRecord, RunStatus, Sample, Seen, SliderSummary, Summary};
pub use run::{BackendChoice, LabError, Prepared, RunSpec, run_motion, run_on_backend};
