//! From a record to the stacked least-squares problem: forces aligned with the kinematics, slider
//! rates from the encoders, the regressor at every sample, the same zero-phase filter on every
//! column and on the forces, the filter's edges trimmed, decimation, and rest left out.
//!
//! Alignment. A record's current at tick k is the current held over the servo period before it,
//! (t_{k-1}, t_k]. The second difference of positions at t_k is exactly the mean acceleration under
//! a triangle of half-width dt about t_k, so the force that belongs with it is the mean of the two
//! periods beside t_k: (F_k + F_{k+1}) / 2. For the parts of Y linear in the accelerations this is
//! exact; elsewhere it is off by O(dt^2) of the signal's curvature.
//!
//! Filters. The positions pass a wide zero-phase Butterworth (`derivative_cutoff_hz`, 250 Hz by
//! default) before the central differences: it removes the encoder count's noise in the
//! acceleration yet leaves the motion's 0.25-5 Hz content within (5/250)^4 = 2e-7 of itself, so Y is
//! built from what is close to the instantaneous motion. The regressor columns and the forces then
//! pass the same narrow zero-phase Butterworth (`cutoff_hz`, 20 Hz): since tau = Y theta is linear
//! in theta, filtering both sides alike keeps it exact whatever Y's nonlinearity (filtering the
//! positions narrowly instead would not: the filtered product of a 5 Hz mass matrix and a 5 Hz
//! acceleration is not the product of the filtered ones, and a Coulomb level's sign, filtered, is not
//! the sign of the filtered velocity). After it the samples are decimated to about five times the
//! cutoff.

use nalgebra::{DMatrix, DVector, Vector6};
use rayon::prelude::*;

use super::filter::{Butterworth2, central_differences, edge_samples};
use super::params::{Kind, Parameter};
use super::regressor::{MechanicalColumns, Regressor, column_rows, mechanical_value};
use super::{LoadTiming, Options};
use sim_model::KinematicsError;

/// Joint-space samples at evenly spaced instants with the motor forces that belong to them.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    /// The record's path or name (`planned motion` for [`Samples::along`]), for messages.
    pub source: String,
    /// Interval between samples (s).
    pub dt_s: f64,
    /// Slider positions q along their rails (m): through the derivative filter for a record,
    /// exact for a planned motion.
    pub q_m: Vec<Vector6<f64>>,
    /// Slider speeds q_dot: central differences for a record, exact for a planned motion.
    pub q_dot_m_per_s: Vec<Vector6<f64>>,
    /// Slider accelerations q_ddot: central differences for a record, exact for a planned
    /// motion.
    pub q_ddot_m_per_s2: Vec<Vector6<f64>>,
    /// The motor's force on each slider along +e (N).
    pub force_n: Vec<Vector6<f64>>,
    /// The record's line of each sample, for messages (0 when there is no file).
    pub line: Vec<usize>,
}

impl Samples {
    /// The number of samples.
    pub fn len(&self) -> usize {
        self.q_m.len()
    }
    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.q_m.is_empty()
    }
}

fn column(v: &[Vector6<f64>], i: usize) -> Vec<f64> {
    v.iter().map(|x| x[i]).collect()
}

/// The samples of a record: forces K_f I aligned with the instants, positions through the
/// derivative filter, rates and accelerations by central differences, the filter's edges trimmed.
pub fn samples_of_record(
    ts: &super::TimeSeries,
    force_constant_n_per_a: &[f64; 6],
    opts: &Options,
) -> Samples {
    let n = ts.len();
    let rate = 1.0 / ts.dt_s;
    let fc = opts.derivative_cutoff_hz.min(0.4 * rate);
    let lp = Butterworth2::low_pass(fc, rate);
    let edge = edge_samples(fc, rate).max(1);
    let mut q = vec![Vector6::zeros(); n];
    let mut qd = vec![Vector6::zeros(); n];
    let mut qdd = vec![Vector6::zeros(); n];
    for i in 0..6 {
        let filtered = lp.filtfilt(&column(&ts.q_m, i), edge);
        let (r, a) = central_differences(&filtered, ts.dt_s);
        for k in 0..n {
            q[k][i] = filtered[k];
            qd[k][i] = r[k];
            qdd[k][i] = a[k];
        }
    }
    let force =
        |k: usize| ts.current_a[k].component_mul(&Vector6::from_row_slice(force_constant_n_per_a));
    // Instant k uses the periods ending at t_k and t_{k+1}: k runs to n - 2.
    let range = edge..n.saturating_sub(edge + 1).max(edge);
    Samples {
        source: ts.source.clone(),
        dt_s: ts.dt_s,
        q_m: q[range.clone()].to_vec(),
        q_dot_m_per_s: qd[range.clone()].to_vec(),
        q_ddot_m_per_s2: qdd[range.clone()].to_vec(),
        force_n: range
            .clone()
            .map(|k| (force(k) + force(k + 1)) * 0.5)
            .collect(),
        line: ts.line[range].to_vec(),
    }
}

