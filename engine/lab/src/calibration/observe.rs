//! What the laboratory takes from one calibration record: the phasors at the excitation frequency
//! (ISO 16063-11 method 3's sine fits) of everything its measurement model needs, over whole
//! periods of the window.

use nalgebra::{Complex, Matrix3, Vector3};
use sim_model::Platform;
use sim_model::kinematics::{forward_kinematics, rotation};
use std::f64::consts::PI;
use std::ops::Range;

use super::world::{Setup, Signals};
use crate::metrics::{MetricsError, sine_fit, whole_periods};

/// The tilt is estimated on every this-many-th sample: 250 Hz for a 2500 Hz record, fifty times
/// the band's top, and a tenth of the forward-kinematics solves.
const TILT_DECIMATION: usize = 10;

/// The phasors (Re{X e^(j w t)}, t from the window's first sample) and sizes of one point.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The excitation frequency on the acquisition's clock (Hz).
    pub freq_hz: f64,
    /// Samples and duration (s) of the whole periods fitted.
    pub samples: usize,
    /// Duration of the whole periods fitted (s): `samples` sample intervals.
    pub window_s: f64,
    /// The excitation axis, and the channel it is read on (0, 1, 2 = x, y, z).
    pub main: usize,
    /// Interferometer displacement (m).
    pub displacement_m: Complex<f64>,
    /// Accelerometer channels (V).
    pub voltage_v: [Complex<f64>; 3],
    /// The specific force along the two transverse axes (m/s^2), the channels decoupled through
    /// the nominal sensitivity matrix and the sensor's response.
    pub transverse_m_s2: [Complex<f64>; 2],
    /// Gravity's share of the specific force along the main axis (m/s^2) for the platform's tilt
    /// as the drawing's forward kinematics gives it from the encoders.
    pub tilt_estimate_m_s2: Complex<f64>,
    /// The same from the true pose: what a perfect tilt estimate would give (the simulation knows
    /// it; the laboratory does not).
    pub tilt_true_m_s2: Complex<f64>,
    /// Reaction force on the frame (N, base frame).
    pub reaction_n: [Complex<f64>; 3],
    /// cos and sin of the fringe phase and of twice it.
    pub periodic: [Complex<f64>; 4],
    /// |g| (m/s^2).
    pub gravity_m_s2: f64,
    /// Type A noise of the main channel at the excitation frequency (V, per part of the phasor):
    /// the RMS, over neighbouring frequencies f + j / T that are not harmonics (|j| <= 12), of what
    /// the channel carries beyond the interferometer's motion there, U_j - S_raw (-w_j^2) D_j. It
    /// holds the sensor's noise and anything the accelerometer feels but the interferometer does
    /// not see (the frame's vibration); motion both see cancels.
    pub noise_v: f64,
    /// How many neighbouring frequencies `noise_v` is the RMS of (two parts each).
    pub noise_bins: usize,
}

impl Observation {
    /// The uncorrected sensitivity of method 3, U / (-w^2 D) (V/(m/s^2), complex).
    pub fn raw(&self) -> Complex<f64> {
        let w = 2.0 * PI * self.freq_hz;
        self.voltage_v[self.main] / (self.displacement_m * -(w * w))
    }
}

fn phasor(t: &[f64], y: &[f64], f: f64) -> Result<Complex<f64>, MetricsError> {
    let s = sine_fit(t, y, f)?;
    Ok(Complex::new(s.a, s.b))
}

