//! The script API: every type, operator and native function a controller script can call. Heavy math
//! (kinematics, inverse dynamics, fuzzy inference) runs here in Rust; a script only combines results.
//! `scripts/api.d.rhai` is generated from these registrations (a test keeps it current).

use nalgebra::{Matrix6, Vector6};
use rhai::{Array, Dynamic, Engine, EvalAltResult, FLOAT, FuncRegistration, INT, Map};
use sim_control::{Command, ModelErrors, Observation, Plan, Reference};
use sim_model::dynamics::{inverse_dynamics, inverse_dynamics_joint, static_forces};
use sim_model::kinematics::{
    accel_from_pose_rates, forward_kinematics, inverse_kinematics, jacobian, twist_from_pose_rates,
};
use std::f64::consts::PI;
use std::sync::Arc;

use crate::types::{FuzzyTable, Mat6, Model, Vec6, memberships5};

type Fallible<T> = Result<T, Box<EvalAltResult>>;

/// Registers a native function with its signature (parameter names and types, then the return
/// type) and a doc comment, both of which go into the generated definitions.
macro_rules! doc {
    ($engine:expr, $name:expr, $signature:expr, $comment:expr, $f:expr) => {
        FuncRegistration::new($name)
            .with_params_info($signature)
            .with_comments([doc_comment($comment)])
            .register_into_engine($engine, $f)
    };
}

/// A doc comment for the definitions: each line prefixed with `///`.
fn doc_comment(text: &str) -> String {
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
    let mut v = Vector6::zeros();
    for (i, x) in a.iter().enumerate() {
        v[i] = number(x, &format!("{what}[{i}]"))?;
    }
    Ok(Vec6(v))
}

fn index(i: INT) -> Fallible<usize> {
    if (0..6).contains(&i) {
        Ok(i as usize)
    } else {
        Err(format!("index {i} is out of range: a Vec6 has indices 0 to 5").into())
    }
}

fn model_err(e: impl std::fmt::Display) -> Box<EvalAltResult> {
    format!("model: {e}").into()
}

/// Everything that does not depend on the run: types, operators, math helpers.
pub fn register_core(engine: &mut Engine) {
    register_vec6(engine);
    register_mat6(engine);
    register_observation(engine);
    register_helpers(engine);
}

