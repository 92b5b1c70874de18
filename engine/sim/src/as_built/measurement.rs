//! The calibration laboratory as built: the error sources of a sensitivity measured by laser
//! interferometry (ISO 16063-11 method 3) on this machine, each a [`Quantity`] (the laboratory's
//! estimate and its standard uncertainty, k = 1), and the physics two of them need: the refractive
//! index of air ([`air_refractive_index`], Edlen's equation as updated by Birch and Downs) and the
//! floor's acceleration noise ([`ground_acceleration_psd`], Peterson's low- and high-noise models).
//!
//! The estimate is also what the simulated world is: a run applies every source at its `value`
//! (`sim_lab::calibration::chain`), and the laboratory corrects for the same value, so the
//! corrected sensitivity is right up to the noise, and the budget carries each `u`. A test draws
//! worlds from the uncertainties instead, to check that the budget covers them.
//!
//! A rig file states them in its `[measurement]` table (`assets/rigs/ideal.toml` lists each field
//! with its meaning); absent fields take [`MeasurementSources::ideal`]'s values: every source at the
//! value that changes nothing, with zero uncertainty, so that the budget holds only the noise.

use serde::{Deserialize, Serialize};

/// A quantity as a laboratory knows it: its best estimate and that estimate's standard
/// uncertainty (k = 1), in the unit of the field's name. Drawn as a normal distribution.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Quantity {
    /// The best estimate: a run applies it and the laboratory corrects for it.
    pub value: f64,
    /// The estimate's standard uncertainty (k = 1), in the same unit; 0 when the file omits it.
    #[serde(default)]
    pub u: f64,
}

impl Quantity {
    /// A value known exactly.
    pub const fn exact(value: f64) -> Quantity {
        Quantity { value, u: 0.0 }
    }
}

/// The frame that carries the mechanism's rails and the interferometer, as one lumped body on
/// its feet: the sliders' and the platform's reaction forces shake it, and the floor moves it.
/// The interferometer stands on it and sees the platform relative to it; the accelerometer feels
/// the frame's acceleration too.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Frame {
    /// Mass of the frame and everything rigidly on it (kg).
    pub mass_kg: Quantity,
    /// Stiffness of its feet on the floor, each of the three translations alike (N/m).
    pub stiffness_n_per_m: Quantity,
    /// Damping ratio of the mode this mass and stiffness make (dimensionless).
    pub damping_ratio: Quantity,
}

/// Every error source of the calibration, with the laboratory's knowledge of it. SI units, except
/// where the field's name says otherwise (degrees Celsius, percent of relative humidity).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasurementSources {
    // --- motion
    /// The platform's tilt that the laboratory's estimate misses, per metre of displacement
    /// amplitude (rad/m): the tilt is estimated from the encoders by the drawing's forward
    /// kinematics and its gravity coupling corrected; the machine's geometric deviations leave
    /// this much. Couples g times the tilt into a horizontal axis (relative error g k / w^2).
    pub tilt_model_rad_per_m: Quantity,
    /// The sensor's transverse sensitivity ratio (fraction of the main sensitivity), towards each
    /// of the two transverse axes; multiplies the platform's transverse motion.
    pub transverse_sensitivity: Quantity,
    // --- interferometer
    /// Angle between the beam and the excitation axis (rad), in each of the two planes: the
    /// interferometer reads the displacement times its cosine.
    pub beam_misalignment_rad: Quantity,
    /// The laser's vacuum wavelength against its nominal value, relative.
    pub wavelength_relative: Quantity,
    /// Air in the beam path: temperature (degrees Celsius), pressure (Pa), relative humidity (%);
    /// the laboratory computes the refractive index from them by [`air_refractive_index`].
    pub air_temperature_c: Quantity,
    /// Air pressure in the beam path (Pa).
    pub air_pressure_pa: Quantity,
    /// Relative humidity of the air in the beam path (%).
    pub air_humidity_percent: Quantity,
    /// Residual periodic nonlinearity after a Heydemann correction (m): the displacement error
    /// at the first and second harmonic of the fringe phase, each in phase and in quadrature.
    pub periodic_nonlinearity_m: Quantity,
    // --- acquisition
    /// Gain of the accelerometer's acquisition channel against its nominal, relative.
    pub channel_gain_relative: Quantity,
    /// Delay of the accelerometer's samples against the interferometer's (s).
    pub time_skew_s: Quantity,
    /// The acquisition's time base against true time, relative; the frequency is taken from it.
    pub time_base_relative: Quantity,
    // --- base
    /// The frame under the mechanism and the interferometer; absent: rigid and fixed.
    pub frame: Option<Frame>,
    /// The floor's acceleration noise between Peterson's models, in decibels: 0 is the new low-noise
    /// model, 1 the new high-noise model (each translation alike); absent: a still floor.
    pub ground_noise_level: Option<f64>,
    // --- sensor
    /// The sensor's sensitivity change per kelvin away from its reference temperature (1/K).
    pub temperature_coefficient_per_k: Quantity,
    /// The sensor's temperature during the calibration (degrees Celsius).
    pub sensor_temperature_c: Quantity,
    /// The temperature the calibrated sensitivity refers to (degrees Celsius; ISO 16063-11: 23).
    pub reference_temperature_c: f64,
    /// The sensor's axes against the platform's (rad), about each of the two transverse axes.
    pub mounting_misalignment_rad: Quantity,
}

