//! The calibration figures: sensitivity by ISO 16063-11 method 3, the 3x3 sensitivity matrix, the
//! transverse vibration ratio (eq. 29), harmonic distortion (eq. 30), expanded uncertainty.

use nalgebra::{Complex, Matrix3};
use std::f64::consts::PI;

use super::fit::{harmonic_fit, sine_fit};
use super::{MetricsError, signal_error};

/// An accelerometer's sensitivity at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensitivity {
    /// The excitation frequency the fits were made at (Hz).
    pub freq_hz: f64,
    /// |S| = u^ / a^ (V/(m/s^2)).
    pub magnitude_v_per_m_s2: f64,
    /// phi_u - phi_a, wrapped to (-pi, pi] (rad).
    pub phase_rad: f64,
    /// a^ = w^2 s^ (m/s^2).
    pub acceleration_amplitude_m_s2: f64,
    /// u^ (V).
    pub voltage_amplitude_v: f64,
    /// Standard uncertainty of |S| from both fits' residuals (type A).
    pub magnitude_std_v_per_m_s2: f64,
    /// Standard uncertainty of the phase (rad).
    pub phase_std_rad: f64,
}

fn wrap(phase_rad: f64) -> f64 {
    let p = (phase_rad + PI).rem_euclid(2.0 * PI) - PI;
    if p <= -PI { p + 2.0 * PI } else { p }
}

/// ISO 16063-11 method 3 (sine approximation): fit the interferometer displacement
/// s(t) = A cos(w t) - B sin(w t) + C and the accelerometer output u(t) the same way, over the same
/// samples (whole periods); a^ = w^2 s^ with phase phi_s + pi; S = u^ / a^, phase phi_u - phi_a.
pub fn iso16063_method3(
    t_s: &[f64],
    displacement_m: &[f64],
    voltage_v: &[f64],
    freq_hz: f64,
) -> Result<Sensitivity, MetricsError> {
    let s = sine_fit(t_s, displacement_m, freq_hz)?;
    let u = sine_fit(t_s, voltage_v, freq_hz)?;
    let w = 2.0 * PI * freq_hz;
    let a_hat = w * w * s.amplitude;
    if a_hat <= 0.0 {
        return Err(signal_error(
            "ISO 16063-11 method 3",
            "the displacement has no component at the excitation frequency",
        ));
    }
    let magnitude = u.amplitude / a_hat;
    let rel = (u.amplitude_std / u.amplitude).hypot(s.amplitude_std / s.amplitude);
    Ok(Sensitivity {
        freq_hz,
        magnitude_std_v_per_m_s2: magnitude * rel,
        phase_std_rad: u.phase_std_rad.hypot(s.phase_std_rad),
        magnitude_v_per_m_s2: magnitude,
        phase_rad: wrap(u.phase_rad - (s.phase_rad + PI)),
        acceleration_amplitude_m_s2: a_hat,
        voltage_amplitude_v: u.amplitude,
    })
}

/// The phasor A + jB of a fitted sine (y = Re{(A + jB) e^(j w t)}).
pub fn phasor(t_s: &[f64], y: &[f64], freq_hz: f64) -> Result<Complex<f64>, MetricsError> {
    let f = sine_fit(t_s, y, freq_hz)?;
    Ok(Complex::new(f.a, f.b))
}

/// The 3x3 sensitivity matrix S (V/(m/s^2), complex: magnitude and phase) from three excitations in
/// one mounting: column j of `acceleration` is the sensor's acceleration phasor (x, y, z) during
/// excitation j, column j of `voltage` the three channels' output phasors. u = S a for each
/// excitation, so S = U A^-1; the diagonal is each axis's sensitivity, the rest the cross-axis terms.
pub fn sensitivity_matrix(
    acceleration: &Matrix3<Complex<f64>>,
    voltage: &Matrix3<Complex<f64>>,
) -> Result<Matrix3<Complex<f64>>, MetricsError> {
    let inv = acceleration.try_inverse().ok_or_else(|| {
        signal_error(
            "sensitivity matrix",
            "the three excitations are not independent (the acceleration matrix is singular)",
        )
    })?;
    Ok(voltage * inv)
}

/// Transverse vibration ratio, eq. (29): sqrt(a_t1^2 + a_t2^2) / a_main (a fraction; x 100 for %).
pub fn transverse_ratio(main_amplitude: f64, transverse_1: f64, transverse_2: f64) -> f64 {
    transverse_1.hypot(transverse_2) / main_amplitude
}

/// Harmonic distortion of the acceleration, eq. (30), from the interferometer displacement: the
/// displacement is fitted with harmonics 1-5 together, each harmonic's acceleration amplitude is
/// (k w)^2 s_k (no numerical differentiation), and H_d = sqrt(a_2^2 + ... + a_5^2) / a_1 (a fraction).
pub fn harmonic_distortion_of_acceleration(
    t_s: &[f64],
    displacement_m: &[f64],
    freq_hz: f64,
) -> Result<f64, MetricsError> {
    let fit = harmonic_fit(t_s, displacement_m, freq_hz, 5)?;
    let a: Vec<f64> = fit
        .amplitudes
        .iter()
        .enumerate()
        .map(|(k, s)| ((k + 1) as f64).powi(2) * s)
        .collect();
    if a[0] <= 0.0 {
        return Err(signal_error(
            "harmonic distortion",
            "no fundamental in the displacement",
        ));
    }
    Ok(a[1..].iter().map(|x| x * x).sum::<f64>().sqrt() / a[0])
}