/// Every column of Y and the forces as signals over the samples, before the filter.
pub struct Signals {
    /// `columns[j][r]`: parameter j's column on row r of `column_rows`.
    pub columns: Vec<Vec<Vec<f64>>>,
    /// The forces less the known terms, per slider.
    pub y: Vec<Vec<f64>>,
}

/// The mechanical columns at every sample, in parallel chunks (forward kinematics warm-started
/// from the sample before). On a pose that does not exist: the sample's index and why.
fn mechanical_all(
    reg: &Regressor,
    s: &Samples,
) -> Result<Vec<MechanicalColumns>, (usize, KinematicsError)> {
    const CHUNK: usize = 2048;
    let chunks: Vec<Result<Vec<MechanicalColumns>, (usize, KinematicsError)>> = (0..s.len())
        .step_by(CHUNK)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|start| {
            let mut pose = reg.platform.home();
            let mut out = Vec::with_capacity(CHUNK);
            for k in start..(start + CHUNK).min(s.len()) {
                let at = reg
                    .instant(&s.q_m[k], &s.q_dot_m_per_s[k], &s.q_ddot_m_per_s2[k], &pose)
                    .map_err(|e| (k, e))?;
                pose = at.cfg.pose;
                out.push(reg.mechanical(&at).map_err(|e| (k, e))?);
            }
            Ok(out)
        })
        .collect();
    let mut all = Vec::with_capacity(s.len());
    for c in chunks {
        all.extend(c?);
    }
    Ok(all)
}

/// A load `f` (a function of the sample) as the forces aligned with sample k see it: their
/// triangle-weighted mean over the two periods beside it. Acting continuously, that mean is
/// (f[k-1] + 10 f[k] + f[k+1]) / 12 (exact for a quadratic); held from the start of each period,
/// it is the loads at the sample before and at it, (f[k-1] + f[k]) / 2.
/// `None`: the forces are the values at the instants themselves (a model's exact samples).
fn timed(timing: Option<LoadTiming>, k: usize, n: usize, f: impl Fn(usize) -> f64) -> f64 {
    let (before, after) = (k.saturating_sub(1), (k + 1).min(n - 1));
    match timing {
        None => f(k),
        Some(LoadTiming::Continuous) => (f(before) + 10.0 * f(k) + f(after)) / 12.0,
        Some(LoadTiming::HeldOverPeriod) => 0.5 * (f(before) + f(k)),
    }
}

