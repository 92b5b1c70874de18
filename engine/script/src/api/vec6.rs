//! `Vec6`: six numbers, one per slider (index 0-5 = slider 1-6), or a pose, twist or acceleration;
//! its constructors, indexing, arithmetic and element-wise helpers.

use nalgebra::Vector6;
use rhai::{Array, Dynamic, Engine, FLOAT, FuncRegistration, INT};

use super::{Fallible, doc, index, interval, limit, op, vec6_from_array};
use crate::types::Vec6;

pub(super) fn register(engine: &mut Engine) {
    engine.register_type_with_name::<Vec6>("Vec6");
    constructors(engine);
    indexers(engine);
    arithmetic(engine);
    reductions(engine);
    limits(engine);
    op!(
        engine,
        "to_string",
        ["v: Vec6", "string"],
        |v: &mut Vec6| { format!("{:?}", v.0.as_slice()) }
    );
    op!(engine, "to_debug", ["v: Vec6", "string"], |v: &mut Vec6| {
        format!("vec6{:?}", v.0.as_slice())
    });
}

fn constructors(engine: &mut Engine) {
    doc!(
        engine,
        "vec6",
        [
            "a: float", "b: float", "c: float", "d: float", "e: float", "f: float", "Vec6"
        ],
        "Six numbers: slider 1-6 values (index 0-5), or a pose, twist or acceleration.",
        |a: FLOAT, b: FLOAT, c: FLOAT, d: FLOAT, e: FLOAT, f: FLOAT| Vec6(Vector6::new(
            a, b, c, d, e, f
        ))
    );
    doc!(
        engine,
        "vec6",
        ["values: array", "Vec6"],
        "A Vec6 from an array of six numbers.",
        |a: Array| vec6_from_array(&a, "vec6")
    );
    doc!(engine, "zeros", ["Vec6"], "Six zeros.", || Vec6(
        Vector6::zeros()
    ));
    doc!(
        engine,
        "fill",
        ["x: float", "Vec6"],
        "Six copies of x.",
        |x: FLOAT| Vec6(Vector6::repeat(x))
    );
}

fn indexers(engine: &mut Engine) {
    FuncRegistration::new_index_getter()
        .with_params_info(["v: Vec6", "i: int", "float"])
        .with_comments([super::doc_comment(
            "v[i]: the value of slider i + 1 (i = 0-5); any other index is an error.",
        )])
        .register_into_engine(engine, |v: &mut Vec6, i: INT| -> Fallible<FLOAT> {
            Ok(v.0[index(i)?])
        });
    FuncRegistration::new_index_setter()
        .with_params_info(["v: Vec6", "i: int", "x: float"])
        .with_comments([super::doc_comment(
            "v[i] = x: sets the value at index i (0-5).",
        )])
        .register_into_engine(engine, |v: &mut Vec6, i: INT, x: FLOAT| -> Fallible<()> {
            v.0[index(i)?] = x;
            Ok(())
        });
    FuncRegistration::new_index_setter()
        .with_params_info(["v: Vec6", "i: int", "x: int"])
        .register_into_engine(engine, |v: &mut Vec6, i: INT, x: INT| -> Fallible<()> {
            v.0[index(i)?] = x as f64;
            Ok(())
        });
}

fn arithmetic(engine: &mut Engine) {
    op!(
        engine,
        "+",
        ["a: Vec6", "b: Vec6", "Vec6"],
        |a: Vec6, b: Vec6| { Vec6(a.0 + b.0) }
    );
    op!(
        engine,
        "-",
        ["a: Vec6", "b: Vec6", "Vec6"],
        |a: Vec6, b: Vec6| { Vec6(a.0 - b.0) }
    );
    op!(engine, "-", ["a: Vec6", "Vec6"], |a: Vec6| Vec6(-a.0));
    doc!(
        engine,
        "*",
        ["a: Vec6", "b: Vec6", "Vec6"],
        "Element by element product.",
        |a: Vec6, b: Vec6| Vec6(a.0.component_mul(&b.0))
    );
    op!(
        engine,
        "*",
        ["a: Vec6", "k: float", "Vec6"],
        |a: Vec6, k: FLOAT| { Vec6(a.0 * k) }
    );
    op!(
        engine,
        "*",
        ["k: float", "a: Vec6", "Vec6"],
        |k: FLOAT, a: Vec6| { Vec6(a.0 * k) }
    );
    op!(
        engine,
        "*",
        ["a: Vec6", "k: int", "Vec6"],
        |a: Vec6, k: INT| { Vec6(a.0 * k as f64) }
    );
    op!(
        engine,
        "*",
        ["k: int", "a: Vec6", "Vec6"],
        |k: INT, a: Vec6| { Vec6(a.0 * k as f64) }
    );
    op!(
        engine,
        "/",
        ["a: Vec6", "k: float", "Vec6"],
        |a: Vec6, k: FLOAT| { Vec6(a.0 / k) }
    );
    op!(
        engine,
        "/",
        ["a: Vec6", "k: int", "Vec6"],
        |a: Vec6, k: INT| { Vec6(a.0 / k as f64) }
    );
    doc!(
        engine,
        "/",
        ["a: Vec6", "b: Vec6", "Vec6"],
        "Element by element quotient.",
        |a: Vec6, b: Vec6| Vec6(a.0.component_div(&b.0))
    );
    op!(
        engine,
        "==",
        ["a: Vec6", "b: Vec6", "bool"],
        |a: Vec6, b: Vec6| a == b
    );
}

