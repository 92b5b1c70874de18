//! The table fit: a global start on a quasi-static surrogate, Levenberg-Marquardt on the
//! simulation, uncertainties from the Jacobian at the optimum.
//!
//! Residuals, in the parameters scaled by their priors (u = (x - prior) / sigma): each cell's
//! (simulated / measured - 1) / `data_sigma_rel`, and each parameter's u (its prior). The
//! covariance of the estimate is max(1, s^2) (J^T J)^-1 with s^2 the residuals' sum of squares over
//! the degrees of freedom (observations, priors counted, minus parameters): the data's own scatter
//! about the model sets the scale where it is larger than the assumed one.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, DVector};
use sim_model::Platform;
use std::time::Instant;

use super::TableError;
use super::data::{Arm, Cell, Figure, Tables};
use super::simulate::{Kind, ParamSpec, Prediction, Simulation, value_in};
use crate::lm::{LmOptions, LmResult, solve};

/// Settings of a table fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Settings of the Levenberg-Marquardt refinement on the simulation.
    pub lm: LmOptions,
    /// The relative scatter a table's cell is taken to have before the fit (it weighs the cells
    /// against the priors): 2 %, about the last printed digit of a millimetre error and the
    /// repeatability of a following-error measurement.
    pub data_sigma_rel: f64,
    /// Run the quasi-static global start (false: start from the rig's values).
    pub global_start: bool,
    /// Search the feedforward path's branches per slider on the simulation before the local fit
    /// (`branch_search`).
    pub branch_search: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            lm: LmOptions {
                max_iterations: 30,
                cost_tolerance: 1e-4,
                // 3 % of a prior's width (45 g of moving mass, 0.2 N/A, 0.009 of a gain): a
                // peak error moves by whole encoder counts (0.1 um in about 1 mm, 1e-4) and by
                // the servo tick at which it peaks, so a step of 1e-3 gives a difference that is
                // mostly that noise; at 3e-2 it is a few per cent of it.
                difference_step: 3e-2,
            },
            data_sigma_rel: 0.02,
            global_start: true,
            branch_search: true,
        }
    }
}

/// What the fit tells its caller as it goes.
pub enum Progress<'a> {
    /// A stage begins or has ended, in words for a progress line.
    Stage(&'a str),
    /// Levenberg-Marquardt accepted a step.
    Iteration {
        /// The iteration, from 1.
        k: usize,
        /// Half the sum of the squared scaled residuals after the step.
        cost: f64,
    },
}

/// One cell after the fit.
#[derive(Clone, Debug, PartialEq)]
pub struct CellFit {
    /// The measured cell.
    pub cell: Cell,
    /// The simulation at the start and at the optimum (m).
    pub start_m: f64,
    /// The simulated value at the optimum (m); from [`predict_cells`], the prediction, as
    /// `start_m` is.
    pub fitted_m: f64,
}

impl CellFit {
    /// fitted / measured - 1.
    pub fn residual(&self) -> f64 {
        self.fitted_m / self.cell.value_m - 1.0
    }
}

/// The outcome of a table fit.
#[derive(Clone, Debug)]
pub struct TableFit {
    /// The parameters fitted; `start`, `estimate`, `uncertainty` and the correlation's rows and
    /// columns are in this order.
    pub params: Vec<ParamSpec>,
    /// Each parameter's value in the rig the fit started from, clamped to its bounds (its unit).
    pub start: Vec<f64>,
    /// Each parameter's value at the optimum (its unit).
    pub estimate: Vec<f64>,
    /// Standard uncertainty of each estimate (its unit).
    pub uncertainty: Vec<f64>,
    /// Correlation coefficients of the estimates, symmetric with ones on the diagonal.
    pub correlation: DMatrix<f64>,
    /// Each cell of the tables, in their order, with its simulated values.
    pub cells: Vec<CellFit>,
    /// s^2: the residuals' sum of squares over the degrees of freedom.
    pub scale: f64,
    /// Half the sum of the squared scaled residuals at each accepted Levenberg-Marquardt
    /// iterate, its start first.
    pub costs: Vec<f64>,
    /// Levenberg-Marquardt iterations run.
    pub iterations: usize,
    /// Simulations of the whole table (each 2 x amplitudes runs).
    pub evaluations: usize,
    /// Wall-clock time of the fit (s).
    pub elapsed_s: f64,
    /// The rig the fit started from, by name or file as the experiment takes it.
    pub rig: String,
    /// Each slider's static load G at the drawing's home (N): the feedforward's static miss is
    /// D = G (1 - g) - o, and a table sees only |D|.
    pub static_load_n: Vec<f64>,
}

