//! Simulated instruments: slider encoders, the laser interferometer and the triaxial accelerometer.
//!
//! Each instrument turns the plant's true state into what the real sensor would report: quantised,
//! filtered and noisy. The caller samples every instrument once per servo period `dt_s` (default
//! 0.4 ms, 2500 Hz) and passes `dt_s` at construction; no instrument carries its own rate.
//!
//! The configuration is `assets/instruments.toml`, loaded with serde (unknown fields rejected) and
//! validated once; a copy is built in ([`InstrumentsConfig::default_config`]). Noise is seeded: one
//! experiment seed gives each noisy instrument its own seed through [`instrument_seed`], and the same
//! seed gives the same readings bit for bit (on one build: `SmallRng`'s stream is not promised across
//! `rand` versions or between 32- and 64-bit targets). Frames: NOTATION.md.

mod accelerometer;
mod encoder;
mod interferometer;

pub use accelerometer::{
    Accelerometer, AccelerometerConfig, AccelerometerReading, Butterworth2,
    specific_force_in_sensor,
};
pub use encoder::{
    Encoder, EncoderConfig, EncoderReading, Encoders, EncodersReading, quantise_position,
};
pub use interferometer::{Interferometer, InterferometerConfig, InterferometerReading};

use nalgebra::{Matrix3, Vector3, Vector6};
use rand_distr::Normal;
use serde::{Deserialize, Serialize};
use sim_model::DescriptionError;
use sim_model::description::{parse_toml, read_text};
use std::path::Path;

/// The built-in instrument configuration.
pub const DEFAULT_INSTRUMENTS_TOML: &str = include_str!("../../../../assets/instruments.toml");
/// The name the built-in configuration is reported under.
pub const DEFAULT_INSTRUMENTS_NAME: &str = "assets/instruments.toml (built in)";
/// The name errors use for a configuration built in code rather than read from a file.
pub const IN_CODE_NAME: &str = "instrument configuration (built in code)";

/// Odd 64-bit constant of the seed mixing: 2^64 / golden ratio (the Fibonacci-hashing multiplier),
/// so that consecutive indices flip about half of the seed's bits.
pub const SEED_MIX: u64 = 0x9E37_79B9_7F4A_7C15;
/// Seed index of the interferometer in [`instrument_seed`].
pub const INTERFEROMETER_SEED_INDEX: u64 = 1;
/// Seed index of the accelerometer in [`instrument_seed`].
pub const ACCELEROMETER_SEED_INDEX: u64 = 2;

/// Tolerance on |axis| = 1 for a measurement axis: far above f64 rounding of a hand-typed unit
/// vector (about 1e-16), far below a typo (which changes the length by more than 1e-3). Same as the
/// platform description's rail directions.
const UNIT_VECTOR_TOLERANCE: f64 = 1e-9;

/// Errors of the instruments: a configuration that cannot be loaded or used, with file and field.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum InstrumentsError {
    /// The file cannot be read or parsed, or a field is wrong: the same errors, with file, field or
    /// line:column, as the platform description's.
    #[error(transparent)]
    Description(#[from] DescriptionError),
    /// The sample interval given to the encoders or the accelerometer is not positive and finite.
    #[error("instruments: the sample interval must be positive and finite, found {dt_s} s")]
    InvalidPeriod {
        /// The interval given (s).
        dt_s: f64,
    },
    /// A noise level the normal distribution refuses (one that is not finite), said as a field
    /// refused by validation is; the distribution's error is the source. The instruments validate
    /// their configuration first, so this is not expected in practice.
    #[error("{file}: field `{field}`: {source}")]
    Noise {
        /// The configuration's name ([`IN_CODE_NAME`] from the instruments' constructors).
        file: String,
        /// The field's path, e.g. `accelerometer.noise_std_v`.
        field: String,
        /// The distribution's error.
        #[source]
        source: rand_distr::NormalError,
    },
}