fn register_vec6(engine: &mut Engine) {
    engine.register_type_with_name::<Vec6>("Vec6");
    doc!(
        engine,
        "vec6",
        &[
            "a: f64", "b: f64", "c: f64", "d: f64", "e: f64", "f: f64", "Vec6"
        ],
        "Six numbers: slider 1-6 values (index 0-5), or a pose, twist or acceleration.",
        |a: FLOAT, b: FLOAT, c: FLOAT, d: FLOAT, e: FLOAT, f: FLOAT| Vec6(Vector6::new(
            a, b, c, d, e, f
        ))
    );
    doc!(
        engine,
        "vec6",
        &["values: Array", "Vec6"],
        "A Vec6 from an array of six numbers.",
        |a: Array| vec6_from_array(&a, "vec6")
    );
    doc!(engine, "zeros", &["Vec6"], "Six zeros.", || Vec6(
        Vector6::zeros()
    ));
    doc!(
        engine,
        "fill",
        &["x: f64", "Vec6"],
        "Six copies of x.",
        |x: FLOAT| Vec6(Vector6::repeat(x))
    );
    engine.register_indexer_get(|v: &mut Vec6, i: INT| -> Fallible<FLOAT> { Ok(v.0[index(i)?]) });
    engine.register_indexer_set(|v: &mut Vec6, i: INT, x: FLOAT| -> Fallible<()> {
        v.0[index(i)?] = x;
        Ok(())
    });
    engine.register_indexer_set(|v: &mut Vec6, i: INT, x: INT| -> Fallible<()> {
        v.0[index(i)?] = x as f64;
        Ok(())
    });
    engine.register_fn("+", |a: Vec6, b: Vec6| Vec6(a.0 + b.0));
    engine.register_fn("-", |a: Vec6, b: Vec6| Vec6(a.0 - b.0));
    engine.register_fn("-", |a: Vec6| Vec6(-a.0));
    doc!(
        engine,
        "*",
        &["a: Vec6", "b: Vec6", "Vec6"],
        "Element by element product.",
        |a: Vec6, b: Vec6| Vec6(a.0.component_mul(&b.0))
    );
    engine.register_fn("*", |a: Vec6, k: FLOAT| Vec6(a.0 * k));
    engine.register_fn("*", |k: FLOAT, a: Vec6| Vec6(a.0 * k));
    engine.register_fn("*", |a: Vec6, k: INT| Vec6(a.0 * k as f64));
    engine.register_fn("*", |k: INT, a: Vec6| Vec6(a.0 * k as f64));
    engine.register_fn("/", |a: Vec6, k: FLOAT| Vec6(a.0 / k));
    engine.register_fn("/", |a: Vec6, k: INT| Vec6(a.0 / k as f64));
    doc!(
        engine,
        "/",
        &["a: Vec6", "b: Vec6", "Vec6"],
        "Element by element quotient.",
        |a: Vec6, b: Vec6| Vec6(a.0.component_div(&b.0))
    );
    engine.register_fn("==", |a: Vec6, b: Vec6| a == b);
    engine.register_fn("len", |_: &mut Vec6| 6 as INT);
    doc!(
        engine,
        "abs",
        &["v: Vec6", "Vec6"],
        "|v| element by element.",
        |v: Vec6| Vec6(v.0.abs())
    );
    doc!(
        engine,
        "max_abs",
        &["v: Vec6", "f64"],
        "The largest |v_i|.",
        |v: Vec6| v.0.amax()
    );
    doc!(
        engine,
        "sum",
        &["v: Vec6", "f64"],
        "The sum of the six values.",
        |v: Vec6| v.0.sum()
    );
    doc!(
        engine,
        "dot",
        &["a: Vec6", "b: Vec6", "f64"],
        "The dot product.",
        |a: Vec6, b: Vec6| a.0.dot(&b.0)
    );
    doc!(
        engine,
        "norm",
        &["v: Vec6", "f64"],
        "The Euclidean norm.",
        |v: Vec6| v.0.norm()
    );
    doc!(
        engine,
        "to_array",
        &["v: Vec6", "Array"],
        "The six values as an array of numbers.",
        |v: Vec6| v
            .0
            .iter()
            .map(|x| Dynamic::from_float(*x))
            .collect::<Array>()
    );
    doc!(
        engine,
        "clamp",
        &["v: Vec6", "lo: f64", "hi: f64", "Vec6"],
        "Each value clamped to [lo, hi].",
        |v: Vec6, lo: FLOAT, hi: FLOAT| Vec6(v.0.map(|x| x.clamp(lo, hi)))
    );
    doc!(
        engine,
        "sat",
        &["v: Vec6", "limit: f64", "Vec6"],
        "Saturation: each value clamped to [-limit, limit].",
        |v: Vec6, l: FLOAT| Vec6(v.0.map(|x| x.clamp(-l, l)))
    );
    doc!(
        engine,
        "sat",
        &["x: Vec6", "Vec6"],
        "The boundary-layer switching function: each value clamped to [-1, 1] (x = s / phi).",
        |v: Vec6| Vec6(v.0.map(|x| x.clamp(-1.0, 1.0)))
    );
    doc!(
        engine,
        "sign",
        &["v: Vec6", "Vec6"],
        "-1, 0 or +1 for each value.",
        |v: Vec6| Vec6(v.0.map(|x| if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }))
    );
    doc!(
        engine,
        "sat",
        &["x: f64", "limit: f64", "f64"],
        "x clamped to [-limit, limit].",
        |x: FLOAT, l: FLOAT| x.clamp(-l, l)
    );
    doc!(
        engine,
        "sat",
        &["x: f64", "f64"],
        "x clamped to [-1, 1].",
        |x: FLOAT| x.clamp(-1.0, 1.0)
    );
    engine.register_fn("to_string", |v: &mut Vec6| format!("{:?}", v.0.as_slice()));
    engine.register_fn("to_debug", |v: &mut Vec6| {
        format!("vec6{:?}", v.0.as_slice())
    });
}