fn amp_key(a: f64) -> u64 {
    a.to_bits()
}

/// A cell's value in a prediction (m).
fn predicted(p: &Prediction, c: &Cell) -> Option<f64> {
    let s = p
        .get(&(c.arm, amp_key(c.amplitude_mm)))?
        .get(c.slider - 1)?;
    Some(match c.figure {
        Figure::Peak => s.peak_error_m,
        Figure::Rms => s.rms_error_m,
    })
}

/// Quasi-static constants of one slider, taken from a simulation at the start: its static load G,
/// the loop's stiffness per unit force constant, the inertial compliance per unit mass and
/// amplitude, the drawing's effective mass (the feedforward model's) and the rest of it.
#[derive(Clone, Copy, Debug)]
struct Surrogate {
    g_n: f64,
    stiffness_per_kf: f64,
    inertia_per_kg_mm: f64,
    model_mass_kg: f64,
    rest_kg: f64,
}

impl Surrogate {
    /// (peak without, peak with, RMS without, RMS with) in m at amplitude `a` (mm) for
    /// (m, kf, g, o).
    fn figures(&self, x: [f64; 4], a: f64) -> [f64; 4] {
        let [m, kf, g, o] = x;
        let k = self.stiffness_per_kf * kf;
        let d0 = self.g_n / k;
        let a0 = self.inertia_per_kg_mm * a * (m + self.rest_kg) / k;
        let d1 = static_miss_n(self.g_n, g, o) / k;
        let a1 = self.inertia_per_kg_mm * a * (m + self.rest_kg - g * self.model_mass_kg) / k;
        let rms = |d: f64, a: f64| (d * d + a * a / 2.0).sqrt();
        [
            d0.abs() + a0.abs(),
            d1.abs() + a1.abs(),
            rms(d0, a0),
            rms(d1, a1),
        ]
    }
}

/// The feedforward's static miss D = G (1 - g) - o on a slider with static load `g_n` (N),
/// feedforward gain `g` and bias `o` (N): what is left of the static load for the loop to hold.
pub fn static_miss_n(g_n: f64, g: f64, o: f64) -> f64 {
    g_n * (1.0 - g) - o
}

/// The bias whose static miss is the opposite of `o`'s, at the same gain: o' = 2 G (1 - g) - o.
/// A peak or RMS error sees the miss mostly by its size, so the two fit a table nearly alike.
pub fn mirrored_bias_n(g_n: f64, g: f64, o: f64) -> f64 {
    o + 2.0 * static_miss_n(g_n, g, o)
}

/// Least-squares line P = P0 + k A through (A, P).
fn line(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (sa, sp) = points
        .iter()
        .fold((0.0, 0.0), |(a, p), (x, y)| (a + x, p + y));
    let (ma, mp) = (sa / n, sp / n);
    let sxx: f64 = points.iter().map(|(x, _)| (x - ma).powi(2)).sum();
    let sxy: f64 = points.iter().map(|(x, y)| (x - ma) * (y - mp)).sum();
    let k = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (mp - k * ma, k)
}