/// The observation from the laboratory's readings `sig` from sample `from` on (the record's
/// window), with `drawing` the laboratory's model of the platform (for the tilt from the
/// encoders), `sensor_in_platform` the sensor's nominal orientation and `nominal_v_per_m_s2` its
/// nominal sensitivity matrix.
pub fn observe(
    sig: &Signals,
    from: usize,
    setup: &Setup,
    drawing: &Platform,
    sensor_in_platform: &Matrix3<f64>,
    nominal_v_per_m_s2: &Matrix3<f64>,
) -> Result<Observation, MetricsError> {
    let f = sig.freq_hz;
    let t_all = &sig.t_s[from.min(sig.t_s.len())..];
    let range = whole_periods(t_all, f);
    let idx = from + range.start..from + range.end;
    let t = &sig.t_s[idx.clone()];
    let t0 = t.first().copied().unwrap_or(0.0);
    let t: Vec<f64> = t.iter().map(|x| x - t0).collect();
    let d = &sig.displacement_m[idx.clone()];
    let dp = phasor(&t, d, f)?;
    let u: [Complex<f64>; 3] = [
        phasor(&t, &sig.voltage_v[0][idx.clone()], f)?,
        phasor(&t, &sig.voltage_v[1][idx.clone()], f)?,
        phasor(&t, &sig.voltage_v[2][idx.clone()], f)?,
    ];
    let h = setup.filter.discrete_response(f);
    let decoupled = nominal_v_per_m_s2
        .map(|x| Complex::new(x, 0.0) * h)
        .try_inverse()
        .map(|inv| inv * nalgebra::Vector3::new(u[0], u[1], u[2]))
        .ok_or_else(|| {
            crate::metrics::signal_error(
                "calibration",
                "the nominal sensitivity matrix is singular",
            )
        })?;
    let [t1, t2] = setup.transverse();
    let main = setup.main;
    // Gravity along the sensor's main axis for a pose: -(R R_ps)^T g.
    let g = drawing.gravity_m_per_s2();
    let along_main =
        |r: &Matrix3<f64>| -> f64 { -((r * sensor_in_platform).transpose() * g)[main] };
    let (td, estimate, truth) = tilt_samples(sig, &idx, t0, drawing, &along_main);
    let reaction: Vec<Vec<f64>> = (0..3)
        .map(|c| {
            sig.reaction_n[idx.clone()]
                .iter()
                .map(|r: &Vector3<f64>| r[c])
                .collect()
        })
        .collect();
    let phase_per_m = 4.0 * PI / setup.wavelength_m;
    let basis = |k: f64, cos: bool| -> Vec<f64> {
        d.iter()
            .map(|x| {
                if cos {
                    (k * phase_per_m * x).cos()
                } else {
                    (k * phase_per_m * x).sin()
                }
            })
            .collect()
    };
    // The unexplained part of the main channel at neighbouring frequencies (orthogonal to f and
    // its harmonics over the window's whole periods).
    let (noise_v, bins) =
        neighbour_noise(&t, d, &sig.voltage_v[main][idx.clone()], f, u[main], dp)?;
    Ok(Observation {
        noise_v,
        noise_bins: bins,
        freq_hz: f,
        samples: t.len(),
        window_s: t.len() as f64 * (t.get(1).copied().unwrap_or(0.0)),
        main,
        displacement_m: dp,
        voltage_v: u,
        transverse_m_s2: [decoupled[t1], decoupled[t2]],
        tilt_estimate_m_s2: phasor(&td, &estimate, f)?,
        tilt_true_m_s2: phasor(&td, &truth, f)?,
        reaction_n: [
            phasor(&t, &reaction[0], f)?,
            phasor(&t, &reaction[1], f)?,
            phasor(&t, &reaction[2], f)?,
        ],
        periodic: [
            phasor(&t, &basis(1.0, true), f)?,
            phasor(&t, &basis(1.0, false), f)?,
            phasor(&t, &basis(2.0, true), f)?,
            phasor(&t, &basis(2.0, false), f)?,
        ],
        gravity_m_s2: g.norm(),
    })
}

/// Gravity along the sensor's main axis (m/s^2, `along_main` of the platform's rotation) on every
/// `TILT_DECIMATION`-th sample of `idx`: the samples' times from `t0` (s), the estimate from the
/// encoders through the drawing's forward kinematics, and the truth from the true pose.
fn tilt_samples(
    sig: &Signals,
    idx: &Range<usize>,
    t0: f64,
    drawing: &Platform,
    along_main: &dyn Fn(&Matrix3<f64>) -> f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let dec: Vec<usize> = idx.clone().step_by(TILT_DECIMATION).collect();
    let td: Vec<f64> = dec.iter().map(|&k| sig.t_s[k] - t0).collect();
    let mut start = sig.pose.get(idx.start).copied().unwrap_or(drawing.home());
    let mut estimate = Vec::with_capacity(dec.len());
    let mut truth = Vec::with_capacity(dec.len());
    for &k in &dec {
        let pose = forward_kinematics(drawing, &sig.q_m[k], &start).unwrap_or(start);
        start = pose;
        estimate.push(along_main(&rotation(&pose.fixed_rows::<3>(3).into_owned())));
        truth.push(along_main(&rotation(
            &sig.pose[k].fixed_rows::<3>(3).into_owned(),
        )));
    }
    (td, estimate, truth)
}

/// Type A noise of the main channel near the excitation frequency `f` (V, per part of the phasor),
/// and how many neighbouring frequencies it is the RMS of: what the channel's samples `v_main`
/// carry at f + j / T (|j| <= 12, not harmonics, below Nyquist) beyond the interferometer's motion
/// `d` (m) there, with method 3's raw sensitivity from the phasors `u_main` (V) and `dp` (m) at f.
/// `t` holds the window's sample times (s).
fn neighbour_noise(
    t: &[f64],
    d: &[f64],
    v_main: &[f64],
    f: f64,
    u_main: Complex<f64>,
    dp: Complex<f64>,
) -> Result<(f64, usize), MetricsError> {
    let cycles = (f * t.len() as f64 * (t.get(1).copied().unwrap_or(0.0))).round() as i64;
    let span = t.len() as f64 * t.get(1).copied().unwrap_or(0.0);
    let raw_s = u_main / (dp * -(2.0 * PI * f).powi(2));
    let nyquist = 0.5 / t.get(1).copied().unwrap_or(1.0);
    let (mut sum, mut bins) = (0.0, 0usize);
    for j in (-12i64..=12).filter(|j| *j != 0 && cycles > 0 && j % cycles != 0) {
        let fj = f + j as f64 / span;
        if fj <= 0.0 || fj >= nyquist {
            continue;
        }
        let (uj, dj) = (phasor(t, v_main, fj)?, phasor(t, d, fj)?);
        let e = uj - raw_s * dj * -(2.0 * PI * fj).powi(2);
        sum += e.norm_sqr();
        bins += 1;
    }
    let noise_v = if bins > 0 {
        (sum / (2.0 * bins as f64)).sqrt()
    } else {
        0.0
    };
    Ok((noise_v, bins))
}