impl Default for MeasurementSources {
    fn default() -> Self {
        MeasurementSources::ideal()
    }
}

impl MeasurementSources {
    /// Every source at the value that changes nothing, known exactly.
    pub fn ideal() -> MeasurementSources {
        let zero = Quantity::exact(0.0);
        MeasurementSources {
            tilt_model_rad_per_m: zero,
            transverse_sensitivity: zero,
            beam_misalignment_rad: zero,
            wavelength_relative: zero,
            air_temperature_c: Quantity::exact(20.0),
            air_pressure_pa: Quantity::exact(101_325.0),
            air_humidity_percent: Quantity::exact(50.0),
            periodic_nonlinearity_m: zero,
            channel_gain_relative: zero,
            time_skew_s: zero,
            time_base_relative: zero,
            frame: None,
            ground_noise_level: None,
            temperature_coefficient_per_k: zero,
            sensor_temperature_c: Quantity::exact(23.0),
            reference_temperature_c: 23.0,
            mounting_misalignment_rad: zero,
        }
    }

    /// The sources as (field name, quantity), frame included, in the order of the struct.
    pub fn quantities(&self) -> Vec<(&'static str, Quantity)> {
        let mut q = vec![
            ("tilt_model_rad_per_m", self.tilt_model_rad_per_m),
            ("transverse_sensitivity", self.transverse_sensitivity),
            ("beam_misalignment_rad", self.beam_misalignment_rad),
            ("wavelength_relative", self.wavelength_relative),
            ("air_temperature_c", self.air_temperature_c),
            ("air_pressure_pa", self.air_pressure_pa),
            ("air_humidity_percent", self.air_humidity_percent),
            ("periodic_nonlinearity_m", self.periodic_nonlinearity_m),
            ("channel_gain_relative", self.channel_gain_relative),
            ("time_skew_s", self.time_skew_s),
            ("time_base_relative", self.time_base_relative),
            (
                "temperature_coefficient_per_k",
                self.temperature_coefficient_per_k,
            ),
            ("sensor_temperature_c", self.sensor_temperature_c),
            ("mounting_misalignment_rad", self.mounting_misalignment_rad),
        ];
        if let Some(f) = &self.frame {
            q.push(("frame.mass_kg", f.mass_kg));
            q.push(("frame.stiffness_n_per_m", f.stiffness_n_per_m));
            q.push(("frame.damping_ratio", f.damping_ratio));
        }
        q
    }