/// The surrogate of each slider from the simulation at the start `x0`; `statics_n` is each
/// slider's static load at home (N).
fn surrogates(
    drawing: &Platform,
    statics_n: &[f64; 6],
    p: &Prediction,
    amps: &[f64],
    x0: &[[f64; 4]; 6],
) -> Result<[Surrogate; 6], TableError> {
    let terms = sim_model::dynamics::task_space_terms(
        drawing,
        &drawing.home(),
        &nalgebra::Vector6::zeros(),
    )
    .map_err(TableError::Drawing)?;
    let j_inv = terms
        .jacobian
        .try_inverse()
        .ok_or_else(|| TableError::Fit("the Jacobian at home is singular".into()))?;
    let m_q = j_inv.transpose() * terms.mass_matrix_x * j_inv;
    let mut out = [Surrogate {
        g_n: 0.0,
        stiffness_per_kf: 0.0,
        inertia_per_kg_mm: 0.0,
        model_mass_kg: 0.0,
        rest_kg: 0.0,
    }; 6];
    for (i, s) in out.iter_mut().enumerate() {
        let peaks: Vec<(f64, f64)> = amps
            .iter()
            .filter_map(|a| {
                let v = p.get(&(Arm::Baseline, amp_key(*a)))?.get(i)?.peak_error_m;
                Some((*a, v))
            })
            .collect();
        let (p0, k) = line(&peaks);
        let [m, kf, _, _] = x0[i];
        let model = m_q[(i, i)];
        let rest = model - drawing.joints()[i].slider_mass_kg;
        let stiffness = statics_n[i] / p0.max(1e-9);
        *s = Surrogate {
            g_n: statics_n[i],
            stiffness_per_kf: stiffness / kf,
            inertia_per_kg_mm: k * stiffness / (m + rest),
            model_mass_kg: model,
            rest_kg: rest,
        };
    }
    Ok(out)
}

/// One slider's surrogate problem for Nelder-Mead, in the prior-scaled coordinates.
struct SliderProblem<'a> {
    s: Surrogate,
    cells: Vec<&'a Cell>,
    specs: [ParamSpec; 4],
    sigma: f64,
}

impl CostFunction for SliderProblem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, argmin::core::Error> {
        let x: [f64; 4] = std::array::from_fn(|k| {
            let p = &self.specs[k];
            (p.prior + u[k] * p.prior_sigma).clamp(p.lower, p.upper)
        });
        let mut c: f64 = u.iter().map(|v| v * v).sum();
        for cell in &self.cells {
            let f = self.s.figures(x, cell.amplitude_mm);
            let v = match (cell.figure, cell.arm) {
                (Figure::Peak, Arm::Baseline) => f[0],
                (Figure::Peak, Arm::Feedforward) => f[1],
                (Figure::Rms, Arm::Baseline) => f[2],
                (Figure::Rms, Arm::Feedforward) => f[3],
            };
            c += ((v / cell.value_m - 1.0) / self.sigma).powi(2);
        }
        Ok(c)
    }
}

/// The quasi-static global start per slider: Nelder-Mead from the start and from the other
/// branch of the feedforward's static error (the peaks see only its size, not its sign).
fn global_start(
    tables: &Tables,
    sur: &[Surrogate; 6],
    specs: &[ParamSpec],
    x0: &[[f64; 4]; 6],
    sigma: f64,
) -> Result<[[f64; 4]; 6], TableError> {
    let mut out = *x0;
    for i in 0..6 {
        let spec_of = |k: Kind| {
            specs
                .iter()
                .find(|p| p.kind == k && p.slider == i)
                .copied()
                .ok_or_else(|| TableError::Fit(format!("no {k:?} parameter for slider {}", i + 1)))
        };
        let problem = SliderProblem {
            s: sur[i],
            cells: tables.cells.iter().filter(|c| c.slider == i + 1).collect(),
            specs: [
                spec_of(Kind::MovingMass)?,
                spec_of(Kind::ForceConstant)?,
                spec_of(Kind::FeedforwardGain)?,
                spec_of(Kind::FeedforwardOffset)?,
            ],
            sigma,
        };
        let to_u = |x: [f64; 4]| -> Vec<f64> {
            (0..4)
                .map(|k| (x[k] - problem.specs[k].prior) / problem.specs[k].prior_sigma)
                .collect()
        };
        let [m, kf, g, o] = x0[i];
        let other = mirrored_bias_n(sur[i].g_n, g, o);
        let mut best: Option<(f64, Vec<f64>)> = None;
        for start in [[m, kf, g, o], [m, kf, g, other]] {
            let u0 = to_u(start);
            let simplex: Vec<Vec<f64>> = std::iter::once(u0.clone())
                .chain((0..4).map(|k| {
                    let mut v = u0.clone();
                    v[k] += 0.5;
                    v
                }))
                .collect();
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(1e-9)
                .map_err(|e| TableError::Optimizer(e.into()))?;
            let problem = SliderProblem {
                cells: problem.cells.clone(),
                ..problem
            };
            let res = Executor::new(problem, solver)
                .configure(|s| s.max_iters(4000))
                .run()
                .map_err(|e| TableError::Optimizer(e.into()))?;
            let cost = res.state().get_best_cost();
            if let Some(u) = res.state().get_best_param()
                && best.as_ref().is_none_or(|(c, _)| cost < *c)
            {
                best = Some((cost, u.clone()));
            }
        }
        if let Some((_, u)) = best {
            out[i] = std::array::from_fn(|k| {
                let p = &problem.specs[k];
                (p.prior + u[k] * p.prior_sigma).clamp(p.lower, p.upper)
            });
        }
    }
    Ok(out)
}

