//! What the time-series tests share: the drawing, the rig the identification is told (the known
//! rig), random machines as built drawn around it with their parameters hidden, the shipped
//! excitation as a run on the reduced plant, and records of runs.

#![allow(dead_code)] // each test file uses its own share

use nalgebra::Vector6;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use sim_lab::experiment::Experiment;
use sim_lab::{ControllerChoice, RunSpec, run_motion};
use sim_model::Platform;
use sim_plant::MachineAsBuilt;
use std::path::PathBuf;
use std::sync::Arc;

pub fn platform() -> Platform {
    Platform::default_platform().expect("the built-in platform is valid")
}

/// The known rig: what identification is told of the machine. Its geometry as built, its force
/// constants, the friction's smoothing (v_brk = 10 mm/s, the upper end of rolling guides, so that
/// a 2 N Coulomb level stays steppable at 0.4 ms on a 2 kg slider), the cogging's pitch and the
/// two harmonics it declares (their amplitudes unknown: zero here). Masses, friction, cable and
/// cogging amplitudes are the drawing's or zero: what identification must find.
pub const KNOWN_RIG: &str = r#"
title = "a test machine, as known before identification"
[sliders]
force_constant_n_per_a = [75.15, 71.25, 79.13, 78.30, 75.45, 80.93]
[sliders.friction]
breakaway_velocity_m_per_s = 0.01
[sliders.cogging]
pitch_m = 0.032
[[sliders.cogging.harmonic]]
order = 1
amplitude_n = 0.0
[[sliders.cogging.harmonic]]
order = 2
amplitude_n = 0.0
[geometry]
rail_origin_um = [[12.0, -8.0, 5.0], [-10.0, 6.0, -4.0], [7.0, 11.0, 3.0], [-9.0, -5.0, -6.0], [4.0, -12.0, 8.0], [-6.0, 9.0, -2.0]]
rail_rotation_urad = [[0.0, 40.0, -60.0], [0.0, -30.0, 50.0], [0.0, 55.0, 20.0], [0.0, -45.0, -35.0], [0.0, 25.0, 65.0], [0.0, -50.0, -25.0]]
platform_joint_um = [[-15.0, 10.0, 0.0], [9.0, -14.0, 0.0], [13.0, 7.0, 0.0], [-8.0, -11.0, 0.0], [10.0, 12.0, 0.0], [-12.0, -9.0, 0.0]]
leg_length_um = [18.0, -12.0, 9.0, -20.0, 14.0, -7.0]
"#;

pub fn known_rig() -> MachineAsBuilt {
    MachineAsBuilt::from_toml_str(KNOWN_RIG, "known.toml", None, &toml::Table::new())
        .expect("the known rig is valid")
}

/// A machine as built drawn around the known rig, within the ranges the rig format's comments
/// give (assets/rigs/ideal.toml): moving masses 2-5 kg, Coulomb 0.2-1.5 N and cable drag 0-0.3 N
/// (their slopes at rest stay below mass / period), viscous 1-30 N s/m, cable force -2..2 N and
/// stiffness -20..20 N/m, cogging amplitudes 0-1 N (fundamental) and 0-0.4 N (second harmonic)
/// at any phase.
pub fn random_machine(seed: u64) -> MachineAsBuilt {
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut m = known_rig();
    m.source = format!("random machine {seed}");
    for (i, s) in m.sliders.iter_mut().enumerate() {
        m.deviations.slider_mass_kg[i] = Some(rng.random_range(2.0..5.0));
        s.friction.coulomb_n = rng.random_range(0.2..1.5);
        s.friction.breakaway_n = s.friction.coulomb_n;
        s.friction.viscous_n_s_per_m = rng.random_range(1.0..30.0);
        s.cable.force_n = rng.random_range(-2.0..2.0);
        s.cable.stiffness_n_per_m = rng.random_range(-20.0..20.0);
        s.cable.drag_n = rng.random_range(0.0..0.3);
        for (h, max) in s.cogging.harmonics.iter_mut().zip([1.0, 0.4]) {
            h.amplitude_n = rng.random_range(0.0..max);
            h.phase_rad = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        }
    }
    m
}

pub fn repo_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel)
}

