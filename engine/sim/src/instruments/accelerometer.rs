//! Triaxial accelerometer on the platform (the paper calibrates an MSV3100A-02, Table 3).
//!
//! Model, per sample:
//! 1. the acceleration of the mounting point r (platform frame),
//!    a_pt = a + omega_dot x (R r) + omega x (omega x (R r)) (base frame);
//! 2. the specific force it senses, in the sensor frame: f_s = (R R_ps)^T (a_pt - g), so a level
//!    sensor at rest reads +9.81 m/s^2 on its up axis, and tilting changes the gravity projection;
//!    R_ps = Rz Ry Rx of `orientation_in_platform_rad` turns sensor axes into platform axes;
//! 3. the output voltages u = S f_s, S the 3x3 sensitivity matrix (row: output channel, column: sensor
//!    axis) in V/(m/s^2), diagonal the main sensitivities, off-diagonal the cross-axis ones;
//! 4. each channel through the sensor's second-order Butterworth low-pass, discretised with the
//!    bilinear transform (no prewarping, see [`Butterworth2`]);
//! 5. additive Gaussian noise (V), then a signed ADC of `adc_bits` over +-`adc_range_v`.

use nalgebra::{Complex, Matrix3, Vector3};
use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, SQRT_2};

use super::{
    IN_CODE_NAME, InstrumentsError, PlatformKinematics, check_bits, check_finite,
    check_non_negative, check_period, check_positive, invalid, normal_noise,
};

/// Standard gravity (m/s^2, CGPM 1901), for the check that an ADC range holds the sensor at rest.
const STANDARD_GRAVITY_M_PER_S2: f64 = 9.80665;

/// Parameters of the triaxial accelerometer and its acquisition channel.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AccelerometerConfig {
    /// Mounting point (the sensor's seismic centre), platform frame (m).
    pub mount_in_platform_m: [f64; 3],
    /// Euler angles (alpha, beta, gamma) of the sensor frame in the platform frame (rad),
    /// R_ps = Rz(gamma) Ry(beta) Rx(alpha) as for the platform pose.
    pub orientation_in_platform_rad: [f64; 3],
    /// Sensitivity matrix, mV/(m/s^2): `[row][column]` = output channel x, y, z per sensor axis x, y, z.
    pub sensitivity_mv_per_m_s2: [[f64; 3]; 3],
    /// Standard deviation of the output noise on each channel (V).
    pub noise_std_v: f64,
    /// Cutoff (-3 dB) of the sensor's second-order Butterworth low-pass (Hz).
    pub cutoff_hz: f64,
    /// Resolution of the acquisition card's signed ADC (bits).
    pub adc_bits: u32,
    /// The ADC spans +-this voltage (V).
    pub adc_range_v: f64,
}

impl AccelerometerConfig {
    /// Checks every field; errors name `file` and `accelerometer.<field>`, with matrix entries as
    /// `[row][column]` counted from 0.
    pub fn validate(&self, file: &str) -> Result<(), InstrumentsError> {
        let field = |f: &str| format!("accelerometer.{f}");
        check_finite(
            file,
            &field("mount_in_platform_m"),
            &self.mount_in_platform_m,
        )?;
        check_finite(
            file,
            &field("orientation_in_platform_rad"),
            &self.orientation_in_platform_rad,
        )?;
        const AXES: [&str; 3] = ["x", "y", "z"];
        for (row, values) in self.sensitivity_mv_per_m_s2.iter().enumerate() {
            for (col, &v) in values.iter().enumerate() {
                let name = field(&format!("sensitivity_mv_per_m_s2[{row}][{col}]"));
                let what = format!("{} output, {} axis", AXES[row], AXES[col]);
                if !v.is_finite() {
                    return Err(invalid(
                        file,
                        &name,
                        format!("expected a finite number in mV/(m/s^2) ({what}), found {v}"),
                    ));
                }
                if row == col && v <= 0.0 {
                    return Err(invalid(
                        file,
                        &name,
                        format!("expected a positive main sensitivity ({what}), found {v}"),
                    ));
                }
            }
        }
        check_non_negative(file, &field("noise_std_v"), self.noise_std_v)?;
        check_positive(file, &field("cutoff_hz"), self.cutoff_hz)?;
        check_bits(file, &field("adc_bits"), self.adc_bits)?;
        check_positive(file, &field("adc_range_v"), self.adc_range_v)?;
        // The range must hold the sensor at rest: 1 g on its most sensitive axis. And an
        // acquisition card's input range is at most +-100 V.
        let one_g_v = (0..3)
            .map(|i| self.sensitivity_mv_per_m_s2[i][i].abs())
            .fold(0.0, f64::max)
            * 1e-3
            * STANDARD_GRAVITY_M_PER_S2;
        if !(one_g_v < self.adc_range_v && self.adc_range_v <= 100.0) {
            return Err(invalid(
                file,
                &field("adc_range_v"),
                format!(
                    "expected a range above the output at rest ({one_g_v:.4} V at 1 g on the most sensitive axis) and at most 100 V, found {} V",
                    self.adc_range_v
                ),
            ));
        }
        Ok(())
    }
}

