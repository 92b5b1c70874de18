//! The 6-PSS platform model: description, kinematics and inverse dynamics.
//!
//! Owns the validated [`Platform`] description (loaded once, then immutable), the closed-form inverse
//! kinematics, the Jacobian and its derivative, forward kinematics, the virtual-work inverse dynamics
//! and the checks that refuse an unreachable or over-limit motion. It knows nothing of the simulator,
//! controllers, scripts or the command line. Notation and frames: NOTATION.md at the repository root.
//!
//! ```
//! use sim_model::{Platform, dynamics::static_forces};
//! let platform = Platform::default_platform()?;
//! let forces_n = static_forces(&platform, &platform.home())?;
//! assert!((forces_n[0] - 9.463).abs() < 1e-3); // platform_checks.md: 9.463 N per slider at home
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod as_built;
pub mod canonical;
pub mod description;
pub mod dynamics;
pub mod error;
pub mod files;
pub mod kinematics;
pub mod motion;

pub use as_built::ChainDeviations;
pub use description::{InertialBasis, MassProperties, MassScales, Platform};
pub use error::{DescriptionError, KinematicsError, LimitError, MotionError, Quantity};
pub use motion::{Axis, Motion, MotionSample};
