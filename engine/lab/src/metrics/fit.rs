//! Least-squares fits of sines and harmonic series to sampled signals.

use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

use super::{MetricsError, signal_error};

/// y(t) ~ A cos(w t) - B sin(w t) + C, the form of ISO 16063-11 method 3; equivalently
/// y = amplitude cos(w t + phase) + offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineFit {
    /// The frequency fitted at, given (Hz).
    pub freq_hz: f64,
    /// A, the cosine coefficient (unit of y), with t measured from the first sample.
    pub a: f64,
    /// B, the coefficient of -sin(w t) (unit of y).
    pub b: f64,
    /// C, the constant term (unit of y).
    pub offset: f64,
    /// sqrt(A^2 + B^2).
    pub amplitude: f64,
    /// atan2(B, A) (rad).
    pub phase_rad: f64,
    /// RMS of what the fit leaves (same unit as y).
    pub residual_rms: f64,
    /// Standard uncertainty of the amplitude from the residual (type A): the covariance
    /// s^2 (X^T X)^-1 of the least-squares estimate, s^2 = RSS / (N - 3), propagated to sqrt(A^2 + B^2).
    pub amplitude_std: f64,
    /// Standard uncertainty of the phase (rad), likewise.
    pub phase_std_rad: f64,
}

/// y(t) ~ C + sum_k (A_k cos(k w t) - B_k sin(k w t)), k = 1..n.
#[derive(Clone, Debug, PartialEq)]
pub struct HarmonicFit {
    /// The fundamental's frequency, given (Hz).
    pub freq_hz: f64,
    /// C, the constant term (unit of y).
    pub offset: f64,
    /// Amplitude of harmonic k at index k - 1.
    pub amplitudes: Vec<f64>,
    /// Phase of harmonic k at index k - 1 (rad).
    pub phases_rad: Vec<f64>,
    /// RMS of what the fit leaves (same unit as y).
    pub residual_rms: f64,
}

/// The samples `t[i0..i1]` that cover the largest whole number of periods of `freq_hz` starting at
/// `t[i0 = 0]`; ISO 16063-11 fits over whole periods so that the offset and the sine decouple.
pub fn whole_periods(t_s: &[f64], freq_hz: f64) -> std::ops::Range<usize> {
    if t_s.len() < 2 || freq_hz <= 0.0 {
        return 0..t_s.len();
    }
    let dt = t_s[1] - t_s[0];
    let span = t_s[t_s.len() - 1] - t_s[0] + dt;
    // 1e-6 of a period absorbs the rounding of sample times (k dt accumulated), never a sample.
    let periods = (span * freq_hz + 1e-6).floor();
    let n = ((periods / freq_hz) / dt).round() as usize;
    0..n.clamp(0, t_s.len())
}

fn check(
    metric: &'static str,
    t_s: &[f64],
    y: &[f64],
    unknowns: usize,
) -> Result<(), MetricsError> {
    if t_s.len() != y.len() {
        return Err(signal_error(
            metric,
            format!("{} times but {} values", t_s.len(), y.len()),
        ));
    }
    if t_s.len() < 2 * unknowns {
        return Err(signal_error(
            metric,
            format!("{} samples are too few for {unknowns} unknowns", t_s.len()),
        ));
    }
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(signal_error(
            metric,
            format!("sample {i} is not finite ({})", y[i]),
        ));
    }
    Ok(())
}

