//! The world the laboratory measures in: every error source at its actual value, applied to a
//! run's ideal instrument readings in the time domain (the chain). A run applies the sources at
//! their stated values ([`World::stated`]); a test draws worlds from their uncertainties
//! ([`World::draw`]) to see whether the budget, an independent formulation in phasors, covers them.
//!
//! What the chain adds, in order: the frame's motion (driven by the mechanism's reaction force and
//! by the floor) and the tilt the laboratory's model misses, both felt by the accelerometer only
//! (the interferometer stands on the frame); the sensor's mounting and transverse sensitivity; the
//! acquisition's gain, temperature coefficient and time skew; the interferometer's cosine error,
//! wavelength, air index and periodic nonlinearity; the acquisition's time base.

use nalgebra::{Matrix3, Vector3, Vector6};
use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, StandardNormal};
use sim_model::Platform;
use sim_model::kinematics::{inverse_kinematics, rotation};
use sim_plant::as_built::MeasurementSources;
use sim_plant::as_built::measurement::{air_refractive_index, ground_acceleration_psd};
use sim_plant::instruments::Butterworth2;
use std::f64::consts::PI;

/// Cutoff of the zero-phase low-pass on the mechanism's first mass moment before it is
/// differentiated twice into the reaction force (Hz): ten times the calibration band's 5 Hz, so
/// the force there is kept (|H|^2 = 1 - 1e-4 at 5 Hz) while the plant's sample-to-sample jitter,
/// amplified by 1/dt^2, does not shake the simulated frame.
const REACTION_CUTOFF_HZ: f64 = 50.0;
/// The floor's noise as this many sinusoids, log-spaced over [`GROUND_BAND_HZ`], each with the
/// power of its share of the spectrum and a seeded phase: 1.7 % apart, far closer than a record's
/// 1/T resolution (0.125 Hz at 0.5 Hz with four cycles), so the fit sees a smooth spectrum.
const GROUND_COMPONENTS: usize = 400;
const GROUND_BAND_HZ: [f64; 2] = [0.05, 50.0];

/// A run's record as the instruments of an ideal laboratory read it, with the motion behind it.
#[derive(Clone, Debug, PartialEq)]
pub struct Signals {
    /// Sample times (s), of the acquisition's clock once [`chain`] has applied its time base.
    pub t_s: Vec<f64>,
    /// Interferometer reading (m).
    pub displacement_m: Vec<f64>,
    /// Accelerometer channels x, y, z (V).
    pub voltage_v: [Vec<f64>; 3],
    /// Encoder readings (m): what the laboratory estimates the platform's tilt from.
    pub q_m: Vec<Vector6<f64>>,
    /// The platform's true pose (m, rad).
    pub pose: Vec<Vector6<f64>>,
    /// Reaction force of the moving mechanism on its frame (N, base frame): minus the second
    /// derivative of its first mass moment.
    pub reaction_n: Vec<Vector3<f64>>,
    /// The excitation's frequency on the acquisition's clock (Hz).
    pub freq_hz: f64,
}

/// What the chain needs to know of the instruments and the machine.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The configured (true) sensitivity matrix (V/(m/s^2)), row = channel.
    pub sensor_v_per_m_s2: Matrix3<f64>,
    /// The sensor's low-pass at the sample interval.
    pub filter: Butterworth2,
    /// The excitation axis (0, 1, 2 = x, y, z).
    pub main: usize,
    /// The interferometer's nominal vacuum wavelength (m).
    pub wavelength_m: f64,
    /// |g| (m/s^2).
    pub gravity_m_s2: f64,
}

impl Setup {
    /// The setup of a run's instruments and platform, excited along `main`.
    pub fn for_run(spec: &crate::run::RunSpec, main: usize) -> Setup {
        let ins = &spec.rig.instruments;
        let s = ins.accelerometer.sensitivity_mv_per_m_s2;
        Setup {
            sensor_v_per_m_s2: Matrix3::from_fn(|r, c| s[r][c] * 1e-3),
            filter: Butterworth2::new(ins.accelerometer.cutoff_hz, spec.rig.settings.rapier.dt_s),
            main,
            wavelength_m: ins.interferometer.wavelength_m,
            gravity_m_s2: spec.platform.gravity_m_per_s2().norm(),
        }
    }