/// Second-order Butterworth low-pass H(s) = wc^2 / (s^2 + sqrt(2) wc s + wc^2) and its bilinear
/// discretisation at the sample interval.
///
/// The bilinear transform s = (2/T)(1 - z^-1)/(1 + z^-1) is used without prewarping: the discrete
/// response at f equals the continuous one at the warped frequency tan(pi f T) / (pi T), which is
/// within 0.5 % of f up to fs/25 (100 Hz at 2500 Hz), so the calibration band (the paper's 0.5-5 Hz)
/// sees the continuous filter. Prewarping to the cutoff would instead compress that band (by 2.4x
/// for 1 kHz at 2500 Hz) and distort its phase. [`Butterworth2::discrete_response`] is what the
/// simulated sensor really does; [`Butterworth2::continuous_response`] the physical model.
#[derive(Clone, Debug, PartialEq)]
pub struct Butterworth2 {
    cutoff_hz: f64,
    dt_s: f64,
    /// Numerator b0, b1, b2 of the discrete filter.
    b: [f64; 3],
    /// Denominator a1, a2 (a0 = 1).
    a: [f64; 2],
}

impl Butterworth2 {
    /// The filter with -3 dB cutoff `cutoff_hz`, sampled every `dt_s`.
    pub fn new(cutoff_hz: f64, dt_s: f64) -> Self {
        let wc = 2.0 * PI * cutoff_hz;
        let k = 2.0 / dt_s;
        let a0 = k * k + SQRT_2 * wc * k + wc * wc;
        let b0 = wc * wc / a0;
        Self {
            cutoff_hz,
            dt_s,
            b: [b0, 2.0 * b0, b0],
            a: [
                (2.0 * wc * wc - 2.0 * k * k) / a0,
                (k * k - SQRT_2 * wc * k + wc * wc) / a0,
            ],
        }
    }

    /// Response of the continuous filter at `freq_hz` (dimensionless, complex).
    pub fn continuous_response(&self, freq_hz: f64) -> Complex<f64> {
        let wc = 2.0 * PI * self.cutoff_hz;
        let w = 2.0 * PI * freq_hz;
        Complex::new(wc * wc, 0.0) / Complex::new(wc * wc - w * w, SQRT_2 * wc * w)
    }

    /// Response of the discrete filter at `freq_hz` (dimensionless, complex): H(z) at z = e^(j w T).
    pub fn discrete_response(&self, freq_hz: f64) -> Complex<f64> {
        let z_inv = Complex::from_polar(1.0, -2.0 * PI * freq_hz * self.dt_s);
        let z_inv2 = z_inv * z_inv;
        (z_inv * self.b[1] + z_inv2 * self.b[2] + self.b[0])
            / (z_inv * self.a[0] + z_inv2 * self.a[1] + 1.0)
    }