/// The seed of instrument `index` derived from one experiment seed:
/// `experiment_seed ^ (index * SEED_MIX)` (wrapping). `SmallRng::seed_from_u64` expands it with
/// SplitMix64, so seeds that differ in any bit give unrelated streams.
pub fn instrument_seed(experiment_seed: u64, index: u64) -> u64 {
    experiment_seed ^ index.wrapping_mul(SEED_MIX)
}

/// The true motion of the platform, filled by the plant each servo period; all in the base frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PlatformKinematics {
    /// Platform origin p (m).
    pub position_m: Vector3<f64>,
    /// Rotation R, platform frame to base frame.
    pub rotation: Matrix3<f64>,
    /// Velocity of the platform origin (m/s).
    pub velocity_m_per_s: Vector3<f64>,
    /// Angular velocity omega (rad/s).
    pub angular_velocity_rad_s: Vector3<f64>,
    /// Acceleration of the platform origin a (m/s^2).
    pub acceleration_m_per_s2: Vector3<f64>,
    /// Angular acceleration omega_dot (rad/s^2).
    pub angular_acceleration_rad_s2: Vector3<f64>,
}

impl PlatformKinematics {
    /// The platform held still at position `position_m` (m, base) with rotation `rotation`.
    pub fn at_rest(position_m: Vector3<f64>, rotation: Matrix3<f64>) -> Self {
        Self {
            position_m,
            rotation,
            velocity_m_per_s: Vector3::zeros(),
            angular_velocity_rad_s: Vector3::zeros(),
            acceleration_m_per_s2: Vector3::zeros(),
            angular_acceleration_rad_s2: Vector3::zeros(),
        }
    }

    /// Acceleration of a point fixed on the platform (m/s^2, base frame):
    /// a + omega_dot x (R r) + omega x (omega x (R r)), with r in the platform frame (m).
    pub fn point_acceleration_in_base_m_s2(
        &self,
        point_in_platform_m: &Vector3<f64>,
    ) -> Vector3<f64> {
        let arm_m = self.rotation * point_in_platform_m;
        let w = &self.angular_velocity_rad_s;
        self.acceleration_m_per_s2
            + self.angular_acceleration_rad_s2.cross(&arm_m)
            + w.cross(&w.cross(&arm_m))
    }
}

/// Position of a point fixed on the platform in the base frame (m): p + R r, r in the platform frame.
pub fn mount_point_in_base_m(
    rotation: &Matrix3<f64>,
    position_m: &Vector3<f64>,
    mount_in_platform_m: &Vector3<f64>,
) -> Vector3<f64> {
    position_m + rotation * mount_in_platform_m
}

/// All instrument parameters, as in `assets/instruments.toml`; validated when loaded.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InstrumentsConfig {
    /// The six slider encoders, all alike (`[encoder]`).
    pub encoder: EncoderConfig,
    /// The laser interferometer (`[interferometer]`).
    pub interferometer: InterferometerConfig,
    /// The triaxial accelerometer on the platform (`[accelerometer]`).
    pub accelerometer: AccelerometerConfig,
}

impl InstrumentsConfig {
    /// The built-in configuration (a copy of assets/instruments.toml).
    pub fn default_config() -> Result<Self, InstrumentsError> {
        Self::from_toml_str(DEFAULT_INSTRUMENTS_TOML, DEFAULT_INSTRUMENTS_NAME)
    }

    /// The default instruments by the shipped-file rule ([`sim_model::files::local_copy`]):
    /// `assets/instruments.toml` under the working directory when there, else the built-in copy;
    /// with the name messages and records give it.
    pub fn shipped() -> Result<(Self, String), InstrumentsError> {
        match sim_model::files::local_copy("assets/instruments.toml") {
            Some(path) => Ok((Self::load(&path)?, path.display().to_string())),
            None => Ok((
                Self::default_config()?,
                DEFAULT_INSTRUMENTS_NAME.to_string(),
            )),
        }
    }

