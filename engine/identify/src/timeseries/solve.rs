//! Base parameters, weighted least squares and honest standard uncertainties.
//!
//! Base set. Each column of the weighted regressor is scaled by its parameter's reference magnitude
//! (max(|known value|, a typical value of its kind)): the scaled column is the force a typical value
//! of the parameter explains. Going through the parameters in the list's order of preference, a
//! parameter joins the base set when the part of its scaled column outside the span of the ones
//! already chosen is above `rank_tolerance` of the largest scaled column (a Gram-Schmidt pass over
//! the R of a QR factorisation, so nothing is squared). The others are expressed through the base
//! set, Y_j = sum_s K_sj Y_s, so the identifiable quantities are the combinations
//! beta_s = theta_s + sum_j K_sj theta_j; a parameter whose own scaled column is below the tolerance
//! is not excited at all. The dependent parameters are held at their known values (their forces are
//! taken off the measured ones), so each base parameter's estimate is its own value given them.
//!
//! Weights and uncertainties. Ordinary least squares first; then each slider's rows are weighted by
//! the inverse of its residual variance, twice. The covariance is the Newey-West sandwich
//! A^-1 B A^-1 with Bartlett weights over L lags of the per-instant scores: the filtered residuals
//! are correlated from one decimated instant to the next (and model errors longer), which the plain
//! sigma^2 (X^T W X)^-1 would ignore (by a factor of about 3 in variance at the default filter).
//! L is twice the lag at which the residuals' autocorrelation has fallen below 0.05 and stays
//! there, and at least four periods of the filter's cutoff (20 lags at the defaults: Bartlett's
//! weights then keep 97 % of the filtered noise's long-run variance), at most a quarter of the
//! record. Residuals are smaller than the errors by the fit's own leverage, p of the record's
//! effective count N_eff = N u_plain^2 / u_hac^2 of independent rows: the covariance is scaled by
//! N_eff / (N_eff - p), the usual degrees-of-freedom correction counted in independent rows.

use nalgebra::{DMatrix, DVector};

use super::params::Parameter;
use super::pipeline::Problem;

/// Correlation below which the residuals count as uncorrelated when the lags are chosen.
const CORRELATION_FLOOR: f64 = 0.05;

/// What the solve found.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// Parameter indices of the base set, in the list's order.
    pub base: Vec<usize>,
    /// For each base parameter, the dependent ones in its combination with their coefficients.
    pub combination: Vec<Vec<(usize, f64)>>,
    /// Parameters with no force of their own in this record.
    pub not_excited: Vec<usize>,
    /// Parameters expressed through the base set (held at their known values).
    pub dependent: Vec<usize>,
    /// Every parameter: the estimate (base) or the known value (dependent).
    pub theta: Vec<f64>,
    /// Standard uncertainty of each base parameter (NaN for a dependent one).
    pub u: Vec<f64>,
    /// The same without the correction for correlated residuals.
    pub u_uncorrelated: Vec<f64>,
    /// The base combinations' values beta_s.
    pub base_value: Vec<f64>,
    /// Covariance of the base estimates, in `base` order.
    pub covariance: DMatrix<f64>,
    /// Condition number of the weighted base regressor with unit-norm columns.
    pub condition_number: f64,
    /// Singular values of the weighted regressor of every excited parameter with unit-norm columns,
    /// relative to the largest.
    pub spectrum: Vec<f64>,
    /// Condition number of the weighted regressor of every parameter but the structural ones, with
    /// unit-norm columns: what this record would give if it had to identify them all (infinite
    /// when one has no force at all).
    pub condition_number_all: f64,
    /// RMS of each slider's residuals over its rows after the last pass, unweighted (N).
    pub residual_rms_n: [f64; 6],
    /// RMS of each slider's forces over its rows, the `y` of the problem (N).
    pub force_rms_n: [f64; 6],
    /// Lags L of the Newey-West covariance, in decimated instants.
    pub hac_lags: usize,
}