/// Linear least squares of y on the columns [1, cos(k w t), -sin(k w t)] for k = 1..n, by the normal
/// equations: the columns are near-orthogonal over a record of a few periods or more (condition
/// number near 2), so squaring it costs nothing measurable.
/// The coefficients, the residual RMS and the coefficients' variances s^2 diag((X^T X)^-1).
///
/// s^2 is taken from the residual averaged in blocks of a sixteenth of a period (L samples):
/// s^2 = L sum(block means^2) / (blocks - unknowns). For white noise that is the plain
/// RSS / (N - unknowns); for residual power far above the fitted frequency (a servo's dither at
/// kHz, which does not bias a fit at a few Hz) it is what is left near the frequency, so the
/// uncertainty is not inflated a hundredfold by power the fit cannot see.
fn fit_series(
    t_s: &[f64],
    y: &[f64],
    freq_hz: f64,
    n: usize,
) -> Result<(DVector<f64>, f64, DVector<f64>), MetricsError> {
    let w = 2.0 * PI * freq_hz;
    let t0 = t_s[0];
    let m = DMatrix::from_fn(t_s.len(), 1 + 2 * n, |i, j| {
        if j == 0 {
            return 1.0;
        }
        let k = j.div_ceil(2) as f64;
        let arg = k * w * (t_s[i] - t0);
        if j % 2 == 1 { arg.cos() } else { -arg.sin() }
    });
    let rhs = DVector::from_column_slice(y);
    let normal = m.transpose() * &m;
    let chol = normal.cholesky().ok_or_else(|| {
        signal_error(
            "sine fit",
            "the fit is singular: the record is too short for the frequency",
        )
    })?;
    let x = chol.solve(&(m.transpose() * &rhs));
    let residual = &rhs - &m * &x;
    let rss = residual.norm_squared();
    let dt = if t_s.len() > 1 { t_s[1] - t_s[0] } else { 1.0 };
    let block =
        ((1.0 / (16.0 * freq_hz * dt)).floor() as usize).clamp(1, (y.len() / (4 + 4 * n)).max(1));
    let means: Vec<f64> = residual
        .as_slice()
        .chunks_exact(block)
        .map(|c| c.iter().sum::<f64>() / block as f64)
        .collect();
    let dof = means.len().saturating_sub(1 + 2 * n).max(1) as f64;
    let s2 = block as f64 * means.iter().map(|b| b * b).sum::<f64>() / dof;
    let variances = chol.inverse().diagonal() * s2;
    Ok((x, (rss / y.len() as f64).sqrt(), variances))
}

/// Fits y = A cos(w t) - B sin(w t) + C at `freq_hz` (t measured from `t_s[0]`).
pub fn sine_fit(t_s: &[f64], y: &[f64], freq_hz: f64) -> Result<SineFit, MetricsError> {
    check("sine fit", t_s, y, 3)?;
    let (x, residual_rms, var) = fit_series(t_s, y, freq_hz, 1)?;
    let (a, b) = (x[1], x[2]);
    let amplitude = a.hypot(b);
    let (va, vb) = (var[1], var[2]);
    let (amplitude_std, phase_std_rad) = if amplitude > 0.0 {
        (
            ((a * a * va + b * b * vb) / (amplitude * amplitude)).sqrt(),
            (b * b * va + a * a * vb).sqrt() / (amplitude * amplitude),
        )
    } else {
        (va.max(vb).sqrt(), f64::INFINITY)
    };
    Ok(SineFit {
        freq_hz,
        a,
        b,
        offset: x[0],
        amplitude,
        phase_rad: b.atan2(a),
        residual_rms,
        amplitude_std,
        phase_std_rad,
    })
}