    /// The two transverse axes of the main axis, in cyclic order.
    pub fn transverse(&self) -> [usize; 2] {
        [(self.main + 1) % 3, (self.main + 2) % 3]
    }
}

/// Every source at one value: the world a laboratory measures in.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    /// Tilt the laboratory's estimate misses, per metre of displacement (rad/m): adds g times it
    /// times the displacement to the specific force along a horizontal main axis (none along z).
    pub tilt_rad_per_m: f64,
    /// Transverse sensitivity ratio towards the two transverse axes.
    pub transverse: [f64; 2],
    /// Beam misalignment in the two planes (rad).
    pub beam_rad: [f64; 2],
    /// The laser's vacuum wavelength against its nominal, relative: divides the interferometer's
    /// reading by 1 + it.
    pub wavelength_relative: f64,
    /// Air temperature (degrees Celsius), pressure (Pa), relative humidity (%).
    pub air: [f64; 3],
    /// Periodic nonlinearity (m): cos and sin of the fringe phase, cos and sin of twice it.
    pub periodic_m: [f64; 4],
    /// The accelerometer acquisition's gain against its nominal, relative: scales all three
    /// channels by 1 + it.
    pub gain_relative: f64,
    /// Delay of the accelerometer's samples against the interferometer's (s).
    pub skew_s: f64,
    /// The acquisition's time base against true time, relative: the sample times are multiplied
    /// and the excitation frequency divided by 1 + it.
    pub time_base_relative: f64,
    /// Frame mass (kg), stiffness (N/m), damping ratio; None: rigid.
    pub frame: Option<[f64; 3]>,
    /// The floor's noise level between Peterson's models and the seed of its phases.
    pub ground: Option<(f64, u64)>,
    /// The sensor's sensitivity change per kelvin away from the reference temperature (1/K).
    pub temperature_coefficient_per_k: f64,
    /// The sensor's temperature during the calibration (degrees Celsius).
    pub sensor_temperature_c: f64,
    /// The temperature the calibrated sensitivity refers to (degrees Celsius); stated, never
    /// drawn.
    pub reference_temperature_c: f64,
    /// Mounting misalignment about the two transverse axes (rad).
    pub mounting_rad: [f64; 2],
}

impl World {
    /// The world as the laboratory states it: every source at its value. `seed` seeds the floor.
    pub fn stated(s: &MeasurementSources, seed: u64) -> World {
        World {
            tilt_rad_per_m: s.tilt_model_rad_per_m.value,
            transverse: [s.transverse_sensitivity.value; 2],
            beam_rad: [s.beam_misalignment_rad.value; 2],
            wavelength_relative: s.wavelength_relative.value,
            air: [
                s.air_temperature_c.value,
                s.air_pressure_pa.value,
                s.air_humidity_percent.value,
            ],
            periodic_m: [s.periodic_nonlinearity_m.value; 4],
            gain_relative: s.channel_gain_relative.value,
            skew_s: s.time_skew_s.value,
            time_base_relative: s.time_base_relative.value,
            frame: s.frame.map(|f| {
                [
                    f.mass_kg.value,
                    f.stiffness_n_per_m.value,
                    f.damping_ratio.value,
                ]
            }),
            ground: s.ground_noise_level.map(|l| (l, seed)),
            temperature_coefficient_per_k: s.temperature_coefficient_per_k.value,
            sensor_temperature_c: s.sensor_temperature_c.value,
            reference_temperature_c: s.reference_temperature_c,
            mounting_rad: [s.mounting_misalignment_rad.value; 2],
        }
    }

