//! Linear encoders of the six sliders: quantised position and the servo's velocity estimate.
//!
//! Position: q_meas = round(q / resolution) x resolution (an incremental encoder's count times its
//! pitch). Velocity, as a servo computes it: the backward difference of the quantised position over
//! one period, then a first-order low-pass at `velocity_filter_hz` discretised exactly. Encoders are
//! noise-free apart from the quantisation, so they take no seed.

use nalgebra::Vector6;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use super::{IN_CODE_NAME, InstrumentsError, check_period, check_positive};

/// Parameters shared by the six slider encoders.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderConfig {
    /// Size of one count along the rail (m). Default 0.1e-6.
    pub resolution_m: f64,
    /// Cutoff of the velocity estimate's first-order low-pass (Hz). Default 500.
    pub velocity_filter_hz: f64,
}

impl EncoderConfig {
    /// Checks every field; errors name `file` and `encoder.<field>`.
    pub fn validate(&self, file: &str) -> Result<(), InstrumentsError> {
        check_positive(file, "encoder.resolution_m", self.resolution_m)?;
        // A linear scale resolves between a picometre (interpolated interferential scales reach
        // a few) and a millimetre; beyond, a number is a unit mistake.
        if !(1e-12..=1e-3).contains(&self.resolution_m) {
            return Err(super::invalid(
                file,
                "encoder.resolution_m",
                format!(
                    "expected a resolution from 1e-12 m to 1e-3 m per count (the paper's scale: 1e-6 m), found {} m",
                    self.resolution_m
                ),
            ));
        }
        check_positive(file, "encoder.velocity_filter_hz", self.velocity_filter_hz)
    }
}

/// Nearest multiple of `resolution_m` to `q_m` (m): the encoder's count times its pitch.
pub fn quantise_position(q_m: f64, resolution_m: f64) -> f64 {
    (q_m / resolution_m).round() * resolution_m
}

/// One encoder sample: slider position q_i along e_i (m) and velocity estimate (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderReading {
    /// The quantised position: a whole number of counts times the resolution (m).
    pub position_m: f64,
    /// The servo's velocity estimate: the filtered backward difference of the positions (m/s).
    pub velocity_m_per_s: f64,
}

/// One slider's encoder with the servo's velocity estimator.
#[derive(Clone, Debug)]
pub struct Encoder {
    resolution_m: f64,
    dt_s: f64,
    /// Low-pass update factor per period, 1 - exp(-2 pi f dt).
    filter_alpha: f64,
    /// Quantised position of the previous sample (m); None before the first.
    previous_m: Option<f64>,
    velocity_m_per_s: f64,
}

impl Encoder {
    /// An encoder sampled every `dt_s` seconds.
    pub fn new(cfg: &EncoderConfig, dt_s: f64) -> Result<Self, InstrumentsError> {
        cfg.validate(IN_CODE_NAME)?;
        check_period(dt_s)?;
        Ok(Self {
            resolution_m: cfg.resolution_m,
            dt_s,
            filter_alpha: 1.0 - (-2.0 * PI * cfg.velocity_filter_hz * dt_s).exp(),
            previous_m: None,
            velocity_m_per_s: 0.0,
        })
    }

    /// Reads the true slider position `q_true_m` (m). The first sample after construction or reset
    /// has no predecessor, so its velocity estimate is zero, as a servo's is at power-up.
    pub fn sample(&mut self, q_true_m: f64) -> EncoderReading {
        let position_m = quantise_position(q_true_m, self.resolution_m);
        let raw_m_per_s = match self.previous_m {
            Some(previous_m) => (position_m - previous_m) / self.dt_s,
            None => 0.0,
        };
        self.previous_m = Some(position_m);
        self.velocity_m_per_s += self.filter_alpha * (raw_m_per_s - self.velocity_m_per_s);
        EncoderReading {
            position_m,
            velocity_m_per_s: self.velocity_m_per_s,
        }
    }

    /// Back to the state after construction.
    pub fn reset(&mut self) {
        self.previous_m = None;
        self.velocity_m_per_s = 0.0;
    }
}

/// The six slider encoders' readings, indexed by slider (0..5 for sliders 1..6).
#[derive(Clone, Debug, PartialEq)]
pub struct EncodersReading {
    /// Each slider's quantised position along its rail (m).
    pub position_m: Vector6<f64>,
    /// Each slider's velocity estimate (m/s).
    pub velocity_m_per_s: Vector6<f64>,
}

/// The six slider encoders.
#[derive(Clone, Debug)]
pub struct Encoders {
    encoders: [Encoder; 6],
}

impl Encoders {
    /// Six identical encoders sampled every `dt_s` seconds.
    pub fn new(cfg: &EncoderConfig, dt_s: f64) -> Result<Self, InstrumentsError> {
        let one = Encoder::new(cfg, dt_s)?;
        Ok(Self {
            encoders: std::array::from_fn(|_| one.clone()),
        })
    }

