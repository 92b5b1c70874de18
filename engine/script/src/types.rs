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

/// A validated 5x5 fuzzy rule table over the linguistic values NB, NS, ZE, PS, PB of two inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FuzzyTable(pub [[f64; 5]; 5]);

/// Centres of the five triangular sets NB, NS, ZE, PS, PB on the normalised input [-1, 1].
const CENTRES: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];

/// Memberships of `x` in NB, NS, ZE, PS, PB: triangles of half-width 0.5 centred on -1, -0.5, 0,
/// 0.5, 1, with the outer two held at 1 beyond +-1. They sum to 1 everywhere.
pub fn memberships5(x: f64) -> [f64; 5] {
    let x = x.clamp(-1.0, 1.0);
    CENTRES.map(|c| (1.0 - (x - c).abs() / 0.5).max(0.0))
}

impl FuzzyTable {
    /// Product inference with weighted-average defuzzification: sum_ij mu_i(x) mu_j(y) rule_ij
    /// (the memberships sum to 1, so no division is needed). Rows are x's values NB..PB, columns y's.
    pub fn infer(&self, x: f64, y: f64) -> f64 {
        let (mx, my) = (memberships5(x), memberships5(y));
        let mut out = 0.0;
        for (i, row) in self.0.iter().enumerate() {
            for (j, rule) in row.iter().enumerate() {
                out += mx[i] * my[j] * rule;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memberships_partition_unity_and_peak_at_their_centres() {
        for k in -30..=30 {
            let x = k as f64 / 20.0;
            let s: f64 = memberships5(x).iter().sum();
            assert!((s - 1.0).abs() < 1e-15, "sum {s} at {x}");
        }
        assert_eq!(memberships5(0.5), [0.0, 0.0, 0.0, 1.0, 0.0]);
        assert_eq!(memberships5(-0.25), [0.0, 0.5, 0.5, 0.0, 0.0]);
        // A table whose rule is the product of the set centres reproduces x y at the grid points
        // and interpolates bilinearly in between.
        let mut t = [[0.0; 5]; 5];
        for (i, row) in t.iter_mut().enumerate() {
            for (j, r) in row.iter_mut().enumerate() {
                *r = CENTRES[i] + 2.0 * CENTRES[j];
            }
        }
        let table = FuzzyTable(t);
        assert!((table.infer(0.3, -0.7) - (0.3 - 1.4)).abs() < 1e-12);
    }
}
