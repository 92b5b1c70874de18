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
    /// A table file cannot be read or is not a table of peak or RMS errors (columns of neither
    /// kind, a value that is not a number or is negative, a slider outside 1 to 6, errors in
    /// micrometres, no rows), or no file gave a cell.
    #[error("{file}: {problem}")]
    File {
        /// The file's path, with `:line` (from 1) for a bad row; `the tables` when no file gave
        /// a cell.
        file: String,
        /// What was expected and what was found.
        problem: String,
    },
    /// The experiment cannot be loaded, edited by `--set`, prepared for the fit (its report
    /// names no baseline or compared controller) or checked, or one of its runs cannot be set
    /// up or run; the text is the underlying error's.
    #[error("the experiment: {0}")]
    Experiment(String),
    /// The rig the fit starts from, or the experiment's `rig_overrides`, cannot be loaded.
    #[error("the rig: {0}")]
    Rig(String),
    /// The fit itself failed: the drawing's kinematics or dynamics at home, the Nelder-Mead
    /// global start (or a parameter it needs missing), a singular Jacobian of the fit at its
    /// optimum, or a candidate whose run reports an error.
    #[error("{0}")]
    Fit(String),
}
