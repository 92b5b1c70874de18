//! The functions that know the run: the controller's model of the platform (with mass errors on
//! purpose), inverse dynamics and kinematics on it, the planned motion at any time, and the servo
//! period.

use rhai::{Engine, FLOAT, Map};
use sim_control::{ModelErrors, Plan, Reference};
use sim_model::dynamics::{inverse_dynamics, inverse_dynamics_joint, static_forces};
use sim_model::kinematics::{forward_kinematics, inverse_kinematics, jacobian};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use super::{Fallible, doc, model_err, number};
use crate::types::{Mat6, Model, Vec6};

/// The servo period a script reads with `servo_period_s()`, shared between the host and the
/// registered function: the period the controller is built with, then each tick's `obs.dt_s`.
/// Stored as the bits of an f64 (NaN: not known), so that setting it costs one relaxed store.
#[derive(Clone, Debug)]
pub struct ServoPeriod(Arc<AtomicU64>);

impl Default for ServoPeriod {
    fn default() -> ServoPeriod {
        ServoPeriod(Arc::new(AtomicU64::new(f64::NAN.to_bits())))
    }
}

impl ServoPeriod {
    /// A period known from the start (s).
    pub fn known(dt_s: f64) -> ServoPeriod {
        let p = ServoPeriod::default();
        p.set(dt_s);
        p
    }

    /// Sets the period (s).
    pub fn set(&self, dt_s: f64) {
        self.0.store(dt_s.to_bits(), Ordering::Relaxed);
    }

    /// The period (s), if known.
    pub fn get(&self) -> Option<f64> {
        let dt_s = f64::from_bits(self.0.load(Ordering::Relaxed));
        (!dt_s.is_nan()).then_some(dt_s)
    }
}

/// The functions that know the run: the controller's model, the planned motion and the servo period.
pub fn register_run(engine: &mut Engine, plan: Arc<Plan>, period: ServoPeriod) {
    models(engine, &plan);
    dynamics(engine);
    kinematics(engine);
    drive_limits(engine);
    motion(engine, plan);
    servo_period(engine, period);
}

/// Registers `Model` and `model()`: the run's platform as the controller knows it, exactly or with
/// relative mass errors.
fn models(engine: &mut Engine, plan: &Plan) {
    engine.register_type_with_name::<Model>("Model");
    let truth = plan.platform.clone();
    let t = truth.clone();
    doc!(
        engine,
        "model",
        ["Model"],
        "The controller's model: the run's platform, exactly.",
        move || Model(t.clone())
    );
    let t = truth;
    doc!(
        engine,
        "model",
        ["mass_errors: map", "Model"],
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
}

/// Registers the inverse dynamics on a model: the slider forces (N) of a motion, in pose or
/// joint space, and those that hold a pose still.
fn dynamics(engine: &mut Engine) {
    doc!(
        engine,
        "inverse_dynamics",
        [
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
        ["model: Model", "q_m: Vec6", "q_dot_m_per_s: Vec6", "q_ddot_m_per_s2: Vec6", "start_pose: Vec6", "Vec6"],
        "Joint-space inverse dynamics: the forces (N) for slider positions, speeds and accelerations
         (the pose by forward kinematics from start_pose).",
        |m: &mut Model, q: Vec6, qd: Vec6, qdd: Vec6, s: Vec6| -> Fallible<Vec6> {
            inverse_dynamics_joint(&m.0, &q.0, &qd.0, &qdd.0, &s.0).map(Vec6).map_err(model_err)
        });
    doc!(
        engine,
        "static_forces",
        ["model: Model", "pose: Vec6", "Vec6"],
        "The slider forces (N) that hold the platform still at pose against gravity.",
        |m: &mut Model, p: Vec6| -> Fallible<Vec6> {
            static_forces(&m.0, &p.0).map(Vec6).map_err(model_err)
        }
    );
}

/// Registers the kinematics on a model: inverse and forward kinematics and the Jacobian.
fn kinematics(engine: &mut Engine) {
    doc!(
        engine,
        "inverse_kinematics",
        ["model: Model", "pose: Vec6", "Vec6"],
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
        ["model: Model", "q_m: Vec6", "start_pose: Vec6", "Vec6"],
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
        ["model: Model", "pose: Vec6", "Mat6"],
        "The Jacobian J of eq. (4) at pose: slider speeds = J twist.",
        |m: &mut Model, p: Vec6| -> Fallible<Mat6> {
            inverse_kinematics(&m.0, &p.0)
                .map(|c| Mat6(jacobian(&c)))
                .map_err(model_err)
        }
    );
}

/// Registers a model's drive limits: the largest force (N) and one DAC count as a force (N).
fn drive_limits(engine: &mut Engine) {
    doc!(
        engine,
        "force_limit_n",
        ["model: Model", "float"],
        "The largest force a drive can deliver (N): the analogue full scale.",
        |m: &mut Model| m.0.actuation().force_limit_n()
    );
    doc!(
        engine,
        "dac_count_n",
        ["model: Model", "float"],
        "One count of the motion controller's 16-bit DAC over the analogue full scale, as a force
         (N): the unit of a PMAC's servo output, whatever chain the run models (obs.force_step_n
         is the chain's own step: the same count on the analogue chain, one per mille on EtherCAT).",
        |m: &mut Model| m.0.actuation().dac_count_n()
    );
}

/// Registers the planned motion at any run time (s): the programmed pose and the reference.
fn motion(engine: &mut Engine, plan: Arc<Plan>) {
    let programmed = plan.clone();
    doc!(
        engine,
        "programmed_pose_at",
        ["time_s: float", "Vec6"],
        "The programmed pose at run time time_s (s): the motion's, held during the hold. A host's
         feedforward starts from these points; the servo's reference may be a spline through them.",
        move |t: FLOAT| Vec6(programmed.programmed_pose(t))
    );
    doc!(
        engine,
        "reference_at",
        ["time_s: float", "Reference"],
        "The planned motion at run time time_s (s), known in advance as on a motion controller's host.",
        move |t: FLOAT| -> Fallible<Reference> {
            plan.at(t)
                .map_err(|e| format!("reference_at({t}): {e}").into())
        }
    );
}

/// Registers `servo_period_s()`: the servo period (s) shared with the host through `period`.
fn servo_period(engine: &mut Engine, period: ServoPeriod) {
    doc!(
        engine,
        "servo_period_s",
        ["float"],
        "The servo period (s): in init, the period the run will tick at (design a filter there);
         in step, this tick's obs.dt_s.",
        move || -> Fallible<FLOAT> {
            period.get().ok_or_else(|| {
                "servo_period_s(): the servo period is not known in init here (the host started \
                 this controller without one); step() knows it, also as obs.dt_s"
                    .into()
            })
        }
    );
}
