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

/// A text parameter with the values it may take, as `params()` declares it with
/// `choice("paper", ["paper", "full_rate"])`: the host checks the default, every override and
/// every change against `allowed`, and hands the script plain text.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// The default value (one of `allowed`).
    pub default: String,
    /// The values the parameter may take, in the order declared.
    pub allowed: Vec<String>,
}

impl Choice {
    /// A choice of `default` among `allowed` (script values): an error unless `allowed` is a
    /// non-empty array of text that holds `default`.
    pub fn new(default: &str, allowed: &rhai::Array) -> Result<Choice, Box<rhai::EvalAltResult>> {
        if allowed.is_empty() {
            return Err("choice: the allowed values are empty; list at least the default".into());
        }
        let mut values = Vec::with_capacity(allowed.len());
        for (i, v) in allowed.iter().enumerate() {
            match v.clone().into_string() {
                Ok(s) => values.push(s),
                Err(found) => {
                    return Err(format!(
                        "choice: allowed value {i} is {found}; the allowed values are text"
                    )
                    .into());
                }
            }
        }
        let choice = Choice {
            default: default.to_string(),
            allowed: values,
        };
        if !choice.allows(default) {
            return Err(format!(
                "choice: the default \"{default}\" is not one of {}",
                choice.listed()
            )
            .into());
        }
        Ok(choice)
    }

    /// Whether `value` is one of the allowed values.
    pub fn allows(&self, value: &str) -> bool {
        self.allowed.iter().any(|a| a == value)
    }

    /// The allowed values quoted and separated by commas: `"paper", "full_rate"`.
    pub fn listed(&self) -> String {
        self.allowed
            .iter()
            .map(|a| format!("\"{a}\""))
            .collect::<Vec<_>>()
            .join(", ")
    }
}