/// The greedy base set on the scaled columns: (base, dependent, not excited, K).
fn select(xe: &DMatrix<f64>, tol: f64) -> (Vec<usize>, Vec<usize>, Vec<usize>, DMatrix<f64>) {
    let p = xe.ncols();
    let r = xe.clone().qr().r();
    let norms: Vec<f64> = (0..p).map(|j| r.column(j).norm()).collect();
    let largest = norms.iter().copied().fold(0.0, f64::max);
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let (mut base, mut dep, mut none) = (Vec::new(), Vec::new(), Vec::new());
    for (j, &norm) in norms.iter().enumerate() {
        // Not above the tolerance (NaN included): no force of its own.
        if norm.partial_cmp(&(tol * largest)) != Some(std::cmp::Ordering::Greater) {
            none.push(j);
            continue;
        }
        let mut w = r.column(j).into_owned();
        for _ in 0..2 {
            for b in &basis {
                let c = b.dot(&w);
                w -= b * c;
            }
        }
        if w.norm() > tol * largest {
            basis.push(&w / w.norm());
            base.push(j);
        } else {
            dep.push(j);
        }
    }
    // K (scaled): R_base k = R_j in the least-squares sense.
    let rb = DMatrix::from_fn(r.nrows(), base.len(), |i, c| r[(i, base[c])]);
    let svd = rb.svd(true, true);
    let mut k = DMatrix::zeros(base.len(), p);
    for &j in &dep {
        let col = svd
            .solve(&r.column(j).into_owned(), 1e-14)
            .unwrap_or_else(|_| DVector::zeros(base.len()));
        k.set_column(j, &col);
    }
    (base, dep, none, k)
}

fn rows_of(x: &DMatrix<f64>, cols: &[usize], scale: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(x.nrows(), cols.len(), |r, c| x[(r, cols[c])] * scale[c])
}

/// Autocorrelation-based Newey-West lag count (see the module's note).
fn lags(e: &[f64], pb: &Problem) -> usize {
    let mut series = vec![vec![f64::NAN; pb.instants]; 6];
    for (r, &v) in e.iter().enumerate() {
        series[pb.slider[r]][pb.instant[r]] = v;
    }
    let at = |l: usize| {
        let (mut num, mut den) = (0.0, 0.0);
        for s in &series {
            for t in l..s.len() {
                if s[t].is_finite() && s[t - l].is_finite() {
                    num += s[t] * s[t - l];
                    den += s[t] * s[t];
                }
            }
        }
        if den > 0.0 { num / den } else { 0.0 }
    };
    let max = (pb.instants / 4).max(4);
    let mut first = max;
    for l in 1..max {
        if (l..(l + 3).min(max)).all(|m| at(m).abs() < CORRELATION_FLOOR) {
            first = l;
            break;
        }
    }
    (2 * first).max(pb.filter_lags).clamp(4, max)
}

/// One weighted fit: the base set chosen under these weights and its estimate.
struct Pass {
    base: Vec<usize>,
    dependent: Vec<usize>,
    not_excited: Vec<usize>,
    k: DMatrix<f64>,
    theta: Vec<f64>,
    /// Residuals of every row (N).
    residual: Vec<f64>,
    /// The weighted base regressor with unit-norm columns, and its SVD.
    xs: DMatrix<f64>,
    svd: nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
    /// 1 / column norm of each weighted base column.
    unit: Vec<f64>,
    /// sqrt(weight) of each row.
    sw: Vec<f64>,
}

