//! Least-squares fits of sines and harmonic series to sampled signals.

use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

use super::{MetricsError, signal_error};

/// y(t) ~ A cos(w t) - B sin(w t) + C, the form of ISO 16063-11 method 3; equivalently
/// y = amplitude cos(w t + phase) + offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineFit {
    pub freq_hz: f64,
    pub a: f64,
    pub b: f64,
    pub offset: f64,
    /// sqrt(A^2 + B^2).
    pub amplitude: f64,
    /// atan2(B, A) (rad).
    pub phase_rad: f64,
    /// RMS of what the fit leaves (same unit as y).
    pub residual_rms: f64,
}

/// y(t) ~ C + sum_k (A_k cos(k w t) - B_k sin(k w t)), k = 1..n.
#[derive(Clone, Debug, PartialEq)]
pub struct HarmonicFit {
    pub freq_hz: f64,
    pub offset: f64,
    /// Amplitude of harmonic k at index k - 1.
    pub amplitudes: Vec<f64>,
    /// Phase of harmonic k at index k - 1 (rad).
    pub phases_rad: Vec<f64>,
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
fn fit_series(
    t_s: &[f64],
    y: &[f64],
    freq_hz: f64,
    n: usize,
) -> Result<(DVector<f64>, f64), MetricsError> {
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
    let x = normal
        .cholesky()
        .map(|c| c.solve(&(m.transpose() * &rhs)))
        .ok_or_else(|| {
            signal_error(
                "sine fit",
                "the fit is singular: the record is too short for the frequency",
            )
        })?;
    let residual = &rhs - &m * &x;
    Ok((x, (residual.norm_squared() / y.len() as f64).sqrt()))
}

/// Fits y = A cos(w t) - B sin(w t) + C at `freq_hz` (t measured from `t_s[0]`).
pub fn sine_fit(t_s: &[f64], y: &[f64], freq_hz: f64) -> Result<SineFit, MetricsError> {
    check("sine fit", t_s, y, 3)?;
    let (x, residual_rms) = fit_series(t_s, y, freq_hz, 1)?;
    let (a, b) = (x[1], x[2]);
    Ok(SineFit {
        freq_hz,
        a,
        b,
        offset: x[0],
        amplitude: a.hypot(b),
        phase_rad: b.atan2(a),
        residual_rms,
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
    let (x, residual_rms) = fit_series(t_s, y, freq_hz, n)?;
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
