//! The closed loop on the simulated rig through the whole hardware path: a controller, the
//! supervisor, the drive adapter, this transport's frames, six emulated AKDs, the rig (rapier).
//! Compared tick by tick with the same loop through `sim_drive::EmulatedSegment`, which hands the
//! drives' process image over without frames.

use std::sync::Arc;

use nalgebra::Vector6;
use sim_control::run::ClosedLoop;
use sim_control::{Backend, Controller, Plan};
use sim_drive::{AdapterConfig, DriveBackend, Limits, Supervisor};
use sim_ethercat::{EmulatedRing, EthercatSegment, SegmentConfig};
use sim_lab::ControllerChoice;
use sim_lab::emulated::{RigPlant, akd_scaling, emulated_drives};
use sim_model::{Axis, Motion, Platform};
use sim_plant::{Rig, RigConfig};

const PERIOD_S: f64 = 0.5e-3;

fn plan(amplitude_m: f64) -> Arc<Plan> {
    let p = Platform::default_platform().expect("platform");
    let m = Motion::sine(p.home(), Axis::Z, amplitude_m, 0.5, 0.0);
    Arc::new(Plan::new(p, m, 0.5))
}

fn rig(plan: &Plan) -> Rig {
    let p = &plan.platform;
    let mut cfg = RigConfig::default_for(p).expect("config");
    cfg.settings = sim_plant::PlantSettings::with_dt(PERIOD_S);
    Rig::new(p, &cfg, &plan.start_pose(), &Vector6::zeros()).expect("rig")
}

/// Controller `name` at its defaults, with `overrides` (`name=value`).
fn controller(name: &str, overrides: &[&str], plan: &Arc<Plan>) -> Box<dyn Controller + Send> {
    let c = ControllerChoice::parse(name).expect("controller");
    let mut params = c.defaults().expect("defaults");
    let overrides: Vec<String> = overrides.iter().map(|o| o.to_string()).collect();
    params.apply(&overrides).expect("override");
    c.build(&params, plan, PERIOD_S).expect("build")
}

/// What one loop saw and did, tick by tick, up to its end or the error that stopped it.
#[derive(Debug, PartialEq)]
struct Outcome {
    /// Each tick's time, the six sliders' following errors (m) and the six commands (N).
    ticks: Vec<(f64, [f64; 6], [f64; 6])>,
    /// The supervisor's trip (time, cause), if one stopped the loop.
    trip: Option<(f64, String)>,
}

fn run<B: Backend>(
    name: &str,
    overrides: &[&str],
    b: &mut Supervisor<B>,
    plan: &Arc<Plan>,
    ticks: usize,
) -> Outcome {
    let mut c = controller(name, overrides, plan);
    let mut lp = ClosedLoop::new(plan);
    lp.start(b).expect("start");
    let mut out = Vec::with_capacity(ticks);
    for _ in 0..ticks {
        let Ok(t) = lp.tick(b, c.as_mut()) else {
            break;
        };
        let o = &t.observation;
        out.push((
            o.time_s,
            std::array::from_fn(|i| o.reference.q_m[i] - o.q_m[i]),
            std::array::from_fn(|i| t.command.feedback_n[i] + t.command.feedforward_n[i]),
        ));
    }
    Outcome {
        ticks: out,
        trip: b.trips.first().map(|t| (t.time_s, t.reason.to_string())),
    }
}

fn rms(x: &Outcome, slider: usize) -> f64 {
    let e: Vec<f64> = x.ticks[1000..].iter().map(|t| t.1[slider]).collect();
    (e.iter().map(|e| e * e).sum::<f64>() / e.len() as f64).sqrt()
}

/// Controller `name` on the rig through the process image (`sim_drive::EmulatedSegment`, the
/// back end of `--backend emulated`) and through the wire in lockstep.
fn wire_and_image(name: &str, overrides: &[&str]) -> (Outcome, Outcome) {
    let p = plan(0.01);
    let limits = Limits::for_platform(&p.platform);
    let ticks = 4000;
    // The process image first: the segment below is brought up only when its frames start.
    let mut via_image = Supervisor::new(
        emulated_drives(rig(&p), &p.platform, 1e-7),
        limits.clone(),
        Some(p.clone()),
    );
    let image = run(name, overrides, &mut via_image, &p, ticks);
    let scaling = akd_scaling(&p.platform, 1e-7);
    let ring = EmulatedRing::new(RigPlant::new(rig(&p)), scaling);
    let cfg = SegmentConfig::new("emulated", PERIOD_S);
    let mut seg = EthercatSegment::open_emulated(&cfg, &ring).expect("bring-up");
    seg.enter_lockstep().expect("emulated");
    let modes = seg.supported_modes();
    let wire = DriveBackend::new(
        seg,
        AdapterConfig {
            scaling,
            period_s: PERIOD_S,
            supported_modes: modes,
        },
        "ethercat emulated",
    );
    let mut via_wire =
        Supervisor::new(wire, limits, Some(p.clone())).with_clock(Box::new(ring.clone()));
    let wire = run(name, overrides, &mut via_wire, &p, ticks);
    assert!(ring.lock().refused.is_empty(), "{name}");
    assert!(ring.lock().plant_error.is_none(), "{name}");
    (wire, image)
}

/// Every shipped controller (the native twins, bit for bit the scripts) through the wire and
/// through the process image: the same following errors and commands at every tick, bit for bit.
/// Both quantise the command to the same per mille, both read inputs one cycle old (a frame brings
/// back what the drives latched before its outputs act; `EmulatedSegment::input_latency_cycles`
/// is 1), and both park the rig until the drives are enabled, so the runs start from the same
/// state at the same time whatever the bring-up took. Measured (slider 1, RMS after the first
/// 1000 ticks): PID 0.241 um, feedforward 0.209, fuzzy SMC 0.398, computed torque 0.629, the PMAC
/// law with the paper's feedforward 7.5 (its weak gains against the 0.15 N per-mille step).
///
/// The PMAC law at its defaults (the manual's very weak Ix30 = 2000, no feedforward, no integral
/// action) lets the platform sag under gravity past the supervisor's 1 mm following-error limit
/// right after the drives take it (the direct simulation, unsupervised, peaks at 1.25 mm): it trips
/// on both, at the same tick and for the same cause.
#[test]
fn every_shipped_controller_runs_the_same_through_the_wire_and_the_process_image() {
    for (name, overrides) in [
        ("native:pid", &[][..]),
        ("native:feedforward", &[]),
        ("native:fuzzy_smc", &[]),
        ("native:computed_torque", &[]),
        ("native:pmac", &["feedforward=paper"]),
        ("native:pmac", &[]),
    ] {
        let (wire, image) = wire_and_image(name, overrides);
        assert_eq!(
            wire.ticks.len(),
            image.ticks.len(),
            "{name} {overrides:?}: {:?}",
            wire.trip
        );
        assert!(
            wire == image,
            "{name} {overrides:?}: the two records differ"
        );
        if name == "native:pmac" && overrides.is_empty() {
            let (t, cause) = wire.trip.expect("the PMAC law at its defaults trips");
            eprintln!("{name}: tripped on both at t = {t} s: {cause}");
            assert!(
                cause.contains("following error") && t < 0.1,
                "{t} s: {cause}"
            );
        } else {
            assert!(wire.trip.is_none(), "{name}: {:?}", wire.trip);
            assert_eq!(wire.ticks.len(), 4000, "{name}");
            eprintln!(
                "{name} {overrides:?}: RMS following error, slider 1: {:e} m",
                rms(&wire, 0)
            );
            assert!(rms(&wire, 0) < 10e-6, "{name}");
        }
    }
}