/// Gains of the feedforward path tried per slider by the branch search.
const BRANCH_GAINS: [f64; 5] = [0.6, 0.8, 1.0, 1.2, 1.4];
/// Static parts D = G (1 - g) - o of the feedforward's miss (N) tried per slider: both signs, since
/// a peak sees only |D|.
const BRANCH_MISSES_N: [f64; 9] = [-3.0, -1.5, -0.75, -0.3, 0.0, 0.3, 0.75, 1.5, 3.0];

/// The search of the feedforward path's branches on the simulation itself: a peak error sees the
/// static part of the feedforward's miss only by its size, and gain and bias trade against each
/// other, so the cost has a valley per sign and slider and a local fit stays in the one it starts
/// in. The sliders' cells depend almost only on their own parameters, so one simulation tries one
/// candidate on every slider at once: `BRANCH_GAINS` x `BRANCH_MISSES_N` candidates cost as many
/// simulations, and each slider keeps its best (its cells' residuals and its parameters' priors).
/// Returns the assembled start, or `u0` when the assembly is no better.
fn branch_search(
    u0: &DVector<f64>,
    cost0: f64,
    params: &[ParamSpec],
    statics_n: &[f64; 6],
    tables: &Tables,
    residuals: &mut dyn FnMut(&DVector<f64>) -> DVector<f64>,
) -> (DVector<f64>, f64) {
    let index = |kind: Kind, slider: usize| {
        params
            .iter()
            .position(|p| p.kind == kind && p.slider == slider)
    };
    let pairs: Vec<(usize, Option<(usize, usize)>)> = (0..6)
        .map(|i| {
            (
                i,
                index(Kind::FeedforwardGain, i).zip(index(Kind::FeedforwardOffset, i)),
            )
        })
        .collect();
    if pairs.iter().all(|(_, p)| p.is_none()) {
        return (u0.clone(), cost0);
    }
    // Each slider's share of the cost: its cells and its parameters' prior terms.
    let n_cells = tables.cells.len();
    let share = |r: &DVector<f64>, i: usize| -> f64 {
        let cells: f64 = tables
            .cells
            .iter()
            .enumerate()
            .filter(|(_, c)| c.slider == i + 1)
            .map(|(k, _)| r[k] * r[k])
            .sum();
        let priors: f64 = params
            .iter()
            .enumerate()
            .filter(|(_, p)| p.slider == i)
            .map(|(k, _)| r[n_cells + k] * r[n_cells + k])
            .sum();
        cells + priors
    };
    let r0 = residuals(u0);
    let mut best: Vec<(f64, Option<(f64, f64)>)> = (0..6).map(|i| (share(&r0, i), None)).collect();
    for g in BRANCH_GAINS {
        for d in BRANCH_MISSES_N {
            let mut u = u0.clone();
            let mut tried = [None; 6];
            for (i, pair) in &pairs {
                if let Some((kg, ko)) = pair {
                    let (pg, po) = (&params[*kg], &params[*ko]);
                    let gv = g.clamp(pg.lower, pg.upper);
                    let ov = (statics_n[*i] * (1.0 - gv) - d).clamp(po.lower, po.upper);
                    u[*kg] = (gv - pg.prior) / pg.prior_sigma;
                    u[*ko] = (ov - po.prior) / po.prior_sigma;
                    tried[*i] = Some((u[*kg], u[*ko]));
                }
            }
            let r = residuals(&u);
            for i in 0..6 {
                let c = share(&r, i);
                if tried[i].is_some() && c < best[i].0 {
                    best[i] = (c, tried[i]);
                }
            }
        }
    }
    let mut u = u0.clone();
    for (i, pair) in &pairs {
        if let (Some((kg, ko)), (_, Some((ug, uo)))) = (pair, best[*i]) {
            u[*kg] = ug;
            u[*ko] = uo;
        }
    }
    let cost = 0.5 * residuals(&u).norm_squared();
    if cost < cost0 {
        (u, cost)
    } else {
        (u0.clone(), cost0)
    }
}

