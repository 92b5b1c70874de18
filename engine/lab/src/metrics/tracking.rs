//! The tracking figures of a run: each slider's peak and RMS following error (eq. 28) over a
//! set of samples.

use nalgebra::Vector6;

/// Largest |x| of each slider over a set of samples.
pub fn peak_abs(samples: &[Vector6<f64>]) -> Vector6<f64> {
    samples.iter().fold(Vector6::zeros(), |acc, s| {
        acc.zip_map(s, |a, b| a.max(b.abs()))
    })
}

/// Root mean square of each slider over a set of samples (eq. 28); zero for no samples.
pub fn rms(samples: &[Vector6<f64>]) -> Vector6<f64> {
    if samples.is_empty() {
        return Vector6::zeros();
    }
    let sum = samples
        .iter()
        .fold(Vector6::zeros(), |acc, s| acc + s.component_mul(s));
    (sum / samples.len() as f64).map(f64::sqrt)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sine of amplitude 2 over whole periods: peak 2, RMS 2 / sqrt(2); each slider its own.
    #[test]
    fn peak_and_rms_of_a_sine() {
        let n = 1000;
        let samples: Vec<Vector6<f64>> = (0..n)
            .map(|k| {
                let s = (2.0 * std::f64::consts::PI * k as f64 / n as f64).sin();
                Vector6::from_fn(|i, _| 2.0 * s * (i + 1) as f64)
            })
            .collect();
        let (p, r) = (peak_abs(&samples), rms(&samples));
        for i in 0..6 {
            let a = 2.0 * (i + 1) as f64;
            assert!((p[i] - a).abs() < 1e-4 * a, "{p}");
            assert!((r[i] - a / 2f64.sqrt()).abs() < 1e-12 * a, "{r}");
        }
        assert_eq!(rms(&[]), Vector6::zeros());
    }
}