    /// Gives slider `i`'s (0-based) encoder its own count (m), as a rig's encoders may differ.
    pub fn set_resolution(&mut self, i: usize, resolution_m: f64) -> Result<(), InstrumentsError> {
        let e = &mut self.encoders[i];
        let cfg = EncoderConfig {
            resolution_m,
            velocity_filter_hz: -(1.0 - e.filter_alpha).ln() / (2.0 * PI * e.dt_s),
        };
        cfg.validate(IN_CODE_NAME)?;
        e.resolution_m = resolution_m;
        Ok(())
    }

    /// Reads the six true slider positions (m).
    pub fn sample(&mut self, q_true_m: &Vector6<f64>) -> EncodersReading {
        let mut reading = EncodersReading {
            position_m: Vector6::zeros(),
            velocity_m_per_s: Vector6::zeros(),
        };
        for (i, encoder) in self.encoders.iter_mut().enumerate() {
            let r = encoder.sample(q_true_m[i]);
            reading.position_m[i] = r.position_m;
            reading.velocity_m_per_s[i] = r.velocity_m_per_s;
        }
        reading
    }

    /// Back to the state after construction.
    pub fn reset(&mut self) {
        self.encoders.iter_mut().for_each(Encoder::reset);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT_S: f64 = 0.4e-3;

    fn default_cfg() -> EncoderConfig {
        EncoderConfig {
            resolution_m: 0.1e-6,
            velocity_filter_hz: 500.0,
        }
    }

    #[test]
    fn position_is_rounded_to_the_nearest_count() {
        let mut enc = Encoder::new(&default_cfg(), DT_S).expect("encoder");
        // 1.23456789 mm is 12345.6789 counts of 0.1 um: reads 12346 counts.
        let r = enc.sample(1.23456789e-3);
        assert!(
            (r.position_m / 0.1e-6 - 12346.0).abs() < 1e-6,
            "{}",
            r.position_m
        );
        let r = enc.sample(-0.26e-6);
        assert!(
            (r.position_m / 0.1e-6 + 3.0).abs() < 1e-6,
            "{}",
            r.position_m
        );
        for k in 0..1000 {
            let q = 0.01 * (k as f64 * 0.37).sin();
            let got = quantise_position(q, 0.1e-6);
            assert!((got - q).abs() <= 0.5e-7 * (1.0 + 1e-6), "{q}: {got}");
        }
    }

    #[test]
    fn velocity_of_a_ramp() {
        // 0.1234567 m/s moves 493.8 counts per period, so the raw differences alternate between
        // 493 and 494 counts: each estimate is within one count per period (res / dt = 0.25 mm/s)
        // of the truth. The mean over N periods: the raw differences telescope to within one count, and
        // the filter's start and end states (each within one count) add at most 1 / 0.715 counts more,
        // so it is within 3 counts over N periods.
        let v_m_per_s = 0.1234567;
        let res_m = 0.1e-6;
        let mut enc = Encoder::new(&default_cfg(), DT_S).expect("encoder");
        let q = |k: usize| 0.05 + v_m_per_s * k as f64 * DT_S;
        // The filter's factor per period is exp(-2 pi 500 0.4e-3) = 0.285: 50 periods settle it to 1e-27.
        const SETTLE: usize = 50;
        const N: usize = 1000;
        let mut sum = 0.0;
        for k in 0..SETTLE + N {
            let r = enc.sample(q(k));
            if k == 0 {
                assert_eq!(r.velocity_m_per_s, 0.0);
            }
            if k >= SETTLE {
                assert!(
                    (r.velocity_m_per_s - v_m_per_s).abs() < res_m / DT_S,
                    "k = {k}: {}",
                    r.velocity_m_per_s
                );
                sum += r.velocity_m_per_s;
            }
        }
        let mean = sum / N as f64;
        assert!(
            (mean - v_m_per_s).abs() < 3.0 * res_m / (N as f64 * DT_S),
            "{mean}"
        );
    }

    #[test]
    fn six_encoders_and_reset() {
        let mut encs = Encoders::new(&default_cfg(), DT_S).expect("encoders");
        let q = Vector6::new(0.0, 1e-6, 2e-6, 3e-6, 4e-6, 5e-6);
        let first = encs.sample(&q);
        let second = encs.sample(&(q * 2.0));
        assert!(second.velocity_m_per_s[5] > 0.0 && second.velocity_m_per_s[0] == 0.0);
        encs.reset();
        assert_eq!(encs.sample(&q), first);
        assert!(
            Encoder::new(
                &EncoderConfig {
                    resolution_m: -1e-7,
                    ..default_cfg()
                },
                DT_S
            )
            .is_err()
        );
    }
}