    /// Checks every field: finite values and uncertainties, uncertainties not negative, and each
    /// value in its physical range. The error is (field, problem).
    pub fn check(&self) -> Result<(), (String, String)> {
        self.check_motion_and_interferometer()?;
        self.check_acquisition_and_sensor()?;
        if let Some(f) = &self.frame {
            check_frame(f)?;
        }
        if let Some(level) = self.ground_noise_level
            && !(level.is_finite() && (0.0..=1.0).contains(&level))
        {
            return Err((
                "measurement.ground_noise_level".into(),
                format!(
                    "expected 0 (Peterson's low-noise model) to 1 (his high-noise model), found {level}"
                ),
            ));
        }
        Ok(())
    }

    /// Checks the motion's sources (tilt, transverse sensitivity) and the interferometer's (beam,
    /// wavelength, air, periodic nonlinearity), in the order of the struct.
    fn check_motion_and_interferometer(&self) -> Result<(), (String, String)> {
        range(
            "tilt_model_rad_per_m",
            self.tilt_model_rad_per_m,
            -1.0,
            1.0,
            "rad/m",
        )?;
        range(
            "transverse_sensitivity",
            self.transverse_sensitivity,
            -0.5,
            0.5,
            "(a fraction of the main sensitivity)",
        )?;
        range(
            "beam_misalignment_rad",
            self.beam_misalignment_rad,
            -0.1,
            0.1,
            "rad",
        )?;
        range(
            "wavelength_relative",
            self.wavelength_relative,
            -1e-3,
            1e-3,
            "(relative)",
        )?;
        range(
            "air_temperature_c",
            self.air_temperature_c,
            -40.0,
            100.0,
            "degrees Celsius",
        )?;
        range(
            "air_pressure_pa",
            self.air_pressure_pa,
            10_000.0,
            150_000.0,
            "Pa",
        )?;
        range(
            "air_humidity_percent",
            self.air_humidity_percent,
            0.0,
            100.0,
            "% relative humidity",
        )?;
        range(
            "periodic_nonlinearity_m",
            self.periodic_nonlinearity_m,
            -1e-6,
            1e-6,
            "m",
        )
    }

    /// Checks the acquisition's sources (channel gain, time skew, time base) and the sensor's
    /// (temperature coefficient, temperatures, mounting), in the order of the struct.
    fn check_acquisition_and_sensor(&self) -> Result<(), (String, String)> {
        range(
            "channel_gain_relative",
            self.channel_gain_relative,
            -0.5,
            0.5,
            "(relative)",
        )?;
        range("time_skew_s", self.time_skew_s, -0.01, 0.01, "s")?;
        range(
            "time_base_relative",
            self.time_base_relative,
            -1e-2,
            1e-2,
            "(relative)",
        )?;
        range(
            "temperature_coefficient_per_k",
            self.temperature_coefficient_per_k,
            -0.1,
            0.1,
            "1/K",
        )?;
        range(
            "sensor_temperature_c",
            self.sensor_temperature_c,
            -60.0,
            150.0,
            "degrees Celsius",
        )?;
        let t_ref = Quantity::exact(self.reference_temperature_c);
        range(
            "reference_temperature_c",
            t_ref,
            -60.0,
            150.0,
            "degrees Celsius",
        )?;
        range(
            "mounting_misalignment_rad",
            self.mounting_misalignment_rad,
            -0.1,
            0.1,
            "rad",
        )
    }
}

/// Checks the frame's mass, stiffness and damping ratio, and that a draw at 3 u of its mass and
/// stiffness stays a physical frame.
fn check_frame(f: &Frame) -> Result<(), (String, String)> {
    range("frame.mass_kg", f.mass_kg, 1.0, 1e7, "kg")?;
    range(
        "frame.stiffness_n_per_m",
        f.stiffness_n_per_m,
        1e3,
        1e13,
        "N/m",
    )?;
    // Draws of the damping ratio below zero are taken as zero.
    within("frame.damping_ratio", f.damping_ratio, 0.0, 10.0, "", 0.0)?;
    // A draw at 3 u must stay a physical frame.
    for (name, q) in [
        ("frame.mass_kg", f.mass_kg),
        ("frame.stiffness_n_per_m", f.stiffness_n_per_m),
    ] {
        if q.u * 3.0 >= q.value {
            return Err((
                format!("measurement.{name}.u"),
                format!(
                    "expected a standard uncertainty below a third of the value ({}), found {}",
                    q.value, q.u
                ),
            ));
        }
    }
    Ok(())
}

