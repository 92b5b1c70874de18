//! Homodyne laser interferometer with a fringe counter, measuring one platform point along one axis.
//!
//! Model: s is the displacement of the mounting point along the measurement axis (base frame) since
//! the first sample. Double pass: the optical phase is phi = 4 pi n s / lambda. The detector gives the
//! quadrature signals I = cos(phi) + noise and Q = sin(phi) + noise (noise: Gaussian, a fraction of the
//! signal amplitude); the receiver takes atan2(Q, I), unwraps it against the previous phase (adding the
//! multiple of 2 pi that keeps the step within +-pi) and reports s = phi_unwrapped lambda / (4 pi n).
//!
//! Fringe counter: unwrapping only works while the phase moves less than pi between two looks, i.e.
//! the point moves less than lambda / (4n) = 0.158 um. Sampled at the servo rate (2500 Hz) that would
//! cap the speed at 0.4 mm/s, while a real receiver counts fringes at MHz rates. So each call
//! subdivides the motion since the previous call by linear interpolation into substeps of at most
//! lambda / (8n) (a phase step of pi / 2, half the unwrap limit, leaving room for noise), draws the
//! noisy signals and unwraps at every substep, and reports the last. The cost is one substep per
//! 79 nm of travel: about 5000 per sample at 1 m/s and 2500 Hz.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use super::{
    IN_CODE_NAME, InstrumentsError, PlatformKinematics, check_finite, check_non_negative,
    check_positive, check_unit, invalid, mount_point_in_base_m, normal_noise,
};

/// Largest phase step (rad) the fringe counter allows between two looks: half of the +-pi an unwrap
/// resolves, so quadrature noise up to ~pi/2 of phase per look still counts the right fringe.
const MAX_SUBSTEP_PHASE_RAD: f64 = PI / 2.0;
/// Substeps allowed per sample: 1e7 x 79 nm = 0.79 m per sample (2000 m/s at 2500 Hz), far beyond
/// any platform motion. A jump beyond it (a plant blow-up) loses fringes, like a real receiver past
/// its slew rate, instead of stalling the simulation.
const MAX_SUBSTEPS_PER_SAMPLE: f64 = 1e7;

/// Parameters of the interferometer.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InterferometerConfig {
    /// Vacuum wavelength of the laser (m). Default 632.8e-9 (He-Ne).
    pub wavelength_m: f64,
    /// Refractive index of the air in the beam path. Default 1.0 (the real 1.00027 would scale every
    /// reading by 2.7e-4; left out for simplicity, set it to include it).
    pub air_refractive_index: f64,
    /// Unit measurement axis in the base frame: s grows when the point moves along it.
    pub axis_in_base: [f64; 3],
    /// Mounting point of the reflector, platform frame (m).
    pub mount_in_platform_m: [f64; 3],
    /// Standard deviation of the additive noise on I and Q, as a fraction of the signal amplitude.
    pub quadrature_noise_std: f64,
}

impl InterferometerConfig {
    /// Checks every field; errors name `file` and `interferometer.<field>`.
    pub fn validate(&self, file: &str) -> Result<(), InstrumentsError> {
        check_positive(file, "interferometer.wavelength_m", self.wavelength_m)?;
        let n = self.air_refractive_index;
        if !(n >= 1.0 && n.is_finite()) {
            return Err(invalid(
                file,
                "interferometer.air_refractive_index",
                format!("expected a refractive index of at least 1, found {n}"),
            ));
        }
        check_unit(file, "interferometer.axis_in_base", &self.axis_in_base)?;
        check_finite(
            file,
            "interferometer.mount_in_platform_m",
            &self.mount_in_platform_m,
        )?;
        check_non_negative(
            file,
            "interferometer.quadrature_noise_std",
            self.quadrature_noise_std,
        )
    }
}

/// One interferometer sample: the quadrature signals (dimensionless) and the displacement (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InterferometerReading {
    /// In-phase signal cos(phi) + noise of the last fringe-counter look.
    pub i: f64,
    /// Quadrature signal sin(phi) + noise of the last look.
    pub q: f64,
    /// Measured displacement of the mounting point along the axis since the first sample (m).
    pub displacement_m: f64,
}

/// The interferometer's receiver state and noise stream.
#[derive(Clone, Debug)]
pub struct Interferometer {
    axis_in_base: Vector3<f64>,
    mount_in_platform_m: Vector3<f64>,
    /// Optical phase per metre of displacement, 4 pi n / lambda (rad/m).
    phase_per_m: f64,
    noise: Option<Normal<f64>>,
    seed: u64,
    rng: SmallRng,
    /// The mounting point at the first sample (m, base); None before it.
    reference_in_base_m: Option<Vector3<f64>>,
    /// True displacement at the previous sample (m), where the next interpolation starts.
    previous_true_m: f64,
    unwrapped_phase_rad: f64,
}

