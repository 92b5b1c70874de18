//! The experiment runner: an experiment script declares platform, controllers, motions and sweeps;
//! the runner checks every point before anything runs, runs the points in parallel (deterministic
//! whatever the thread count), keeps each finished point on disk at once (so an interrupted run can
//! resume), splits into shards for CI job matrices and merges them back.

mod certificate;
mod report;
mod results;
mod runner;
mod spec;

pub use certificate::{
    CalibrationRow, PAPER_TABLE3_CSV, calibration_certificate, calibration_repeats,
    calibration_report, calibration_rows,
};
pub mod table;
pub use report::{
    Agreement, CrossAxis, METRIC_NAMES, PaperSeries, PaperTable2, RENAMED_METRICS, ablation_report,
    cross_axis_quantity, is_figure_quantity, paper_series, paper_table2_comparison,
    paper_table2_report, point_value, slider_quantity,
};
/// The content hash the results and the dry-run gate (`crate::gate`) use.
pub(crate) use results::fnv1a_hex;
pub use results::{PointResult, RESULTS_SCHEMA_VERSION, Results, merge, read_results};
pub use runner::{Experiment, PointFailure, PointRunner, Progress, RecordSink, RunOptions, Shard};
pub use spec::{
    ConditionsSpec, EXPERIMENT_SCHEMA_VERSION, FigureKind, FigureSpec, PaperData, Point, PointDecl,
    ReportKind, ReportSpec, describe, expand, parse_value, set_path, values_match,
};
pub use table::{Block, Table};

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