/// The cells of `tables` in the prediction `p` (m), NaN where the prediction lacks one.
fn cells_at(tables: &Tables, p: &Prediction) -> Vec<f64> {
    tables
        .cells
        .iter()
        .map(|c| predicted(p, c).unwrap_or(f64::NAN))
        .collect()
}

/// The values `x` of `params` arranged per slider in the order of `Kind::ALL` (NaN where a slider
/// has no parameter of a kind).
fn per_slider(params: &[ParamSpec], x: &[f64]) -> [[f64; 4]; 6] {
    std::array::from_fn(|i| {
        std::array::from_fn(|k| {
            let kind = Kind::ALL[k];
            params
                .iter()
                .zip(x)
                .find(|(p, _)| p.kind == kind && p.slider == i)
                .map_or(f64::NAN, |(_, v)| *v)
        })
    })
}

/// The table fit's problem in the parameters scaled by their priors, u = (x - prior) / prior_sigma.
struct ScaledProblem<'a> {
    tables: &'a Tables,
    params: &'a [ParamSpec],
    /// The relative scatter of a cell (`FitOptions::data_sigma_rel`).
    sigma: f64,
}

impl ScaledProblem<'_> {
    /// The parameters' values (their units) at the scaled point `u`.
    fn to_x(&self, u: &DVector<f64>) -> Vec<f64> {
        self.params
            .iter()
            .zip(u.iter())
            .map(|(p, v)| p.prior + v * p.prior_sigma)
            .collect()
    }

    /// The scaled point of the parameters' values `x` (their units).
    fn to_u(&self, x: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            self.params.len(),
            self.params
                .iter()
                .zip(x)
                .map(|(p, x)| (x - p.prior) / p.prior_sigma),
        )
    }

    /// The parameters' lower and upper bounds in the scaled coordinates.
    fn bounds(&self) -> (DVector<f64>, DVector<f64>) {
        let params = self.params;
        let lower = DVector::from_iterator(
            params.len(),
            params.iter().map(|p| (p.lower - p.prior) / p.prior_sigma),
        );
        let upper = DVector::from_iterator(
            params.len(),
            params.iter().map(|p| (p.upper - p.prior) / p.prior_sigma),
        );
        (lower, upper)
    }

    /// The residuals at `u`, simulated with `run`: each cell's (simulated / measured - 1) / sigma,
    /// then each parameter's u. A candidate whose runs fail (unstable, out of reach) gets large
    /// residuals, so that a step to it is refused.
    fn residuals(
        &self,
        u: &DVector<f64>,
        run: &mut dyn FnMut(&[f64]) -> Result<Prediction, TableError>,
    ) -> DVector<f64> {
        let tables = self.tables;
        let sigma = self.sigma;
        let x = self.to_x(u);
        let cells = match run(&x) {
            Ok(p) => cells_at(tables, &p),
            Err(_) => vec![f64::NAN; tables.cells.len()],
        };
        let mut r: Vec<f64> = tables
            .cells
            .iter()
            .zip(&cells)
            .map(|(c, v)| {
                let rel = v / c.value_m - 1.0;
                if rel.is_finite() { rel / sigma } else { 1e3 }
            })
            .collect();
        r.extend(u.iter().copied());
        DVector::from_vec(r)
    }
}