/// The regressor and the forces at every sample. `stribeck_excess_n` gives the terms taken as
/// known (the Stribeck hump's excess over the Coulomb level, per slider); `timing` how the forces
/// of a record see the loads, None for forces at the instants themselves.
pub fn signals(
    reg: &Regressor,
    params: &[Parameter],
    s: &Samples,
    timing: Option<LoadTiming>,
    stribeck_excess_n: &[f64; 6],
) -> Result<Signals, (usize, KinematicsError)> {
    let mech = mechanical_all(reg, s)?;
    let n = s.len();
    let load = |i: usize, kind: Kind, k: usize| -> f64 {
        timed(timing, k, n, |k| {
            reg.load(i, kind, s.q_m[k][i], s.q_dot_m_per_s[k][i])
                .unwrap_or(0.0)
        })
    };
    let columns = params
        .iter()
        .map(|p| {
            column_rows(p)
                .map(|i| {
                    (0..n)
                        .map(|k| match mechanical_value(&mech[k], p, i) {
                            Some(v) => v,
                            None => load(i, p.kind, k),
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let y = (0..6)
        .map(|i| {
            (0..n)
                .map(|k| {
                    let h = timed(timing, k, n, |k| {
                        reg.stribeck_shape(i, s.q_dot_m_per_s[k][i])
                    });
                    s.force_n[k][i] - stribeck_excess_n[i] * h
                })
                .collect()
        })
        .collect();
    Ok(Signals { columns, y })
}

/// The stacked problem: one row per kept (instant, slider).
#[derive(Clone, Debug)]
pub struct Problem {
    /// The regressor: one row per kept (instant, slider), one column per parameter (N per unit
    /// of the parameter); filtered when `filtered` is.
    pub x: DMatrix<f64>,
    /// The motor forces less the known Stribeck term, one per row (N); filtered when `filtered`
    /// is.
    pub y: DVector<f64>,
    /// The slider of each row, 0 to 5.
    pub slider: Vec<usize>,
    /// The decimated instant of each row.
    pub instant: Vec<usize>,
    /// Decimated instants kept after the filter's edges are trimmed, rows at rest included.
    pub instants: usize,
    /// Rate of the decimated instants (Hz).
    pub rate_hz: f64,
    /// Samples of the record behind each decimated instant (the decimation factor).
    pub decimation: usize,
    /// Rows left out because their slider was at rest.
    pub rows_at_rest: usize,
    /// Lags over which the narrow filter alone correlates the residuals: four periods of its
    /// cutoff at the decimated rate (its impulse response has died out by then).
    pub filter_lags: usize,
    /// Whether the narrow filter was applied (false: exact samples).
    pub filtered: bool,
    /// The record's line of each decimated instant.
    pub line: Vec<usize>,
}

/// Per slider, whether each sample is near a stretch at rest: |v| below `speed` for at least
/// `duration` samples, widened by `margin` samples each side (where the filter spreads it).
fn near_rest(s: &Samples, speed: f64, duration: usize, margin: usize) -> Vec<Vec<bool>> {
    let n = s.len();
    (0..6)
        .map(|i| {
            let mut mask = vec![false; n];
            let mut k = 0;
            while k < n {
                if s.q_dot_m_per_s[k][i].abs() < speed {
                    let start = k;
                    while k < n && s.q_dot_m_per_s[k][i].abs() < speed {
                        k += 1;
                    }
                    if k - start >= duration {
                        let (a, b) = (start.saturating_sub(margin), (k + margin).min(n));
                        mask[a..b].iter_mut().for_each(|m| *m = true);
                    }
                } else {
                    k += 1;
                }
            }
            mask
        })
        .collect()
}

/// The filtered, trimmed, decimated problem. `filter`: whether to apply the narrow filter (exact
/// samples of a model need none).
pub fn problem(
    params: &[Parameter],
    s: &Samples,
    sig: &Signals,
    opts: &Options,
    filter: bool,
) -> Problem {
    let rate = 1.0 / s.dt_s;
    let n = s.len();
    let (edge, decimation, filter_lags) = if filter {
        let fc = opts.cutoff_hz.min(0.4 * rate);
        let d = ((rate / (5.0 * fc)).floor() as usize).max(1);
        (
            edge_samples(fc, rate),
            d,
            (4.0 * rate / (d as f64 * fc)).ceil() as usize,
        )
    } else {
        (0, 1, 0)
    };
    let smooth = |x: &Vec<f64>| -> Vec<f64> {
        if filter {
            Butterworth2::low_pass(opts.cutoff_hz.min(0.4 * rate), rate).filtfilt(x, edge)
        } else {
            x.clone()
        }
    };
    let columns: Vec<Vec<Vec<f64>>> = sig
        .columns
        .par_iter()
        .map(|rows| rows.iter().map(smooth).collect())
        .collect();
    let y: Vec<Vec<f64>> = sig.y.par_iter().map(smooth).collect();
    let keep: Vec<usize> = (edge..n.saturating_sub(edge)).step_by(decimation).collect();
    let margin = if filter { edge } else { 0 };
    let duration = (opts.rest_duration_s * rate).ceil() as usize;
    let rest = near_rest(s, opts.rest_speed_m_per_s, duration.max(1), margin);
    let mut rows = Vec::new();
    let mut rows_at_rest = 0;
    for (t, &k) in keep.iter().enumerate() {
        for (i, r) in rest.iter().enumerate() {
            if r[k] {
                rows_at_rest += 1;
            } else {
                rows.push((t, i, k));
            }
        }
    }
    let p = params.len();
    let mut x = DMatrix::zeros(rows.len(), p);
    let mut yv = DVector::zeros(rows.len());
    for (r, &(_, i, k)) in rows.iter().enumerate() {
        yv[r] = y[i][k];
        for (j, prm) in params.iter().enumerate() {
            let range = column_rows(prm);
            if range.contains(&i) {
                x[(r, j)] = columns[j][i - range.start][k];
            }
        }
    }
    Problem {
        x,
        y: yv,
        slider: rows.iter().map(|r| r.1).collect(),
        instant: rows.iter().map(|r| r.0).collect(),
        instants: keep.len(),
        rate_hz: rate / decimation as f64,
        decimation,
        rows_at_rest,
        filter_lags,
        filtered: filter,
        line: keep.iter().map(|&k| s.line[k]).collect(),
    }
}