fn pass(pb: &Problem, known: &[f64], reference: &[f64], weight: &[f64; 6], tol: f64) -> Pass {
    let p = known.len();
    let sw: Vec<f64> = pb.slider.iter().map(|&i| weight[i].sqrt()).collect();
    let xw = DMatrix::from_fn(pb.x.nrows(), p, |r, c| pb.x[(r, c)] * sw[r]);
    let xe = DMatrix::from_fn(xw.nrows(), p, |r, c| xw[(r, c)] * reference[c]);
    let (base, dependent, not_excited, k) = select(&xe, tol);
    // The forces left for the base set once the other parameters' known share is taken off.
    let mut y = pb.y.clone();
    for &j in dependent.iter().chain(&not_excited) {
        y -= pb.x.column(j) * known[j];
    }
    let yw = DVector::from_fn(y.len(), |r, _| y[r] * sw[r]);
    let unit: Vec<f64> = base.iter().map(|&j| 1.0 / xw.column(j).norm()).collect();
    let xs = rows_of(&xw, &base, &unit);
    let svd = xs.clone().svd(true, true);
    let z = svd
        .solve(&yw, 0.0)
        .unwrap_or_else(|_| DVector::zeros(base.len()));
    let mut theta = known.to_vec();
    for (c, &j) in base.iter().enumerate() {
        theta[j] = z[c] * unit[c];
    }
    let fit = rows_of(&pb.x, &base, &vec![1.0; base.len()])
        * DVector::from_fn(base.len(), |c, _| theta[base[c]]);
    let residual = (0..y.len()).map(|r| y[r] - fit[r]).collect();
    Pass {
        base,
        dependent,
        not_excited,
        k,
        theta,
        residual,
        xs,
        svd,
        unit,
        sw,
    }
}

/// Root mean square per slider of `v` over the rows.
fn rms_per_slider(pb: &Problem, v: impl Fn(usize) -> f64) -> [f64; 6] {
    let (mut ss, mut count) = ([0.0; 6], [0usize; 6]);
    for (r, &i) in pb.slider.iter().enumerate() {
        ss[i] += v(r) * v(r);
        count[i] += 1;
    }
    std::array::from_fn(|i| (ss[i] / count[i].max(1) as f64).sqrt())
}

/// The Newey-West covariance of the unit-scaled estimate, its lag count, and the plain
/// sigma^2 (X^T W X)^-1 beside it.
fn covariance(pb: &Problem, f: &Pass) -> (DMatrix<f64>, DMatrix<f64>, usize) {
    let nb = f.base.len();
    let ew: Vec<f64> = f.residual.iter().zip(&f.sw).map(|(a, b)| a * b).collect();
    let l = lags(&ew, pb);
    let mut scores = DMatrix::zeros(pb.instants, nb);
    for r in 0..f.xs.nrows() {
        for c in 0..nb {
            scores[(pb.instant[r], c)] += f.xs[(r, c)] * ew[r];
        }
    }
    let mut meat = scores.transpose() * &scores;
    for lag in 1..=l.min(pb.instants.saturating_sub(1)) {
        let w = 1.0 - lag as f64 / (l as f64 + 1.0);
        let cross =
            scores.rows(lag, pb.instants - lag).transpose() * scores.rows(0, pb.instants - lag);
        meat += (&cross + cross.transpose()) * w;
    }
    let v = f
        .svd
        .v_t
        .as_ref()
        .map(|vt| vt.transpose())
        .unwrap_or_else(|| DMatrix::identity(nb, nb));
    let inv_s2 = DMatrix::from_diagonal(&f.svd.singular_values.map(|s| 1.0 / (s * s)));
    let bread = &v * inv_s2 * v.transpose();
    let dof = f.xs.nrows().saturating_sub(nb).max(1) as f64;
    let s2 = ew.iter().map(|x| x * x).sum::<f64>() / dof;
    (&bread * meat * &bread, bread * s2, l)
}

/// Condition number of the regressor of the non-structural parameters, unit-norm columns.
fn condition_all(pb: &Problem, params: &[Parameter], sw: &[f64]) -> f64 {
    let cols: Vec<usize> = (0..params.len())
        .filter(|&j| params[j].structural.is_none())
        .collect();
    let xw = DMatrix::from_fn(pb.x.nrows(), cols.len(), |r, c| pb.x[(r, cols[c])] * sw[r]);
    let mut unit = Vec::with_capacity(cols.len());
    for c in 0..cols.len() {
        let n = xw.column(c).norm();
        if n.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return f64::INFINITY;
        }
        unit.push(1.0 / n);
    }
    let all: Vec<usize> = (0..cols.len()).collect();
    let sv = rows_of(&xw, &all, &unit).singular_values();
    sv.max() / sv.min()
}

