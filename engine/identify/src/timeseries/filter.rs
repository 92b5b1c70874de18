//! Zero-phase filtering and differences of sampled signals.
//!
//! The filter is a second-order Butterworth low-pass (bilinear transform, cutoff prewarped) run
//! forward and then backward over the signal: no phase shift at any frequency, magnitude
//! |H(f)|^2 = 1 / (1 + (f / f_c)^4), so -6 dB at the cutoff and 1 - (f / f_c)^4 well below it. The
//! ends are padded by odd reflection about the end values (which continues a signal's value and slope)
//! and the filter starts in its steady state for the first padded value, so the edge transient is
//! small; what is left of it is trimmed by the caller ([`edge_samples`]).

use std::f64::consts::{PI, SQRT_2};

/// A second-order low-pass section, direct form II transposed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Butterworth2 {
    b: [f64; 3],
    a: [f64; 2],
}

impl Butterworth2 {
    /// The low-pass at `cutoff_hz` for samples at `rate_hz` (cutoff below the Nyquist frequency).
    pub fn low_pass(cutoff_hz: f64, rate_hz: f64) -> Butterworth2 {
        let k = (PI * cutoff_hz / rate_hz).tan();
        let norm = 1.0 / (1.0 + SQRT_2 * k + k * k);
        let b0 = k * k * norm;
        Butterworth2 {
            b: [b0, 2.0 * b0, b0],
            a: [
                2.0 * (k * k - 1.0) * norm,
                (1.0 - SQRT_2 * k + k * k) * norm,
            ],
        }
    }

    /// One pass over `x` in place, starting in the steady state of a constant input x[0].
    fn pass(&self, x: &mut [f64]) {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let Some(&x0) = x.first() else { return };
        let mut z2 = (b2 - a2) * x0;
        let mut z1 = (b1 - a1) * x0 + z2;
        for v in x.iter_mut() {
            let y = b0 * *v + z1;
            z1 = b1 * *v - a1 * y + z2;
            z2 = b2 * *v - a2 * y;
            *v = y;
        }
    }

    /// The signal filtered forward and backward (zero phase), padded by `pad` samples of odd
    /// reflection at each end.
    pub fn filtfilt(&self, x: &[f64], pad: usize) -> Vec<f64> {
        let n = x.len();
        if n < 2 {
            return x.to_vec();
        }
        let pad = pad.min(n - 1);
        let mut y = Vec::with_capacity(n + 2 * pad);
        y.extend((1..=pad).rev().map(|j| 2.0 * x[0] - x[j]));
        y.extend_from_slice(x);
        y.extend((1..=pad).map(|j| 2.0 * x[n - 1] - x[n - 1 - j]));
        self.pass(&mut y);
        y.reverse();
        self.pass(&mut y);
        y.reverse();
        y.drain(..pad);
        y.truncate(n);
        y
    }
}

/// Samples at each end of a record that the zero-phase filter at `cutoff_hz` leaves unreliable, at
/// `rate_hz`: two periods of the cutoff. The filter's impulse response decays as
/// exp(-2 pi f_c t / sqrt 2), to 1.4e-4 after 2 / f_c, on top of an edge transient the reflection
/// has already made small.
pub fn edge_samples(cutoff_hz: f64, rate_hz: f64) -> usize {
    (2.0 * rate_hz / cutoff_hz).ceil() as usize
}

/// The rate and the acceleration of `x` at every sample, at interval `dt_s` (the two samples at
/// each end get their neighbours' values; they are trimmed anyway).
///
/// The rate is the five-point central difference (x[k-2] - 8 x[k-1] + 8 x[k+1] - x[k+2]) / 12 dt,
/// the rate at the instant to O(dt^4): the three-point one is the mean rate over two periods, low
/// by (w dt)^2 / 6 for a sine, 2.6e-5 at 5 Hz and 0.4 ms. The acceleration is the second difference
/// `(x[k+1] - 2 x[k] + x[k-1]) / dt^2`: exactly the mean of the second derivative under a triangle
/// of half-width dt about sample k, the same weighting a force held over each period gets when the
/// two periods beside the sample are averaged.
pub fn central_differences(x: &[f64], dt_s: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    let mut rate = vec![0.0; n];
    let mut acc = vec![0.0; n];
    if n < 5 {
        return (rate, acc);
    }
    for k in 2..n - 2 {
        rate[k] = (x[k - 2] - 8.0 * x[k - 1] + 8.0 * x[k + 1] - x[k + 2]) / (12.0 * dt_s);
        acc[k] = (x[k + 1] - 2.0 * x[k] + x[k - 1]) / (dt_s * dt_s);
    }
    for k in [0, 1] {
        rate[k] = rate[2];
        acc[k] = acc[2];
        rate[n - 1 - k] = rate[n - 3];
        acc[n - 1 - k] = acc[n - 3];
    }
    (rate, acc)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The forward-backward magnitude is 1 / (1 + (f/fc)^4) with no phase: a sine at half the
    /// cutoff comes out scaled by 1/(1 + 1/16) and not shifted.
    #[test]
    fn filtfilt_has_the_butterworth_magnitude_and_no_phase() {
        let (rate, fc, f) = (2500.0, 20.0, 10.0);
        let x: Vec<f64> = (0..20_000)
            .map(|k| (2.0 * PI * f * k as f64 / rate).sin())
            .collect();
        let y = Butterworth2::low_pass(fc, rate).filtfilt(&x, 500);
        let gain = 1.0 / (1.0 + (f / fc).powi(4));
        // Away from the ends, y = gain x: the bilinear transform's warping at 10 Hz of 2500 Hz is
        // below 1e-4 of the gain.
        let worst = (5000..15_000)
            .map(|k| (y[k] - gain * x[k]).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-4, "{worst}");
    }

    /// A ramp passes unchanged once the edges are trimmed: zero phase, unit gain at DC. (At the
    /// ends the filter starts from a constant's steady state, which a ramp is not.)
    #[test]
    fn a_ramp_passes_unchanged_inside_the_trimmed_edges() {
        let (fc, rate) = (20.0, 2500.0);
        let f = Butterworth2::low_pass(fc, rate);
        let x: Vec<f64> = (0..3000).map(|k| 0.3 + 1e-4 * k as f64).collect();
        let edge = edge_samples(fc, rate);
        let y = f.filtfilt(&x, edge);
        let worst = x[edge..x.len() - edge]
            .iter()
            .zip(&y[edge..])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // What is left of the start transient after 2 / f_c: 3e-11 m on a 0.3 m ramp.
        assert!(worst < 1e-9, "{worst}");
        let (rate, acc) = central_differences(&x, 0.4e-3);
        assert!((rate[100] - 0.25).abs() < 1e-9 && acc[100].abs() < 1e-6);
    }
}
