//! The uncertainty budget of one calibration point: the measurement model (the complex
//! sensitivity as a function of the observation and every input quantity), its evaluation by
//! sensitivity coefficients (GUM, with the second-order term of GUM 5.1.2 for inputs whose first
//! derivative vanishes, as the cosine errors') and by Monte Carlo over all inputs at once (GUM
//! Supplement 1: seeded, the number of trials chosen by the caller).
//!
//! The model inverts [`super::world::chain`] source by source, in phasors:
//!
//! ```text
//! D  = (D_obs - sum_i e_i P_i - N_d) (n_lab / n(T, p, RH)) (1 + d_lambda) / (cos b1 cos b2)
//! w  = w_lab (1 + d_tb)
//! A  = -w^2 D                                    the platform's acceleration on the frame
//! A_f = -w^2 R / (k - m w^2 + j w c)             the frame's, from the reaction force R
//! F  = A + A_f + H_g N_g + G_fk + g kappa D        H_g = (k + j w c) / (k - m w^2 + j w c)
//! F_s = F cos d1 cos d2 + sin d1 F_t2 - sin d2 F_t1 + T1 F_t1 + T2 F_t2
//! U  = (U_obs - N_u) e^(j w tau) / ((1 + gain) (1 + alpha (T_s - T_ref)))
//! S  = U / F_s
//! ```
//!
//! D_obs, U_obs are the observed phasors, P_i the periodic error's basis, G_fk the gravity coupling
//! of the tilt estimated from the encoders, F_t the transverse specific forces from the channels;
//! N_d, N_u, N_g the noise phasors (zero estimate, standard uncertainty sqrt(2/N) sigma per part
//! for white noise, sqrt(S(f)/T) for the floor).

use nalgebra::Complex;
use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, StandardNormal};
use sim_plant::as_built::MeasurementSources;
use sim_plant::as_built::measurement::{air_refractive_index, ground_acceleration_psd};
use std::f64::consts::PI;

use super::observe::Observation;

/// Groups of inputs, one row of the budget each.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Group {
    /// The tilt the laboratory's estimate from the encoders misses, coupling gravity into a
    /// horizontal main axis (an exact zero when the main axis is z).
    Tilt,
    /// The sensor's transverse sensitivity towards the two transverse axes, times the platform's
    /// transverse motion.
    Transverse,
    /// The interferometer beam's misalignment to the excitation axis in two planes (its cosine
    /// error).
    BeamAlignment,
    /// The laser's vacuum wavelength against its nominal value.
    Wavelength,
    /// The air's temperature, pressure and humidity, through the refractive index (Edlen).
    Air,
    /// The interferometer's residual periodic nonlinearity at the first and second harmonic of
    /// the fringe phase, each in phase and in quadrature.
    Nonlinearity,
    /// The accelerometer acquisition channel's gain.
    ChannelGain,
    /// The delay of the accelerometer's samples against the interferometer's.
    TimeSkew,
    /// The acquisition's time base, through the excitation frequency.
    TimeBase,
    /// The frame under the rails (mass, stiffness, damping ratio), moved by the mechanism's
    /// reaction force; exact zeros when no frame is stated.
    Frame,
    /// The floor's acceleration near f (Peterson's models), in phase and in quadrature.
    Ground,
    /// The sensor's temperature coefficient and its temperature against the reference.
    Temperature,
    /// The sensor's mounting misalignment about the two transverse axes.
    Mounting,
    /// The main channel's noise and vibration near f that the interferometer does not see (type A,
    /// from neighbouring frequencies; the sensor's white noise when too few were seen).
    AccelerometerNoise,
    /// The interferometer's displacement noise, in phase and in quadrature.
    InterferometerNoise,
}

impl Group {
    /// Every group, in the budget's row order.
    pub const ALL: [Group; 15] = [
        Group::Tilt,
        Group::Transverse,
        Group::BeamAlignment,
        Group::Wavelength,
        Group::Air,
        Group::Nonlinearity,
        Group::ChannelGain,
        Group::TimeSkew,
        Group::TimeBase,
        Group::Frame,
        Group::Ground,
        Group::Temperature,
        Group::Mounting,
        Group::AccelerometerNoise,
        Group::InterferometerNoise,
    ];

