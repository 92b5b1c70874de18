//! Identification from summary tables: the rig's parameters fitted through simulation to the peak
//! and RMS following errors a paper publishes.
//!
//! The tables say little per number and nothing of time, so each candidate machine is simulated:
//! the experiment that made the tables (its controllers, motion and servo) is run on the reduced
//! plant with the native twins of its controllers and without the calibration instruments, for the
//! two controllers the tables compare, at the tables' amplitudes. The fitted parameters are, per
//! slider, the moving mass, the force constant (the loop's stiffness), and the feedforward path's
//! gain and bias; everything else of the rig stays as given. A global start on a quasi-static
//! surrogate (Nelder-Mead from several starts, argmin) is refined by Levenberg-Marquardt on the
//! simulation, with bounds and priors; uncertainties and correlations come from the Jacobian at the
//! optimum (`fit.rs`).

mod data;
mod fit;
mod output;
mod simulate;

pub use data::{Arm, Cell, Figure, Tables};
pub use fit::{
    CellFit, FitOptions, Progress, TableFit, fit_tables, mirrored_bias_n, predict_cells,
    static_miss_n,
};
pub use simulate::{Kind, ParamSpec, Simulation, default_params};

/// Why a table fit cannot start or could not run.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// A table file is not a table of peak or RMS errors (columns of neither kind, a value that
    /// is not a number or is negative, a slider outside 1 to 6, errors in micrometres, no rows),
    /// or no file gave a cell.
    #[error("{file}: {problem}")]
    File {
        /// The file's path, with `:line` (from 1) for a bad row; `the tables` when no file gave
        /// a cell.
        file: String,
        /// What was expected and what was found.
        problem: String,
    },
    /// A table file cannot be read (missing, unreadable, not UTF-8, larger than
    /// `sim_model::files::MAX_ASSET_BYTES`).
    #[error("{file}: {source}")]
    Read {
        /// The file's path.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The experiment cannot be loaded (its script fails: [`ExperimentError::Script`]), edited by
    /// `--set` or checked, or one of its runs cannot be set up.
    ///
    /// [`ExperimentError::Script`]: sim_lab::experiment::ExperimentError::Script
    #[error("the experiment: {0}")]
    Experiment(#[source] sim_lab::experiment::ExperimentError),
    /// The experiment cannot be prepared for the fit: a `--set` without `=`, a report that names
    /// no baseline or compared controller, a controller it names that is missing, a declaration
    /// that is not a map.
    #[error("the experiment: {0}")]
    Declaration(String),
    /// One of the experiment's runs cannot start (its controller, motion or rig is refused).
    #[error("the experiment: {0}")]
    Run(#[source] sim_lab::LabError),
    /// The experiment's `rig_overrides` are not a TOML table (a null, a value TOML has not).
    #[error("the rig: rig_overrides: {0}")]
    RigOverrides(#[source] serde_json::Error),
    /// The rig the fit starts from, with the experiment's `rig_overrides`, cannot be loaded.
    #[error("the rig: {0}")]
    Rig(#[source] sim_plant::as_built::RigFileError),
    /// The drawing's kinematics or dynamics at home fail.
    #[error("{0}")]
    Drawing(#[source] sim_model::KinematicsError),
    /// The Nelder-Mead global start cannot be set up or failed (argmin's error).
    #[error("{0}")]
    Optimizer(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The fit itself failed: the Jacobian at home singular, a parameter the global start needs
    /// missing, a singular Jacobian of the fit at its optimum, or a candidate whose run reports
    /// an error.
    #[error("{0}")]
    Fit(String),
}