fn register_mat6(engine: &mut Engine) {
    engine.register_type_with_name::<Mat6>("Mat6");
    engine.register_fn("*", |m: Mat6, v: Vec6| Vec6(m.0 * v.0));
    engine.register_fn("*", |a: Mat6, b: Mat6| Mat6(a.0 * b.0));
    doc!(
        engine,
        "transpose",
        &["m: Mat6", "Mat6"],
        "The transpose.",
        |m: Mat6| Mat6(m.0.transpose())
    );
    doc!(
        engine,
        "inverse",
        &["m: Mat6", "Mat6"],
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
        &["m: Mat6", "b: Vec6", "Vec6"],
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
        &["m: Mat6", "row: i64", "column: i64", "f64"],
        "The entry at (row, column), 0-5.",
        |m: Mat6, r: INT, c: INT| -> Fallible<FLOAT> { Ok(m.0[(index(r)?, index(c)?)]) }
    );
    doc!(
        engine,
        "identity6",
        &["Mat6"],
        "The 6x6 identity.",
        || Mat6(Matrix6::identity())
    );
}

/// Registers a documented property getter.
macro_rules! getter {
    ($engine:expr, $ty:ty, $name:expr, $comment:expr, $f:expr) => {
        FuncRegistration::new_getter($name)
            .with_comments([doc_comment($comment)])
            .register_into_engine($engine, $f as fn(&mut $ty) -> _)
    };
}

fn register_observation(engine: &mut Engine) {
    engine.register_type_with_name::<Observation>("Observation");
    getter!(
        engine,
        Observation,
        "time_s",
        "Time of this tick (s), from the start of the run.",
        |o| o.time_s
    );
    getter!(engine, Observation, "dt_s", "The servo period (s).", |o| o
        .dt_s);
    getter!(
        engine,
        Observation,
        "force_limit_n",
        "The largest force the drive chain in use can command per slider (N).",
        |o| o.chain.force_limit_n
    );
    getter!(
        engine,
        Observation,
        "force_step_n",
        "One step of the drive chain's command (N): a DAC count, or one per mille on EtherCAT.",
        |o| o.chain.force_step_n
    );
    getter!(
        engine,
        Observation,
        "q_m",
        "Slider positions measured by the encoders (m).",
        |o| Vec6(o.q_m)
    );
    getter!(
        engine,
        Observation,
        "q_dot_m_per_s",
        "The servo's velocity estimates of the sliders (m/s).",
        |o| Vec6(o.q_dot_m_per_s)
    );
    getter!(
        engine,
        Observation,
        "reference",
        "The planned motion at this tick.",
        |o| o.reference
    );
    getter!(
        engine,
        Observation,
        "previous",
        "The command returned at the previous tick.",
        |o| o.previous
    );

    engine.register_type_with_name::<Reference>("Reference");
    getter!(
        engine,
        Reference,
        "time_s",
        "The time this reference belongs to (s).",
        |r| r.time_s
    );
    getter!(
        engine,
        Reference,
        "pose",
        "Planned pose [x, y, z (m); alpha, beta, gamma (rad)].",
        |r| Vec6(r.pose)
    );
    getter!(
        engine,
        Reference,
        "pose_rate",
        "Its time derivative (m/s; rad/s of the Euler angles).",
        |r| Vec6(r.pose_rate)
    );
    getter!(
        engine,
        Reference,
        "pose_acc",
        "Its second time derivative.",
        |r| Vec6(r.pose_acc)
    );
    getter!(
        engine,
        Reference,
        "twist",
        "Planned twist [v (m/s); omega (rad/s)], base frame.",
        |r| Vec6(r.twist)
    );
    getter!(
        engine,
        Reference,
        "accel",
        "Planned [a (m/s^2); omega_dot (rad/s^2)], base frame.",
        |r| Vec6(r.accel)
    );
    getter!(
        engine,
        Reference,
        "q_m",
        "Planned slider positions (m).",
        |r| Vec6(r.q_m)
    );
    getter!(
        engine,
        Reference,
        "q_dot_m_per_s",
        "Planned slider speeds J twist (m/s).",
        |r| Vec6(r.q_dot_m_per_s)
    );
    getter!(
        engine,
        Reference,
        "q_ddot_m_per_s2",
        "Planned slider accelerations (m/s^2), eq. (12).",
        |r| Vec6(r.q_ddot_m_per_s2)
    );

    engine.register_type_with_name::<Command>("Command");
    doc!(
        engine,
        "command",
        &["feedback_n: Vec6", "feedforward_n: Vec6", "Command"],
        "Six slider forces (N) split into the servo law's feedback and the model's feedforward.",
        |fb: Vec6, ff: Vec6| Command {
            feedback_n: fb.0,
            feedforward_n: ff.0
        }
    );
    getter!(
        engine,
        Command,
        "feedback_n",
        "The servo law's forces (N).",
        |c| Vec6(c.feedback_n)
    );
    getter!(
        engine,
        Command,
        "feedforward_n",
        "The model's feedforward forces (N).",
        |c| Vec6(c.feedforward_n)
    );
}