    /// The name in metrics (`budget_<name>_relative`).
    pub fn name(self) -> &'static str {
        match self {
            Group::Tilt => "tilt",
            Group::Transverse => "transverse",
            Group::BeamAlignment => "beam_alignment",
            Group::Wavelength => "wavelength",
            Group::Air => "air",
            Group::Nonlinearity => "nonlinearity",
            Group::ChannelGain => "channel_gain",
            Group::TimeSkew => "time_skew",
            Group::TimeBase => "time_base",
            Group::Frame => "frame",
            Group::Ground => "ground",
            Group::Temperature => "temperature",
            Group::Mounting => "mounting",
            Group::AccelerometerNoise => "accelerometer_noise",
            Group::InterferometerNoise => "interferometer_noise",
        }
    }

    /// What the row is, for tables.
    pub fn label(self) -> &'static str {
        match self {
            Group::Tilt => "tilt-gravity coupling (tilt model)",
            Group::Transverse => "transverse motion x transverse sensitivity",
            Group::BeamAlignment => "beam alignment (cosine error)",
            Group::Wavelength => "laser wavelength",
            Group::Air => "refractive index of air (T, p, RH; Edlen)",
            Group::Nonlinearity => "interferometer periodic nonlinearity",
            Group::ChannelGain => "acquisition channel gain",
            Group::TimeSkew => "time skew accelerometer/interferometer",
            Group::TimeBase => "acquisition time base",
            Group::Frame => "frame motion (mass, stiffness, damping)",
            Group::Ground => "floor motion (ground noise)",
            Group::Temperature => "sensor temperature coefficient",
            Group::Mounting => "sensor mounting orientation",
            Group::AccelerometerNoise => "noise and vibration near f (type A)",
            Group::InterferometerNoise => "interferometer noise",
        }
    }
}

// Indices of the inputs in the model's vector.
const TILT: usize = 0;
const T1: usize = 1;
const T2: usize = 2;
const B1: usize = 3;
const B2: usize = 4;
const WL: usize = 5;
const AT: usize = 6;
const AP: usize = 7;
const AH: usize = 8;
const P0: usize = 9;
const GAIN: usize = 13;
const SKEW: usize = 14;
const TB: usize = 15;
const ALPHA: usize = 16;
const TS: usize = 17;
const M1: usize = 18;
const M2: usize = 19;
const FM: usize = 20;
const FK: usize = 21;
const FZ: usize = 22;
const NU: usize = 23;
const ND: usize = 25;
const NG: usize = 27;
/// Number of inputs.
pub const INPUTS: usize = 29;

/// One input quantity of the model: its name, its group, estimate and standard uncertainty.
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    /// What the input is, as the budget's lines name it (`tilt model`, `air pressure`, ...).
    pub name: &'static str,
    /// The budget row it counts in.
    pub group: Group,
    /// Its estimate, in `unit`; zero for a noise phasor's part.
    pub estimate: f64,
    /// Its standard uncertainty, in `unit`; zero when known exactly.
    pub u: f64,
    /// Its unit as tables print it (`rad/m`, `degrees C`, `m/s^2`, ...); empty for a ratio.
    pub unit: &'static str,
}

/// The noise the instruments add, per sample: the accelerometer channel's (V, its noise and its
/// ADC's quantisation together), the interferometer's displacement (m), and the floor's level
/// between Peterson's models (None: a still floor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Standard deviation of the accelerometer channel per sample (V), its ADC's quantisation
    /// included.
    pub voltage_v: f64,
    /// Standard deviation of the interferometer's displacement per sample (m).
    pub displacement_m: f64,
    /// The floor's noise level between Peterson's low-noise (0) and high-noise (1) models; None:
    /// a still floor.
    pub ground_level: Option<f64>,
}

/// The inputs of a point, in the model's order.
pub fn inputs(s: &MeasurementSources, obs: &Observation, noise: &Noise) -> Vec<Input> {
    let mut list = motion_inputs(s, obs);
    list.extend(channel_inputs(s));
    list.extend(noise_inputs(obs, noise));
    list
}

/// An input whose estimate and standard uncertainty are the quantity `x`'s.
fn quantity(
    name: &'static str,
    group: Group,
    unit: &'static str,
    x: sim_plant::as_built::Quantity,
) -> Input {
    Input {
        name,
        group,
        estimate: x.value,
        u: x.u,
        unit,
    }
}

