//! The value types a script handles: six-vectors (one entry per slider, or a pose or twist), 6x6
//! matrices (the Jacobian), the controller's model, and a fuzzy rule table.

use nalgebra::{Matrix6, Vector6};
use sim_model::Platform;
use std::sync::Arc;

/// Six numbers: slider forces or positions (index 0-5 = slider 1-6), or a pose, twist or
/// acceleration (x, y, z, then the angular part).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec6(pub Vector6<f64>);

/// A 6x6 matrix (the Jacobian J of eq. 4, or its inverse).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mat6(pub Matrix6<f64>);

/// The controller's model of the platform: the run's platform, with mass errors when asked for.
#[derive(Clone, Debug)]
pub struct Model(pub Arc<Platform>);

pub use sim_control::fuzzy::{FuzzyTable, memberships5};
