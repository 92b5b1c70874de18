//! The calibration budget against the world it describes: each error source applied to a run's
//! readings in the time domain (`calibration::world::chain`) is what the budget's phasor model
//! removes (two formulations of one source); GUM and Monte Carlo agree where the model is linear;
//! over drawn worlds the truth lies in the Monte Carlo interval about 95 % of the time; and on the
//! ideal rig the budget holds only the noise.

use nalgebra::Matrix3;
use sim_lab::calibration::{
    self, Model, Observation, Setup, Signals, World, budget, observe, world,
};
use sim_lab::experiment::Experiment;
use sim_lab::{RunRecord, RunSpec, run_motion};
use sim_plant::as_built::{Frame, MeasurementSources, Quantity};

/// One calibration point on the reduced plant (the shipped declaration, shortened to one point).
fn point(rig: &str, axis: &str, f: f64, amplitude_mm: f64, extra: &[&str]) -> (RunSpec, RunRecord) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/calibration.rhai"
    );
    let cycles = (2.0 * f).ceil().max(4.0);
    let mut sets = vec![
        "plant=\"reduced\"".to_string(),
        format!("rig=\"{rig}\""),
        format!("sweep={{\"motion.axis\":[\"{axis}\"]}}"),
        format!(
            "points=[{{\"motion.frequency_hz\":{f},\"motion.amplitude_mm\":{amplitude_mm},\"motion.cycles\":{cycles},\"motion.discard_cycles\":{}}}]",
            f.ceil().max(1.0)
        ),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let exp = Experiment::load(std::path::Path::new(path), &sets).expect("loads");
    let spec = exp.run_spec(&exp.points[0]).expect("spec");
    let record = run_motion(&spec).expect("runs");
    (spec, record)
}

struct Lab {
    ideal: Signals,
    from: usize,
    setup: Setup,
    spec: RunSpec,
    truth: f64,
}

fn lab(spec: RunSpec, record: &RunRecord) -> Lab {
    let sine = &spec.motion.sines[0];
    let (ideal, from) = calibration::signals(&spec, record, sine.freq_hz).expect("signals");
    let setup = Setup::for_run(&spec, sine.axis.index());
    let main = setup.main;
    let s = spec.rig.instruments.accelerometer.sensitivity_mv_per_m_s2;
    let truth = s[main][main] * 1e-3 * setup.filter.discrete_response(sine.freq_hz).norm();
    Lab {
        ideal,
        from,
        setup,
        spec,
        truth,
    }
}

impl Lab {
    /// The readings in `world`, observed by a laboratory that knows `sources`.
    fn observe(&self, world: &World, sources: &MeasurementSources) -> Observation {
        let seen = world::chain(&self.ideal, &self.setup, world, sources);
        observe::observe(
            &seen,
            self.from,
            &self.setup,
            &self.spec.platform,
            &Matrix3::identity(),
            &self.setup.sensor_v_per_m_s2,
        )
        .expect("observes")
    }

    fn model<'a>(&self, obs: &'a Observation, sources: &MeasurementSources) -> Model<'a> {
        Model::for_laboratory(obs, sources, self.setup.wavelength_m)
    }

    /// The model's sensitivity at the world's own values (the laboratory knowing everything).
    fn corrected_at(
        &self,
        world: &World,
        knows: &MeasurementSources,
    ) -> (nalgebra::Complex<f64>, Observation) {
        let obs = self.observe(world, knows);
        let inputs = budget::inputs(knows, &obs, &calibration::noise(&self.spec));
        let mut x: Vec<f64> = inputs.iter().map(|i| i.estimate).collect();
        // The world's values in the model's order (noise inputs stay 0).
        let w = world;
        let vals = [
            w.tilt_rad_per_m,
            w.transverse[0],
            w.transverse[1],
            w.beam_rad[0],
            w.beam_rad[1],
            w.wavelength_relative,
            w.air[0],
            w.air[1],
            w.air[2],
            w.periodic_m[0],
            w.periodic_m[1],
            w.periodic_m[2],
            w.periodic_m[3],
            w.gain_relative,
            w.skew_s,
            w.time_base_relative,
            w.temperature_coefficient_per_k,
            w.sensor_temperature_c,
            w.mounting_rad[0],
            w.mounting_rad[1],
        ];
        x[..vals.len()].copy_from_slice(&vals);
        if let Some([m, k, z]) = w.frame {
            x[20] = m;
            x[21] = k;
            x[22] = z;
        }
        if obs.main == 2 {
            x[0] = 0.0;
        }
        let y = self.model(&obs, knows).eval(&x);
        (y, obs)
    }
}