fn register_helpers(engine: &mut Engine) {
    doc!(
        engine,
        "lowpass_alpha",
        &["cutoff_hz: f64", "dt_s: f64", "f64"],
        "Update factor of a first-order low-pass sampled every dt_s: 1 - exp(-2 pi f dt).
         Use as y = y + (x - y) * alpha.",
        |f: FLOAT, dt: FLOAT| 1.0 - (-2.0 * PI * f * dt).exp()
    );
    doc!(
        engine,
        "twist_from_pose_rates",
        &["pose: Vec6", "pose_rate: Vec6", "Vec6"],
        "The twist [v; omega] (base frame) of a pose moving at pose_rate (Euler-angle rates).",
        |p: Vec6, r: Vec6| Vec6(twist_from_pose_rates(&p.0, &r.0))
    );
    doc!(
        engine,
        "accel_from_pose_rates",
        &["pose: Vec6", "pose_rate: Vec6", "pose_acc: Vec6", "Vec6"],
        "The acceleration [a; omega_dot] (base frame) from the pose, its rate and its second derivative.",
        |p: Vec6, r: Vec6, a: Vec6| Vec6(accel_from_pose_rates(&p.0, &r.0, &a.0))
    );
    doc!(
        engine,
        "memberships5",
        &["x: f64", "Array"],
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
        &["rules: Array", "FuzzyTable"],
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
        &["table: FuzzyTable", "x: f64", "y: f64", "f64"],
        "Fuzzy inference: product of the memberships, weighted average of the rules.",
        |t: &mut FuzzyTable, x: FLOAT, y: FLOAT| t.infer(x, y)
    );
    doc!(
        engine,
        "infer",
        &["table: FuzzyTable", "x: Vec6", "y: Vec6", "Vec6"],
        "Fuzzy inference for each of six (x, y) pairs.",
        |t: &mut FuzzyTable, x: Vec6, y: Vec6| Vec6(Vector6::from_fn(
            |i, _| t.infer(x.0[i], y.0[i])
        ))
    );
}

