//! Errors of the model crate; each variant carries the numbers needed to act on it.

use std::fmt;

/// A platform description that cannot be loaded: the file, the field and what is wrong.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DescriptionError {
    /// The file cannot be read: missing, unreadable, not UTF-8, or larger than
    /// [`crate::files::MAX_ASSET_BYTES`].
    #[error("{file}: {message}")]
    Io {
        /// The path as given.
        file: String,
        /// The I/O error's text.
        message: String,
    },
    /// TOML syntax or schema error; the message carries line:column from the parser.
    #[error("{file}: {message}")]
    Parse {
        /// The file's name with `:line:column` of the error appended when the parser gives a
        /// position.
        file: String,
        /// The parser's message (an unknown field, a missing one, a wrong type).
        message: String,
    },
    /// The file parses but a value is refused by validation (a non-positive mass, a rail
    /// direction that is not a unit vector, a home pose out of reach).
    #[error("{file}: field `{field}`: {problem}")]
    Invalid {
        /// The file's name: its path, the built-in copy's name, or for a machine as built the
        /// file its deviations come from.
        file: String,
        /// The field's path in the file, e.g. `joint[3].stroke_m` (joints numbered from 1).
        field: String,
        /// What was expected and what was found.
        problem: String,
    },
}

/// Kinematic failures at one pose or one set of slider positions. Legs are numbered from 1.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum KinematicsError {
    #[error(
        "leg {leg} cannot reach its rail: (d.e)^2 - |d|^2 + L^2 = {discriminant_m2:.3e} m^2 < 0"
    )]
    /// Inverse kinematics has no real solution: the platform joint is farther from the rail than
    /// the leg's length. Eq. (2).
    LegCannotReach {
        /// The leg, 1 to 6.
        leg: usize,
        /// (d.e)^2 - |d|^2 + L^2, negative (m^2).
        discriminant_m2: f64,
    },
    #[error(
        "forward kinematics did not converge: {iterations} iterations, slider residual {residual_m:.3e} m"
    )]
    /// Newton-Raphson forward kinematics did not bring the slider residual below
    /// [`crate::kinematics::FK_TOLERANCE_M`]: it ran out of iterations or met a singular step.
    ForwardKinematicsDiverged {
        /// Iterations done before giving up.
        iterations: usize,
        /// The largest slider-position error at the last iterate (m).
        residual_m: f64,
    },
    #[error("the Jacobian is singular at this pose (n.e = {min_leg_rail_cos:.3e} on leg {leg})")]
    /// A solve with the Jacobian (or its transpose) failed: the pose is singular.
    Singular {
        /// The leg, 1 to 6, with the smallest |n.e|; 0 when the caller names no leg.
        leg: usize,
        /// That leg's |n.e|; 0 when `leg` is 0.
        min_leg_rail_cos: f64,
    },
}

/// The quantity a workspace or motion check failed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A leg's reach to its rail; no check reports it at present (an unreachable pose is a
    /// [`KinematicsError::LegCannotReach`]).
    Reach,
    /// A slider position against its stroke end (m).
    Stroke,
    /// A leg's |n.e| against `limits.min_leg_rail_cos`.
    LegRailAngle,
    /// The Jacobian's scaled condition number against `limits.max_condition_number`.
    ConditionNumber,
    /// The speed of the platform origin, base frame (m/s).
    PlatformSpeed,
    /// The acceleration of the platform origin, base frame (m/s^2).
    PlatformAcceleration,
    /// A slider's speed along its rail (m/s).
    SliderSpeed,
    /// A slider's acceleration along its rail (m/s^2).
    SliderAcceleration,
    /// A slider's force of the inverse dynamics against the drive chain's force limit (N).
    SliderForce,
    /// A translation from home on one of x, y, z (m).
    Translation,
    /// A rotation from home on one of alpha, beta, gamma (rad).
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
    /// Time of the failing sample from the motion's start (s); `None` for a single pose.
    pub time_s: Option<f64>,
    /// The leg or slider, 1 to 6; `None` for a whole-platform quantity.
    pub leg: Option<usize>,
    /// What was checked.
    pub quantity: Quantity,
    /// The value found, in SI units (m, m/s, m/s^2, N, or dimensionless).
    pub value: f64,
    /// The bound it breaks, same unit; for a stroke the violated end.
    pub limit: f64,
    /// The unit of `value` and `limit` as printed (`m`, `m/s`, `m/s^2`, `N`, `rad`), empty when
    /// dimensionless.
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
    /// A sample breaks a limit (range, stroke, leg-to-rail angle, condition number, speed,
    /// acceleration or force); the error's `time_s` is set.
    #[error("motion refused: {0}")]
    Limit(LimitError),
    /// Inverse kinematics or inverse dynamics failed at a sample (a leg that cannot reach, a
    /// singular pose).
    #[error("motion refused: at t = {time_s:.4} s: {reason}")]
    Kinematics {
        /// Time of the sample from the motion's start (s).
        time_s: f64,
        /// The failure.
        reason: KinematicsError,
    },
    /// A duration and rate whose samples cannot be counted, or more than a check should take on.
    #[error(
        "motion refused: {duration_s} s at {rate_hz} Hz is {samples:.3e} samples: expected a finite duration of at most {max_samples:.1e} samples ({max_s:.0} s at this rate); shorten the duration or lower the rate"
    )]
    TooLong {
        /// The duration asked for (s).
        duration_s: f64,
        /// The sampling rate asked for (Hz).
        rate_hz: f64,
        /// `duration_s * rate_hz`, which may be infinite, negative or NaN.
        samples: f64,
        /// The bound, [`crate::motion::MAX_CHECKED_SAMPLES`].
        max_samples: f64,
        /// The longest duration the bound allows at `rate_hz` (s).
        max_s: f64,
    },
    /// A sinusoid with a value no motion can have: the one rule for every way a motion is given
    /// (command line, experiment, viewer).
    #[error(
        "motion refused: sinusoid {index} ({axis}): {what}: expected {expected}, found {found}"
    )]
    Sine {
        /// The sinusoid's position in the motion, from 1.
        index: usize,
        /// Its axis's name (`x`, ..., `gamma`).
        axis: &'static str,
        /// The value refused: `frequency`, `amplitude` or `phase`.
        what: &'static str,
        /// What the value must be, in words.
        expected: &'static str,
        /// The value found (Hz, m or rad, as `what` says).
        found: f64,
    },
}