/// A laboratory that knows of a frame (so the model has its terms) but is otherwise ideal.
fn with_frame(mut s: MeasurementSources) -> MeasurementSources {
    s.frame = Some(Frame {
        mass_kg: Quantity {
            value: 400.0,
            u: 80.0,
        },
        stiffness_n_per_m: Quantity { value: 2e7, u: 4e6 },
        damping_ratio: Quantity {
            value: 0.05,
            u: 0.02,
        },
    });
    s
}

/// The cases of `every_source_the_chain_applies_the_model_removes` for the sources acting on the
/// motion and the interferometer: `base` with one of tilt, transverse motion, beam alignment,
/// wavelength, air and periodic error set far beyond its usual size, each seen by a laboratory
/// that knows `ideal_sources`.
fn motion_source_cases<'a>(
    base: &World,
    ideal_sources: &'a MeasurementSources,
) -> Vec<(&'static str, World, &'a MeasurementSources)> {
    vec![
        (
            "tilt",
            World {
                tilt_rad_per_m: 0.05,
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "transverse",
            World {
                transverse: [0.3, -0.2],
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "beam",
            World {
                beam_rad: [0.02, -0.015],
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "wavelength",
            World {
                wavelength_relative: 2e-4,
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "air",
            World {
                air: [35.0, 80_000.0, 90.0],
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "nonlinearity",
            World {
                periodic_m: [5e-9, -3e-9, 4e-9, 2e-9],
                ..base.clone()
            },
            ideal_sources,
        ),
    ]
}

/// The cases of `every_source_the_chain_applies_the_model_removes` for the sources acting on the
/// accelerometer's channel and its support: `base` with one of channel gain, time skew, time
/// base, temperature, mounting and the frame set far beyond its usual size, each seen by a
/// laboratory that knows `ideal_sources` (`knows_frame` for the frame).
fn channel_source_cases<'a>(
    base: &World,
    ideal_sources: &'a MeasurementSources,
    knows_frame: &'a MeasurementSources,
) -> Vec<(&'static str, World, &'a MeasurementSources)> {
    vec![
        (
            "gain",
            World {
                gain_relative: 3e-3,
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "skew",
            World {
                skew_s: 1.3e-4,
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "time base",
            World {
                time_base_relative: 1e-3,
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "temperature",
            World {
                temperature_coefficient_per_k: 1e-3,
                sensor_temperature_c: 13.0,
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "mounting",
            World {
                mounting_rad: [0.03, -0.02],
                ..base.clone()
            },
            ideal_sources,
        ),
        (
            "frame",
            World {
                frame: Some([400.0, 2e6, 0.05]),
                ..base.clone()
            },
            knows_frame,
        ),
    ]
}

/// Each source, set alone to a value far beyond its usual size, changes method 3's raw result by
/// the source's effect (checked to be at least 50 ppm or 50 urad, so the check below is not
/// vacuous), and the budget's model, evaluated at that value, removes it: the corrected
/// sensitivity is the source-free one within 2 ppm and 2 urad. Noise is off, so what is left is
/// the two formulations' disagreement (time-domain chain against phasor model): for the frame it
/// is the RK4 integration and the 50 Hz smoothing of the reaction force (below 1e-4 of the effect).
#[test]
fn every_source_the_chain_applies_the_model_removes() {
    let mut exercised = std::collections::BTreeMap::new();
    // The prototype's rig: its platform moves transversely (0.01-0.5 %), so the transverse
    // sensitivity and the mounting have something to act on.
    for (axis, f, amp) in [("x", 1.0, 50.0), ("y", 5.0, 1.0), ("z", 2.5, 10.0)] {
        let (spec, record) = point("zhai2024", axis, f, amp, &["noise=false"]);
        let lab = lab(spec, &record);
        let ideal_sources = MeasurementSources::ideal();
        let knows_frame = with_frame(MeasurementSources::ideal());
        let base = World::stated(&MeasurementSources::ideal(), 1);
        let (y0, obs0) = lab.corrected_at(&base, &MeasurementSources::ideal());
        let raw0 = obs0.raw();
        let mut cases = motion_source_cases(&base, &ideal_sources);
        cases.extend(channel_source_cases(&base, &ideal_sources, &knows_frame));
        for (name, w, knows) in cases {
            let (y, obs) = lab.corrected_at(&w, knows);
            let raw = obs.raw();
            let effect = (raw.norm() / raw0.norm() - 1.0)
                .abs()
                .max((raw / raw0).arg().abs());
            let at = format!("{axis} {f} Hz, {name}");
            if effect > 5e-5 {
                *exercised.entry(name).or_insert(0) += 1;
            }
            let dm = y.norm() / y0.norm() - 1.0;
            let dp = (y / y0).arg();
            // The frame also rings with what is not periodic in the motion (its start, the servo's
            // settling): the accelerometer feels that at frequencies next to f, and the budget
            // carries it as its type A noise line; allow three of those.
            let noise = 3.0 * obs.noise_v / obs.voltage_v[obs.main].norm();
            let tol = 2e-6 + if name == "frame" { noise } else { 0.0 };
            assert!(
                dm.abs() < tol && dp.abs() < tol,
                "{at}: effect {effect:e}, left {dm:e} in magnitude, {dp:e} rad (allowed {tol:e})"
            );
        }
    }
    // Every source but the periodic error (which a millimetre stroke averages out of the fit: the
    // budget's smallest line) moved the raw result by 50 ppm or more somewhere.
    for name in [
        "tilt",
        "transverse",
        "beam",
        "wavelength",
        "air",
        "gain",
        "skew",
        "time base",
        "temperature",
        "mounting",
        "frame",
    ] {
        assert!(
            exercised.contains_key(name),
            "{name} never changed the raw result: {exercised:?}"
        );
    }
}

/// Where the model is linear in its inputs (every input of the prototype's laboratory but the
/// cosine errors, whose first derivatives vanish), GUM's law of propagation and the Monte Carlo
/// give the same standard uncertainty, within 5 % (with 20,000 trials the Monte Carlo's own
/// scatter is 0.5 %); and with the cosine errors' second-order term GUM stays within 5 % too.
#[test]
fn gum_and_monte_carlo_agree_where_the_model_is_linear() {
    let (spec, record) = point("zhai2024", "x", 2.0, 15.0, &[]);
    let sources = spec.rig.machine.measurement.clone();
    let lab = lab(spec, &record);
    let world = World::stated(&sources, 5);
    let obs = lab.observe(&world, &sources);
    let mut inputs = budget::inputs(&sources, &obs, &calibration::noise(&lab.spec));
    let model = lab.model(&obs, &sources);
    let all = budget::evaluate(&model, &inputs, 20_000, 11);
    for i in inputs.iter_mut() {
        if matches!(
            i.group,
            calibration::Group::BeamAlignment | calibration::Group::Mounting
        ) {
            i.u = 0.0;
        }
    }
    let linear = budget::evaluate(&model, &inputs, 20_000, 11);
    for (what, b) in [("linear inputs", &linear), ("all inputs", &all)] {
        let mc = b.monte_carlo.u_v_per_m_s2 / b.value.norm();
        assert!(
            (b.u_relative / mc - 1.0).abs() < 0.05,
            "{what}: GUM {:e}, MC {mc:e}",
            b.u_relative
        );
        let mcp = b.monte_carlo.u_phase_rad;
        assert!(
            (b.u_phase_rad / mcp - 1.0).abs() < 0.05,
            "{what}: phase GUM {:e}, MC {mcp:e}",
            b.u_phase_rad
        );
    }
    assert!(
        linear.u_relative > 1e-4,
        "the budget is not trivial: {:e}",
        linear.u_relative
    );
}

/// Over worlds drawn from the prototype laboratory's stated uncertainties (every source at once,
/// the floor's phases too), the true sensitivity lies inside the Monte Carlo's 95 % interval of
/// the laboratory that knows only the stated values: about 95 % of the time. 3 points x 40
/// worlds, each its own; the figure is printed. The bounds are the binomial's: 120 draws at
/// p = 0.95 fall below 105 with probability 0.2 %, and all 120 fall inside with 0.2 %.
#[test]
fn the_truth_lies_in_the_monte_carlo_interval_about_95_percent_of_the_time() {
    let mut inside = 0;
    let mut total = 0;
    for (k, (axis, f, amp)) in [("x", 0.5, 100.0), ("y", 2.0, 15.0), ("z", 5.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        let (spec, record) = point("zhai2024", axis, f, amp, &[]);
        let sources = spec.rig.machine.measurement.clone();
        let lab = lab(spec, &record);
        for seed in 0..40u64 {
            // A world of its own for each point and seed: 120 independent draws.
            let world = World::draw(&sources, 1000 + 100 * k as u64 + seed);
            let obs = lab.observe(&world, &sources);
            let inputs = budget::inputs(&sources, &obs, &calibration::noise(&lab.spec));
            let b = budget::evaluate(&lab.model(&obs, &sources), &inputs, 2000, seed);
            let [lo, hi] = b.monte_carlo.interval_v_per_m_s2;
            total += 1;
            if (lo..=hi).contains(&lab.truth) {
                inside += 1;
            }
        }
    }
    let share = inside as f64 / total as f64;
    eprintln!(
        "coverage of the Monte Carlo 95 % interval over drawn worlds: {inside} of {total} ({:.1} %)",
        100.0 * share
    );
    assert!((105..=119).contains(&inside), "{inside} of {total}");
}

/// On the ideal rig the budget holds only the noise: every other line is exactly zero, and the
/// recovered sensitivity lies within its expanded uncertainty (k = 2) and within 15 ppm.
#[test]
fn on_the_ideal_rig_the_budget_holds_only_the_noise() {
    for (axis, f, amp) in [("x", 1.0, 50.0), ("z", 5.0, 1.0)] {
        let (spec, record) = point("ideal", axis, f, amp, &[]);
        let sine = spec.motion.sines[0];
        let lab = lab(spec.clone(), &record);
        let cal = calibration::calibrate(&spec, &record, sine.axis.index(), sine.freq_hz, 1000)
            .expect("calibrates");
        for (g, rel, phase) in cal.budget.contributions() {
            let noise = matches!(
                g,
                calibration::Group::AccelerometerNoise | calibration::Group::InterferometerNoise
            );
            assert!(
                noise || (rel == 0.0 && phase == 0.0),
                "{axis} {f} Hz: {g:?} {rel:e}"
            );
        }
        let err = cal.budget.value.norm() / lab.truth - 1.0;
        let u = cal.budget.u_relative;
        assert!(
            u > 0.0 && err.abs() <= 2.0 * u && err.abs() < 15e-6,
            "{axis} {f} Hz: {err:e} +- {:e}",
            2.0 * u
        );
    }
}

/// The prototype's stated tilt-model uncertainty covers the tilt its geometry really adds: the
/// drawing's forward kinematics from the encoders misses it by at most 2 u on the horizontal
/// axes (the simulation knows the true pose; the laboratory does not).
#[test]
fn the_stated_tilt_uncertainty_covers_the_geometry() {
    for (axis, f, amp) in [
        ("x", 0.5, 100.0),
        ("y", 0.5, 100.0),
        ("x", 5.0, 1.0),
        ("y", 2.0, 15.0),
    ] {
        let (spec, record) = point("zhai2024", axis, f, amp, &[]);
        let u = spec.rig.machine.measurement.tilt_model_rad_per_m.u;
        let sources = spec.rig.machine.measurement.clone();
        let lab = lab(spec, &record);
        let obs = lab.observe(&World::stated(&sources, 1), &sources);
        let missed = (obs.tilt_true_m_s2 - obs.tilt_estimate_m_s2).norm()
            / (obs.gravity_m_s2 * obs.displacement_m.norm());
        eprintln!("{axis} {f} Hz: the encoders' tilt misses {missed:.2e} rad/m (u = {u:e})");
        assert!(
            missed > 0.0 && missed <= 2.0 * u,
            "{axis} {f} Hz: {missed:e} rad/m against u = {u:e}"
        );
    }
}

/// A calibration whose points do not each name their axis and frequency (in the sweep or the
/// points) is refused at load, naming the key: its certificate would have left them out.
#[test]
fn a_calibration_without_an_axis_or_frequency_per_point_is_refused() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/calibration.rhai"
    );
    for (set, key) in [
        ("sweep={}", "motion.axis"),
        ("points=[]", "motion.frequency_hz"),
    ] {
        let e = match Experiment::load(std::path::Path::new(path), &[set.to_string()]) {
            Ok(_) => panic!("{set}: accepted"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains("field `sweep`")
                && e.contains(&format!("reads each point's `{key}`"))
                && e.contains("point 0 has none"),
            "{set}: {e}"
        );
    }
}
