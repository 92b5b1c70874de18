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
    #[error("{file}: {problem}")]
    File { file: String, problem: String },
    #[error("the experiment: {0}")]
    Experiment(String),
    #[error("the rig: {0}")]
    Rig(String),
    #[error("{0}")]
    Fit(String),
}
