//! Calibration as a laboratory reports it: the laboratory's error sources applied to a run's
//! readings ([`world`]), what it observes of a record ([`observe`]), the uncertainty budget of each
//! point by GUM and by Monte Carlo ([`budget`]), and [`calibrate`], which does all three for one
//! point of an experiment. The sources and their uncertainties are the rig file's `[measurement]`
//! table (`sim_plant::as_built::MeasurementSources`).

pub mod budget;
pub mod observe;
pub mod world;

pub use budget::{Budget, Group, Input, Model, MonteCarlo, Noise};
pub use observe::Observation;
pub use world::{Setup, Signals, World};

use nalgebra::Vector6;
use sim_control::run::Phase;

use crate::record::RunRecord;
use crate::run::RunSpec;

/// Default number of Monte Carlo trials per point (GUM S1 suggests 1e6 for two significant
/// digits of a 95 % interval; 1,000 gives the interval's ends to about 5 % of u, which is what a
/// certificate's two digits of U need).
pub const DEFAULT_TRIALS: usize = 1000;

/// One calibration point as the laboratory evaluates it.
#[derive(Clone, Debug)]
pub struct PointCalibration {
    /// The readings after the world's sources (what method 3 sees).
    pub signals: Signals,
    /// Where the window starts in `signals`.
    pub window_from: usize,
    /// The phasors at the excitation frequency over whole periods of the window
    /// ([`observe::observe`]).
    pub observation: Observation,
    /// The point's uncertainty budget, by GUM and by Monte Carlo.
    pub budget: Budget,
}

/// The instruments' noise per sample, as the budget takes it: the accelerometer channel's own
/// noise with its ADC's quantisation, the interferometer's displacement noise (its quadrature
/// noise over the phase per metre), and the rig's floor.
pub fn noise(spec: &RunSpec) -> Noise {
    let acc = &spec.rig.instruments.accelerometer;
    let adc_step = acc.adc_range_v / 2f64.powi(acc.adc_bits as i32 - 1);
    let q = &spec.rig.instruments.interferometer;
    Noise {
        voltage_v: (acc.noise_std_v.powi(2) + adc_step * adc_step / 12.0).sqrt(),
        displacement_m: q.quadrature_noise_std * q.wavelength_m
            / (4.0 * std::f64::consts::PI * q.air_refractive_index),
        ground_level: spec.rig.machine.measurement.ground_noise_level,
    }
}

/// The record's readings from the start of control on, with the motion behind them.
pub fn signals(spec: &RunSpec, record: &RunRecord, freq_hz: f64) -> Option<(Signals, usize)> {
    let samples: Vec<_> = record
        .samples
        .iter()
        .filter(|s| s.phase == Phase::Control)
        .collect();
    if samples.len() < 8 {
        return None;
    }
    let dt = spec.rig.settings.rapier.dt_s;
    let truth = spec.rig.machine.true_platform(&spec.platform).ok()?;
    let pose: Vec<Vector6<f64>> = samples.iter().map(|s| s.pose).collect();
    let from = samples
        .iter()
        .position(|s| s.time_s >= record.summary.window_s[0] - crate::record::WINDOW_TOLERANCE_S)?;
    Some((
        Signals {
            t_s: samples.iter().map(|s| s.time_s).collect(),
            displacement_m: samples.iter().map(|s| s.interferometer_m).collect(),
            voltage_v: std::array::from_fn(|c| {
                samples.iter().map(|s| s.accelerometer_v[c]).collect()
            }),
            q_m: samples.iter().map(|s| s.q_m).collect(),
            reaction_n: world::reaction_force(&truth, &pose, dt),
            pose,
            freq_hz,
        },
        from,
    ))
}

/// The point's calibration: its readings through the rig's laboratory at the stated values of
/// the sources, the observation over whole periods of the window, and the budget with `trials`
/// Monte Carlo draws seeded by the point's seed. None when the record has no window or its fits
/// fail (a run that stopped early, no motion at the frequency).
pub fn calibrate(
    spec: &RunSpec,
    record: &RunRecord,
    main: usize,
    freq_hz: f64,
    trials: usize,
) -> Option<PointCalibration> {
    let (ideal, from) = signals(spec, record, freq_hz)?;
    let ins = &spec.rig.instruments;
    let acc = &ins.accelerometer;
    let setup = Setup::for_run(spec, main);
    let sensor = setup.sensor_v_per_m_s2;
    let sources = &spec.rig.machine.measurement;
    let world = World::stated(sources, spec.rig.seed);
    let seen = world::chain(&ideal, &setup, &world, sources);
    let orientation =
        sim_model::kinematics::rotation(&nalgebra::Vector3::from(acc.orientation_in_platform_rad));
    let obs = observe::observe(&seen, from, &setup, &spec.platform, &orientation, &sensor).ok()?;
    let noise = noise(spec);
    let inputs = budget::inputs(sources, &obs, &noise);
    let model = Model::for_laboratory(&obs, sources, ins.interferometer.wavelength_m);
    let budget = budget::evaluate(&model, &inputs, trials, spec.rig.seed ^ 0x00B0_D6E7);
    Some(PointCalibration {
        signals: seen,
        window_from: from,
        observation: obs.clone(),
        budget,
    })
}