    /// Loads and validates an instrument file.
    pub fn load(path: &Path) -> Result<Self, InstrumentsError> {
        let (text, source) = read_text(path)?;
        Self::from_toml_str(&text, &source)
    }

    /// Parses and validates a configuration; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, InstrumentsError> {
        let cfg: Self = parse_toml(text, source)?;
        cfg.validate(source)?;
        Ok(cfg)
    }

    /// Checks every field; errors name `source`, the field and what is wrong.
    pub fn validate(&self, source: &str) -> Result<(), InstrumentsError> {
        self.encoder.validate(source)?;
        self.interferometer.validate(source)?;
        self.accelerometer.validate(source)
    }
}

/// All instruments of one experiment, seeded from one experiment seed.
#[derive(Clone, Debug)]
pub struct Instruments {
    /// The six slider encoders (no noise, so no seed).
    pub encoders: Encoders,
    /// The laser interferometer, seeded with [`INTERFEROMETER_SEED_INDEX`].
    pub interferometer: Interferometer,
    /// The triaxial accelerometer, seeded with [`ACCELEROMETER_SEED_INDEX`].
    pub accelerometer: Accelerometer,
}

/// One servo period's readings of all instruments.
#[derive(Clone, Debug, PartialEq)]
pub struct InstrumentsReading {
    /// The six encoders' positions and velocity estimates.
    pub encoders: EncodersReading,
    /// The interferometer's signals and displacement; NaN from [`Instruments::sample_encoders`].
    pub interferometer: InterferometerReading,
    /// The accelerometer's specific force and channel voltages; NaN from
    /// [`Instruments::sample_encoders`].
    pub accelerometer: AccelerometerReading,
}

impl Instruments {
    /// Builds every instrument for sampling every `dt_s`; `gravity_m_per_s2` is the description's
    /// gravity (base frame), the noise seeds come from `experiment_seed` via [`instrument_seed`].
    pub fn new(
        cfg: &InstrumentsConfig,
        dt_s: f64,
        gravity_m_per_s2: Vector3<f64>,
        experiment_seed: u64,
    ) -> Result<Self, InstrumentsError> {
        Ok(Self {
            encoders: Encoders::new(&cfg.encoder, dt_s)?,
            interferometer: Interferometer::new(
                &cfg.interferometer,
                instrument_seed(experiment_seed, INTERFEROMETER_SEED_INDEX),
            )?,
            accelerometer: Accelerometer::new(
                &cfg.accelerometer,
                dt_s,
                gravity_m_per_s2,
                instrument_seed(experiment_seed, ACCELEROMETER_SEED_INDEX),
            )?,
        })
    }

    /// Samples every instrument once: true slider positions (m) and true platform motion in.
    pub fn sample(
        &mut self,
        q_true_m: &Vector6<f64>,
        platform: &PlatformKinematics,
    ) -> InstrumentsReading {
        InstrumentsReading {
            encoders: self.encoders.sample(q_true_m),
            interferometer: self.interferometer.sample_platform(platform),
            accelerometer: self.accelerometer.sample(platform),
        }
    }

    /// Samples the encoders only: the interferometer and the accelerometer read NaN (a tracking
    /// run that needs no calibration instruments, at a fraction of the cost: the interferometer's
    /// fringe counter takes up to thousands of looks per period at speed).
    pub fn sample_encoders(&mut self, q_true_m: &Vector6<f64>) -> InstrumentsReading {
        InstrumentsReading {
            encoders: self.encoders.sample(q_true_m),
            interferometer: InterferometerReading {
                i: f64::NAN,
                q: f64::NAN,
                displacement_m: f64::NAN,
            },
            accelerometer: AccelerometerReading {
                specific_force_in_sensor_m_s2: Vector3::repeat(f64::NAN),
                voltage_v: Vector3::repeat(f64::NAN),
                adc_saturated: false,
            },
        }
    }

    /// Back to the state after construction (noise streams restart from their seeds).
    pub fn reset(&mut self) {
        self.encoders.reset();
        self.interferometer.reset();
        self.accelerometer.reset();
    }
}