/// The inputs that act on the observed motion and the specific force, `TILT` to the periodic
/// error's (`P0` + 3): the tilt model, the transverse sensitivities, the beam's misalignments, the
/// wavelength, the air and the periodic error.
fn motion_inputs(s: &MeasurementSources, obs: &Observation) -> Vec<Input> {
    let tilt = if obs.main == 2 {
        // Gravity couples into the vertical axis only at second order in the tilt.
        sim_plant::as_built::Quantity::exact(0.0)
    } else {
        s.tilt_model_rad_per_m
    };
    vec![
        quantity("tilt model", Group::Tilt, "rad/m", tilt),
        quantity(
            "transverse sensitivity, first axis",
            Group::Transverse,
            "",
            s.transverse_sensitivity,
        ),
        quantity(
            "transverse sensitivity, second axis",
            Group::Transverse,
            "",
            s.transverse_sensitivity,
        ),
        quantity(
            "beam misalignment, first plane",
            Group::BeamAlignment,
            "rad",
            s.beam_misalignment_rad,
        ),
        quantity(
            "beam misalignment, second plane",
            Group::BeamAlignment,
            "rad",
            s.beam_misalignment_rad,
        ),
        quantity("wavelength", Group::Wavelength, "", s.wavelength_relative),
        quantity(
            "air temperature",
            Group::Air,
            "degrees C",
            s.air_temperature_c,
        ),
        quantity("air pressure", Group::Air, "Pa", s.air_pressure_pa),
        quantity("air humidity", Group::Air, "%", s.air_humidity_percent),
        quantity(
            "periodic error, cos phase",
            Group::Nonlinearity,
            "m",
            s.periodic_nonlinearity_m,
        ),
        quantity(
            "periodic error, sin phase",
            Group::Nonlinearity,
            "m",
            s.periodic_nonlinearity_m,
        ),
        quantity(
            "periodic error, cos 2 phase",
            Group::Nonlinearity,
            "m",
            s.periodic_nonlinearity_m,
        ),
        quantity(
            "periodic error, sin 2 phase",
            Group::Nonlinearity,
            "m",
            s.periodic_nonlinearity_m,
        ),
    ]
}

/// The inputs of the acquisition, the sensor and the frame, `GAIN` to `FZ`: channel gain, time
/// skew, time base, the temperature coefficient and the sensor's temperature, the mounting and the
/// frame's mass, stiffness and damping ratio (exact zeros when no frame is stated).
fn channel_inputs(s: &MeasurementSources) -> Vec<Input> {
    let frame = s.frame.unwrap_or(sim_plant::as_built::Frame {
        mass_kg: sim_plant::as_built::Quantity::exact(0.0),
        stiffness_n_per_m: sim_plant::as_built::Quantity::exact(0.0),
        damping_ratio: sim_plant::as_built::Quantity::exact(0.0),
    });
    vec![
        quantity(
            "channel gain",
            Group::ChannelGain,
            "",
            s.channel_gain_relative,
        ),
        quantity("time skew", Group::TimeSkew, "s", s.time_skew_s),
        quantity("time base", Group::TimeBase, "", s.time_base_relative),
        quantity(
            "temperature coefficient",
            Group::Temperature,
            "1/K",
            s.temperature_coefficient_per_k,
        ),
        quantity(
            "sensor temperature",
            Group::Temperature,
            "degrees C",
            s.sensor_temperature_c,
        ),
        quantity(
            "mounting, first axis",
            Group::Mounting,
            "rad",
            s.mounting_misalignment_rad,
        ),
        quantity(
            "mounting, second axis",
            Group::Mounting,
            "rad",
            s.mounting_misalignment_rad,
        ),
        quantity("frame mass", Group::Frame, "kg", frame.mass_kg),
        quantity(
            "frame stiffness",
            Group::Frame,
            "N/m",
            frame.stiffness_n_per_m,
        ),
        quantity("frame damping ratio", Group::Frame, "", frame.damping_ratio),
    ]
}