/// Checks the field `name`: its value in `lo` to `hi` (in `unit`), its uncertainty finite and not
/// negative, and the value +- `spread` u within the same range.
fn within(
    name: &str,
    q: Quantity,
    lo: f64,
    hi: f64,
    unit: &str,
    spread: f64,
) -> Result<(), (String, String)> {
    if !(q.value.is_finite() && q.value >= lo && q.value <= hi) {
        return Err((
            format!("measurement.{name}.value"),
            format!("expected {lo} to {hi} {unit}, found {:?}", q.value),
        ));
    }
    if !(q.u.is_finite() && q.u >= 0.0) {
        return Err((
            format!("measurement.{name}.u"),
            format!(
                "expected a standard uncertainty of zero or more, found {:?}",
                q.u
            ),
        ));
    }
    if q.value - spread * q.u < lo || q.value + spread * q.u > hi {
        return Err((
            format!("measurement.{name}.u"),
            format!(
                "expected a standard uncertainty that keeps value +- 3 u within {lo} to {hi} {unit}, found {:?}",
                q.u
            ),
        ));
    }
    Ok(())
}

/// [`within`] at a spread of 3 u: the value and every draw within 3 u of it must lie in the
/// field's physical range, so that the Monte Carlo never evaluates a meaningless world.
fn range(name: &str, q: Quantity, lo: f64, hi: f64, unit: &str) -> Result<(), (String, String)> {
    within(name, q, lo, hi, unit, 3.0)
}

/// Saturation vapour pressure of water over a flat surface (Pa) at `temperature_c`, by the
/// IAPWS-IF97 saturation equation (the form the NIST engineering metrology toolbox uses).
pub fn saturation_vapour_pressure_pa(temperature_c: f64) -> f64 {
    const K: [f64; 10] = [
        1.167_052_145_28e3,
        -7.242_131_670_32e5,
        -1.707_384_694_01e1,
        1.202_082_470_25e4,
        -3.232_555_032_23e6,
        1.491_510_861_35e1,
        -4.823_265_736_16e3,
        4.051_134_054_21e5,
        -2.385_555_756_78e-1,
        6.501_753_484_48e2,
    ];
    let t = temperature_c + 273.15;
    let omega = t + K[8] / (t - K[9]);
    let a = omega * omega + K[0] * omega + K[1];
    let b = K[2] * omega * omega + K[3] * omega + K[4];
    let c = K[5] * omega * omega + K[6] * omega + K[7];
    let x = -b + (b * b - 4.0 * a * c).sqrt();
    1e6 * (2.0 * c / x).powi(4)
}

/// Refractive index of air for light of vacuum wavelength `wavelength_m`, by Edlen's equation as
/// updated by Birch and Downs (Metrologia 30, 155 (1993) and 31, 315 (1994)): dispersion of
/// standard dry air, the temperature and pressure term, and the water-vapour term from the
/// relative humidity through [`saturation_vapour_pressure_pa`]. Valid for ordinary laboratory air
/// (about 10-30 degrees Celsius, 80-120 kPa); about 1e-8 from the measured index there.
pub fn air_refractive_index(
    wavelength_m: f64,
    temperature_c: f64,
    pressure_pa: f64,
    humidity_percent: f64,
) -> f64 {
    // sigma^2: the vacuum wavenumber in 1/um, squared.
    let sigma2 = (1e-6 / wavelength_m).powi(2);
    let n_s = 1e-8 * (8342.54 + 2_406_147.0 / (130.0 - sigma2) + 15_998.0 / (38.9 - sigma2));
    let t = temperature_c;
    let p = pressure_pa;
    let n_tp =
        p * n_s / 96_095.43 * (1.0 + 1e-8 * (0.601 - 0.009_72 * t) * p) / (1.0 + 0.003_661 * t);
    let vapour_pa = humidity_percent / 100.0 * saturation_vapour_pressure_pa(t);
    1.0 + n_tp - vapour_pa * (3.7345 - 0.0401 * sigma2) * 1e-10
}