/// Reduction from `before` to `after` in percent: 100 (before - after) / before.
pub fn reduction_percent(before: f64, after: f64) -> f64 {
    100.0 * (before - after) / before
}

/// The mean of repeated results and its expanded uncertainty U = k u with k = 2, u the type-A
/// standard uncertainty of the mean s / sqrt(n) (GUM 4.2). Needs two results or more.
pub fn expanded_uncertainty(values: &[f64]) -> Result<(f64, f64), MetricsError> {
    let n = values.len();
    if n < 2 {
        return Err(signal_error(
            "expanded uncertainty",
            format!("needs at least 2 repeats, found {n}"),
        ));
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    Ok((mean, 2.0 * (var / n as f64).sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(f: f64, periods: f64) -> Vec<f64> {
        let n = (periods / f / 0.4e-3).round() as usize;
        (0..n).map(|i| i as f64 * 0.4e-3).collect()
    }

    /// A sensor of sensitivity 0.102 V/(m/s^2) lagging 0.05 rad: s = s0 cos(w t), so a = -w^2 s0
    /// cos(w t) and u = S w^2 s0 cos(w t + pi - 0.05): method 3 returns S and -0.05 rad.
    #[test]
    fn method3_recovers_a_known_sensor() {
        let (f, s0, sens, lag) = (2.0, 0.004, 0.102, 0.05);
        let w = 2.0 * PI * f;
        let t = record(f, 4.0);
        let d: Vec<f64> = t.iter().map(|t| s0 * (w * t).cos() + 1e-5).collect();
        let u: Vec<f64> = t
            .iter()
            .map(|t| sens * w * w * s0 * (w * t + PI - lag).cos() + 0.3)
            .collect();
        let r = iso16063_method3(&t, &d, &u, f).expect("fit");
        assert!(
            (r.magnitude_v_per_m_s2 - sens).abs() < 1e-12 * sens,
            "{r:?}"
        );
        assert!((r.phase_rad + lag).abs() < 1e-10, "{r:?}");
        assert!((r.acceleration_amplitude_m_s2 - w * w * s0).abs() < 1e-12);
    }

    /// S = U A^-1 recovers a full matrix from three excitations that are not pure axes.
    #[test]
    fn sensitivity_matrix_inverts_three_excitations() {
        let c = |re: f64, im: f64| Complex::new(re, im);
        let s = Matrix3::new(
            c(0.102, 0.0),
            c(0.0005, 1e-5),
            c(0.0003, 0.0),
            c(0.0004, 0.0),
            c(0.102, -2e-4),
            c(0.0006, 0.0),
            c(0.0003, 0.0),
            c(0.0002, 0.0),
            c(0.098, 0.0),
        );
        let a = Matrix3::new(
            c(1.0, 0.1),
            c(0.01, 0.0),
            c(0.0, 0.002),
            c(0.002, 0.0),
            c(2.0, -0.3),
            c(0.01, 0.0),
            c(0.0, 0.001),
            c(0.003, 0.0),
            c(0.5, 0.05),
        );
        let u = s * a;
        let got = sensitivity_matrix(&a, &u).expect("regular");
        assert!((got - s).iter().all(|d| d.norm() < 1e-15), "{got}");
        assert!(sensitivity_matrix(&Matrix3::zeros(), &u).is_err());
    }

    /// 2 % second and 1 % third harmonic of acceleration: in displacement they are 2 %/4 and 1 %/9
    /// of the fundamental; eq. (30) gives sqrt(0.02^2 + 0.01^2).
    #[test]
    fn harmonic_distortion_of_a_known_acceleration() {
        let f = 1.0;
        let w = 2.0 * PI * f;
        let t = record(f, 3.0);
        let d: Vec<f64> = t
            .iter()
            .map(|t| {
                0.01 * (w * t).cos()
                    + 0.01 * 0.02 / 4.0 * (2.0 * w * t + 0.4).cos()
                    + 0.01 * 0.01 / 9.0 * (3.0 * w * t).sin()
            })
            .collect();
        let hd = harmonic_distortion_of_acceleration(&t, &d, f).expect("fit");
        assert!((hd - 0.02f64.hypot(0.01)).abs() < 1e-12, "{hd}");
    }

    #[test]
    fn ratio_reduction_and_uncertainty() {
        assert!((transverse_ratio(10.0, 0.003, 0.004) - 5e-4).abs() < 1e-18);
        assert!(
            (reduction_percent(1.069, 0.638) - 40.318).abs() < 1e-3,
            "Table 2, slider 1, 10 mm"
        );
        let (m, u) = expanded_uncertainty(&[1.0, 1.2, 0.8, 1.0]).expect("four repeats");
        // s = sqrt(0.08 / 3), u = s / 2, U = 2 u = s.
        assert!((m - 1.0).abs() < 1e-15 && (u - (0.08f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!(expanded_uncertainty(&[1.0]).is_err());
        assert!((wrap(3.5) - (3.5 - 2.0 * PI)).abs() < 1e-15 && wrap(PI) == PI);
    }
}
