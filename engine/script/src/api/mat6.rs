//! `Mat6`: a 6x6 matrix (the Jacobian J of eq. 4 or its inverse): products, transpose, inverse,
//! linear solve and entries.

use nalgebra::Matrix6;
use rhai::{Engine, FLOAT, INT};

use super::{Fallible, doc, index, op};
use crate::types::{Mat6, Vec6};

pub(super) fn register(engine: &mut Engine) {
    engine.register_type_with_name::<Mat6>("Mat6");
    op!(
        engine,
        "*",
        ["m: Mat6", "v: Vec6", "Vec6"],
        |m: Mat6, v: Vec6| { Vec6(m.0 * v.0) }
    );
    op!(
        engine,
        "*",
        ["a: Mat6", "b: Mat6", "Mat6"],
        |a: Mat6, b: Mat6| { Mat6(a.0 * b.0) }
    );
    doc!(
        engine,
        "transpose",
        ["m: Mat6", "Mat6"],
        "The transpose.",
        |m: Mat6| Mat6(m.0.transpose())
    );
    doc!(
        engine,
        "inverse",
        ["m: Mat6", "Mat6"],
        "The inverse; an error if the matrix is singular.",
        |m: Mat6| -> Fallible<Mat6> {
            m.0.try_inverse()
                .map(Mat6)
                .ok_or_else(|| "inverse: the matrix is singular".into())
        }
    );
    doc!(
        engine,
        "solve",
        ["m: Mat6", "b: Vec6", "Vec6"],
        "x with m x = b (LU); an error if m is singular.",
        |m: Mat6, b: Vec6| -> Fallible<Vec6> {
            m.0.lu()
                .solve(&b.0)
                .map(Vec6)
                .ok_or_else(|| "solve: the matrix is singular".into())
        }
    );
    doc!(
        engine,
        "get",
        ["m: Mat6", "row: int", "column: int", "float"],
        "The entry at (row, column), 0-5.",
        |m: Mat6, r: INT, c: INT| -> Fallible<FLOAT> { Ok(m.0[(index(r)?, index(c)?)]) }
    );
    doc!(engine, "identity6", ["Mat6"], "The 6x6 identity.", || Mat6(
        Matrix6::identity()
    ));
}