    /// The filter run over a whole series, started in steady state at its first sample (as the
    /// sensor's channels start).
    pub fn filter_series(&self, x: &[f64]) -> Vec<f64> {
        let Some(&first) = x.first() else {
            return Vec::new();
        };
        let mut state = self.steady_state(first);
        x.iter().map(|&v| self.step(&mut state, v)).collect()
    }

    /// The state of a channel that has seen the constant input `x` forever (output = x, DC gain 1).
    fn steady_state(&self, x: f64) -> [f64; 2] {
        let s2 = (self.b[2] - self.a[1]) * x;
        [(self.b[1] - self.a[0]) * x + s2, s2]
    }

    /// One sample of one channel (transposed direct form II).
    fn step(&self, state: &mut [f64; 2], x: f64) -> f64 {
        let y = self.b[0] * x + state[0];
        state[0] = self.b[1] * x - self.a[0] * y + state[1];
        state[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

/// Specific force at the sensor in the sensor frame (m/s^2): (R R_ps)^T (a_pt - g), with a_pt the
/// acceleration of `mount_in_platform_m` and g the gravity (base frame).
pub fn specific_force_in_sensor(
    platform: &PlatformKinematics,
    mount_in_platform_m: &Vector3<f64>,
    sensor_in_platform: &Matrix3<f64>,
    gravity_m_per_s2: &Vector3<f64>,
) -> Vector3<f64> {
    let a_pt = platform.point_acceleration_in_base_m_s2(mount_in_platform_m);
    (platform.rotation * sensor_in_platform).transpose() * (a_pt - gravity_m_per_s2)
}

/// One accelerometer sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelerometerReading {
    /// The true specific force at the sensor, sensor frame (m/s^2), before sensitivity and filter.
    pub specific_force_in_sensor_m_s2: Vector3<f64>,
    /// The acquired output voltages of channels x, y, z (V): filtered, noisy, quantised.
    pub voltage_v: Vector3<f64>,
    /// Whether any channel clipped at the ADC range.
    pub adc_saturated: bool,
}

/// The accelerometer and its acquisition channel: filter states and noise stream.
#[derive(Clone, Debug)]
pub struct Accelerometer {
    mount_in_platform_m: Vector3<f64>,
    sensor_in_platform: Matrix3<f64>,
    sensitivity_v_per_m_s2: Matrix3<f64>,
    gravity_m_per_s2: Vector3<f64>,
    filter: Butterworth2,
    /// Filter state per channel; None before the first sample.
    states: Option<[[f64; 2]; 3]>,
    noise: Option<Normal<f64>>,
    seed: u64,
    rng: SmallRng,
    adc_step_v: f64,
    adc_full_counts: f64,
}

impl Accelerometer {
    /// An accelerometer sampled every `dt_s`, in the gravity field `gravity_m_per_s2` (base frame),
    /// its noise stream starting from `seed`.
    pub fn new(
        cfg: &AccelerometerConfig,
        dt_s: f64,
        gravity_m_per_s2: Vector3<f64>,
        seed: u64,
    ) -> Result<Self, InstrumentsError> {
        cfg.validate(IN_CODE_NAME)?;
        check_period(dt_s)?;
        check_finite(
            IN_CODE_NAME,
            "gravity_m_per_s2",
            gravity_m_per_s2.as_slice(),
        )?;
        let noise = normal_noise("accelerometer.noise_std_v", cfg.noise_std_v)?;
        let s = &cfg.sensitivity_mv_per_m_s2;
        let adc_full_counts = 2f64.powi(cfg.adc_bits as i32 - 1);
        Ok(Self {
            mount_in_platform_m: Vector3::from(cfg.mount_in_platform_m),
            sensor_in_platform: sim_model::kinematics::rotation(&Vector3::from(
                cfg.orientation_in_platform_rad,
            )),
            sensitivity_v_per_m_s2: Matrix3::new(
                s[0][0], s[0][1], s[0][2], s[1][0], s[1][1], s[1][2], s[2][0], s[2][1], s[2][2],
            ) / 1000.0,
            gravity_m_per_s2,
            filter: Butterworth2::new(cfg.cutoff_hz, dt_s),
            states: None,
            noise,
            seed,
            rng: SmallRng::seed_from_u64(seed),
            adc_step_v: cfg.adc_range_v / adc_full_counts,
            adc_full_counts,
        })
    }

    /// Sensitivity matrix S (V/(m/s^2)): row = output channel, column = sensor axis.
    pub fn sensitivity_v_per_m_s2(&self) -> Matrix3<f64> {
        self.sensitivity_v_per_m_s2
    }

    /// The sensor's low-pass, for its continuous and discrete responses.
    pub fn filter(&self) -> &Butterworth2 {
        &self.filter
    }

    /// The physical (continuous) filter response at `freq_hz`; channel i's response to a specific
    /// force along sensor axis j is S_ij times it.
    pub fn frequency_response(&self, freq_hz: f64) -> Complex<f64> {
        self.filter.continuous_response(freq_hz)
    }

    /// The response the simulated sensor actually has at `freq_hz` (the discretised filter).
    pub fn discrete_frequency_response(&self, freq_hz: f64) -> Complex<f64> {
        self.filter.discrete_response(freq_hz)
    }

    /// Back to the state after construction: filters unset, noise stream from the seed.
    pub fn reset(&mut self) {
        self.states = None;
        self.rng = SmallRng::seed_from_u64(self.seed);
    }

    /// One sample of the true platform motion. The first sample after construction or reset starts
    /// the filters in steady state at its input, as for a sensor powered long before the run.
    pub fn sample(&mut self, platform: &PlatformKinematics) -> AccelerometerReading {
        let f_s = specific_force_in_sensor(
            platform,
            &self.mount_in_platform_m,
            &self.sensor_in_platform,
            &self.gravity_m_per_s2,
        );
        let u_v = self.sensitivity_v_per_m_s2 * f_s;
        let filter = &self.filter;
        let states = self
            .states
            .get_or_insert_with(|| std::array::from_fn(|c| filter.steady_state(u_v[c])));
        let mut voltage_v = Vector3::zeros();
        let mut adc_saturated = false;
        for c in 0..3 {
            let mut y = filter.step(&mut states[c], u_v[c]);
            if let Some(normal) = &self.noise {
                y += normal.sample(&mut self.rng);
            }
            // ADC: nearest count, clamped symmetrically at +-range (as the drive's DAC).
            let counts = (y / self.adc_step_v).round();
            adc_saturated |= counts.abs() > self.adc_full_counts;
            voltage_v[c] =
                counts.clamp(-self.adc_full_counts, self.adc_full_counts) * self.adc_step_v;
        }
        AccelerometerReading {
            specific_force_in_sensor_m_s2: f_s,
            voltage_v,
            adc_saturated,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::kinematics::rotation;

    const DT_S: f64 = 0.4e-3;
    const G: f64 = 9.81;
    /// One ADC count of 24 bits over +-10 V (V): the resolution every voltage check allows for.
    const LSB_V: f64 = 10.0 / 8_388_608.0;

    fn cfg(noise_std_v: f64) -> AccelerometerConfig {
        AccelerometerConfig {
            mount_in_platform_m: [0.0, 0.0, 0.045],
            orientation_in_platform_rad: [0.0, 0.0, 0.0],
            sensitivity_mv_per_m_s2: [[102.0, 0.5, 0.3], [0.4, 102.0, 0.6], [0.3, 0.2, 98.0]],
            noise_std_v,
            cutoff_hz: 1000.0,
            adc_bits: 24,
            adc_range_v: 10.0,
        }
    }

    fn sensor(c: &AccelerometerConfig, seed: u64) -> Accelerometer {
        Accelerometer::new(c, DT_S, Vector3::new(0.0, 0.0, -G), seed).expect("accelerometer")
    }

    fn at_rest(rot: Matrix3<f64>) -> PlatformKinematics {
        PlatformKinematics::at_rest(Vector3::new(0.0, 0.0, 0.6), rot)
    }

    #[test]
    fn level_at_rest_reads_gravity_through_the_sensitivity() {
        let mut acc = sensor(&cfg(0.0), 0);
        let expect = acc.sensitivity_v_per_m_s2() * Vector3::new(0.0, 0.0, G);
        for _ in 0..100 {
            let r = acc.sample(&at_rest(Matrix3::identity()));
            assert_eq!(r.specific_force_in_sensor_m_s2, Vector3::new(0.0, 0.0, G));
            assert!((r.voltage_v - expect).amax() <= LSB_V, "{:?}", r.voltage_v);
        }
        assert!((expect.z - 0.098 * G).abs() < 1e-12 && (expect.x - 0.0003 * G).abs() < 1e-12);
    }

    #[test]
    fn tilt_about_x_changes_the_gravity_projection() {
        let alpha = 0.1f64;
        let mut acc = sensor(&cfg(0.0), 0);
        let r = acc.sample(&at_rest(rotation(&Vector3::new(alpha, 0.0, 0.0))));
        let expect_f = Vector3::new(0.0, G * alpha.sin(), G * alpha.cos());
        assert!((r.specific_force_in_sensor_m_s2 - expect_f).amax() < 1e-14);
        let expect_v = acc.sensitivity_v_per_m_s2() * expect_f;
        assert!((r.voltage_v - expect_v).amax() <= LSB_V);
        // The same tilt in the sensor's mounting instead of the platform reads the same.
        let mut c = cfg(0.0);
        c.orientation_in_platform_rad = [alpha, 0.0, 0.0];
        let mut mounted = sensor(&c, 0);
        let m = mounted.sample(&at_rest(Matrix3::identity()));
        assert!((m.specific_force_in_sensor_m_s2 - expect_f).amax() < 1e-14);
        // A sensor turned 90 deg about z sees platform +x acceleration on its -y axis.
        c.orientation_in_platform_rad = [0.0, 0.0, PI / 2.0];
        let mut turned = sensor(&c, 0);
        let mut kin = at_rest(Matrix3::identity());
        kin.acceleration_m_per_s2.x = 1.0;
        let f = turned.sample(&kin).specific_force_in_sensor_m_s2;
        assert!((f - Vector3::new(0.0, -1.0, G)).amax() < 1e-14, "{f:?}");
    }

    /// Amplitudes of sin and cos (V) in channel `c` over a whole number of periods of `freq_hz`.
    fn sine_response(freq_hz: f64, settle: usize, n: usize, c: usize) -> (Complex<f64>, f64) {
        let mut acc = sensor(&cfg(0.0), 0);
        let w = 2.0 * PI * freq_hz;
        let (mut re, mut im, mut mean) = (0.0, 0.0, 0.0);
        for k in 0..settle + n {
            let t = k as f64 * DT_S;
            let mut kin = at_rest(Matrix3::identity());
            kin.acceleration_m_per_s2.x = (w * t).sin();
            let u = acc.sample(&kin).voltage_v[c];
            if k >= settle {
                re += 2.0 * u * (w * t).sin() / n as f64;
                im += 2.0 * u * (w * t).cos() / n as f64;
                mean += u / n as f64;
            }
        }
        (Complex::new(re, im), mean)
    }

    #[test]
    fn sine_along_x_passes_with_the_filter_gain() {
        // A unit sine of acceleration along x: channel x reads S_xx H(f) sin, plus S_xz g from gravity.
        let s = sensor(&cfg(0.0), 0);
        let sxx = s.sensitivity_v_per_m_s2()[(0, 0)];
        let sxz = s.sensitivity_v_per_m_s2()[(0, 2)];
        // 1 Hz: one settling period, one period fitted (2500 samples each).
        let (got, mean) = sine_response(1.0, 2500, 2500, 0);
        let h = s.discrete_frequency_response(1.0);
        assert!((h.norm() - 1.0).abs() < 1e-5, "|H(1 Hz)| = {}", h.norm());
        assert!((got - h * sxx).norm() < 2.0 * LSB_V, "{got} vs {}", h * sxx);
        assert!((mean - sxz * G).abs() < 2.0 * LSB_V);
        // 200 Hz (12.5 samples per period; 50 periods): gain 0.998, phase -16 deg, so the filter's
        // difference equation is checked against its own frequency response, not just against 1.
        let (got, _) = sine_response(200.0, 625, 625, 0);
        let h = s.discrete_frequency_response(200.0);
        assert!((got - h * sxx).norm() < 2.0 * LSB_V, "{got} vs {}", h * sxx);
        assert!(h.arg() < -0.25, "{}", h.arg());
    }

    #[test]
    fn discrete_response_is_the_continuous_one_at_the_warped_frequency() {
        // f64 rounding of a few complex operations on numbers of order 1.
        const ROUNDING: f64 = 1e-12;
        let f = Butterworth2::new(1000.0, DT_S);
        assert!((f.continuous_response(0.0) - Complex::new(1.0, 0.0)).norm() < ROUNDING);
        assert!((f.discrete_response(0.0) - Complex::new(1.0, 0.0)).norm() < ROUNDING);
        assert!((f.continuous_response(1000.0).norm() - 0.5f64.sqrt()).abs() < ROUNDING);
        assert!((f.continuous_response(1000.0).arg() + PI / 2.0).abs() < ROUNDING);
        assert!(f.discrete_response(1250.0).norm() < 1e-9, "zero at Nyquist");
        for freq_hz in [0.5, 5.0, 100.0, 600.0, 1200.0] {
            let warped_hz = (PI * freq_hz * DT_S).tan() / (PI * DT_S);
            let d = f.discrete_response(freq_hz);
            let c = f.continuous_response(warped_hz);
            assert!((d - c).norm() < ROUNDING, "{freq_hz} Hz: {d} vs {c}");
        }
    }

    #[test]
    fn same_seed_same_output_different_seed_differs() {
        let run = |seed: u64| {
            let mut acc = sensor(&cfg(20e-6), seed);
            (0..200)
                .flat_map(|k| {
                    let mut kin = at_rest(Matrix3::identity());
                    kin.acceleration_m_per_s2.z = (0.01 * k as f64).sin();
                    acc.sample(&kin)
                        .voltage_v
                        .map(f64::to_bits)
                        .iter()
                        .copied()
                        .collect::<Vec<_>>()
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(9), run(9));
        assert_ne!(run(9), run(10));
        let mut acc = sensor(&cfg(20e-6), 9);
        let a = acc.sample(&at_rest(Matrix3::identity()));
        acc.reset();
        assert_eq!(a, acc.sample(&at_rest(Matrix3::identity())));
    }

    #[test]
    fn adc_clips_at_its_range() {
        let mut acc = sensor(&cfg(0.0), 0);
        let mut kin = at_rest(Matrix3::identity());
        kin.acceleration_m_per_s2.x = 200.0; // 20.4 V on channel x
        let r = acc.sample(&kin);
        assert!(
            r.adc_saturated && (r.voltage_v.x - 10.0).abs() < 1e-12,
            "{r:?}"
        );
    }

    #[test]
    fn rejects_bad_configuration() {
        let mut c = cfg(0.0);
        c.sensitivity_mv_per_m_s2[1][0] = f64::NAN;
        let m = c.validate("a.toml").expect_err("NaN").to_string();
        assert!(
            m.contains("accelerometer.sensitivity_mv_per_m_s2[1][0]") && m.contains("y output"),
            "{m}"
        );
        let mut c = cfg(0.0);
        c.sensitivity_mv_per_m_s2[2][2] = -98.0;
        let m = c.validate("a.toml").expect_err("negative").to_string();
        assert!(m.contains("[2][2]") && m.contains("positive"), "{m}");
        let mut c = cfg(0.0);
        c.adc_bits = 40;
        assert!(Accelerometer::new(&c, DT_S, Vector3::zeros(), 0).is_err());
        assert!(Accelerometer::new(&cfg(0.0), f64::NAN, Vector3::zeros(), 0).is_err());
    }
}
