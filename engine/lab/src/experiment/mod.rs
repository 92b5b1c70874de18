//! The experiment runner: an experiment script declares platform, controllers, motions and sweeps;
//! the runner checks every point before anything runs, runs the points in parallel (deterministic
//! whatever the thread count), keeps each finished point on disk at once (so an interrupted run can
//! resume), splits into shards for CI job matrices and merges them back.

mod certificate;
mod quantity;
mod report;
mod results;
mod runner;
mod spec;

pub use certificate::{
    CalibrationRow, PAPER_TABLE3_CSV, calibration_certificate, calibration_repeats,
    calibration_report, calibration_rows,
};
pub mod table;
pub use quantity::{
    Channel, CrossAxis, FigureY, Metric, Plotted, Quantity, QuantityError, RENAMED_METRICS,
    SeriesKind, Statistic,
};
pub use report::{
    Agreement, PaperSeries, PaperTable2, ablation_report, paper_series, paper_table2_comparison,
    paper_table2_report,
};
/// The content hash the results and the dry-run gate (`crate::gate`) use.
pub(crate) use results::fnv1a_hex;
pub use results::{PointResult, RESULTS_SCHEMA_VERSION, Results, merge, read_results};
pub use runner::{
    DeclError, Experiment, PointFailure, PointRunner, Progress, RecordSink, RunOptions, Shard,
};
pub use spec::{
    ConditionsSpec, EXPERIMENT_SCHEMA_VERSION, FigureKind, FigureSpec, PaperData, Point, PointDecl,
    ReportKind, ReportSpec, describe, expand, parse_value, set_path, values_match,
};
pub use table::{Block, Table};

/// What is wrong with an experiment, its points, its options or its outputs.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The experiment script or a controller it names fails to load or compile, or a
    /// controller's default parameters cannot be had.
    #[error(transparent)]
    Script(#[from] sim_control::ControlError),
    /// A field of the declaration is wrong: of the wrong type, unknown, out of range, or naming
    /// something the experiment does not have.
    #[error("{context}: field `{path}`: {problem}")]
    Field {
        /// Where: the experiment file, `experiment`, or a point (`point key=value, ...`, with its
        /// controller).
        context: String,
        /// The field's dotted path in the declaration (`motion.cycles`, `sweep.<key>`,
        /// `figures[i].y`, ...).
        path: String,
        /// What was expected and what was found.
        problem: String,
    },
    /// A `--set key=value` that cannot be applied: no `=`, a path through something that is not a
    /// map, a parameter no controller declares, or a key the sweep, the points or a controller's
    /// own `set` would replace.
    #[error("--set {key}: {problem}")]
    Set {
        /// The key set (the whole argument when it has no `=`).
        key: String,
        /// Why it cannot be applied, and what to set instead where there is a fix.
        problem: String,
    },
    /// A point cannot be made into a run, or its run fails the checks before it starts: its rig,
    /// platform, motion, drive, instruments, controller or parameters.
    #[error("{context}: {problem}")]
    Point {
        /// The point: `point N (key=value, ...)`.
        context: String,
        /// What is wrong: the failing step's error (a rig file's, the platform's, the run's
        /// checks), kept as the source, or the runner's own words.
        #[source]
        problem: runner::PointFailure,
    },
    /// A file cannot be read or written: `results.json`, `summary.csv`, a point's time series,
    /// or what a record sink writes.
    #[error("{file}: {problem}")]
    Output {
        /// The file or folder, or `the outputs of point N` for a record sink's failure.
        file: String,
        /// The I/O, JSON or sink error, or the schema found in place of the expected one: the
        /// error itself, kept as the source.
        #[source]
        problem: runner::PointFailure,
    },
    /// The run as a whole cannot go on: a bad `--shard`, a `--resume` from another declaration,
    /// shards that are not of one experiment or disagree on a point, points that fail their
    /// checks, a thread pool that cannot start, a worker that panicked.
    #[error("{problem}")]
    Options {
        /// What is wrong, naming the option where one is at fault.
        problem: String,
    },
}
