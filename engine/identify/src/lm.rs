//! Levenberg-Marquardt for small bounded least-squares problems with an expensive residual
//! (each evaluation runs simulations), Jacobian by forward differences.
//!
//! Written here rather than taken from the `levenberg-marquardt` crate: its 0.15 release builds on
//! nalgebra 0.34, and this workspace is on 0.35 (rapier's); a second nalgebra for a hundred lines
//! was not worth it.

use nalgebra::{DMatrix, DVector};

/// Settings of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmOptions {
    /// Largest number of iterations (each one Jacobian and one or more trial steps).
    pub max_iterations: usize,
    /// Stop when the cost falls by less than this fraction in `STALLED_STEPS` accepted steps in a
    /// row (one small drop may be a heavily damped step along a curved valley, not the minimum).
    pub cost_tolerance: f64,
    /// Forward-difference step in the scaled coordinates (the parameters over their prior widths).
    pub difference_step: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 25,
            cost_tolerance: 1e-6,
            difference_step: 1e-3,
        }
    }
}

/// A solve's outcome: the parameters, the residuals there, the Jacobian there and what happened.
#[derive(Clone, Debug)]
pub struct LmResult {
    /// The parameters reached, inside the bounds.
    pub x: DVector<f64>,
    /// The residuals `f(x)` there.
    pub residuals: DVector<f64>,
    /// d residuals / d x at `x` by forward differences (rows residuals, columns parameters).
    pub jacobian: DMatrix<f64>,
    /// Iterations run, the last one counted even when no step lowered the cost.
    pub iterations: usize,
    /// Calls of `f`, the finite differences included.
    pub evaluations: usize,
    /// Half the sum of squared residuals at each accepted iterate, the start first.
    pub costs: Vec<f64>,
}

/// The Jacobian of `f` at `x` (residual `r0` there) by forward differences of `h` in each
/// coordinate, stepping inward at an upper bound.
fn jacobian<E>(
    f: &mut impl FnMut(&DVector<f64>) -> Result<DVector<f64>, E>,
    x: &DVector<f64>,
    r0: &DVector<f64>,
    upper: &DVector<f64>,
    h: f64,
    evaluations: &mut usize,
) -> Result<DMatrix<f64>, E> {
    let mut jac = DMatrix::zeros(r0.len(), x.len());
    for j in 0..x.len() {
        let step = if x[j] + h > upper[j] { -h } else { h };
        let mut xj = x.clone();
        xj[j] += step;
        let rj = f(&xj)?;
        *evaluations += 1;
        jac.set_column(j, &((rj - r0) / step));
    }
    Ok(jac)
}

/// Accepted steps in a row that each lower the cost by less than the tolerance before the solver
/// stops.
pub const STALLED_STEPS: usize = 3;

/// Minimises half the sum of squares of `f(x)` over the box [lower, upper], from `x0`.
/// `on_iteration(k, cost)` is told after every accepted step.
pub fn solve<E>(
    mut f: impl FnMut(&DVector<f64>) -> Result<DVector<f64>, E>,
    x0: DVector<f64>,
    lower: &DVector<f64>,
    upper: &DVector<f64>,
    opts: LmOptions,
    mut on_iteration: impl FnMut(usize, f64),
) -> Result<LmResult, E> {
    let clamp = |x: DVector<f64>| x.zip_zip_map(lower, upper, |v, lo, hi| v.clamp(lo, hi));
    let mut x = clamp(x0);
    let mut r = f(&x)?;
    let mut evaluations = 1;
    let mut cost = 0.5 * r.norm_squared();
    let mut costs = vec![cost];
    let mut lambda = 1e-3;
    let mut stalled = 0;
    let mut jac = jacobian(
        &mut f,
        &x,
        &r,
        upper,
        opts.difference_step,
        &mut evaluations,
    )?;
    let mut iterations = 0;
    while iterations < opts.max_iterations {
        iterations += 1;
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * &r;
        let mut accepted = false;
        // Raise the damping until a step lowers the cost (or give up at a damping that makes
        // the step negligible).
        while lambda < 1e10 {
            let mut a = jtj.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += lambda * (1.0 + jtj[(i, i)]);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial = clamp(&x + step);
            let rt = f(&trial)?;
            evaluations += 1;
            let ct = 0.5 * rt.norm_squared();
            if ct < cost {
                let drop = (cost - ct) / cost.max(f64::MIN_POSITIVE);
                x = trial;
                r = rt;
                cost = ct;
                costs.push(cost);
                lambda = (lambda / 10.0).max(1e-12);
                accepted = true;
                on_iteration(iterations, cost);
                stalled = if drop < opts.cost_tolerance {
                    stalled + 1
                } else {
                    0
                };
                if stalled >= STALLED_STEPS {
                    jac = jacobian(
                        &mut f,
                        &x,
                        &r,
                        upper,
                        opts.difference_step,
                        &mut evaluations,
                    )?;
                    return Ok(LmResult {
                        x,
                        residuals: r,
                        jacobian: jac,
                        iterations,
                        evaluations,
                        costs,
                    });
                }
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            break;
        }
        jac = jacobian(
            &mut f,
            &x,
            &r,
            upper,
            opts.difference_step,
            &mut evaluations,
        )?;
    }
    Ok(LmResult {
        x,
        residuals: r,
        jacobian: jac,
        iterations,
        evaluations,
        costs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock's valley as residuals (10 (y - x^2), 1 - x): the minimum at (1, 1), from the
    /// classical start (-1.2, 1); and a bound that holds the solution at x <= 0.5.
    #[test]
    fn finds_the_rosenbrock_minimum_and_respects_a_bound() {
        let f = |v: &DVector<f64>| -> Result<DVector<f64>, ()> {
            Ok(DVector::from_vec(vec![
                10.0 * (v[1] - v[0] * v[0]),
                1.0 - v[0],
            ]))
        };
        let lo = DVector::from_vec(vec![-5.0, -5.0]);
        let hi = DVector::from_vec(vec![5.0, 5.0]);
        let opts = LmOptions {
            difference_step: 1e-7,
            cost_tolerance: 1e-14,
            max_iterations: 200,
        };
        let r = solve(
            f,
            DVector::from_vec(vec![-1.2, 1.0]),
            &lo,
            &hi,
            opts,
            |_, _| {},
        )
        .expect("solves");
        assert!(
            (r.x[0] - 1.0).abs() < 1e-5 && (r.x[1] - 1.0).abs() < 1e-5,
            "{}",
            r.x
        );
        let hi = DVector::from_vec(vec![0.5, 5.0]);
        let r = solve(
            f,
            DVector::from_vec(vec![-1.2, 1.0]),
            &lo,
            &hi,
            opts,
            |_, _| {},
        )
        .expect("solves");
        assert!(r.x[0] <= 0.5 && (r.x[0] - 0.5).abs() < 1e-3, "{}", r.x);
    }
}
