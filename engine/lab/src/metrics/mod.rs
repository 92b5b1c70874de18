//! The metrics of a calibration run, each a function of recorded signals: sine fits, the following
//! error, the transverse vibration ratio (eq. 29), harmonic distortion (eq. 30), sensitivity by
//! ISO 16063-11 method 3 (sine approximation), the 3x3 sensitivity matrix, and expanded uncertainty.
//! Every function has unit tests on synthetic signals whose answer is known.

mod fit;
mod sensitivity;
mod tracking;

pub use fit::{HarmonicFit, SineFit, harmonic_fit, sine_fit, whole_periods};
pub use sensitivity::{
    Sensitivity, expanded_uncertainty, harmonic_distortion_of_acceleration, iso16063_method3,
    phasor, reduction_percent, sensitivity_matrix, transverse_ratio,
};
pub use tracking::{peak_abs, rms};

/// A metric that cannot be computed from the signals given.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum MetricsError {
    /// The signals do not allow the metric: lengths that differ, too few samples, a value that
    /// is not finite, a singular fit, no component at the frequency.
    #[error("{metric}: {problem}")]
    Signal {
        /// The metric, as messages name it (`sine fit`, `ISO 16063-11 method 3`, ...).
        metric: &'static str,
        /// What is wrong with the signals.
        problem: String,
    },
}

pub(crate) fn signal_error(metric: &'static str, problem: impl Into<String>) -> MetricsError {
    MetricsError::Signal {
        metric,
        problem: problem.into(),
    }
}