    /// A world drawn from the laboratory's knowledge: each source normal about its value with its
    /// standard uncertainty (the frame's mass and stiffness redrawn until positive), the floor's
    /// phases from the same seed.
    pub fn draw(s: &MeasurementSources, seed: u64) -> World {
        let mut rng = SmallRng::seed_from_u64(seed);
        let mut w = World::stated(s, seed);
        let mut d = |q: sim_plant::as_built::Quantity| {
            let z: f64 = StandardNormal.sample(&mut rng);
            q.value + q.u * z
        };
        w.tilt_rad_per_m = d(s.tilt_model_rad_per_m);
        w.transverse = [d(s.transverse_sensitivity), d(s.transverse_sensitivity)];
        w.beam_rad = [d(s.beam_misalignment_rad), d(s.beam_misalignment_rad)];
        w.wavelength_relative = d(s.wavelength_relative);
        w.air = [
            d(s.air_temperature_c),
            d(s.air_pressure_pa),
            d(s.air_humidity_percent).clamp(0.0, 100.0),
        ];
        w.periodic_m = [
            d(s.periodic_nonlinearity_m),
            d(s.periodic_nonlinearity_m),
            d(s.periodic_nonlinearity_m),
            d(s.periodic_nonlinearity_m),
        ];
        w.gain_relative = d(s.channel_gain_relative);
        w.skew_s = d(s.time_skew_s);
        w.time_base_relative = d(s.time_base_relative);
        w.temperature_coefficient_per_k = d(s.temperature_coefficient_per_k);
        w.sensor_temperature_c = d(s.sensor_temperature_c);
        w.mounting_rad = [
            d(s.mounting_misalignment_rad),
            d(s.mounting_misalignment_rad),
        ];
        if let Some(f) = &s.frame {
            let mut positive = |q: sim_plant::as_built::Quantity| loop {
                let v = d(q);
                if v > 0.0 {
                    break v;
                }
            };
            let (m, k) = (positive(f.mass_kg), positive(f.stiffness_n_per_m));
            w.frame = Some([m, k, d(f.damping_ratio).max(0.0)]);
        }
        w
    }

    /// Whether this world leaves an ideal laboratory's readings as they are (then the chain is
    /// skipped and the readings stay bit for bit the run's).
    pub fn is_identity(&self, lab: &MeasurementSources) -> bool {
        let lab_air = [
            lab.air_temperature_c.value,
            lab.air_pressure_pa.value,
            lab.air_humidity_percent.value,
        ];
        self.tilt_rad_per_m == 0.0
            && self.transverse == [0.0; 2]
            && self.beam_rad == [0.0; 2]
            && self.wavelength_relative == 0.0
            && self.air == lab_air
            && self.periodic_m == [0.0; 4]
            && self.gain_relative == 0.0
            && self.skew_s == 0.0
            && self.time_base_relative == 0.0
            && self.frame.is_none()
            && self.ground.is_none()
            && self.temperature_coefficient_per_k
                * (self.sensor_temperature_c - self.reference_temperature_c)
                == 0.0
            && self.mounting_rad == [0.0; 2]
    }
}

