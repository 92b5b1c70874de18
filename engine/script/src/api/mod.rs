//! The script API: every type, operator and native function a controller script can call.
//!
//! Heavy math (kinematics, inverse dynamics, fuzzy inference) runs here in Rust; a script only
//! combines results.
//! `scripts/api.d.rhai` is generated from these registrations (a test keeps it current), so each one
//! carries its signature in the names a script uses (`float`, `int`, `array`, `map`, `Vec6`).
//!
//! No function here may panic on any input a script can give: a value outside what the function
//! accepts is a Rhai error naming the function and the value (the host adds file:line:column and the
//! time). A test calls every function with NaN, infinities, huge and negative numbers.

use rhai::{Array, Dynamic, EvalAltResult, INT};

use crate::types::Vec6;

mod helpers;
mod mat6;
mod observation;
mod run;
mod vec6;

pub use run::{ServoPeriod, register_run};

type Fallible<T> = Result<T, Box<EvalAltResult>>;

/// Registers a native function with its signature (parameter names and types, then the return
/// type) and a doc comment, both of which go into the generated definitions.
macro_rules! documented {
    ($engine:expr, $name:expr, $signature:expr, $comment:expr, $f:expr) => {
        rhai::FuncRegistration::new($name)
            .with_params_info($signature)
            .with_comments([crate::api::doc_comment($comment)])
            .register_into_engine($engine, $f)
    };
}

/// Registers an operator (or a function that needs no comment) with its signature.
macro_rules! op {
    ($engine:expr, $name:expr, $signature:expr, $f:expr) => {
        rhai::FuncRegistration::new($name)
            .with_params_info($signature)
            .register_into_engine($engine, $f)
    };
}

/// Registers a documented property getter of `$ty`, shown as `property Type.name: Return`.
macro_rules! getter {
    ($engine:expr, $ty:ty, $receiver:expr, $name:expr, $returns:expr, $comment:expr, $f:expr) => {
        rhai::FuncRegistration::new_getter($name)
            .with_params_info([$receiver, $returns])
            .with_comments([crate::api::doc_comment($comment)])
            .register_into_engine($engine, $f as fn(&mut $ty) -> _)
    };
}

pub(crate) use {documented as doc, getter, op};

/// A doc comment for the definitions: each line prefixed with `///`.
pub(crate) fn doc_comment(text: &str) -> String {
    text.lines()
        .map(|l| format!("/// {}", l.trim()))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A number from a script value that is an integer or a float.
fn number(v: &Dynamic, what: &str) -> Fallible<f64> {
    if let Ok(f) = v.as_float() {
        Ok(f)
    } else if let Ok(i) = v.as_int() {
        Ok(i as f64)
    } else {
        Err(format!("{what}: expected a number, found {}", v.type_name()).into())
    }
}

/// A Vec6 from an array of six numbers.
pub fn vec6_from_array(a: &Array, what: &str) -> Fallible<Vec6> {
    if a.len() != 6 {
        return Err(format!("{what}: expected 6 numbers, found {}", a.len()).into());
    }
    let mut v = nalgebra::Vector6::zeros();
    for (i, x) in a.iter().enumerate() {
        v[i] = number(x, &format!("{what}[{i}]"))?;
    }
    Ok(Vec6(v))
}

/// A slider or row index 0-5 (a Vec6 entry, a Mat6 row or column).
fn index(i: INT) -> Fallible<usize> {
    match usize::try_from(i) {
        Ok(k) if k < 6 => Ok(k),
        _ => Err(format!("index {i} is out of range: a Vec6 has indices 0 to 5").into()),
    }
}

/// A number for a message: plain, or in exponent form when very small or large (`1.75e-7`).
fn shown(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-3..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Checks the bounds of `what`'s interval [lo, hi]: neither NaN and lo <= hi (f64::clamp panics
/// otherwise; an interval the wrong way round is a mistake worth a message, not a silent swap).
fn interval(what: &str, lo: f64, hi: f64) -> Fallible<()> {
    if lo.is_nan() || hi.is_nan() {
        Err(format!(
            "{what}: a bound is NaN (lo = {}, hi = {})",
            shown(lo),
            shown(hi)
        )
        .into())
    } else if lo > hi {
        Err(format!(
            "{what}: lo = {} is above hi = {}; expected lo <= hi",
            shown(lo),
            shown(hi)
        )
        .into())
    } else {
        Ok(())
    }
}

/// Checks a saturation limit: zero or more (the interval [-limit, limit]), not NaN.
fn limit(what: &str, l: f64) -> Fallible<f64> {
    if l >= 0.0 {
        Ok(l)
    } else {
        Err(format!("{what}: the limit must be 0 or more, found {}", shown(l)).into())
    }
}

fn model_err(e: impl std::fmt::Display) -> Box<EvalAltResult> {
    format!("model: {e}").into()
}

/// Everything that does not depend on the run: types, operators, math helpers.
pub fn register_core(engine: &mut rhai::Engine) {
    vec6::register(engine);
    mat6::register(engine);
    observation::register(engine);
    helpers::register(engine);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_and_limits_name_the_numbers() {
        assert!(interval("clamp", -1.0, 1.0).is_ok() && interval("clamp", 2.0, 2.0).is_ok());
        let e = interval("clamp", 1.0, -1.0)
            .expect_err("reversed")
            .to_string();
        assert!(e.contains("lo = 1") && e.contains("hi = -1"), "{e}");
        assert!(interval("clamp", f64::NAN, 1.0).is_err());
        let e = interval("clamp", 1.75e-7, -1.75e-7)
            .expect_err("reversed")
            .to_string();
        assert!(e.contains("lo = 1.75e-7 is above hi = -1.75e-7"), "{e}");
        assert_eq!(limit("sat", 0.0).ok(), Some(0.0));
        assert!(limit("sat", -0.5).is_err() && limit("sat", f64::NAN).is_err());
        assert!(index(-1).is_err() && index(6).is_err() && index(INT::MIN).is_err());
        assert_eq!(index(5).ok(), Some(5));
    }
}
