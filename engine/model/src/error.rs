//! Errors of the model crate; each variant carries the numbers needed to act on it.

use std::fmt;

/// A platform description that cannot be loaded: the file, the field and what is wrong.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DescriptionError {
    #[error("{file}: {message}")]
    Io { file: String, message: String },
    /// TOML syntax or schema error; the message carries line:column from the parser.
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: field `{field}`: {problem}")]
    Invalid {
        file: String,
        field: String,
        problem: String,
    },
}

/// Kinematic failures at one pose or one set of slider positions. Legs are numbered from 1.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum KinematicsError {
    #[error(
        "leg {leg} cannot reach its rail: (d.e)^2 - |d|^2 + L^2 = {discriminant_m2:.3e} m^2 < 0"
    )]
    LegCannotReach { leg: usize, discriminant_m2: f64 },
    #[error(
        "forward kinematics did not converge: {iterations} iterations, slider residual {residual_m:.3e} m"
    )]
    ForwardKinematicsDiverged { iterations: usize, residual_m: f64 },
    #[error("the Jacobian is singular at this pose (n.e = {min_leg_rail_cos:.3e} on leg {leg})")]
    Singular { leg: usize, min_leg_rail_cos: f64 },
}

/// The quantity a workspace or motion check failed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Reach,
    Stroke,
    LegRailAngle,
    ConditionNumber,
    PlatformSpeed,
    PlatformAcceleration,
    SliderSpeed,
    SliderAcceleration,
    SliderForce,
    Translation,
    Rotation,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::Reach => "leg reach",
            Quantity::Stroke => "slider stroke",
            Quantity::LegRailAngle => "leg-to-rail |n.e|",
            Quantity::ConditionNumber => "Jacobian condition number",
            Quantity::PlatformSpeed => "platform speed",
            Quantity::PlatformAcceleration => "platform acceleration",
            Quantity::SliderSpeed => "slider speed",
            Quantity::SliderAcceleration => "slider acceleration",
            Quantity::SliderForce => "slider force",
            Quantity::Translation => "translation range",
            Quantity::Rotation => "rotation range",
        })
    }
}

/// A pose or motion that breaks a limit. `leg` is 1-based and `None` for whole-platform quantities;
/// `time_s` is `None` for a single pose.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct LimitError {
    pub time_s: Option<f64>,
    pub leg: Option<usize>,
    pub quantity: Quantity,
    /// The value found, in SI units (m, m/s, m/s^2, N, or dimensionless).
    pub value: f64,
    /// The bound it breaks, same unit; for a stroke the violated end.
    pub limit: f64,
    pub unit: &'static str,
}

impl fmt::Display for LimitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(t) = self.time_s {
            write!(f, "at t = {t:.4} s: ")?;
        }
        if let Some(leg) = self.leg {
            write!(f, "leg {leg}: ")?;
        }
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        write!(
            f,
            "{} {:.6}{unit} beyond the limit {:.6}{unit}",
            self.quantity, self.value, self.limit
        )
    }
}

/// Why a motion was refused before it ran. The inner errors are part of the message, not a `source`,
/// so a report chain prints them once.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("motion refused: {0}")]
    Limit(LimitError),
    #[error("motion refused: at t = {time_s:.4} s: {reason}")]
    Kinematics {
        time_s: f64,
        reason: KinematicsError,
    },
    /// A duration and rate whose samples cannot be counted, or more than a check should take on.
    #[error(
        "motion refused: {duration_s} s at {rate_hz} Hz is {samples:.3e} samples: expected a finite duration of at most {max_samples:.1e} samples ({max_s:.0} s at this rate); shorten the duration or lower the rate"
    )]
    TooLong {
        duration_s: f64,
        rate_hz: f64,
        samples: f64,
        max_samples: f64,
        max_s: f64,
    },
    /// A sinusoid with a value no motion can have: the one rule for every way a motion is given
    /// (command line, experiment, viewer).
    #[error(
        "motion refused: sinusoid {index} ({axis}): {what}: expected {expected}, found {found}"
    )]
    Sine {
        index: usize,
        axis: &'static str,
        what: &'static str,
        expected: &'static str,
        found: f64,
    },
}
