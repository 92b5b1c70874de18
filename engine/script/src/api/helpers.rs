//! Helpers a control law combines: a low-pass factor, pose-rate conversions, fuzzy inference, and
//! `choice` for a text parameter's allowed values.

use nalgebra::Vector6;
use rhai::{Array, Dynamic, Engine, EvalAltResult, FLOAT, ImmutableString};
use sim_model::kinematics::{accel_from_pose_rates, twist_from_pose_rates};
use std::f64::consts::PI;

use super::{Fallible, doc, number};
use crate::types::{Choice, FuzzyTable, Vec6, memberships5};

pub(super) fn register(engine: &mut Engine) {
    doc!(
        engine,
        "lowpass_alpha",
        ["cutoff_hz: float", "dt_s: float", "float"],
        "Update factor of a first-order low-pass sampled every dt_s: 1 - exp(-2 pi f dt).
         Use as y = y + (x - y) * alpha.",
        |f: FLOAT, dt: FLOAT| 1.0 - (-2.0 * PI * f * dt).exp()
    );
    doc!(
        engine,
        "twist_from_pose_rates",
        ["pose: Vec6", "pose_rate: Vec6", "Vec6"],
        "The twist [v; omega] (base frame) of a pose moving at pose_rate (Euler-angle rates).",
        |p: Vec6, r: Vec6| Vec6(twist_from_pose_rates(&p.0, &r.0))
    );
    doc!(
        engine,
        "accel_from_pose_rates",
        ["pose: Vec6", "pose_rate: Vec6", "pose_acc: Vec6", "Vec6"],
        "The acceleration [a; omega_dot] (base frame) from the pose, its rate and its second derivative.",
        |p: Vec6, r: Vec6, a: Vec6| Vec6(accel_from_pose_rates(&p.0, &r.0, &a.0))
    );
    doc!(
        engine,
        "memberships5",
        ["x: float", "array"],
        "Memberships of x (normalised to [-1, 1]) in NB, NS, ZE, PS, PB: triangles centred on
         -1, -0.5, 0, 0.5, 1, the outer two held at 1 beyond the ends; they sum to 1.",
        |x: FLOAT| memberships5(x)
            .iter()
            .map(|m| Dynamic::from_float(*m))
            .collect::<Array>()
    );
    engine.register_type_with_name::<FuzzyTable>("FuzzyTable");
    doc!(
        engine,
        "fuzzy_table",
        ["rules: array", "FuzzyTable"],
        "A 5x5 rule table: rules[i][j] is the output for input x in set i and y in set j
         (sets NB, NS, ZE, PS, PB). Checked once here.",
        |rules: Array| -> Fallible<FuzzyTable> {
            let mut t = [[0.0; 5]; 5];
            if rules.len() != 5 {
                return Err(format!("fuzzy_table: expected 5 rows, found {}", rules.len()).into());
            }
            for (i, row) in rules.iter().enumerate() {
                let row = row
                    .read_lock::<Array>()
                    .ok_or_else(|| -> Box<EvalAltResult> {
                        format!("fuzzy_table: row {i} is not an array").into()
                    })?;
                if row.len() != 5 {
                    return Err(format!(
                        "fuzzy_table: row {i} has {} rules, expected 5",
                        row.len()
                    )
                    .into());
                }
                for (j, r) in row.iter().enumerate() {
                    t[i][j] = number(r, &format!("fuzzy_table: rule [{i}][{j}]"))?;
                }
            }
            Ok(FuzzyTable(t))
        }
    );
    doc!(
        engine,
        "infer",
        ["table: FuzzyTable", "x: float", "y: float", "float"],
        "Fuzzy inference: product of the memberships, weighted average of the rules.",
        |t: &mut FuzzyTable, x: FLOAT, y: FLOAT| t.infer(x, y)
    );
    doc!(
        engine,
        "infer",
        ["table: FuzzyTable", "x: Vec6", "y: Vec6", "Vec6"],
        "Fuzzy inference for each of six (x, y) pairs.",
        |t: &mut FuzzyTable, x: Vec6, y: Vec6| Vec6(Vector6::from_fn(
            |i, _| t.infer(x.0[i], y.0[i])
        ))
    );
    doc!(
        engine,
        "choice",
        ["default: string", "allowed: array", "Choice"],
        "A text parameter with its allowed values, for params(): choice(\"paper\", [\"paper\", \"full_rate\"]).
         The host checks the default, every override and every change against them.",
        |default: ImmutableString, allowed: Array| -> Fallible<Choice> { Choice::new(&default, &allowed) }
    );
}
