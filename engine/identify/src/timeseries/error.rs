//! What can go wrong identifying from a time series: every message is one line that names the
//! file, and the column and line, or the parameters, and what would put it right.

/// Errors of the time-series route.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// The record cannot be read (missing, unreadable, not UTF-8, larger than
    /// `sim_model::files::MAX_RECORD_BYTES`).
    #[error("{file}: {source}")]
    Io {
        /// The record's path or name.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },

    /// The record is empty (nothing but white space).
    #[error("{file}: empty: expected a header line (time_s, q_i_m, current_i_a, ...) and rows")]
    Empty {
        /// The record's path or name.
        file: String,
    },

    /// A column the route needs is not in the header; `hint` says what was found instead.
    #[error("{file}: no column `{column}` in the header{hint}")]
    MissingColumn {
        /// The record's path or name.
        file: String,
        /// The column's name, e.g. `q_3_m`.
        column: String,
        /// Text appended to the message, starting with `;` or ` (`: a column of the same
        /// quantity in another unit, a near name, or the header's first columns.
        hint: String,
    },

    /// A value the route needs is not a finite number.
    #[error("{file}:{line}: column `{column}`: expected a number, found `{value}`")]
    NotNumeric {
        /// The record's path or name.
        file: String,
        /// The file's line, from 1 (the header is line 1).
        line: usize,
        /// The column's name.
        column: String,
        /// The text found, trimmed (empty when the row has no such field).
        value: String,
    },

    /// A value that cannot be what the column's name says (its unit, its range).
    #[error("{file}:{line}: column `{column}`: {problem}")]
    BadValue {
        /// The record's path or name.
        file: String,
        /// The file's line, from 1 (the header is line 1).
        line: usize,
        /// The column's name (`time_s`, `q_3_m`, `current_3_a`, `phase`).
        column: String,
        /// What was expected and what was found, with the likely unit mistake.
        problem: String,
    },

    /// The samples are not evenly spaced (a gap, a repeated tick, a merged record).
    #[error(
        "{file}:{line}: column `time_s`: the sample interval is {found_s:.6} s where the record's is {expected_s:.6} s: the route needs evenly spaced samples (one record, no gaps)"
    )]
    Interval {
        /// The record's path or name.
        file: String,
        /// The line of the sample that ends the odd interval, from 1.
        line: usize,
        /// That interval (s).
        found_s: f64,
        /// The record's mean interval (s).
        expected_s: f64,
    },

    /// The record leaves too few rows for the parameters: checked on the record before any work
    /// (`usable` and `needed` then count the record's samples), and again on the stacked problem
    /// (they then count its rows, one per instant and slider).
    #[error(
        "{file}: {usable} usable samples ({usable_s:.2} s) are too few for {parameters} parameters: at least {needed} ({needed_s:.2} s at {rate_hz:.0} Hz after the {cutoff_hz} Hz filter) are needed; record a longer run"
    )]
    TooShort {
        /// The record's path or name.
        file: String,
        /// How many there are: the record's samples, or the problem's rows.
        usable: usize,
        /// What they last (s).
        usable_s: f64,
        /// Parameters to identify.
        parameters: usize,
        /// How many are needed, from [`super::ROWS_PER_PARAMETER`] rows per parameter.
        needed: usize,
        /// What they would last (s).
        needed_s: f64,
        /// The record's sample rate, or the problem's decimated rate (Hz).
        rate_hz: f64,
        /// The narrow filter's cutoff, `Options::cutoff_hz` (Hz).
        cutoff_hz: f64,
    },

    /// The slider positions of a row are not a pose of the machine.
    #[error("{file}:{line}: the slider positions are not a pose of the machine as built: {source}")]
    Kinematics {
        /// The record's path or name.
        file: String,
        /// The file's line of the sample, from 1; 0 for samples from no file.
        line: usize,
        /// The kinematics error (forward kinematics diverged, a leg cannot reach, a singular
        /// pose).
        #[source]
        source: sim_model::KinematicsError,
    },

    /// The trajectory does not excite some parameters: each with what would excite it.
    #[error("{file}: the regressor is rank-deficient: this record cannot identify {list}")]
    Unidentifiable {
        /// The record's path or name.
        file: String,
        /// Parameter names, in the order of the parameter set.
        parameters: Vec<String>,
        /// `name (what would identify it)`, joined.
        list: String,
    },

    /// The known rig or the drawing cannot be used (it does not assemble, it has no force constant).
    #[error("the known rig {rig}: {source}")]
    Rig {
        /// Where the known rig came from (its path, or its built-in name).
        rig: String,
        /// The underlying error.
        #[source]
        source: KnownRigError,
    },

    /// An option of [`super::Options`] is out of its range (a cutoff that is not positive, the
    /// narrow cutoff not below the derivative one, a rank tolerance outside (0, 1)).
    #[error("identification option `{option}`: {problem}")]
    Options {
        /// The option's field name, e.g. `cutoff_hz`.
        option: String,
        /// What was expected and what was found.
        problem: String,
    },
}

/// Why the known rig, or the drawing with it, cannot be used: the source of
/// [`IdentifyError::Rig`].
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum KnownRigError {
    /// The machine as built does not assemble from the drawing and the known rig.
    #[error(transparent)]
    Description(#[from] sim_model::DescriptionError),
    /// A pose of a planned motion is out of the built machine's reach.
    #[error(transparent)]
    Kinematics(#[from] sim_model::KinematicsError),
}
