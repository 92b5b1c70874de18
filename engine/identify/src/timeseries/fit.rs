//! The result of the time-series route: the named estimates with their standard uncertainties,
//! the identifiable combinations, the condition number and the residuals; the checks of a record
//! against the machine; and the report.

use nalgebra::{DMatrix, Vector6};
use sim_model::kinematics::{bias_acceleration, inverse_kinematics, jacobian};
use sim_model::{Motion, Platform};
use sim_plant::MachineAsBuilt;

use super::error::IdentifyError;
use super::filter::edge_samples;
use super::params::Parameter;
use super::pipeline::{Problem, Samples};
use super::solve::Solution;
use super::{Options, ROWS_PER_PARAMETER, TimeSeries};

/// What became of a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Estimated, alone or with structural partners held at their known values.
    Identified,
    /// Estimated, but only its combination with parameters the record cannot separate from it is
    /// identified; they are held at their known values.
    InCombination,
    /// Not identifiable from this record: held at its known value.
    HeldAtKnown,
    /// Never identifiable alone (it enters only in a fixed combination): held at its known value.
    Structural,
    /// No force of its own in this record: held at its known value.
    NotExcited,
}

/// One parameter's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The parameter estimated.
    pub parameter: Parameter,
    /// What the known rig and the drawing say.
    pub known: f64,
    /// The estimate, or the known value held.
    pub value: f64,
    /// Standard uncertainty (NaN when not estimated).
    pub u: f64,
    /// The uncertainty without the correction for correlated residuals, for comparison.
    pub u_uncorrelated: f64,
    /// What became of it.
    pub status: Status,
}

/// One identifiable combination beta = theta_lead + sum_j k_j theta_j.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseCombination {
    /// The parameter estimated for it (an index into the estimates).
    pub lead: usize,
    /// The others in it, with their coefficients.
    pub terms: Vec<(usize, f64)>,
    /// `m_s1 + m_L`.
    pub text: String,
    /// beta, in the lead parameter's unit, with the others at their held values.
    pub value: f64,
    /// Standard uncertainty (the held parameters' values taken as exact).
    pub u: f64,
}

/// What a motion's regressor would identify.
#[derive(Clone, Debug, PartialEq)]
pub struct ExcitationReport {
    /// Parameters in the list.
    pub parameters: usize,
    /// Identifiable combinations (the base set's size).
    pub base_parameters: usize,
    /// Condition number of the weighted base regressor with unit-norm columns.
    pub condition_number: f64,
    /// Condition number of the regressor of every non-structural parameter (unit-norm columns).
    pub condition_number_all: f64,
    /// Parameters it cannot identify (besides the structural ones), with what would.
    pub not_identifiable: Vec<String>,
    /// The smallest relative singular value of the excited parameters' regressor.
    pub smallest_singular_value: f64,
}

/// The identified machine.
#[derive(Clone, Debug)]
pub struct TimeSeriesFit {
    /// The record's path or name.
    pub source: String,
    /// Where the known rig came from (its path, or its built-in name).
    pub known_rig: String,
    /// One per parameter, in the parameter list's order.
    pub estimates: Vec<Estimate>,
    /// One per base parameter, in the list's order.
    pub base: Vec<BaseCombination>,
    /// Covariance of the base estimates, in `base` order.
    pub covariance: DMatrix<f64>,
    /// Condition number of the weighted base regressor with unit-norm columns.
    pub condition_number: f64,
    /// Relative singular values of the excited parameters' regressor, largest first.
    pub spectrum: Vec<f64>,
    /// Condition number of the regressor of every non-structural parameter (unit-norm columns):
    /// infinite when the record gives one of them no force at all.
    pub condition_number_all: f64,
    /// RMS of each slider's force residuals after the fit (N), indexed 0 to 5.
    pub residual_rms_n: [f64; 6],
    /// RMS of each slider's measured forces less the known Stribeck term (N), indexed 0 to 5:
    /// the scale for `residual_rms_n`.
    pub force_rms_n: [f64; 6],
    /// Lags of the Newey-West covariance, in decimated instants.
    pub hac_lags: usize,
    /// Rows (instant x slider) of the least-squares problem, and those left out at rest.
    pub rows: usize,
    /// Rows left out because their slider was at rest.
    pub rows_at_rest: usize,
    /// Rate of the decimated instants (Hz).
    pub rate_hz: f64,
    /// Samples behind each decimated instant (the decimation factor).
    pub decimation: usize,
    /// The samples' rate, 1 / dt (Hz).
    pub record_rate_hz: f64,
    /// The samples' count times their interval (s); for a record, after the derivative filter's
    /// edges are trimmed.
    pub duration_s: f64,
    /// Whether the record's filters were applied (false: exact samples).
    pub filtered: bool,
    /// The options the route ran with.
    pub options: Options,
    /// Each motor's force constant K_f turning currents into forces: the known rig's, else the
    /// drawing's.
    pub force_constants_n_per_a: [f64; 6],
    pub(crate) known: MachineAsBuilt,
    /// The drawing's leg mass and slider viscous coefficient (their share of the rig's fields).
    pub(crate) drawing_leg_mass_kg: f64,
    pub(crate) drawing_viscous_n_s_per_m: f64,
}