/// The start `start` with the first four kinds of parameter replaced by the quasi-static global
/// start's values; `start` itself when a slider lacks one of those kinds. `at_start` is the
/// simulation at `start`, `statics_n` each slider's static load at home (N).
fn global_start_proposal(
    problem: &ScaledProblem,
    drawing: &Platform,
    statics_n: &[f64; 6],
    at_start: &Prediction,
    amps: &[f64],
    start: &[f64],
) -> Result<Vec<f64>, TableError> {
    let (tables, params) = (problem.tables, problem.params);
    let mut x_start = start.to_vec();
    let x0 = per_slider(params, start);
    if x0.iter().flatten().all(|v| v.is_finite()) {
        let sur = surrogates(drawing, statics_n, at_start, amps, &x0)?;
        let g = global_start(tables, &sur, params, &x0, problem.sigma)?;
        // The surrogate knows the first four kinds; the others keep their start.
        for (p, v) in params.iter().zip(x_start.iter_mut()) {
            if let Some(k) = Kind::ALL[..4].iter().position(|k| *k == p.kind) {
                *v = g[p.slider][k];
            }
        }
    }
    Ok(x_start)
}

/// The spread of a table fit's estimate, from the Jacobian at its optimum.
struct Spread {
    /// s^2: the residuals' sum of squares over the degrees of freedom.
    scale: f64,
    /// Standard uncertainty of each estimate (its unit).
    uncertainty: Vec<f64>,
    correlation: DMatrix<f64>,
}

/// The spread of the estimate of `params` at the optimum `result`: max(1, s^2) (J^T J)^-1 in the
/// scaled coordinates, scaled back by the priors' widths.
fn spread(result: &LmResult, params: &[ParamSpec]) -> Result<Spread, TableError> {
    // Uncertainties: s^2 (J^T J)^-1 in u, scaled back by the priors' widths.
    let n = result.residuals.len();
    let p = params.len();
    let scale = result.residuals.norm_squared() / (n.saturating_sub(p)).max(1) as f64;
    // A fit better than the assumed scatter keeps the assumed scatter: the uncertainty never
    // shrinks below what the cells' own 2 % allow (exact synthetic data would otherwise claim a
    // precision no measured table has).
    let inflation = scale.max(1.0);
    let jtj = result.jacobian.transpose() * &result.jacobian;
    let cov_u = jtj.clone().try_inverse().ok_or_else(|| {
        TableError::Fit(
            "the fit's Jacobian is singular: a parameter does not act on any cell".into(),
        )
    })? * inflation;
    let uncertainty: Vec<f64> = params
        .iter()
        .enumerate()
        .map(|(i, s)| cov_u[(i, i)].max(0.0).sqrt() * s.prior_sigma)
        .collect();
    let mut correlation = DMatrix::zeros(p, p);
    for i in 0..p {
        for j in 0..p {
            correlation[(i, j)] = cov_u[(i, j)] / (cov_u[(i, i)] * cov_u[(j, j)]).sqrt();
        }
    }
    Ok(Spread {
        scale,
        uncertainty,
        correlation,
    })
}

/// Each cell of `tables` with its simulated values at the start and at the optimum (m).
fn cell_fits(tables: &Tables, start_cells: &[f64], end_cells: &[f64]) -> Vec<CellFit> {
    tables
        .cells
        .iter()
        .zip(start_cells.iter().zip(end_cells))
        .map(|(c, (s, e))| CellFit {
            cell: *c,
            start_m: *s,
            fitted_m: *e,
        })
        .collect()
}

/// The scaled point the local fit starts from, and its cost: the global start's proposal
/// `x_start` or the rig's values `start`, whichever the simulation `run` finds better, then the
/// branch search's assembly where that is better still (each as `opts` asks).
fn local_start(
    problem: &ScaledProblem,
    opts: &FitOptions,
    start: &[f64],
    x_start: &[f64],
    statics_n: &[f64; 6],
    run: &mut dyn FnMut(&[f64]) -> Result<Prediction, TableError>,
    progress: &mut dyn FnMut(Progress),
) -> (DVector<f64>, f64) {
    // The global start is a proposal: the simulation decides between it and the rig's values.
    let mut u0 = problem.to_u(x_start);
    let mut start_cost = 0.5 * problem.residuals(&u0, run).norm_squared();
    if opts.global_start {
        let u_rig = problem.to_u(start);
        let rig_cost = 0.5 * problem.residuals(&u_rig, run).norm_squared();
        progress(Progress::Stage(&format!(
            "the global start's cost {start_cost:.3} against the rig's {rig_cost:.3}"
        )));
        if rig_cost < start_cost {
            u0 = u_rig;
            start_cost = rig_cost;
        }
    }
    if opts.branch_search {
        progress(Progress::Stage(&format!(
            "searching the feedforward path's branches: {} candidates per slider",
            BRANCH_GAINS.len() * BRANCH_MISSES_N.len()
        )));
        let (u, c) = branch_search(
            &u0,
            start_cost,
            problem.params,
            statics_n,
            problem.tables,
            &mut |u: &DVector<f64>| problem.residuals(u, run),
        );
        progress(Progress::Stage(&format!(
            "the branch search's cost {c:.3} against {start_cost:.3}"
        )));
        u0 = u;
        start_cost = c;
    }
    (u0, start_cost)
}

