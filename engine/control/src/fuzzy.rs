//! Fuzzy inference on a 5x5 rule table over the linguistic values NB, NS, ZE, PS, PB: the math of
//! the fuzzy sliding-mode controller, shared by the script API and the native twin.

/// Centres of the five triangular sets NB, NS, ZE, PS, PB on the normalised input [-1, 1].
pub const CENTRES: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];

/// Memberships of `x` in NB, NS, ZE, PS, PB: triangles of half-width 0.5 centred on -1, -0.5, 0,
/// 0.5, 1, with the outer two held at 1 beyond +-1. They sum to 1 everywhere.
pub fn memberships5(x: f64) -> [f64; 5] {
    let x = x.clamp(-1.0, 1.0);
    CENTRES.map(|c| (1.0 - (x - c).abs() / 0.5).max(0.0))
}

/// A 5x5 rule table: `rules[i][j]` is the output for input x in set i and y in set j.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FuzzyTable(pub [[f64; 5]; 5]);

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
        // A table whose rule is linear in the set centres reproduces x + 2y at the grid points and
        // interpolates bilinearly in between.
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