/// The reaction force of the mechanism on its frame (N, base frame) at each pose: minus the second
/// derivative of the first mass moment of the platform (with payload), the six sliders and the
/// six legs, positioned by the inverse kinematics of `platform` (the machine as built), smoothed
/// by a zero-phase low-pass at 50 Hz (`REACTION_CUTOFF_HZ`) before the central differences.
pub fn reaction_force(platform: &Platform, pose: &[Vector6<f64>], dt_s: f64) -> Vec<Vector3<f64>> {
    let n = pose.len();
    if n < 3 {
        return vec![Vector3::zeros(); n];
    }
    let leg_ratio =
        |j: &sim_model::description::Joint| platform.leg().com_from_lower_joint_m / j.leg_length_m;
    let moment: Vec<Vector3<f64>> = pose
        .iter()
        .map(|x| {
            let p = x.fixed_rows::<3>(0).into_owned();
            let r = rotation(&x.fixed_rows::<3>(3).into_owned());
            let mut m = platform.top().mass_kg * (p + r * platform.top().com_in_body_m);
            // A pose the drawing cannot reach has no slider positions: the platform alone.
            if let Ok(cfg) = inverse_kinematics(platform, x) {
                for (j, leg) in platform.joints().iter().zip(cfg.legs.iter()) {
                    let lower = j.rail_origin_in_base_m + leg.q_m * j.rail_dir_in_base;
                    let upper = p + r * j.joint_in_platform_m;
                    m += j.slider_mass_kg * lower;
                    m += platform.leg().mass_kg * (lower + leg_ratio(j) * (upper - lower));
                }
            }
            m
        })
        .collect();
    let lp = Butterworth2::new(REACTION_CUTOFF_HZ, dt_s);
    // Forward and backward over the series extended at both ends by its odd reflection (as
    // scipy's filtfilt), so that neither pass starts with a transient inside the record: a record
    // ends mid-motion, and a step there would kick the simulated frame during the window.
    let pad = ((6.0 / (REACTION_CUTOFF_HZ * dt_s)).ceil() as usize).min(n - 1);
    let mut smooth = vec![Vector3::zeros(); n];
    for c in 0..3 {
        let x: Vec<f64> = moment.iter().map(|m| m[c]).collect();
        let mut ext = Vec::with_capacity(n + 2 * pad);
        ext.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
        ext.extend_from_slice(&x);
        ext.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
        let mut y = lp.filter_series(&ext);
        y.reverse();
        let mut z = lp.filter_series(&y);
        z.reverse();
        for (s, v) in smooth.iter_mut().zip(&z[pad..pad + n]) {
            s[c] = *v;
        }
    }
    let mut f = vec![Vector3::zeros(); n];
    for k in 1..n - 1 {
        f[k] = -(smooth[k + 1] - 2.0 * smooth[k] + smooth[k - 1]) / (dt_s * dt_s);
    }
    f[0] = f[1];
    f[n - 1] = f[n - 2];
    f
}

/// The floor's acceleration, velocity and displacement along one axis, as sums of seeded
/// sinusoids with Peterson's spectrum at `level` ([`GROUND_COMPONENTS`]).
struct Ground {
    /// Per component: angular frequency (rad/s), acceleration amplitude (m/s^2), phase (rad).
    components: Vec<(f64, f64, f64)>,
}

impl Ground {
    fn new(level: f64, seed: u64) -> Ground {
        let mut rng = SmallRng::seed_from_u64(seed);
        let [lo, hi] = GROUND_BAND_HZ;
        let step = (hi / lo).ln() / GROUND_COMPONENTS as f64;
        let components = (0..GROUND_COMPONENTS)
            .map(|k| {
                let f = lo * (step * (k as f64 + 0.5)).exp();
                let df = f * step;
                let a = (2.0 * ground_acceleration_psd(f, level) * df).sqrt();
                let u: f64 = rand::Rng::random(&mut rng);
                (2.0 * PI * f, a, 2.0 * PI * u)
            })
            .collect();
        Ground { components }
    }
}

/// The floor's displacement, velocity and acceleration along each axis at the samples and half-way between them
/// (index 2 i at sample i, 2 i + 1 half-way to the next), by rotating each sinusoid's phasor half a
/// step at a time; zero without ground noise.
fn floor_motion(world: &World, t_s: &[f64]) -> [Vec<(f64, f64, f64)>; 3] {
    let n = t_s.len();
    let Some((level, seed)) = world.ground else {
        return std::array::from_fn(|_| vec![(0.0, 0.0, 0.0); 2 * n]);
    };
    let h = if n > 1 { 0.5 * (t_s[1] - t_s[0]) } else { 0.0 };
    std::array::from_fn(|axis| {
        let g = Ground::new(
            level,
            sim_plant::instruments::instrument_seed(seed, axis as u64 + 1),
        );
        let mut out = vec![(0.0, 0.0, 0.0); 2 * n];
        for &(w, a, ph) in &g.components {
            let step = nalgebra::Complex::from_polar(1.0, w * h);
            let mut z =
                nalgebra::Complex::from_polar(1.0, w * t_s.first().copied().unwrap_or(0.0) + ph);
            for o in out.iter_mut() {
                // x = -a/w^2 cos, v = a/w sin, acceleration a cos.
                o.0 -= a / (w * w) * z.re;
                o.1 += a / w * z.im;
                o.2 += a * z.re;
                z *= step;
            }
        }
        out
    })
}