impl Interferometer {
    /// An interferometer whose noise stream starts from `seed`.
    pub fn new(cfg: &InterferometerConfig, seed: u64) -> Result<Self, InstrumentsError> {
        cfg.validate(IN_CODE_NAME)?;
        let noise = normal_noise(
            "interferometer.quadrature_noise_std",
            cfg.quadrature_noise_std,
        )?;
        Ok(Self {
            axis_in_base: Vector3::from(cfg.axis_in_base),
            mount_in_platform_m: Vector3::from(cfg.mount_in_platform_m),
            phase_per_m: 4.0 * PI * cfg.air_refractive_index / cfg.wavelength_m,
            noise,
            seed,
            rng: SmallRng::seed_from_u64(seed),
            reference_in_base_m: None,
            previous_true_m: 0.0,
            unwrapped_phase_rad: 0.0,
        })
    }

    /// The reflector's mounting point, platform frame (m).
    pub fn mount_in_platform_m(&self) -> Vector3<f64> {
        self.mount_in_platform_m
    }

    /// Back to the state after construction: no reference point, noise stream from the seed.
    pub fn reset(&mut self) {
        self.rng = SmallRng::seed_from_u64(self.seed);
        self.reference_in_base_m = None;
        self.previous_true_m = 0.0;
        self.unwrapped_phase_rad = 0.0;
    }

    /// Samples the reflector on the platform: its base-frame position is p + R mount.
    pub fn sample_platform(&mut self, platform: &PlatformKinematics) -> InterferometerReading {
        let point = mount_point_in_base_m(
            &platform.rotation,
            &platform.position_m,
            &self.mount_in_platform_m,
        );
        self.sample(&point)
    }

    /// Samples with the reflector at `point_in_base_m` (m, base frame). The first call sets the zero.
    /// A non-finite point gives a NaN displacement and leaves the counter as it was.
    pub fn sample(&mut self, point_in_base_m: &Vector3<f64>) -> InterferometerReading {
        if !point_in_base_m.iter().all(|c| c.is_finite()) {
            return InterferometerReading {
                i: f64::NAN,
                q: f64::NAN,
                displacement_m: f64::NAN,
            };
        }
        let Some(reference) = self.reference_in_base_m else {
            // Counter zeroed at the first look: the phase starts from atan2 of the noisy signals at
            // phi = 0, i.e. at 0 up to the noise.
            self.reference_in_base_m = Some(*point_in_base_m);
            self.previous_true_m = 0.0;
            let (i, q) = self.signals(0.0);
            self.unwrapped_phase_rad = q.atan2(i);
            return self.reading(i, q);
        };
        let true_m = self.axis_in_base.dot(&(point_in_base_m - reference));
        let step_m = true_m - self.previous_true_m;
        let substeps = (step_m.abs() * self.phase_per_m / MAX_SUBSTEP_PHASE_RAD)
            .ceil()
            .clamp(1.0, MAX_SUBSTEPS_PER_SAMPLE) as u64;
        let (mut i, mut q) = (1.0, 0.0);
        for j in 1..=substeps {
            let s_m = self.previous_true_m + step_m * (j as f64 / substeps as f64);
            (i, q) = self.signals(self.phase_per_m * s_m);
            // Standard unwrap: the multiple of 2 pi that keeps the step within +-pi.
            let step_rad = q.atan2(i) - self.unwrapped_phase_rad;
            self.unwrapped_phase_rad += step_rad - 2.0 * PI * (step_rad / (2.0 * PI)).round();
        }
        self.previous_true_m = true_m;
        self.reading(i, q)
    }

    /// The detector's quadrature pair at optical phase `phase_rad`, with noise.
    fn signals(&mut self, phase_rad: f64) -> (f64, f64) {
        let (sin, cos) = phase_rad.sin_cos();
        match &self.noise {
            Some(normal) => (
                cos + normal.sample(&mut self.rng),
                sin + normal.sample(&mut self.rng),
            ),
            None => (cos, sin),
        }
    }