/// The noise inputs, `NU` to `NG` + 1, each with a zero estimate: the accelerometer channel's
/// noise near f (V), the interferometer's (m) and the floor's acceleration (m/s^2), each in phase
/// and in quadrature.
fn noise_inputs(obs: &Observation, noise: &Noise) -> Vec<Input> {
    let white = 2f64.sqrt() / (obs.samples.max(1) as f64).sqrt();
    // The main channel's noise at f: observed at the neighbouring frequencies (type A), never
    // below what the sensor's own white noise gives (type B) when too few neighbours were seen.
    let accelerometer_u = if obs.noise_bins >= 4 {
        obs.noise_v
    } else {
        white * noise.voltage_v
    };
    let ground_u = noise.ground_level.map_or(0.0, |l| {
        (ground_acceleration_psd(obs.freq_hz, l) / obs.window_s.max(f64::MIN_POSITIVE)).sqrt()
    });
    let zero = |name, group, unit, u| Input {
        name,
        group,
        estimate: 0.0,
        u,
        unit,
    };
    vec![
        zero(
            "noise near f, in phase",
            Group::AccelerometerNoise,
            "V",
            accelerometer_u,
        ),
        zero(
            "noise near f, quadrature",
            Group::AccelerometerNoise,
            "V",
            accelerometer_u,
        ),
        zero(
            "interferometer noise, in phase",
            Group::InterferometerNoise,
            "m",
            white * noise.displacement_m,
        ),
        zero(
            "interferometer noise, quadrature",
            Group::InterferometerNoise,
            "m",
            white * noise.displacement_m,
        ),
        zero(
            "floor acceleration, in phase",
            Group::Ground,
            "m/s^2",
            ground_u,
        ),
        zero(
            "floor acceleration, quadrature",
            Group::Ground,
            "m/s^2",
            ground_u,
        ),
    ]
}

/// The measurement model of one point.
#[derive(Clone, Debug)]
pub struct Model<'a> {
    /// The point's observed phasors.
    pub obs: &'a Observation,
    /// The refractive index the laboratory assumed (from its estimates of the air).
    pub n_lab: f64,
    /// The laser's nominal vacuum wavelength (m), for the refractive index of the drawn air.
    pub wavelength_m: f64,
    /// The temperature the sensitivity refers to (degrees Celsius), as the sources state it.
    pub reference_temperature_c: f64,
    /// Whether a frame is modelled (else the base is rigid and follows the floor).
    pub frame: bool,
}

impl<'a> Model<'a> {
    /// The model of a laboratory that knows `sources`, for a laser of vacuum wavelength
    /// `wavelength_m`: the index it assumed from its estimates of the air, its reference
    /// temperature, and a frame if it states one.
    pub fn for_laboratory(
        obs: &'a Observation,
        sources: &MeasurementSources,
        wavelength_m: f64,
    ) -> Model<'a> {
        Model {
            obs,
            n_lab: air_refractive_index(
                wavelength_m,
                sources.air_temperature_c.value,
                sources.air_pressure_pa.value,
                sources.air_humidity_percent.value,
            ),
            wavelength_m,
            reference_temperature_c: sources.reference_temperature_c,
            frame: sources.frame.is_some(),
        }
    }

    /// The complex sensitivity (V/(m/s^2)) for input values `x` (in [`inputs`]' order).
    pub fn eval(&self, x: &[f64]) -> Complex<f64> {
        let o = self.obs;
        let c = |re: f64, im: f64| Complex::new(re, im);
        let periodic: Complex<f64> = (0..4).map(|i| o.periodic[i] * x[P0 + i]).sum();
        let n = air_refractive_index(self.wavelength_m, x[AT], x[AP], x[AH]);
        let d =
            (o.displacement_m - periodic - c(x[ND], x[ND + 1])) * (self.n_lab / n) * (1.0 + x[WL])
                / (x[B1].cos() * x[B2].cos());
        let w = 2.0 * PI * o.freq_hz * (1.0 + x[TB]);
        let a = d * -(w * w);
        let ground = c(x[NG], x[NG + 1]);
        let (a_frame, ground_through) = if self.frame {
            let (m, k) = (x[FM], x[FK]);
            let damping = 2.0 * x[FZ] * (k * m).abs().sqrt();
            let den = c(k - m * w * w, w * damping);
            (
                o.reaction_n[o.main] * -(w * w) / den,
                c(k, w * damping) / den * ground,
            )
        } else {
            (c(0.0, 0.0), ground)
        };
        let f =
            a + a_frame + ground_through + o.tilt_estimate_m_s2 + d * (o.gravity_m_s2 * x[TILT]);
        let [f1, f2] = o.transverse_m_s2;
        let fs = f * (x[M1].cos() * x[M2].cos()) + f2 * x[M1].sin() - f1 * x[M2].sin()
            + f1 * x[T1]
            + f2 * x[T2];
        let u = (o.voltage_v[o.main] - c(x[NU], x[NU + 1])) * Complex::from_polar(1.0, w * x[SKEW])
            / ((1.0 + x[GAIN]) * (1.0 + x[ALPHA] * (x[TS] - self.reference_temperature_c)));
        u / fs
    }
}