/// Fits the fundamental at `freq_hz` and its harmonics 2..=n together.
pub fn harmonic_fit(
    t_s: &[f64],
    y: &[f64],
    freq_hz: f64,
    n: usize,
) -> Result<HarmonicFit, MetricsError> {
    check("harmonic fit", t_s, y, 1 + 2 * n)?;
    let (x, residual_rms, _) = fit_series(t_s, y, freq_hz, n)?;
    let amplitudes = (0..n).map(|k| x[1 + 2 * k].hypot(x[2 + 2 * k])).collect();
    let phases_rad = (0..n).map(|k| x[2 + 2 * k].atan2(x[1 + 2 * k])).collect();
    Ok(HarmonicFit {
        freq_hz,
        offset: x[0],
        amplitudes,
        phases_rad,
        residual_rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn times(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 * dt).collect()
    }

    /// A sine of known amplitude, phase and offset comes back to rounding (1e-12 relative), with
    /// or without whole periods; a harmonic series likewise.
    #[test]
    fn fits_recover_known_sines() {
        let t = times(6000, 0.4e-3);
        let (f, amp, phase, c) = (1.25, 0.0123, 0.7, -0.004);
        let y: Vec<f64> = t
            .iter()
            .map(|t| amp * (2.0 * PI * f * t + phase).cos() + c)
            .collect();
        let s = sine_fit(&t, &y, f).expect("fit");
        assert!((s.amplitude - amp).abs() < 1e-12 * amp, "{}", s.amplitude);
        assert!((s.phase_rad - phase).abs() < 1e-10);
        assert!((s.offset - c).abs() < 1e-13);
        assert!(s.residual_rms < 1e-14);
        let h: Vec<f64> = t
            .iter()
            .map(|t| {
                let w = 2.0 * PI * f * t;
                1.0 * w.cos() + 0.02 * (2.0 * w + 0.3).cos() + 0.005 * (5.0 * w - 1.0).cos()
            })
            .collect();
        assert_eq!(
            whole_periods(&t, f).end,
            6000,
            "2.4 s: 3 whole periods of 0.8 s"
        );
        let r = whole_periods(&t[..5900], f);
        assert_eq!(
            r.end, 4000,
            "2.36 s: 2 whole periods, 4000 samples of 0.4 ms"
        );
        let fit = harmonic_fit(&t[r.clone()], &h[r], f, 5).expect("fit");
        for (k, want) in [1.0, 0.02, 0.0, 0.0, 0.005].iter().enumerate() {
            assert!(
                (fit.amplitudes[k] - want).abs() < 1e-12,
                "harmonic {}: {}",
                k + 1,
                fit.amplitudes[k]
            );
        }
        assert!((fit.phases_rad[1] - 0.3).abs() < 1e-9 && (fit.phases_rad[4] + 1.0).abs() < 1e-9);
    }

    /// White noise of 1e-3 on a unit sine, N = 5000 over whole periods: the amplitude's standard
    /// uncertainty is 1e-3 sqrt(2 / N) = 2.0e-5, and over 200 seeds the errors scatter by that much
    /// (the estimate within 10 %: the scatter of 200 samples is known to +-5 %).
    #[test]
    fn the_fit_uncertainty_is_the_scatter_it_predicts() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let t = times(5000, 0.4e-3);
        let noise = Normal::new(0.0, 1e-3).expect("normal");
        let (mut sq, mut predicted) = (0.0, 0.0);
        for seed in 0..200 {
            let mut rng = rand::rngs::SmallRng::seed_from_u64(seed);
            let y: Vec<f64> = t
                .iter()
                .map(|t| (2.0 * PI * t + 0.3).cos() + noise.sample(&mut rng))
                .collect();
            let f = sine_fit(&t, &y, 1.0).expect("fit");
            sq += (f.amplitude - 1.0).powi(2);
            predicted += f.amplitude_std;
        }
        let (scatter, predicted) = ((sq / 200.0).sqrt(), predicted / 200.0);
        assert!((predicted - 2.0e-5).abs() < 0.02 * 2.0e-5, "{predicted}");
        assert!(
            (scatter / predicted - 1.0).abs() < 0.1,
            "{scatter} vs {predicted}"
        );
    }

    #[test]
    fn bad_signals_are_refused() {
        let t = times(100, 1e-3);
        assert!(sine_fit(&t, &t[..50], 1.0).is_err());
        let mut y = vec![0.0; 100];
        y[7] = f64::NAN;
        let e = sine_fit(&t, &y, 1.0).expect_err("NaN");
        assert!(e.to_string().contains("sample 7"), "{e}");
        assert!(sine_fit(&t[..4], &y[..4], 1.0).is_err());
    }
}