/// Singular values of the weighted regressor of the excited parameters with unit-norm columns,
/// relative to the largest, largest first.
fn spectrum(pb: &Problem, f: &Pass) -> Vec<f64> {
    let excited: Vec<usize> = (0..f.theta.len())
        .filter(|j| !f.not_excited.contains(j))
        .collect();
    let xw = DMatrix::from_fn(pb.x.nrows(), excited.len(), |r, c| {
        pb.x[(r, excited[c])] * f.sw[r]
    });
    let unit: Vec<f64> = (0..excited.len())
        .map(|c| 1.0 / xw.column(c).norm())
        .collect();
    let all: Vec<usize> = (0..excited.len()).collect();
    let sv = rows_of(&xw, &all, &unit).singular_values();
    let top = sv.max();
    let mut s: Vec<f64> = sv.iter().map(|x| x / top).collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// The weighted least-squares solve of `pb` for `params`, given their `known` values (held for
/// the dependent ones): OLS, then `reweightings` passes weighted per slider.
pub fn solve(
    pb: &Problem,
    params: &[Parameter],
    known: &[f64],
    tol: f64,
    reweightings: usize,
) -> Solution {
    let reference: Vec<f64> = params
        .iter()
        .zip(known)
        .map(|(q, k)| q.reference.max(k.abs()))
        .collect();
    let mut weight = [1.0; 6];
    let mut f = pass(pb, known, &reference, &weight, tol);
    for _ in 0..reweightings {
        let rms = rms_per_slider(pb, |r| f.residual[r]);
        for i in 0..6 {
            if rms[i] > 0.0 {
                weight[i] = 1.0 / (rms[i] * rms[i]);
            }
        }
        f = pass(pb, known, &reference, &weight, tol);
    }
    let (cov_z, cov_plain, hac_lags) = covariance(pb, &f);
    let nb = f.base.len();
    let mut u = vec![f64::NAN; known.len()];
    let mut u_uncorrelated = vec![f64::NAN; known.len()];
    // Effective independent rows: the plain variance's share of the corrected one, row-weighted.
    let ratio: f64 = (0..nb)
        .map(|a| cov_plain[(a, a)] / cov_z[(a, a)])
        .sum::<f64>()
        / nb.max(1) as f64;
    let n_eff = pb.y.len() as f64 * ratio.min(1.0);
    let dof = if n_eff > 2.0 * nb as f64 {
        n_eff / (n_eff - nb as f64)
    } else {
        2.0
    };
    let covariance = DMatrix::from_fn(nb, nb, |a, b| cov_z[(a, b)] * f.unit[a] * f.unit[b] * dof);
    for a in 0..nb {
        u[f.base[a]] = covariance[(a, a)].sqrt();
        u_uncorrelated[f.base[a]] = cov_plain[(a, a)].sqrt() * f.unit[a];
    }
    // In the scaled columns E = Y ref, E_j = sum_s k_sj E_s, so Y_j = sum_s k_sj (ref_s / ref_j) Y_s.
    let combination: Vec<Vec<(usize, f64)>> = f
        .base
        .iter()
        .enumerate()
        .map(|(c, &s)| {
            f.dependent
                .iter()
                // A typical value of the dependent parameter that moves the combination by less
                // than 1e-3 of the lead's typical value is left out of the list (and of beta).
                .filter(|&&j| f.k[(c, j)].abs() > 1e-3)
                .map(|&j| (j, f.k[(c, j)] * reference[s] / reference[j]))
                .collect()
        })
        .collect();
    let base_value = f
        .base
        .iter()
        .zip(&combination)
        .map(|(&s, comb)| f.theta[s] + comb.iter().map(|(j, k)| k * f.theta[*j]).sum::<f64>())
        .collect();
    let sv = &f.svd.singular_values;
    Solution {
        condition_number: sv.max() / sv.min(),
        spectrum: spectrum(pb, &f),
        condition_number_all: condition_all(pb, params, &f.sw),
        residual_rms_n: rms_per_slider(pb, |r| f.residual[r]),
        force_rms_n: rms_per_slider(pb, |r| pb.y[r]),
        hac_lags,
        combination,
        base_value,
        covariance,
        u,
        u_uncorrelated,
        base: f.base,
        not_excited: f.not_excited,
        dependent: f.dependent,
        theta: f.theta,
    }
}