/// Peterson's (1993, USGS open-file report 93-322) model of the Earth's background noise:
/// acceleration power spectral density in dB re 1 (m/s^2)^2/Hz as A + B log10(period), piecewise;
/// (period from (s), A, B).
const NLNM: [(f64, f64, f64); 21] = [
    (0.10, -162.36, 5.64),
    (0.17, -166.70, 0.00),
    (0.40, -170.00, -8.30),
    (0.80, -166.40, 28.90),
    (1.24, -168.60, 52.48),
    (2.40, -159.98, 29.81),
    (4.30, -141.10, 0.00),
    (5.00, -71.36, -99.77),
    (6.00, -97.26, -66.49),
    (10.00, -132.18, -31.57),
    (12.00, -205.27, 36.16),
    (15.60, -37.65, -104.33),
    (21.90, -114.37, -47.10),
    (31.60, -160.58, -16.28),
    (45.00, -187.50, 0.00),
    (70.00, -216.47, 15.70),
    (101.00, -185.00, 0.00),
    (154.00, -168.34, -7.61),
    (328.00, -217.43, 11.90),
    (600.00, -258.28, 26.60),
    (10_000.00, -346.88, 48.75),
];
const NHNM: [(f64, f64, f64); 11] = [
    (0.10, -108.73, -17.23),
    (0.22, -150.34, -80.50),
    (0.32, -122.31, -23.87),
    (0.80, -116.85, 32.51),
    (3.80, -108.48, 18.08),
    (4.60, -74.66, -32.95),
    (6.30, 0.66, -127.18),
    (7.90, -93.37, -22.42),
    (15.40, 73.54, -162.98),
    (20.00, -151.52, 10.01),
    (354.80, -206.66, 31.63),
];

fn peterson_db(model: &[(f64, f64, f64)], period_s: f64) -> f64 {
    // Beyond the models' 0.1 s (10 Hz), the 0.1 s value: the floor's noise there depends on the
    // building, not on the Earth, and the calibration band ends at 5 Hz.
    let p = period_s.clamp(model[0].0, 1e5);
    let (_, a, b) = model
        .iter()
        .rev()
        .find(|(from, _, _)| p >= *from)
        .copied()
        .unwrap_or(model[0]);
    a + b * p.log10()
}