/// The frame's acceleration (m/s^2, base frame) at each sample: m x'' + c (x' - x_g') + k (x - x_g) = F,
/// F the reaction force, integrated by RK4 with the force cubic between samples. Without a frame
/// the base follows the floor (or stands still).
fn frame_acceleration(
    world: &World,
    t_s: &[f64],
    reaction_n: &[Vector3<f64>],
) -> Option<Vec<Vector3<f64>>> {
    let n = t_s.len();
    if n < 2 || (world.frame.is_none() && world.ground.is_none()) {
        return None;
    }
    let floor = floor_motion(world, t_s);
    let mut out = vec![Vector3::zeros(); n];
    match world.frame {
        None => {
            for (axis, f) in floor.iter().enumerate() {
                for (o, g) in out.iter_mut().zip(f.iter().step_by(2)) {
                    o[axis] = g.2;
                }
            }
        }
        Some([m, k, zeta]) => {
            let c = 2.0 * zeta * (k * m).sqrt();
            let accel = |x: f64, v: f64, force: f64, (xg, vg, _): (f64, f64, f64)| {
                (force - c * (v - vg) - k * (x - xg)) / m
            };
            for (axis, fl) in floor.iter().enumerate() {
                // Start at the static deflection of the first force, so no start transient rings.
                let mut x = reaction_n[0][axis] / k + fl[0].0;
                let mut v = fl[0].1;
                for i in 0..n {
                    let g0 = fl[2 * i];
                    out[i][axis] = accel(x, v, reaction_n[i][axis], g0);
                    if i + 1 == n {
                        break;
                    }
                    let h = t_s[i + 1] - t_s[i];
                    let (f0, f1) = (reaction_n[i][axis], reaction_n[i + 1][axis]);
                    // The force half-way by four-point (cubic) interpolation: below resonance the
                    // frame's acceleration is the small difference F - k x, so the linear midpoint's
                    // (w dt)^2 / 8 of F would be 7e-4 of it (a 3 Hz force on a 36 Hz mode).
                    let before = reaction_n[i.saturating_sub(1)][axis];
                    let after = reaction_n[(i + 2).min(n - 1)][axis];
                    let fm = (9.0 * (f0 + f1) - before - after) / 16.0;
                    let (gm, g1) = (fl[2 * i + 1], fl[2 * i + 2]);
                    let k1 = (v, accel(x, v, f0, g0));
                    let k2 = (
                        v + 0.5 * h * k1.1,
                        accel(x + 0.5 * h * k1.0, v + 0.5 * h * k1.1, fm, gm),
                    );
                    let k3 = (
                        v + 0.5 * h * k2.1,
                        accel(x + 0.5 * h * k2.0, v + 0.5 * h * k2.1, fm, gm),
                    );
                    let k4 = (v + h * k3.1, accel(x + h * k3.0, v + h * k3.1, f1, g1));
                    x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                    v += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
                }
            }
        }
    }
    Some(out)
}

/// `x` delayed by `delay_s` (x(t - delay)), by four-point Lagrange interpolation on the uniform
/// grid of step `dt_s` (held at the ends): at 5 Hz and 2500 Hz its error is about (w dt)^4 / 24,
/// below 1e-9.
fn delayed(x: &[f64], delay_s: f64, dt_s: f64) -> Vec<f64> {
    let n = x.len() as isize;
    let at = |i: isize| x[i.clamp(0, n - 1) as usize];
    (0..n)
        .map(|k| {
            let pos = k as f64 - delay_s / dt_s;
            let i = pos.floor() as isize;
            let u = pos - i as f64;
            let (a, b, c, d) = (at(i - 1), at(i), at(i + 1), at(i + 2));
            -u * (u - 1.0) * (u - 2.0) / 6.0 * a + (u + 1.0) * (u - 1.0) * (u - 2.0) / 2.0 * b
                - (u + 1.0) * u * (u - 2.0) / 2.0 * c
                + (u + 1.0) * u * (u - 1.0) / 6.0 * d
        })
        .collect()
}