/// Fits `params` of the rig of `sim` to `tables`. `drawing` is the platform the rig was built to.
pub fn fit_tables(
    tables: &Tables,
    sim: &Simulation,
    drawing: &Platform,
    params: &[ParamSpec],
    opts: &FitOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<TableFit, TableError> {
    let clock = Instant::now();
    let kf0 = drawing.actuation().force_constant_n_per_a;
    let kg0 = drawing.joints()[0].slider_mass_kg;
    let amps = tables.amplitudes_mm();
    let start: Vec<f64> = params
        .iter()
        .map(|p| value_in(&sim.base_rig, kf0, kg0, p).clamp(p.lower, p.upper))
        .collect();
    let mut evaluations = 0usize;
    let mut run = |x: &[f64]| -> Result<Prediction, TableError> {
        evaluations += 1;
        sim.predict(&sim.overrides(params, x, kf0, kg0))
    };
    let statics = sim_model::dynamics::static_forces(drawing, &drawing.home())
        .map_err(TableError::Drawing)?;
    let statics_n: [f64; 6] = std::array::from_fn(|i| statics[i].abs());
    progress(Progress::Stage("simulating the start"));
    let at_start = run(&start)?;
    let start_cells = cells_at(tables, &at_start);
    let problem = ScaledProblem {
        tables,
        params,
        sigma: opts.data_sigma_rel,
    };
    let mut x_start = start.clone();
    if opts.global_start {
        progress(Progress::Stage(
            "global start on the quasi-static surrogate",
        ));
        x_start = global_start_proposal(&problem, drawing, &statics_n, &at_start, &amps, &start)?;
    }
    let (lower, upper) = problem.bounds();
    let (u0, start_cost) = local_start(
        &problem, opts, &start, &x_start, &statics_n, &mut run, progress,
    );
    progress(Progress::Stage(&format!(
        "Levenberg-Marquardt on the simulation from cost {start_cost:.3}"
    )));
    let result = solve(
        |u: &DVector<f64>| -> Result<DVector<f64>, TableError> {
            Ok(problem.residuals(u, &mut run))
        },
        u0,
        &lower,
        &upper,
        opts.lm,
        |k, cost| progress(Progress::Iteration { k, cost }),
    )?;
    let x = problem.to_x(&result.x);
    let at_end = run(&x)?;
    let end_cells = cells_at(tables, &at_end);
    let Spread {
        scale,
        uncertainty,
        correlation,
    } = spread(&result, params)?;
    Ok(TableFit {
        params: params.to_vec(),
        start,
        estimate: x,
        uncertainty,
        correlation,
        cells: cell_fits(tables, &start_cells, &end_cells),
        scale,
        costs: result.costs,
        iterations: result.iterations,
        evaluations,
        elapsed_s: clock.elapsed().as_secs_f64(),
        rig: sim.rig.clone(),
        static_load_n: statics_n.to_vec(),
    })
}

/// The cells of `tables` as the rig with `params` at `x` gives them (a hold-out's prediction).
pub fn predict_cells(
    tables: &Tables,
    sim: &Simulation,
    drawing: &Platform,
    params: &[ParamSpec],
    x: &[f64],
) -> Result<Vec<CellFit>, TableError> {
    let kf0 = drawing.actuation().force_constant_n_per_a;
    let kg0 = drawing.joints()[0].slider_mass_kg;
    let p = sim.predict(&sim.overrides(params, x, kf0, kg0))?;
    Ok(tables
        .cells
        .iter()
        .map(|c| {
            let v = predicted(&p, c).unwrap_or(f64::NAN);
            CellFit {
                cell: *c,
                start_m: v,
                fitted_m: v,
            }
        })
        .collect())
}