/// One-sided acceleration power spectral density of the floor at `freq_hz` ((m/s^2)^2/Hz), each
/// translation alike: Peterson's low-noise (`level` 0) and high-noise (`level` 1) models
/// interpolated in decibels.
pub fn ground_acceleration_psd(freq_hz: f64, level: f64) -> f64 {
    let period = 1.0 / freq_hz;
    let db = (1.0 - level) * peterson_db(&NLNM, period) + level * peterson_db(&NHNM, period);
    10f64.powf(db / 10.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HE_NE_M: f64 = 632.991e-9;

    /// The saturation pressure at two tabulated points (IAPWS: 2339.2 Pa at 20 C, 101.418 kPa at
    /// the normal boiling point 99.974 C), to 0.1 %.
    #[test]
    fn saturation_pressure_matches_the_steam_tables() {
        assert!((saturation_vapour_pressure_pa(20.0) / 2339.2 - 1.0).abs() < 1e-3);
        assert!((saturation_vapour_pressure_pa(99.974) / 101_325.0 - 1.0).abs() < 1e-3);
    }

    /// Edlen's index for a He-Ne laser in laboratory air is about 2.71e-4 above 1, and its
    /// sensitivities are the textbook ones (Estler, Appl. Opt. 24, 808 (1985)): -0.93e-6 per
    /// kelvin, +2.7e-9 per pascal, -8.5e-9 per percent of humidity at 20 C, each to 5 %. These are
    /// finite differences of the equation, against numbers it was not written from.
    #[test]
    fn refractive_index_of_air_and_its_sensitivities() {
        let n = |t: f64, p: f64, h: f64| air_refractive_index(HE_NE_M, t, p, h);
        let n0 = n(20.0, 101_325.0, 50.0);
        assert!((n0 - 1.0 - 2.714e-4).abs() < 3e-7, "{:e}", n0 - 1.0);
        let dt = (n(20.5, 101_325.0, 50.0) - n(19.5, 101_325.0, 50.0)) / 1.0;
        let dp = (n(20.0, 101_425.0, 50.0) - n(20.0, 101_225.0, 50.0)) / 200.0;
        let dh = (n(20.0, 101_325.0, 55.0) - n(20.0, 101_325.0, 45.0)) / 10.0;
        assert!((dt / -0.93e-6 - 1.0).abs() < 0.05, "dn/dT {dt:e}");
        assert!((dp / 2.7e-9 - 1.0).abs() < 0.05, "dn/dp {dp:e}");
        assert!((dh / -8.5e-9 - 1.0).abs() < 0.05, "dn/dRH {dh:e}");
        // Vacuum: no air, no index.
        assert!((air_refractive_index(HE_NE_M, 20.0, 0.0, 0.0) - 1.0).abs() < 1e-15);
    }

    /// Peterson's models are continuous across their segments (to the table's rounding, 1.5 dB):
    /// a mistyped coefficient would jump by tens of decibels. At 1 s they read -166.4 and
    /// -116.85 dB, and the high-noise model lies above the low one everywhere in the band.
    #[test]
    fn peterson_models_are_continuous_and_ordered() {
        for model in [&NLNM[..], &NHNM[..]] {
            for w in model.windows(2) {
                let p = w[1].0;
                let below = w[0].1 + w[0].2 * p.log10();
                let above = w[1].1 + w[1].2 * p.log10();
                assert!((below - above).abs() < 1.5, "at {p} s: {below} vs {above}");
            }
        }
        assert!((peterson_db(&NLNM, 1.0) + 166.4).abs() < 1e-9);
        assert!((peterson_db(&NHNM, 1.0) + 116.85).abs() < 1e-9);
        for f in [0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 50.0] {
            let (lo, hi) = (
                ground_acceleration_psd(f, 0.0),
                ground_acceleration_psd(f, 1.0),
            );
            let mid = ground_acceleration_psd(f, 0.5);
            assert!(
                hi > lo && (mid / (lo * hi).sqrt() - 1.0).abs() < 1e-12,
                "{f} Hz"
            );
        }
    }

    fn problem(s: &MeasurementSources) -> (String, String) {
        match s.check() {
            Err(e) => e,
            Ok(()) => panic!("accepted: {s:?}"),
        }
    }

    #[test]
    fn checks_name_the_field() {
        assert!(MeasurementSources::ideal().check().is_ok());
        let mut s = MeasurementSources::ideal();
        s.air_pressure_pa.value = f64::NAN;
        assert_eq!(problem(&s).0, "measurement.air_pressure_pa.value");
        let mut s = MeasurementSources::ideal();
        s.time_skew_s.u = -1.0;
        assert_eq!(problem(&s).0, "measurement.time_skew_s.u");
        // A draw at 3 u would leave the physical range: refused, not evaluated.
        let mut s = MeasurementSources::ideal();
        s.time_skew_s.u = 0.005;
        let (field, why) = problem(&s);
        assert!(
            field == "measurement.time_skew_s.u" && why.contains("+- 3 u"),
            "{why}"
        );
        let mut s = MeasurementSources::ideal();
        s.ground_noise_level = Some(2.0);
        assert!(problem(&s).1.contains("high-noise"));
        let mut s = MeasurementSources::ideal();
        s.frame = Some(Frame {
            mass_kg: Quantity {
                value: 500.0,
                u: 200.0,
            },
            stiffness_n_per_m: Quantity::exact(5e7),
            damping_ratio: Quantity::exact(0.05),
        });
        assert_eq!(problem(&s).0, "measurement.frame.mass_kg.u");
    }
}