    fn reading(&self, i: f64, q: f64) -> InterferometerReading {
        InterferometerReading {
            i,
            q,
            displacement_m: self.unwrapped_phase_rad / self.phase_per_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    const DT_S: f64 = 0.4e-3;

    fn cfg(noise: f64) -> InterferometerConfig {
        InterferometerConfig {
            wavelength_m: 632.8e-9,
            air_refractive_index: 1.0,
            axis_in_base: [0.0, 0.0, 1.0],
            mount_in_platform_m: [0.0, 0.0, 0.045],
            quadrature_noise_std: noise,
        }
    }

    /// Samples a vertical motion z(t) of the platform for `n` servo periods; returns (truth, reading).
    fn run(ifm: &mut Interferometer, n: usize, z_m: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
        (0..n)
            .map(|k| {
                let t = k as f64 * DT_S;
                let kin = PlatformKinematics::at_rest(
                    Vector3::new(0.0, 0.0, z_m(t)),
                    Matrix3::identity(),
                );
                let r = ifm.sample_platform(&kin);
                (z_m(t) - z_m(0.0), r.displacement_m)
            })
            .collect()
    }

    #[test]
    fn recovers_a_1_mm_5_hz_sine_to_a_nanometre() {
        // The bound; with no noise the error is f64 rounding of a ~2e4 rad phase (~1e-18 m).
        const TOLERANCE_M: f64 = 1e-9;
        let mut ifm = Interferometer::new(&cfg(0.0), 1).expect("interferometer");
        let samples = run(&mut ifm, 2500, |t| 0.6 + 1e-3 * (2.0 * PI * 5.0 * t).sin());
        let worst = samples
            .iter()
            .map(|(t, m)| (t - m).abs())
            .fold(0.0, f64::max);
        assert!(worst < TOLERANCE_M, "worst error {worst} m");
    }

    #[test]
    fn tracks_1_m_per_s_without_fringe_loss() {
        // 0.4 mm per sample is 1264 fringes; one lost fringe would show as lambda / 2 = 316 nm.
        const TOLERANCE_M: f64 = 1e-9;
        let mut ifm = Interferometer::new(&cfg(1e-3), 3).expect("interferometer");
        let samples = run(&mut ifm, 100, |t| 0.5 + 1.0 * t);
        let (truth, measured) = samples[99];
        assert!((truth - 99.0 * DT_S).abs() < 1e-12);
        // Noise 1e-3 of amplitude is ~1e-3 rad of phase, 5e-11 m: far below the tolerance.
        let worst = samples
            .iter()
            .map(|(t, m)| (t - m).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < TOLERANCE_M,
            "worst {worst} m, last {measured} vs {truth}"
        );
    }

    #[test]
    fn off_axis_motion_and_rotation_use_the_mounting_point() {
        let mut c = cfg(0.0);
        c.axis_in_base = [1.0, 0.0, 0.0];
        let mut ifm = Interferometer::new(&c, 1).expect("interferometer");
        let at_home = PlatformKinematics::at_rest(Vector3::new(0.0, 0.0, 0.6), Matrix3::identity());
        ifm.sample_platform(&at_home);
        // Rotating by 0.01 rad about y moves the point 0.045 m above the origin by 0.045 sin(0.01) in x;
        // a 1 mm shift in y is off axis and not seen.
        let tilted = PlatformKinematics::at_rest(
            Vector3::new(0.0, 1e-3, 0.6),
            sim_model::kinematics::rotation(&Vector3::new(0.0, 0.01, 0.0)),
        );
        let r = ifm.sample_platform(&tilted);
        assert!(
            (r.displacement_m - 0.045 * 0.01f64.sin()).abs() < 1e-12,
            "{r:?}"
        );
        assert!(
            ifm.sample(&Vector3::new(f64::NAN, 0.0, 0.0))
                .displacement_m
                .is_nan()
        );
    }

    #[test]
    fn same_seed_gives_identical_output_with_noise() {
        let motion = |t: f64| 0.6 + 2e-3 * (2.0 * PI * 3.0 * t).sin();
        let bits = |seed: u64| {
            let mut ifm = Interferometer::new(&cfg(1e-2), seed).expect("interferometer");
            run(&mut ifm, 500, motion)
                .iter()
                .map(|(_, m)| m.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(11), bits(11));
        assert_ne!(bits(11), bits(12));
        let mut ifm = Interferometer::new(&cfg(1e-2), 11).expect("interferometer");
        let first = run(&mut ifm, 50, motion);
        ifm.reset();
        assert_eq!(first, run(&mut ifm, 50, motion));
    }

    #[test]
    fn rejects_bad_configuration() {
        let mut c = cfg(0.0);
        c.air_refractive_index = 0.9;
        let m = Interferometer::new(&c, 0).expect_err("n < 1").to_string();
        assert!(m.contains("interferometer.air_refractive_index"), "{m}");
        let mut c = cfg(0.0);
        c.mount_in_platform_m[2] = f64::INFINITY;
        let m = c
            .validate("x.toml")
            .expect_err("infinite mount")
            .to_string();
        assert!(m.contains("interferometer.mount_in_platform_m[2]"), "{m}");
    }
}