fn coefficient_text(k: f64, name: &str) -> String {
    if (k - 1.0).abs() < 1e-6 {
        format!(" + {name}")
    } else if (k + 1.0).abs() < 1e-6 {
        format!(" - {name}")
    } else if k < 0.0 {
        format!(" - {:.4} {name}", -k)
    } else {
        format!(" + {k:.4} {name}")
    }
}

impl TimeSeriesFit {
    #[allow(clippy::too_many_arguments)] // the pieces of one result, assembled once
    pub(crate) fn new(
        samples: &Samples,
        pb: &Problem,
        params: &[Parameter],
        known_values: &[f64],
        sol: Solution,
        drawing: &Platform,
        known: &MachineAsBuilt,
        opts: &Options,
    ) -> TimeSeriesFit {
        let structural = |j: usize| params[j].structural.is_some();
        let estimates = params
            .iter()
            .enumerate()
            .map(|(j, p)| {
                let status = if let Some(c) = sol.base.iter().position(|&s| s == j) {
                    if sol.combination[c].iter().any(|(d, _)| !structural(*d)) {
                        Status::InCombination
                    } else {
                        Status::Identified
                    }
                } else if sol.not_excited.contains(&j) {
                    Status::NotExcited
                } else if structural(j) {
                    Status::Structural
                } else {
                    Status::HeldAtKnown
                };
                Estimate {
                    parameter: p.clone(),
                    known: known_values[j],
                    value: sol.theta[j],
                    u: sol.u[j],
                    u_uncorrelated: sol.u_uncorrelated[j],
                    status,
                }
            })
            .collect();
        let base = sol
            .base
            .iter()
            .enumerate()
            .map(|(c, &s)| {
                let terms = sol.combination[c].clone();
                let text = terms.iter().fold(params[s].name.clone(), |t, (j, k)| {
                    t + coefficient_text(*k, &params[*j].name).as_str()
                });
                BaseCombination {
                    lead: s,
                    terms,
                    text,
                    value: sol.base_value[c],
                    u: sol.u[s],
                }
            })
            .collect();
        TimeSeriesFit {
            source: samples.source.clone(),
            known_rig: known.source.clone(),
            estimates,
            base,
            covariance: sol.covariance,
            condition_number: sol.condition_number,
            spectrum: sol.spectrum,
            condition_number_all: sol.condition_number_all,
            residual_rms_n: sol.residual_rms_n,
            force_rms_n: sol.force_rms_n,
            hac_lags: sol.hac_lags,
            rows: pb.y.len(),
            rows_at_rest: pb.rows_at_rest,
            rate_hz: pb.rate_hz,
            decimation: pb.decimation,
            record_rate_hz: 1.0 / samples.dt_s,
            duration_s: samples.len() as f64 * samples.dt_s,
            filtered: pb.filtered,
            options: opts.clone(),
            force_constants_n_per_a: super::force_constants(drawing, known),
            known: known.clone(),
            drawing_leg_mass_kg: drawing.leg().mass_kg,
            drawing_viscous_n_s_per_m: drawing.slider_viscous_n_s_per_m(),
        }
    }

    /// The estimate of the parameter named `name`.
    pub fn get(&self, name: &str) -> Option<&Estimate> {
        self.estimates.iter().find(|e| e.parameter.name == name)
    }

    /// The parameters this record cannot identify (the structural ones aside), each with what
    /// would identify it.
    pub fn not_identifiable(&self) -> Vec<String> {
        self.estimates
            .iter()
            .filter(|e| matches!(e.status, Status::HeldAtKnown | Status::NotExcited))
            .filter(|e| e.parameter.structural.is_none())
            .map(|e| {
                let how = if e.status == Status::NotExcited {
                    "not excited"
                } else {
                    "not separable from the others"
                };
                format!("{} ({how}: {})", e.parameter.name, e.parameter.hint)
            })
            .collect()
    }

    pub(crate) fn check_identifiable(&self) -> Result<(), IdentifyError> {
        let list = self.not_identifiable();
        if list.is_empty() {
            return Ok(());
        }
        Err(IdentifyError::Unidentifiable {
            file: self.source.clone(),
            parameters: list
                .iter()
                .map(|l| l.split(' ').next().unwrap_or("").to_string())
                .collect(),
            list: list.join(", "),
        })
    }

