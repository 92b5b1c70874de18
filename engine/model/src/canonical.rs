//! Serialisations of nalgebra values for the description types' `Serialize` (nalgebra's own serde
//! feature would rebuild rapier): a vector as a list of its elements, a 3x3 matrix as a list of
//! its rows. The dry-run gate hashes the JSON these give (`sim_lab::gate`), so the form is part
//! of the gate's identity of a run: change it only with the gate's schema version.

use nalgebra::{Matrix3, SVector};
use serde::Serializer;
use serde::ser::SerializeSeq;

/// A column vector as `[v0, v1, ...]`.
pub fn vector<S: Serializer, const N: usize>(v: &SVector<f64, N>, s: S) -> Result<S::Ok, S::Error> {
    let mut seq = s.serialize_seq(Some(N))?;
    for x in v.iter() {
        seq.serialize_element(x)?;
    }
    seq.end()
}

/// A 3x3 matrix as its rows, `[[m00, m01, m02], [m10, ...], ...]`.
pub fn matrix3<S: Serializer>(m: &Matrix3<f64>, s: S) -> Result<S::Ok, S::Error> {
    let rows: [[f64; 3]; 3] = std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]));
    serde::Serialize::serialize(&rows, s)
}
