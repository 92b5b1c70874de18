//! The experiment runner: an experiment script declares platform, controllers, motions and sweeps;
//! the runner checks every point before anything runs, runs the points in parallel (deterministic
//! whatever the thread count), keeps each finished point on disk at once (so an interrupted run can
//! resume), splits into shards for CI job matrices and merges them back.

mod report;
mod results;
mod runner;
mod spec;

pub use report::{
    CalibrationRow, PaperTable2, calibration_report, calibration_rows, paper_table2_report,
};
pub use results::{PointResult, Results, merge, read_results};
pub use runner::{Experiment, Progress, RunOptions, Shard};
pub use spec::{
    EXPERIMENT_SCHEMA_VERSION, Point, PointDecl, describe, expand, parse_value, set_path,
};

/// What is wrong with an experiment, its points, its options or its outputs.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Script(#[from] sim_control::ControlError),
    #[error("{context}: field `{path}`: {problem}")]
    Field {
        context: String,
        path: String,
        problem: String,
    },
    #[error("--set {key}: {problem}")]
    Set { key: String, problem: String },
    #[error("{context}: {problem}")]
    Point { context: String, problem: String },
    #[error("{file}: {problem}")]
    Output { file: String, problem: String },
    #[error("{problem}")]
    Options { problem: String },
}