fn reductions(engine: &mut Engine) {
    op!(engine, "len", ["v: Vec6", "int"], |_: &mut Vec6| 6 as INT);
    doc!(
        engine,
        "abs",
        ["v: Vec6", "Vec6"],
        "|v| element by element.",
        |v: Vec6| Vec6(v.0.abs())
    );
    doc!(
        engine,
        "max_abs",
        ["v: Vec6", "float"],
        "The largest |v_i|.",
        |v: Vec6| v.0.amax()
    );
    doc!(
        engine,
        "sum",
        ["v: Vec6", "float"],
        "The sum of the six values.",
        |v: Vec6| v.0.sum()
    );
    doc!(
        engine,
        "dot",
        ["a: Vec6", "b: Vec6", "float"],
        "The dot product.",
        |a: Vec6, b: Vec6| a.0.dot(&b.0)
    );
    doc!(
        engine,
        "norm",
        ["v: Vec6", "float"],
        "The Euclidean norm.",
        |v: Vec6| v.0.norm()
    );
    doc!(
        engine,
        "to_array",
        ["v: Vec6", "array"],
        "The six values as an array of numbers.",
        |v: Vec6| v
            .0
            .iter()
            .map(|x| Dynamic::from_float(*x))
            .collect::<Array>()
    );
    doc!(
        engine,
        "sign",
        ["v: Vec6", "Vec6"],
        "-1, 0 or +1 for each value.",
        |v: Vec6| Vec6(v.0.map(|x| if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }))
    );
}

/// Clamping and saturation: the bounds are checked first, so that a reversed or NaN bound is an
/// error naming it (f64::clamp would panic).
fn limits(engine: &mut Engine) {
    doc!(
        engine,
        "clamp",
        ["v: Vec6", "lo: float", "hi: float", "Vec6"],
        "Each value clamped to [lo, hi]; an error if lo > hi or a bound is NaN.",
        |v: Vec6, lo: FLOAT, hi: FLOAT| -> Fallible<Vec6> {
            interval("clamp", lo, hi)?;
            Ok(Vec6(v.0.map(|x| x.clamp(lo, hi))))
        }
    );
    doc!(
        engine,
        "sat",
        ["v: Vec6", "limit: float", "Vec6"],
        "Saturation: each value clamped to [-limit, limit]; an error if limit < 0 or NaN.",
        |v: Vec6, l: FLOAT| -> Fallible<Vec6> {
            let l = limit("sat", l)?;
            Ok(Vec6(v.0.map(|x| x.clamp(-l, l))))
        }
    );
    doc!(
        engine,
        "sat",
        ["x: Vec6", "Vec6"],
        "The boundary-layer switching function: each value clamped to [-1, 1] (x = s / phi).",
        |v: Vec6| Vec6(v.0.map(|x| x.clamp(-1.0, 1.0)))
    );
    doc!(
        engine,
        "sat",
        ["x: float", "limit: float", "float"],
        "x clamped to [-limit, limit]; an error if limit < 0 or NaN.",
        |x: FLOAT, l: FLOAT| -> Fallible<FLOAT> { Ok(x.clamp(-limit("sat", l)?, l)) }
    );
    doc!(
        engine,
        "sat",
        ["x: float", "float"],
        "x clamped to [-1, 1].",
        |x: FLOAT| x.clamp(-1.0, 1.0)
    );
}
