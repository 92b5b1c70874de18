//! Closed-loop speed: the rapier plant with each controller at 0.4 ms steps (target: 10,000 steps
//! per second with the Rhai feedforward controller, 4x real time), and each controller's own cost
//! per tick, Rhai against its native twin.

use criterion::{Criterion, criterion_main};
use nalgebra::Vector6;
use sim_control::run::ClosedLoop;
use sim_control::{Command, Observation, Plan};
use sim_lab::{ControllerChoice, SimBackend};
use sim_model::{Axis, Motion, Platform};
use sim_plant::{Rig, RigConfig};
use std::hint::black_box;
use std::sync::Arc;

fn setup() -> (Platform, Arc<Plan>) {
    let p = Platform::default_platform().expect("platform");
    let motion = Motion::sine(p.home(), Axis::Z, 0.01, 0.5, 0.0);
    let plan = Arc::new(Plan::new(p.clone(), motion, 0.0));
    (p, plan)
}

/// One servo tick of the whole loop: read, controller, write (drives, rapier, instruments).
fn closed_loop(c: &mut Criterion) {
    let (p, plan) = setup();
    let mut group = c.benchmark_group("closed_loop_tick");
    for name in ["feedforward", "native:feedforward", "pid", "native:pid"] {
        let cfg = RigConfig::default_for(&p).expect("config");
        let rig = Rig::new(&p, &cfg, &plan.start_pose(), &Vector6::zeros()).expect("rig");
        let mut backend = SimBackend::new(rig, "rapier");
        let choice = ControllerChoice::parse(name).expect("controller");
        let params = choice.defaults().expect("defaults");
        let mut controller = choice.build(&params, &plan, 0.4e-3).expect("build");
        let mut lp = ClosedLoop::new(&plan);
        lp.start(&mut backend).expect("start");
        group.bench_function(name, |b| {
            b.iter(|| {
                black_box(lp.tick(&mut backend, controller.as_mut()).expect("tick"));
            })
        });
    }
    group.finish();
}

/// The controller alone on a moving observation (built beforehand, so only the law is timed): what
/// one tick of each law costs.
fn controller_cost(c: &mut Criterion) {
    let (p, plan) = setup();
    // The default platform's analogue chain, as the controller sees it on the simulated rig.
    let (force_limit_n, force_step_n) =
        sim_plant::drive::DriveConfig::from_platform(&p).chain_limits();
    let chain = sim_control::ChainLimits {
        force_limit_n,
        force_step_n,
    };
    let observations: Vec<Observation> = (0..5000)
        .map(|k| {
            let t = k as f64 * 0.4e-3;
            let reference = plan.at(t).expect("reference");
            Observation {
                time_s: t,
                dt_s: 0.4e-3,
                chain,
                q_m: reference.q_m + Vector6::repeat(1e-5),
                q_dot_m_per_s: reference.q_dot_m_per_s,
                reference,
                previous: Command::default(),
            }
        })
        .collect();
    let mut group = c.benchmark_group("controller_step");
    // Every shipped script beside its native twin.
    for name in ControllerChoice::shipped_with_twins() {
        let choice = ControllerChoice::parse(&name).expect("controller");
        let params = choice.defaults().expect("defaults");
        let mut controller = choice.build(&params, &plan, 0.4e-3).expect("build");
        let mut k = 0usize;
        group.bench_function(name, |b| {
            b.iter(|| {
                // Wrapping to the start jumps back in time; the laws do not care.
                let obs = &observations[k % observations.len()];
                k += 1;
                black_box(controller.step(obs).expect("step"));
            })
        });
    }
    group.finish();
}

/// The machine as built on the reduced plant: one rig step of the ideal rig against zhai2024's
/// (target: the imperfections cost at most 10 %), and the whole tick of the native PMAC servo with
/// the paper's feedforward on zhai2024 along the SPLINE1 reference (target: 150,000 steps per
/// second, for the fits of `sim identify`).
fn as_built(c: &mut Criterion) {
    let (p, plan) = setup();
    let dt = 0.442e-3;
    let mut group = c.benchmark_group("as_built_reduced");
    for rig_name in ["ideal", "zhai2024"] {
        let mut cfg = RigConfig::default_for(&p).expect("config");
        cfg.plant = sim_plant::PlantKind::Reduced;
        cfg.settings = sim_lab::run::servo_settings(dt).expect("period");
        cfg.machine = Arc::new(sim_plant::MachineAsBuilt::load(rig_name).expect("rig"));
        // The interferometer's cost follows the motion, which the imperfections change; without
        // the calibration instruments the two steps differ by the imperfections alone.
        cfg.calibration_instruments = false;
        let mut rig = Rig::new(&p, &cfg, &plan.start_pose(), &Vector6::zeros()).expect("rig");
        let statics = sim_model::dynamics::static_forces(&p, &p.home()).expect("statics");
        // A weak PD about home keeps the (open-loop unstable) mechanism in place; its cost is a few
        // nanoseconds against the step's microseconds.
        group.bench_function(format!("rig_step_{rig_name}"), |b| {
            b.iter(|| {
                let e = &rig.read().instruments.encoders;
                let f = statics + (p.home_q_m() - e.position_m) * 1e4 - e.velocity_m_per_s * 300.0;
                rig.write_command(&f, &Vector6::zeros()).expect("write");
                black_box(rig.step().expect("step"));
            })
        });
    }
    let spline = Arc::new(
        Plan::new(
            p.clone(),
            Motion::sine(p.home(), Axis::Z, 0.02, 0.5, 0.0),
            0.0,
        )
        .with_trajectory(sim_control::plan::Trajectory::Spline1 { segment_s: 0.05 }),
    );
    let mut cfg = RigConfig::default_for(&p).expect("config");
    cfg.plant = sim_plant::PlantKind::Reduced;
    cfg.settings = sim_lab::run::servo_settings(dt).expect("period");
    cfg.machine = Arc::new(sim_plant::MachineAsBuilt::load("zhai2024").expect("rig"));
    // Tracking only, as a fit of the following errors runs: no interferometer, no accelerometer.
    cfg.calibration_instruments = false;
    let rig = Rig::new(&p, &cfg, &spline.start_pose(), &Vector6::zeros()).expect("rig");
    let mut backend = SimBackend::new(rig, "reduced");
    let choice = ControllerChoice::parse("native:pmac").expect("controller");
    let mut params = choice.defaults().expect("defaults");
    params
        .apply(&[
            "ix30=1650".into(),
            "ix31=9700".into(),
            "ix32=9572".into(),
            "feedforward=paper".into(),
        ])
        .expect("params");
    let mut controller = choice.build(&params, &spline, dt).expect("build");
    let mut lp = ClosedLoop::new(&spline);
    lp.start(&mut backend).expect("start");
    group.bench_function("tick_native_pmac_zhai2024", |b| {
        b.iter(|| {
            black_box(lp.tick(&mut backend, controller.as_mut()).expect("tick"));
        })
    });
    group.finish();
}

/// This file's benchmarks, under the command line's options (what `criterion_group!` writes,
/// written out so that it has a doc).
fn benches() {
    let mut c = Criterion::default().configure_from_args();
    closed_loop(&mut c);
    controller_cost(&mut c);
    as_built(&mut c);
}

criterion_main!(benches);