/// One input's line in the budget: sensitivity coefficients and its contributions.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// The input quantity.
    pub input: Input,
    /// d|S|/|S| per unit of the input at the estimate (central difference at +-u; zero for an
    /// exact input).
    pub coefficient_relative: f64,
    /// d(phase)/d(input) at the estimate (rad per unit of the input), likewise.
    pub coefficient_phase: f64,
    /// The input's contribution to u(|S|)/|S|, second-order term included.
    pub u_relative: f64,
    /// The input's contribution to u(phase) (rad), second-order term included.
    pub u_phase_rad: f64,
}

/// The Monte Carlo evaluation (GUM Supplement 1) of a point.
#[derive(Clone, Debug, PartialEq)]
pub struct MonteCarlo {
    /// Number of draws of all inputs.
    pub trials: usize,
    /// Mean of |S| over the draws (V/(m/s^2)).
    pub mean_v_per_m_s2: f64,
    /// Standard deviation of |S| over the draws (V/(m/s^2)): its standard uncertainty.
    pub u_v_per_m_s2: f64,
    /// Mean of the phase over the draws (rad), each taken about the estimate's so that none
    /// wraps.
    pub mean_phase_rad: f64,
    /// Standard deviation of the phase over the draws (rad).
    pub u_phase_rad: f64,
    /// The probabilistically symmetric 95 % coverage interval of |S| (V/(m/s^2)): the 2.5 % and
    /// 97.5 % quantiles of the draws.
    pub interval_v_per_m_s2: [f64; 2],
    /// The same interval of the phase (rad).
    pub interval_phase_rad: [f64; 2],
}

/// A point's budget.
#[derive(Clone, Debug, PartialEq)]
pub struct Budget {
    /// The corrected sensitivity (V/(m/s^2), complex): the model at the estimates.
    pub value: Complex<f64>,
    /// Method 3's uncorrected value.
    pub raw: Complex<f64>,
    /// One line per input, in the model's order ([`inputs`]).
    pub lines: Vec<Line>,
    /// GUM combined standard uncertainty of |S| relative to |S|: the root-sum-square of the
    /// lines' contributions.
    pub u_relative: f64,
    /// GUM combined standard uncertainty of the phase (rad), likewise.
    pub u_phase_rad: f64,
    /// The same budget by Monte Carlo (GUM Supplement 1).
    pub monte_carlo: MonteCarlo,
}

impl Budget {
    /// Each group's contribution (relative, phase rad), root-sum-square over its inputs.
    pub fn contributions(&self) -> Vec<(Group, f64, f64)> {
        Group::ALL
            .iter()
            .map(|&g| {
                let (m, p) = self
                    .lines
                    .iter()
                    .filter(|l| l.input.group == g)
                    .fold((0.0, 0.0), |(m, p), l| {
                        (m + l.u_relative.powi(2), p + l.u_phase_rad.powi(2))
                    });
                (g, m.sqrt(), p.sqrt())
            })
            .collect()
    }
}

/// One draw of an input: normal about its estimate; the frame's mass and stiffness redrawn until
/// positive (a bound of 3 u below the value is checked on loading, so a redraw is rare).
fn draw(input: &Input, rng: &mut SmallRng) -> f64 {
    if input.u == 0.0 {
        return input.estimate;
    }
    let positive = matches!(input.name, "frame mass" | "frame stiffness");
    loop {
        let z: f64 = StandardNormal.sample(rng);
        let v = input.estimate + input.u * z;
        if !positive || v > 0.0 {
            return if input.name == "air humidity" {
                v.clamp(0.0, 100.0)
            } else {
                v
            };
        }
    }
}