/// The functions that know the run: the controller's model and the planned motion.
pub fn register_run(engine: &mut Engine, plan: Arc<Plan>) {
    engine.register_type_with_name::<Model>("Model");
    let truth = Arc::new(plan.platform.clone());
    let t = truth.clone();
    doc!(
        engine,
        "model",
        &["Model"],
        "The controller's model: the run's platform, exactly.",
        move || Model(t.clone())
    );
    let t = truth;
    doc!(
        engine,
        "model",
        &["mass_errors: Map", "Model"],
        "The run's platform with relative mass errors, e.g. #{ payload: 0.1, leg: -0.05 }
         (keys plate, payload, leg, slider; +0.1 = 10 % heavy; inertias scale with mass).",
        move |errors: Map| -> Fallible<Model> {
            let mut e = ModelErrors::default();
            for (k, v) in &errors {
                let x = number(v, &format!("model: mass error `{k}`"))?;
                match k.as_str() {
                    "plate" => e.plate = x,
                    "payload" => e.payload = x,
                    "leg" => e.leg = x,
                    "slider" => e.slider = x,
                    other => {
                        return Err(format!(
                            "model: unknown mass error `{other}`; expected plate, payload, leg or slider"
                        )
                        .into());
                    }
                }
            }
            e.apply(&t).map(|p| Model(Arc::new(p))).map_err(model_err)
        }
    );
    doc!(
        engine,
        "inverse_dynamics",
        &[
            "model: Model",
            "pose: Vec6",
            "twist: Vec6",
            "accel: Vec6",
            "Vec6"
        ],
        "The six slider forces (N) that move the platform along pose, twist [v; omega] and accel
         [a; omega_dot] (base frame): the virtual-work inverse dynamics, eqs. (21)-(25).",
        |m: &mut Model, p: Vec6, v: Vec6, a: Vec6| -> Fallible<Vec6> {
            inverse_dynamics(&m.0, &p.0, &v.0, &a.0)
                .map(Vec6)
                .map_err(model_err)
        }
    );
    doc!(engine, "inverse_dynamics_joint",
        &["model: Model", "q_m: Vec6", "q_dot_m_per_s: Vec6", "q_ddot_m_per_s2: Vec6", "start_pose: Vec6", "Vec6"],
        "Joint-space inverse dynamics: the forces (N) for slider positions, speeds and accelerations
         (the pose by forward kinematics from start_pose).",
        |m: &mut Model, q: Vec6, qd: Vec6, qdd: Vec6, s: Vec6| -> Fallible<Vec6> {
            inverse_dynamics_joint(&m.0, &q.0, &qd.0, &qdd.0, &s.0).map(Vec6).map_err(model_err)
        });
    doc!(
        engine,
        "static_forces",
        &["model: Model", "pose: Vec6", "Vec6"],
        "The slider forces (N) that hold the platform still at pose against gravity.",
        |m: &mut Model, p: Vec6| -> Fallible<Vec6> {
            static_forces(&m.0, &p.0).map(Vec6).map_err(model_err)
        }
    );
    doc!(
        engine,
        "inverse_kinematics",
        &["model: Model", "pose: Vec6", "Vec6"],
        "The slider positions (m) of a pose (closed form).",
        |m: &mut Model, p: Vec6| -> Fallible<Vec6> {
            inverse_kinematics(&m.0, &p.0)
                .map(|c| Vec6(c.q_m()))
                .map_err(model_err)
        }
    );
    doc!(
        engine,
        "forward_kinematics",
        &["model: Model", "q_m: Vec6", "start_pose: Vec6", "Vec6"],
        "The pose whose sliders are at q_m, by Newton-Raphson from start_pose (1e-12 m).",
        |m: &mut Model, q: Vec6, s: Vec6| -> Fallible<Vec6> {
            forward_kinematics(&m.0, &q.0, &s.0)
                .map(Vec6)
                .map_err(model_err)
        }
    );
    doc!(
        engine,
        "jacobian",
        &["model: Model", "pose: Vec6", "Mat6"],
        "The Jacobian J of eq. (4) at pose: slider speeds = J twist.",
        |m: &mut Model, p: Vec6| -> Fallible<Mat6> {
            inverse_kinematics(&m.0, &p.0)
                .map(|c| Mat6(jacobian(&c)))
                .map_err(model_err)
        }
    );
    doc!(
        engine,
        "force_limit_n",
        &["model: Model", "f64"],
        "The largest force a drive can deliver (N): the analogue full scale.",
        |m: &mut Model| m.0.actuation.force_limit_n()
    );
    let programmed = plan.clone();
    doc!(
        engine,
        "programmed_pose_at",
        &["time_s: f64", "Vec6"],
        "The programmed pose at run time time_s (s): the motion's, held during the hold. A host's
         feedforward starts from these points; the servo's reference may be a spline through them.",
        move |t: FLOAT| Vec6(programmed.programmed_pose(t))
    );
    doc!(
        engine,
        "reference_at",
        &["time_s: f64", "Reference"],
        "The planned motion at run time time_s (s), known in advance as on a motion controller's host.",
        move |t: FLOAT| -> Fallible<Reference> {
            plan.at(t)
                .map_err(|e| format!("reference_at({t}): {e}").into())
        }
    );
}