    /// The summary of what the regressor identifies.
    pub fn excitation_report(&self) -> ExcitationReport {
        ExcitationReport {
            parameters: self.estimates.len(),
            base_parameters: self.base.len(),
            condition_number: self.condition_number,
            condition_number_all: self.condition_number_all,
            not_identifiable: self.not_identifiable(),
            smallest_singular_value: self.spectrum.last().copied().unwrap_or(0.0),
        }
    }
}

/// Checks the record's values against the machine: positions within each rail's stroke (a
/// millimetre column is named as such), currents within the drive's.
pub(crate) fn check_units(
    ts: &TimeSeries,
    built: &Platform,
    drawing: &Platform,
) -> Result<(), IdentifyError> {
    // A servo holds its slider within the stroke; 1 mm beyond it is not a position of this rig.
    const STROKE_MARGIN_M: f64 = 1e-3;
    let a = &drawing.actuation();
    let current_limit = 1.5 * a.motor_current_peak_a.max(a.drive_current_peak_a);
    for (k, (q, c)) in ts.q_m.iter().zip(&ts.current_a).enumerate() {
        for i in 0..6 {
            let [lo, hi] = built.joints()[i].stroke_m;
            if q[i] < lo - STROKE_MARGIN_M || q[i] > hi + STROKE_MARGIN_M {
                let mm = q[i] * 1e-3;
                let hint = if mm >= lo && mm <= hi {
                    ": is it in millimetres? The column must be in metres"
                } else {
                    ""
                };
                return Err(IdentifyError::BadValue {
                    file: ts.source.clone(),
                    line: ts.line[k],
                    column: format!("q_{}_m", i + 1),
                    problem: format!(
                        "{} m is beyond the rail's stroke [{lo}, {hi}] m{hint}",
                        q[i]
                    ),
                });
            }
            if c[i].abs() > current_limit {
                return Err(IdentifyError::BadValue {
                    file: ts.source.clone(),
                    line: ts.line[k],
                    column: format!("current_{}_a", i + 1),
                    problem: format!(
                        "{} A is beyond what the drive can deliver ({} A peak): is it in milliamperes? The column must be in amperes",
                        c[i],
                        a.drive_current_peak_a.max(a.motor_current_peak_a)
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Refuses a record too short for `parameters` before any work: the rows left after both filters'
/// edges and the decimation.
pub(crate) fn check_length(
    ts: &TimeSeries,
    parameters: usize,
    opts: &Options,
) -> Result<(), IdentifyError> {
    let rate = if ts.dt_s > 0.0 { 1.0 / ts.dt_s } else { 2500.0 };
    let fc = opts.cutoff_hz.min(0.4 * rate);
    let decimation = ((rate / (5.0 * fc)).floor() as usize).max(1);
    let edges = 2
        * (edge_samples(opts.derivative_cutoff_hz.min(0.4 * rate), rate) + edge_samples(fc, rate))
        + 2;
    let rows = 6 * ts.len().saturating_sub(edges) / decimation;
    let needed = ROWS_PER_PARAMETER * parameters;
    if rows >= needed {
        return Ok(());
    }
    let rate_d = rate / decimation as f64;
    Err(IdentifyError::TooShort {
        file: ts.source.clone(),
        usable: ts.len(),
        usable_s: ts.len() as f64 / rate,
        parameters,
        needed: needed / 6 * decimation + edges,
        needed_s: (needed as f64 / 6.0 / rate_d) + edges as f64 / rate,
        rate_hz: rate,
        cutoff_hz: opts.cutoff_hz,
    })
}

impl Samples {
    /// The exact joint-space samples of a planned motion on `platform` (the machine as built),
    /// every 1 / `rate_hz` over `duration_s`, with no force (to be filled by the caller).
    pub fn along(
        motion: &Motion,
        duration_s: f64,
        rate_hz: f64,
        platform: &Platform,
    ) -> Result<Samples, sim_model::KinematicsError> {
        let n = (duration_s * rate_hz).round() as usize + 1;
        let mut s = Samples {
            source: "planned motion".into(),
            dt_s: 1.0 / rate_hz,
            q_m: Vec::with_capacity(n),
            q_dot_m_per_s: Vec::with_capacity(n),
            q_ddot_m_per_s2: Vec::with_capacity(n),
            force_n: vec![Vector6::zeros(); n],
            line: vec![0; n],
        };
        for k in 0..n {
            let m = motion.sample(k as f64 / rate_hz);
            let cfg = inverse_kinematics(platform, &m.pose)?;
            let j = jacobian(&cfg);
            s.q_m.push(cfg.q_m());
            s.q_dot_m_per_s.push(j * m.twist);
            s.q_ddot_m_per_s2
                .push(j * m.accel + bias_acceleration(platform, &cfg, &m.twist));
        }
        Ok(s)
    }
}