fn invalid(file: &str, field: &str, problem: String) -> InstrumentsError {
    InstrumentsError::Description(DescriptionError::Invalid {
        file: file.to_string(),
        field: field.to_string(),
        problem,
    })
}

/// Zero-mean normal noise of standard deviation `std` for `field` of the configuration built in
/// code: none when `std` is not positive, an error (the distribution's, kept) when it is not finite.
fn normal_noise(field: &str, std: f64) -> Result<Option<Normal<f64>>, InstrumentsError> {
    if std > 0.0 {
        Normal::new(0.0, std)
            .map(Some)
            .map_err(|source| InstrumentsError::Noise {
                file: IN_CODE_NAME.to_string(),
                field: field.to_string(),
                source,
            })
    } else {
        Ok(None)
    }
}

fn check_period(dt_s: f64) -> Result<(), InstrumentsError> {
    if dt_s > 0.0 && dt_s.is_finite() {
        Ok(())
    } else {
        Err(InstrumentsError::InvalidPeriod { dt_s })
    }
}

fn check_positive(file: &str, field: &str, value: f64) -> Result<(), InstrumentsError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            file,
            field,
            format!("expected a positive number, found {value}"),
        ))
    }
}

fn check_non_negative(file: &str, field: &str, value: f64) -> Result<(), InstrumentsError> {
    if value >= 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            file,
            field,
            format!("expected zero or a positive number, found {value}"),
        ))
    }
}

fn check_finite(file: &str, field: &str, values: &[f64]) -> Result<(), InstrumentsError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(invalid(
            file,
            &format!("{field}[{i}]"),
            format!("expected a finite number, found {}", values[i]),
        )),
        None => Ok(()),
    }
}

fn check_unit(file: &str, field: &str, v: &[f64; 3]) -> Result<(), InstrumentsError> {
    check_finite(file, field, v)?;
    let norm = Vector3::from(*v).norm();
    if (norm - 1.0).abs() > UNIT_VECTOR_TOLERANCE {
        return Err(invalid(
            file,
            field,
            format!("expected a unit vector, found {v:?} of length {norm}"),
        ));
    }
    Ok(())
}

