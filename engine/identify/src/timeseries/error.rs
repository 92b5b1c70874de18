//! What can go wrong identifying from a time series: every message is one line that names the
//! file, and the column and line, or the parameters, and what would put it right.

/// Errors of the time-series route.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum IdentifyError {
    #[error("{file}: {message}")]
    Io { file: String, message: String },

    /// A column the route needs is not in the header; `hint` says what was found instead.
    #[error("{file}: no column `{column}` in the header{hint}")]
    MissingColumn {
        file: String,
        column: String,
        hint: String,
    },

    #[error("{file}:{line}: column `{column}`: expected a number, found `{value}`")]
    NotNumeric {
        file: String,
        line: usize,
        column: String,
        value: String,
    },

    /// A value that cannot be what the column's name says (its unit, its range).
    #[error("{file}:{line}: column `{column}`: {problem}")]
    BadValue {
        file: String,
        line: usize,
        column: String,
        problem: String,
    },

    /// The samples are not evenly spaced (a gap, a repeated tick, a merged record).
    #[error(
        "{file}:{line}: column `time_s`: the sample interval is {found_s:.6} s where the record's is {expected_s:.6} s: the route needs evenly spaced samples (one record, no gaps)"
    )]
    Interval {
        file: String,
        line: usize,
        found_s: f64,
        expected_s: f64,
    },

    #[error(
        "{file}: {usable} usable samples ({usable_s:.2} s) are too few for {parameters} parameters: at least {needed} ({needed_s:.2} s at {rate_hz:.0} Hz after the {cutoff_hz} Hz filter) are needed; record a longer run"
    )]
    TooShort {
        file: String,
        usable: usize,
        usable_s: f64,
        parameters: usize,
        needed: usize,
        needed_s: f64,
        rate_hz: f64,
        cutoff_hz: f64,
    },

    /// The slider positions of a row are not a pose of the machine.
    #[error("{file}:{line}: the slider positions are not a pose of the machine as built: {reason}")]
    Kinematics {
        file: String,
        line: usize,
        reason: String,
    },

    /// The trajectory does not excite some parameters: each with what would excite it.
    #[error("{file}: the regressor is rank-deficient: this record cannot identify {list}")]
    Unidentifiable {
        file: String,
        /// Parameter names, in the order of the parameter set.
        parameters: Vec<String>,
        /// `name (what would identify it)`, joined.
        list: String,
    },

    /// The known rig or the drawing cannot be used (it does not assemble, it has no force constant).
    #[error("the known rig {rig}: {problem}")]
    Rig { rig: String, problem: String },

    #[error("identification option `{option}`: {problem}")]
    Options { option: String, problem: String },
}
