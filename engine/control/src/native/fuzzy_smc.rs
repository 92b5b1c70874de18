//! Fuzzy sliding-mode control per slider (twin of `scripts/fuzzy_smc.rhai`; the law is documented
//! there): s = e_dot + lambda e, F = F_eq + m lambda e_dot + K(s, s_dot) sat(s / phi).

use nalgebra::Vector6;
use sim_model::Platform;
use sim_model::dynamics::inverse_dynamics;
use std::f64::consts::PI;

use crate::command::{Command, ControlError, Controller, Observation};
use crate::fuzzy::FuzzyTable;
use crate::params::{Param, ParamError, Params};
use crate::plan::Plan;

const NAME: &str = "native:fuzzy_smc";

/// The gain factor of K_max (the script's table): rows s NB..PB, columns s_dot NB..PB.
pub const RULES: [[f64; 5]; 5] = [
    [1.00, 0.90, 0.80, 0.65, 0.50],
    [0.90, 0.75, 0.65, 0.55, 0.50],
    [0.70, 0.60, 0.50, 0.60, 0.70],
    [0.50, 0.55, 0.65, 0.75, 0.90],
    [0.50, 0.65, 0.80, 0.90, 1.00],
];

/// The parameters and defaults of scripts/fuzzy_smc.rhai.
pub fn fuzzy_smc_defaults() -> Params {
    let mut p = Params::from_numbers(&[
        ("lambda_per_s", 120.0),
        ("effective_mass_kg", 3.6),
        ("gain_n", 50.0),
        ("boundary_m_per_s", 0.02),
        ("s_scale_m_per_s", 0.02),
        ("s_dot_scale_m_per_s2", 2.0),
        ("s_dot_filter_hz", 100.0),
        ("model_mass_error", 0.0),
    ]);
    p.0.insert("switching".into(), Param::Text("fuzzy".into()));
    p
}

/// The fuzzy sliding-mode controller's state.
pub struct FuzzySmc {
    /// lambda, effective mass, K_max, phi, s scale, s_dot scale, s_dot filter (SI, as named).
    p: [f64; 7],
    sign: bool,
    model: Platform,
    rules: FuzzyTable,
    s_prev: Vector6<f64>,
    s_dot: Vector6<f64>,
    started: bool,
}

fn param_error(reason: ParamError) -> ControlError {
    ControlError::Param {
        controller: NAME.into(),
        reason,
    }
}

impl FuzzySmc {
    /// The controller with `params` (those of [`fuzzy_smc_defaults`], `switching` `fuzzy` or
    /// `sign`), its model the plan's platform with `model_mass_error`. Fails on a missing or invalid
    /// parameter.
    pub fn new(params: &Params, plan: &Plan) -> Result<FuzzySmc, ControlError> {
        let n = |k: &str| params.number(k).map_err(param_error);
        let sign = match params.text("switching").map_err(param_error)? {
            "fuzzy" => false,
            "sign" => true,
            other => {
                return Err(param_error(ParamError::WrongKind {
                    name: "switching".into(),
                    expected: "\"fuzzy\" or \"sign\"",
                    found: other.into(),
                }));
            }
        };
        let model = super::model_with_mass_error(NAME, n("model_mass_error")?, plan)?;
        Ok(FuzzySmc {
            p: [
                n("lambda_per_s")?,
                n("effective_mass_kg")?,
                n("gain_n")?,
                n("boundary_m_per_s")?,
                n("s_scale_m_per_s")?,
                n("s_dot_scale_m_per_s2")?,
                n("s_dot_filter_hz")?,
            ],
            sign,
            model,
            rules: FuzzyTable(RULES),
            s_prev: Vector6::zeros(),
            s_dot: Vector6::zeros(),
            started: false,
        })
    }
}

impl Controller for FuzzySmc {
    fn name(&self) -> &str {
        NAME
    }

    fn step(&mut self, obs: &Observation) -> Result<Command, ControlError> {
        let [lambda, mass, gain, phi, s_scale, s_dot_scale, filter_hz] = self.p;
        let r = &obs.reference;
        let e = r.q_m - obs.q_m;
        let e_dot = r.q_dot_m_per_s - obs.q_dot_m_per_s;
        let s = e_dot + e * lambda;
        if self.started {
            let a = 1.0 - (-2.0 * PI * filter_hz * obs.dt_s).exp();
            self.s_dot += ((s - self.s_prev) / obs.dt_s - self.s_dot) * a;
        }
        self.s_prev = s;
        self.started = true;
        let equivalent =
            inverse_dynamics(&self.model, &r.pose, &r.twist, &r.accel).map_err(|reason| {
                ControlError::Model {
                    controller: NAME.into(),
                    reason,
                    time_s: obs.time_s,
                }
            })?;
        let switching = if self.sign {
            s.map(|x| {
                if x > 0.0 {
                    1.0
                } else if x < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }) * gain
        } else {
            let x = s / s_scale;
            let y = self.s_dot / s_dot_scale;
            let k = Vector6::from_fn(|i, _| self.rules.infer(x[i], y[i]));
            k.component_mul(&(s / phi).map(|v| v.clamp(-1.0, 1.0))) * gain
        };
        Ok(Command {
            feedback_n: switching + e_dot * (mass * lambda),
            feedforward_n: equivalent,
        })
    }
}