/// The shipped excitation (experiments/excitation.rhai) with `sets` applied, as the run of its
/// one point on the reduced plant under native:pid (the shipped pid.rhai's bit-identical twin:
/// the interpreter would only cost time) with `machine` as the machine as built.
pub fn excitation_spec(sets: &[&str], machine: MachineAsBuilt) -> RunSpec {
    let mut all = vec!["plant=reduced".to_string()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let exp = Experiment::load(&repo_path("experiments/excitation.rhai"), &all)
        .expect("the excitation experiment loads");
    let mut spec = exp.run_spec(&exp.points[0]).expect("its point is valid");
    spec.controller = ControllerChoice::parse("native:pid").expect("native pid");
    spec.rig.machine = Arc::new(machine);
    spec
}

/// The run's time series as `sim run --out` writes it.
pub fn record_csv(spec: &RunSpec) -> String {
    let r = run_motion(spec).expect("the run starts");
    assert_eq!(
        r.summary.status,
        sim_lab::RunStatus::Completed,
        "{:?}",
        r.summary.error
    );
    r.csv()
}

/// The CSV with white noise of `std_a` added to every current (seeded): a current measurement's
/// noise. The columns are found by name.
pub fn with_current_noise(csv: &str, std_a: f64, seed: u64) -> String {
    use rand_distr::{Distribution, Normal};
    let mut rng = SmallRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, std_a).expect("a positive std");
    let mut lines = csv.lines();
    let header = lines.next().unwrap_or("");
    let cols: Vec<usize> = header
        .split(',')
        .enumerate()
        .filter(|(_, h)| h.starts_with("current_") && h.ends_with("_a"))
        .map(|(k, _)| k)
        .collect();
    let mut out = String::with_capacity(csv.len());
    out.push_str(header);
    out.push('\n');
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
        for &k in &cols {
            let v: f64 = f[k].parse().expect("a current");
            f[k] = format!("{:.6}", v + noise.sample(&mut rng));
        }
        out.push_str(&f.join(","));
        out.push('\n');
    }
    out
}

/// |estimate - truth| over max(|truth|, the parameter's reference magnitude).
pub fn relative_error(estimate: f64, truth: f64, reference: f64) -> f64 {
    (estimate - truth).abs() / truth.abs().max(reference)
}

pub fn v6(a: [f64; 6]) -> Vector6<f64> {
    Vector6::from_row_slice(&a)
}

/// A record of `machine` moving exactly along `motion` for `duration_s` at 2500 Hz, in the columns
/// of `sim run --out` that the route reads: positions at each tick, and as current the motor force
/// the model needs at the middle of the period before it over the force constant (the loads acting
/// continuously). For records that only have to be well formed, or excite what they excite.
pub fn model_csv(motion: &sim_model::Motion, duration_s: f64, machine: &MachineAsBuilt) -> String {
    use sim_model::dynamics::inverse_dynamics_at;
    use sim_model::kinematics::{inverse_kinematics, jacobian};
    use sim_plant::as_built::SliderLoad;
    let p = platform();
    let built = machine.true_platform(&p).expect("built");
    let kf = sim_identify::timeseries::force_constants(&p, machine);
    let dt = 4e-4;
    let force = |t: f64| {
        let m = motion.sample(t);
        let cfg = inverse_kinematics(&built, &m.pose).expect("ik");
        let id = inverse_dynamics_at(&built, &cfg, &m.twist, &m.accel).expect("id");
        let (q, qd) = (cfg.q_m(), jacobian(&cfg) * m.twist);
        Vector6::from_fn(|i, _| {
            let mut load = SliderLoad::new(&machine.sliders[i], p.home_q_m()[i]);
            id[i] - load.force_n(q[i], qd[i], dt)
        })
    };
    let mut out = String::from("time_s,phase");
    for name in ["q", "current"] {
        for i in 1..=6 {
            out.push_str(&format!(
                ",{name}_{i}_{}",
                if name == "q" { "m" } else { "a" }
            ));
        }
    }
    out.push('\n');
    let n = (duration_s / dt).round() as usize;
    for k in 0..=n {
        let t = k as f64 * dt;
        let q = inverse_kinematics(&built, &motion.pose(t))
            .expect("ik")
            .q_m();
        let f = force(t - dt / 2.0);
        out.push_str(&format!("{t:.6},control"));
        for v in q.iter() {
            out.push_str(&format!(",{v:.9}"));
        }
        for i in 0..6 {
            out.push_str(&format!(",{:.6}", f[i] / kf[i]));
        }
        out.push('\n');
    }
    out
}
