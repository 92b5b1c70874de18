//! The closed loop on the simulated rig through the whole hardware path: PID, the supervisor, the
//! drive adapter, this transport's frames, six emulated AKDs, the rig (rapier). Compared with the
//! same loop through `sim_drive::EmulatedSegment`, which hands the drives' process image over
//! without frames.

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
    let m = Motion::sine(p.home, Axis::Z, amplitude_m, 0.5, 0.0);
    Arc::new(Plan::new(p, m, 0.5))
}

fn rig(plan: &Plan) -> Rig {
    let p = &plan.platform;
    let mut cfg = RigConfig::default_for(p).expect("config");
    cfg.settings = sim_plant::PlantSettings::with_dt(PERIOD_S);
    Rig::new(p, &cfg, &plan.start_pose(), &Vector6::zeros()).expect("rig")
}

fn pid(plan: &Arc<Plan>) -> Box<dyn Controller + Send> {
    let c = ControllerChoice::parse("native:pid").expect("pid");
    c.build(&c.defaults().expect("defaults"), plan, PERIOD_S)
        .expect("build")
}

/// Slider 1's following error over `ticks` ticks, or the error that stopped the loop.
fn run<B: Backend>(
    b: &mut Supervisor<B>,
    plan: &Arc<Plan>,
    ticks: usize,
) -> Result<Vec<f64>, String> {
    let mut c = pid(plan);
    let mut lp = ClosedLoop::new(plan);
    lp.start(b).map_err(|e| e.to_string())?;
    let mut errors = Vec::with_capacity(ticks);
    for _ in 0..ticks {
        let t = lp.tick(b, c.as_mut()).map_err(|e| e.to_string())?;
        errors.push(t.observation.reference.q_m[0] - t.observation.q_m[0]);
    }
    Ok(errors)
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|e| e * e).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn pid_on_the_rig_runs_through_the_wire_behind_the_supervisor() {
    let p = plan(0.01);
    let scaling = akd_scaling(&p.platform, 1e-7);
    let ring = EmulatedRing::new(RigPlant(rig(&p)), scaling);
    let mut cfg = SegmentConfig::new("emulated", PERIOD_S);
    cfg.watchdog_s = 0.2;
    cfg.frame_timeout_s = 20e-3;
    let seg = EthercatSegment::open_emulated(&cfg, &ring).expect("bring-up");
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
    let limits = Limits::for_platform(&p.platform);
    let mut via_wire = Supervisor::new(wire, limits.clone(), Some(p.clone()));
    let mut via_image = Supervisor::new(
        emulated_drives(rig(&p), &p.platform, 1e-7),
        limits,
        Some(p.clone()),
    );
    let ticks = 4000;
    let a = run(&mut via_wire, &p, ticks).expect("through the wire");
    let b = run(&mut via_image, &p, ticks).expect("through the process image");
    let (ra, rb) = (rms(&a[1000..]), rms(&b[1000..]));
    eprintln!(
        "RMS following error, slider 1: through the wire {ra:e} m, through the process image {rb:e} m"
    );
    assert!(via_wire.trips.is_empty(), "{:?}", via_wire.trips);
    assert!(via_image.trips.is_empty());
    // Both quantise the command to the same per mille. The wire adds one period of latency (a
    // frame reads inputs latched before its outputs act; the process image returns them after):
    // at the PID's 40 Hz that is 7 degrees of phase, and the RMS errors agree within the bound the
    // adapter's own comparison with the direct simulation uses (measured: 0.242 um against 0.244;
    // the rig also runs for the bring-up's process-data frames, a number that can depend on
    // timing).
    assert!((ra - rb).abs() < 0.05e-6, "{ra:e} vs {rb:e}");
    assert!(ring.lock().refused.is_empty());
    assert!(ring.lock().plant_error.is_none());
}