/// The misaligned sensor's main specific force: the main component times the cosines of both
/// angles, plus each angle's share of the other transverse component (first order). The budget's
/// model uses the same form.
pub fn mounted_main(main: f64, transverse: [f64; 2], mounting_rad: [f64; 2]) -> f64 {
    main * mounting_rad[0].cos() * mounting_rad[1].cos() + mounting_rad[0].sin() * transverse[1]
        - mounting_rad[1].sin() * transverse[0]
}

/// The laboratory's readings in `world`: `sig` (an ideal laboratory's, with the motion) with
/// every source applied; `lab` is what the laboratory believes (its air index). Returns the
/// readings unchanged when the world changes nothing ([`World::is_identity`]).
pub fn chain(sig: &Signals, setup: &Setup, world: &World, lab: &MeasurementSources) -> Signals {
    if world.is_identity(lab) {
        return sig.clone();
    }
    let n = sig.t_s.len();
    let mut out = sig.clone();
    if n < 2 {
        return out;
    }
    let dt = sig.t_s[1] - sig.t_s[0];
    let (main, [t1, t2]) = (setup.main, setup.transverse());
    let s = setup.sensor_v_per_m_s2;
    let s_inv = s.try_inverse().unwrap_or_else(Matrix3::identity);
    // The sensor-frame specific forces the channels carry (filtered by the sensor).
    let mut f: Vec<Vector3<f64>> = (0..n)
        .map(|k| {
            s_inv
                * Vector3::new(
                    sig.voltage_v[0][k],
                    sig.voltage_v[1][k],
                    sig.voltage_v[2][k],
                )
        })
        .collect();
    // What the sensor feels beyond the run's ideal world, before its filter.
    let mut add = vec![Vector3::zeros(); n];
    if main != 2 && world.tilt_rad_per_m != 0.0 {
        for (a, d) in add.iter_mut().zip(&sig.displacement_m) {
            a[main] += setup.gravity_m_s2 * world.tilt_rad_per_m * d;
        }
    }
    if let Some(af) = frame_acceleration(world, &sig.t_s, &sig.reaction_n) {
        for ((a, x), pose) in add.iter_mut().zip(af).zip(&sig.pose) {
            let r = rotation(&pose.fixed_rows::<3>(3).into_owned());
            *a += r.transpose() * x;
        }
    }
    for c in 0..3 {
        let x: Vec<f64> = add.iter().map(|a| a[c]).collect();
        if x.iter().any(|v| *v != 0.0) {
            for (fk, y) in f.iter_mut().zip(setup.filter.filter_series(&x)) {
                fk[c] += y;
            }
        }
    }
    let scale = (1.0 + world.gain_relative)
        * (1.0
            + world.temperature_coefficient_per_k
                * (world.sensor_temperature_c - world.reference_temperature_c));
    let mut u: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    for fk in &f {
        let mut fm = *fk;
        fm[main] = mounted_main(fk[main], [fk[t1], fk[t2]], world.mounting_rad);
        let mut v = s * fm;
        v[main] += s[(main, main)] * (world.transverse[0] * fk[t1] + world.transverse[1] * fk[t2]);
        for c in 0..3 {
            u[c].push(v[c] * scale);
        }
    }
    if world.skew_s != 0.0 {
        for ch in &mut u {
            *ch = delayed(ch, world.skew_s, dt);
        }
    }
    out.voltage_v = u;
    // The interferometer: the beam's cosine, the true wavelength and air against the assumed ones,
    // then the periodic error of the fringe phase.
    let n_lab = air_refractive_index(
        setup.wavelength_m,
        lab.air_temperature_c.value,
        lab.air_pressure_pa.value,
        lab.air_humidity_percent.value,
    );
    let n_true = air_refractive_index(setup.wavelength_m, world.air[0], world.air[1], world.air[2]);
    let k = world.beam_rad[0].cos() * world.beam_rad[1].cos() * n_true
        / n_lab
        / (1.0 + world.wavelength_relative);
    // The fringe phase of the periodic error, in vacuum wavelengths (as the observation's basis).
    let phase_per_m = 4.0 * PI / setup.wavelength_m;
    for d in &mut out.displacement_m {
        let scaled = *d * k;
        let phi = phase_per_m * scaled;
        let p = &world.periodic_m;
        *d = scaled
            + p[0] * phi.cos()
            + p[1] * phi.sin()
            + p[2] * (2.0 * phi).cos()
            + p[3] * (2.0 * phi).sin();
    }
    if world.time_base_relative != 0.0 {
        for t in &mut out.t_s {
            *t *= 1.0 + world.time_base_relative;
        }
        out.freq_hz = sig.freq_hz / (1.0 + world.time_base_relative);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Lagrange delay of a 5 Hz sine sampled at 2500 Hz by 1.7 samples is the sine shifted, to
    /// 1e-9 of its amplitude (away from the held ends).
    #[test]
    fn delay_interpolates_a_sine() {
        let dt = 0.4e-3;
        let w = 2.0 * PI * 5.0;
        let x: Vec<f64> = (0..2500).map(|k| (w * k as f64 * dt).sin()).collect();
        let y = delayed(&x, 1.7 * dt, dt);
        for (k, yk) in y.iter().enumerate().take(2490).skip(10) {
            let t = k as f64 * dt - 1.7 * dt;
            assert!((yk - (w * t).sin()).abs() < 1e-9, "{k}");
        }
    }

    /// The frame driven by a sine force settles to the phasor response -w^2 F / (k - m w^2 + j w c)
    /// that the budget's model uses, to 1e-6 of it (RK4 at 2500 Hz on a 36 Hz mode).
    #[test]
    fn frame_follows_its_transfer_function() {
        let (m, k, z) = (400.0, 2e7, 0.05);
        let dt = 0.4e-3;
        let f = 3.0;
        let w = 2.0 * PI * f;
        let t: Vec<f64> = (0..25_000).map(|i| i as f64 * dt).collect();
        let force: Vec<Vector3<f64>> = t
            .iter()
            .map(|t| Vector3::new(40.0 * (w * t).cos(), 0.0, 0.0))
            .collect();
        let world = World {
            frame: Some([m, k, z]),
            ..World::stated(&MeasurementSources::ideal(), 0)
        };
        let a = frame_acceleration(&world, &t, &force).expect("a frame");
        // Fit the last 5 s (15 periods), long after the start transient (tau = 0.09 s).
        let from = 12_500;
        let (mut re, mut im) = (0.0, 0.0);
        for i in from..t.len() {
            re += a[i][0] * (w * t[i]).cos();
            im -= a[i][0] * (w * t[i]).sin();
        }
        let n = (t.len() - from) as f64;
        let got = nalgebra::Complex::new(2.0 * re / n, 2.0 * im / n);
        let c = 2.0 * z * (k * m).sqrt();
        let want = nalgebra::Complex::new(40.0, 0.0) * -(w * w)
            / nalgebra::Complex::new(k - m * w * w, w * c);
        assert!((got - want).norm() < 1e-6 * want.norm(), "{got} vs {want}");
    }

    /// The floor's synthesised acceleration has the model's power: over 400 s, the variance of
    /// its acceleration in 0.5-5 Hz equals the integral of the spectrum there, to 10 % (the
    /// sinusoids' phases are random, their powers exact).
    #[test]
    fn ground_noise_has_the_spectrum_it_is_drawn_from() {
        let g = Ground::new(1.0, 7);
        let band: f64 = g
            .components
            .iter()
            .filter(|c| (2.0 * PI * 0.5..2.0 * PI * 5.0).contains(&c.0))
            .map(|c| c.1 * c.1 / 2.0)
            .sum();
        let (lo, hi) = (0.5f64, 5.0f64);
        let steps = 10_000;
        let integral: f64 = (0..steps)
            .map(|i| {
                let f = lo * (hi / lo).powf((i as f64 + 0.5) / steps as f64);
                ground_acceleration_psd(f, 1.0) * f * (hi / lo).ln() / steps as f64
            })
            .sum();
        assert!(
            (band / integral - 1.0).abs() < 0.1,
            "{band:e} vs {integral:e}"
        );
    }
}