fn wrap(p: f64) -> f64 {
    (p + PI).rem_euclid(2.0 * PI) - PI
}

/// Sample quantile of sorted values (GUM S1 7.7: the q-th of M values, q = p M rounded).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let m = sorted.len();
    let i = ((p * m as f64).round() as usize).clamp(1, m) - 1;
    sorted[i]
}

/// The budget of a point: GUM by sensitivity coefficients (central differences at +-u, with the
/// second-order term) and Monte Carlo with `trials` draws of all inputs from `seed`.
pub fn evaluate(model: &Model, inputs: &[Input], trials: usize, seed: u64) -> Budget {
    let x0: Vec<f64> = inputs.iter().map(|i| i.estimate).collect();
    let y0 = model.eval(&x0);
    let m0 = y0.norm();
    let mut lines = Vec::with_capacity(inputs.len());
    for (i, input) in inputs.iter().enumerate() {
        let (mut cr, mut cp, mut ur, mut up) = (0.0, 0.0, 0.0, 0.0);
        if input.u > 0.0 {
            let mut x = x0.clone();
            x[i] = input.estimate + input.u;
            let yp = model.eval(&x);
            x[i] = input.estimate - input.u;
            let ym = model.eval(&x);
            let (mp, mm) = (yp.norm() / m0 - 1.0, ym.norm() / m0 - 1.0);
            let (pp, pm) = ((yp / y0).arg(), (ym / y0).arg());
            cr = (mp - mm) / (2.0 * input.u);
            cp = (pp - pm) / (2.0 * input.u);
            // GUM 5.1.2, note: + 1/2 (f'' u^2)^2 for a normal input; f'' u^2 = f(+) + f(-) - 2 f(0).
            let (m2, p2) = (mp + mm, pp + pm);
            ur = ((cr * input.u).powi(2) + 0.5 * m2 * m2).sqrt();
            up = ((cp * input.u).powi(2) + 0.5 * p2 * p2).sqrt();
        }
        lines.push(Line {
            input: input.clone(),
            coefficient_relative: cr,
            coefficient_phase: cp,
            u_relative: ur,
            u_phase_rad: up,
        });
    }
    let u_relative = lines
        .iter()
        .map(|l| l.u_relative.powi(2))
        .sum::<f64>()
        .sqrt();
    let u_phase_rad = lines
        .iter()
        .map(|l| l.u_phase_rad.powi(2))
        .sum::<f64>()
        .sqrt();
    let monte_carlo = monte_carlo(model, inputs, y0, trials, seed);
    Budget {
        value: y0,
        raw: model.obs.raw(),
        lines,
        u_relative,
        u_phase_rad,
        monte_carlo,
    }
}

fn monte_carlo(
    model: &Model,
    inputs: &[Input],
    y0: Complex<f64>,
    trials: usize,
    seed: u64,
) -> MonteCarlo {
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut mags = Vec::with_capacity(trials);
    let mut phases = Vec::with_capacity(trials);
    let mut x = vec![0.0; inputs.len()];
    for _ in 0..trials {
        for (xi, input) in x.iter_mut().zip(inputs) {
            *xi = draw(input, &mut rng);
        }
        let y = model.eval(&x);
        mags.push(y.norm());
        // The phase about the estimate's, so that a draw across +-pi does not wrap.
        phases.push(y0.arg() + wrap((y / y0).arg()));
    }
    let stats = |v: &mut Vec<f64>| -> (f64, f64, [f64; 2]) {
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        v.sort_by(f64::total_cmp);
        let interval = if v.is_empty() {
            [mean; 2]
        } else {
            [quantile(v, 0.025), quantile(v, 0.975)]
        };
        (mean, var.sqrt(), interval)
    };
    let (mean_m, u_m, int_m) = stats(&mut mags);
    let (mean_p, u_p, int_p) = stats(&mut phases);
    MonteCarlo {
        trials,
        mean_v_per_m_s2: mean_m,
        u_v_per_m_s2: u_m,
        mean_phase_rad: mean_p,
        u_phase_rad: u_p,
        interval_v_per_m_s2: int_m,
        interval_phase_rad: int_p,
    }
}