fn check_bits(file: &str, field: &str, bits: u32) -> Result<(), InstrumentsError> {
    if (2..=32).contains(&bits) {
        Ok(())
    } else {
        Err(invalid(
            file,
            field,
            format!("expected 2 to 32 bits, found {bits}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_model::kinematics::{accel_from_pose_rates, rotation, twist_from_pose_rates};

    fn with_edit(from: &str, to: &str) -> Result<InstrumentsConfig, InstrumentsError> {
        assert!(
            DEFAULT_INSTRUMENTS_TOML.contains(from),
            "test edit {from:?} not in the default file"
        );
        InstrumentsConfig::from_toml_str(
            &DEFAULT_INSTRUMENTS_TOML.replacen(from, to, 1),
            "edited.toml",
        )
    }

    fn message(r: Result<InstrumentsConfig, InstrumentsError>) -> String {
        match r {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn default_config_loads() {
        let cfg = InstrumentsConfig::default_config().expect("built-in configuration");
        assert_eq!(cfg.encoder.resolution_m, 0.1e-6);
        assert_eq!(cfg.interferometer.wavelength_m, 632.8e-9);
        assert_eq!(cfg.accelerometer.sensitivity_mv_per_m_s2[2][2], 98.0);
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("does-not-exist.toml");
        assert!(matches!(
            InstrumentsConfig::load(&path),
            Err(InstrumentsError::Description(DescriptionError::Io { .. }))
        ));
    }

    #[test]
    fn validation_errors_name_the_field() {
        let m = message(with_edit(
            "axis_in_base = [0.0, 0.0, 1.0]",
            "axis_in_base = [0.0, 0.1, 1.0]",
        ));
        assert!(
            m.contains("edited.toml") && m.contains("interferometer.axis_in_base"),
            "{m}"
        );
        assert!(m.contains("unit vector"), "{m}");
        let m = message(with_edit("resolution_m = 1.0e-7", "resolution_m = -1.0e-7"));
        assert!(
            m.contains("encoder.resolution_m") && m.contains("-0.0000001"),
            "{m}"
        );
        let m = message(with_edit("[0.4, 102.0, 0.6]", "[nan, 102.0, 0.6]"));
        assert!(
            m.contains("accelerometer.sensitivity_mv_per_m_s2[1][0]") && m.contains("finite"),
            "{m}"
        );
    }

    /// What the instruments can be (issue 15, item 10): an encoder of 1e300 m or 1 cm per count,
    /// an ADC range of 1e-9 V (every reading saturated) or one below the output at rest, and one
    /// of 1 kV, each refused with the field and numbers.
    #[test]
    fn instruments_that_cannot_be_are_refused() {
        for (from, to, field, why) in [
            (
                "resolution_m = 1.0e-7",
                "resolution_m = 1.0e300",
                "encoder.resolution_m",
                "from 1e-12 m to 1e-3 m",
            ),
            (
                "resolution_m = 1.0e-7",
                "resolution_m = 0.01",
                "encoder.resolution_m",
                "found 0.01 m",
            ),
            (
                "adc_range_v = 10.0",
                "adc_range_v = 1.0e-9",
                "accelerometer.adc_range_v",
                "above the output at rest",
            ),
            (
                "adc_range_v = 10.0",
                "adc_range_v = 0.5",
                "accelerometer.adc_range_v",
                "found 0.5 V",
            ),
            (
                "adc_range_v = 10.0",
                "adc_range_v = 1000.0",
                "accelerometer.adc_range_v",
                "at most 100 V",
            ),
        ] {
            let m = message(with_edit(from, to));
            assert!(m.contains(field) && m.contains(why), "{to}: {m}");
        }
    }

    #[test]
    fn parse_error_has_line_and_column() {
        let m = message(with_edit(
            "velocity_filter_hz = 500.0",
            "velocity_filter_hz = 500.0\nvelocity_filtre_hz = 1.0",
        ));
        let line = DEFAULT_INSTRUMENTS_TOML
            .lines()
            .position(|l| l.starts_with("velocity_filter_hz"))
            .expect("filter line")
            + 2;
        assert!(
            m.starts_with(&format!("edited.toml:{line}:1:")) && m.contains("velocity_filtre_hz"),
            "{m}"
        );
    }

    #[test]
    fn seeds_are_mixed_per_instrument() {
        assert_eq!(instrument_seed(42, 0), 42);
        assert_eq!(instrument_seed(42, 1), 42 ^ SEED_MIX);
        assert_ne!(
            instrument_seed(7, INTERFEROMETER_SEED_INDEX),
            instrument_seed(7, ACCELEROMETER_SEED_INDEX)
        );
    }

    /// Point acceleration by the rigid-body formula against a second central difference of p + R r.
    #[test]
    fn point_acceleration_matches_finite_difference() {
        // Step of the central difference (s): truncation ~h^2 |x''''| ~ 1e-8, rounding
        // ~eps |x| / h^2 ~ 2e-16 x 0.6 / 1e-8 ~ 1e-8, so agreement to 1e-6 m/s^2 is a real check.
        const H_S: f64 = 1e-4;
        const TOLERANCE_M_S2: f64 = 1e-6;
        let pose = |t: f64| {
            Vector6::new(
                0.01 * (3.0 * t).sin(),
                0.02 * (2.0 * t).cos(),
                0.6 + 0.005 * t * t,
                0.1 * (2.0 * t).sin(),
                0.05 * t,
                0.2 * t.cos(),
            )
        };
        let rate = |t: f64| {
            Vector6::new(
                0.03 * (3.0 * t).cos(),
                -0.04 * (2.0 * t).sin(),
                0.01 * t,
                0.2 * (2.0 * t).cos(),
                0.05,
                -0.2 * t.sin(),
            )
        };
        let acc = |t: f64| {
            Vector6::new(
                -0.09 * (3.0 * t).sin(),
                -0.08 * (2.0 * t).cos(),
                0.01,
                -0.4 * (2.0 * t).sin(),
                0.0,
                -0.2 * t.cos(),
            )
        };
        let r = Vector3::new(0.1, -0.05, 0.045);
        let point = |t: f64| {
            let x = pose(t);
            mount_point_in_base_m(
                &rotation(&x.fixed_rows::<3>(3).into_owned()),
                &x.fixed_rows::<3>(0).into_owned(),
                &r,
            )
        };
        for t in [0.0, 0.7, 2.3] {
            let (x, xd, xdd) = (pose(t), rate(t), acc(t));
            let twist = twist_from_pose_rates(&x, &xd);
            let twist_dot = accel_from_pose_rates(&x, &xd, &xdd);
            let kin = PlatformKinematics {
                position_m: x.fixed_rows::<3>(0).into_owned(),
                rotation: rotation(&x.fixed_rows::<3>(3).into_owned()),
                velocity_m_per_s: twist.fixed_rows::<3>(0).into_owned(),
                angular_velocity_rad_s: twist.fixed_rows::<3>(3).into_owned(),
                acceleration_m_per_s2: twist_dot.fixed_rows::<3>(0).into_owned(),
                angular_acceleration_rad_s2: twist_dot.fixed_rows::<3>(3).into_owned(),
            };
            let formula = kin.point_acceleration_in_base_m_s2(&r);
            let fd = (point(t + H_S) - 2.0 * point(t) + point(t - H_S)) / (H_S * H_S);
            assert!(
                (formula - fd).norm() < TOLERANCE_M_S2,
                "t = {t}: {formula:?} vs {fd:?}"
            );
        }
    }

    #[test]
    fn bundle_samples_and_resets_identically() {
        let cfg = InstrumentsConfig::default_config().expect("built-in configuration");
        let g = Vector3::new(0.0, 0.0, -9.81);
        let mut all = Instruments::new(&cfg, 0.4e-3, g, 5).expect("instruments");
        let run = |all: &mut Instruments| {
            (0..50)
                .map(|k| {
                    let t = k as f64 * 0.4e-3;
                    let mut kin = PlatformKinematics::at_rest(
                        Vector3::new(0.0, 0.0, 0.6 + 1e-3 * (30.0 * t).sin()),
                        Matrix3::identity(),
                    );
                    kin.acceleration_m_per_s2.z = -0.9 * (30.0 * t).sin();
                    all.sample(&Vector6::repeat(1e-3 * t), &kin)
                })
                .collect::<Vec<_>>()
        };
        let first = run(&mut all);
        all.reset();
        assert_eq!(first, run(&mut all));
        assert!(Instruments::new(&cfg, -1.0, g, 5).is_err());
    }

    /// A noise level the distribution refuses keeps the distribution's error as the source, in
    /// the words of a field refused by validation; none is asked for a level that is not positive.
    #[test]
    fn refused_noise_keeps_the_distribution_error_as_the_source() {
        use std::error::Error as _;
        let field = "accelerometer.noise_std_v";
        let Err(e) = normal_noise(field, f64::INFINITY) else {
            panic!("an infinite noise level was taken");
        };
        let bad = rand_distr::NormalError::BadVariance;
        assert_eq!(
            e.to_string(),
            invalid(IN_CODE_NAME, field, bad.to_string()).to_string()
        );
        assert_eq!(
            e.source()
                .and_then(|s| s.downcast_ref::<rand_distr::NormalError>()),
            Some(&bad),
            "{e:?}"
        );
        assert!(matches!(normal_noise(field, 0.0), Ok(None)));
        assert!(matches!(normal_noise(field, f64::NAN), Ok(None)));
        assert!(matches!(normal_noise(field, 1e-3), Ok(Some(_))));
    }
}
