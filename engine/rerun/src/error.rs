//! The crate's one error type.

use std::path::PathBuf;

/// What went wrong writing or reading a recording; each variant names the file or entity involved.
#[derive(Debug, thiserror::Error)]
pub enum RerunError {
    /// The folder the recording goes into could not be created.
    #[error("{}: cannot create the folder for the recording: {source}", .path.display())]
    CreateFolder {
        /// The folder.
        path: PathBuf,
        /// Why it could not be created.
        source: std::io::Error,
    },
    /// The recording file could not be created (no permission, a file in the way, ...).
    #[error("{}: cannot create the recording: {source}", .path.display())]
    Create {
        /// The recording file.
        path: PathBuf,
        /// What the SDK reported.
        source: rerun::RecordingStreamError,
    },
    /// The data logged could not all be written to the file.
    #[error("{}: cannot finish writing the recording: {source}", .path.display())]
    Flush {
        /// The recording file.
        path: PathBuf,
        /// What the SDK reported.
        source: rerun::sink::SinkFlushError,
    },
    /// An entity's data could not be serialised or sent.
    #[error("logging `{entity}`: {source}")]
    Log {
        /// The entity path, e.g. `run/series/slider_1/following_error_um`.
        entity: String,
        /// What the SDK reported.
        source: rerun::RecordingStreamError,
    },
    /// A decimation rate that is not a positive, finite number of Hz.
    #[error("{what}: expected a positive rate in Hz, found {found_hz}")]
    Rate {
        /// The option, e.g. `pose_rate_hz`.
        what: &'static str,
        /// The value given (Hz).
        found_hz: f64,
    },
    /// The built-in instrument configuration (the interferometer and accelerometer geometry) did
    /// not load.
    #[error("the built-in instruments: {0}")]
    Instruments(#[from] sim_plant::instruments::InstrumentsError),
    /// The recording file could not be opened for reading.
    #[error("{}: cannot open the recording: {source}", .path.display())]
    Open {
        /// The recording file.
        path: PathBuf,
        /// Why it could not be opened.
        source: std::io::Error,
    },
    /// The file is not an RRD stream this version of rerun can decode.
    #[error("{}: cannot decode the recording: {reason}", .path.display())]
    Decode {
        /// The recording file.
        path: PathBuf,
        /// The decoder's message, with its causes.
        reason: String,
    },
}

/// Wraps an SDK error with the entity being logged.
pub(crate) fn at<T, E: Into<rerun::RecordingStreamError>>(
    entity: &str,
    result: Result<T, E>,
) -> Result<T, RerunError> {
    result.map_err(|e| RerunError::Log {
        entity: entity.to_string(),
        source: e.into(),
    })
}
