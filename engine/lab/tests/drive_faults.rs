//! The drive adapter (sim-drive) and the supervisor without hardware: six emulated CiA 402 drives whose motion
//! comes from the simulated rig. Each fault trips the supervisor, ramps the forces down, and leaves a
//! record of what happened and when; a run through the emulated drives matches the direct simulation
//! within the per-mille quantisation.

use nalgebra::Vector6;
use sim_control::run::ClosedLoop;
use sim_control::{Backend, Command, Controller, Plan};
use sim_drive::cia402::{DriveState, Goal, next_controlword};
use sim_drive::emulated::error_code;
use sim_drive::{
    AdapterConfig, Clock, DriveBackend, EmulatedDrive, EmulatedSegment, Limits, Scaling,
    Supervisor, TripReason,
};
use sim_lab::emulated::{RigPlant, akd_scaling, emulated_drives};
use sim_lab::{ControllerChoice, SimBackend};
use sim_model::{Axis, Motion, Platform};
use sim_plant::{Rig, RigConfig};
use std::sync::{Arc, Mutex};

fn platform() -> Platform {
    Platform::default_platform().expect("platform")
}

fn plan(amplitude_m: f64) -> Arc<Plan> {
    let p = platform();
    let m = Motion::sine(p.home(), Axis::Z, amplitude_m, 0.5, 0.0);
    Arc::new(Plan::new(p, m, 0.5))
}

/// EtherCAT distributed clocks need a cycle that is a multiple of 62.5 us: the paper's 0.4 ms is
/// not one, so the drive tests run the rig (and the direct comparison) at 0.5 ms.
const PERIOD_S: f64 = 0.5e-3;

fn rig(plan: &Plan) -> Rig {
    let p = &plan.platform;
    let mut cfg = RigConfig::default_for(p).expect("config");
    cfg.settings = sim_plant::PlantSettings::with_dt(PERIOD_S);
    Rig::new(p, &cfg, &plan.start_pose(), &Vector6::zeros()).expect("rig")
}

/// The AKD scaling of the default platform: 2 A rated, 75 N/A, 0.1 um counts.
fn scaling(p: &Platform) -> Scaling {
    akd_scaling(p, 1e-7)
}

/// The drives sim_lab builds for `--backend emulated`, moving a rig at the test's period.
fn emulated(plan: &Plan) -> DriveBackend<EmulatedSegment<RigPlant>> {
    emulated_drives(rig(plan), &plan.platform, 1e-7)
}

fn pid(plan: &Arc<Plan>) -> Box<dyn Controller + Send> {
    let c = ControllerChoice::parse("native:pid").expect("pid");
    c.build(&c.defaults().expect("defaults"), plan, PERIOD_S)
        .expect("build")
}

/// Runs `ticks` ticks, calling `inject` before each; returns the slider-1 errors and the error that
/// stopped the loop, if any.
fn run<B: Backend>(
    backend: &mut Supervisor<B>,
    plan: &Arc<Plan>,
    ticks: usize,
    mut inject: impl FnMut(usize, &mut Supervisor<B>),
) -> (Vec<f64>, Option<String>) {
    let mut c = pid(plan);
    let mut lp = ClosedLoop::new(plan);
    lp.start(backend).expect("start");
    let mut errors = Vec::new();
    for k in 0..ticks {
        inject(k, backend);
        match lp.tick(backend, c.as_mut()) {
            Ok(t) => errors.push(t.observation.reference.q_m[0] - t.observation.q_m[0]),
            Err(e) => {
                // As run_closed_loop does: the ramp goes through the loop, a tick at a time (a
                // faulted drive's reading or write fails in it; the ramp goes on).
                let _ramp = lp.ramp_down(backend, |_| (), |_, _| ());
                return (errors, Some(e.to_string()));
            }
        }
    }
    (errors, None)
}

/// After a trip's ramp: the drives disabled, the supervisor in its error state until reset.
fn assert_disabled_and_latched<B: Backend>(s: &Supervisor<B>) {
    assert_eq!(s.lifecycle(), sim_control::Lifecycle::Error, "latched");
    assert_eq!(
        s.inner_ref().lifecycle(),
        sim_control::Lifecycle::Inactive,
        "disabled"
    );
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|e| e * e).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn the_state_machine_enables_in_three_cycles_and_resets_on_a_rising_edge() {
    let mut d = EmulatedDrive::default();
    for _ in 0..3 {
        d.command(next_controlword(d.state, Goal::Enabled, false), 10);
    }
    assert_eq!(d.state, DriveState::OperationEnabled);
    d.fault(0x2310);
    d.command(next_controlword(d.state, Goal::Enabled, true), 10);
    assert_eq!(
        d.state,
        DriveState::SwitchOnDisabled,
        "reset on the rising edge"
    );
    d.fault(0x2310);
    d.command(0x0080, 10);
    assert_eq!(d.state, DriveState::Fault, "bit 7 held high is no new edge");
    d.command(0, 10);
    d.command(0x0080, 10);
    assert_eq!(d.state, DriveState::SwitchOnDisabled);
    // Quick stop from operation enabled, then disabled.
    for _ in 0..3 {
        d.command(next_controlword(d.state, Goal::Enabled, false), 10);
    }
    d.command(next_controlword(d.state, Goal::QuickStop, false), 10);
    assert_eq!(d.state, DriveState::QuickStopActive);
}

#[test]
fn the_adapter_checks_cycle_mode_and_that_drives_follow() {
    let p = plan(0.0);
    let mut b = emulated(&p);
    b.configure().expect("configure");
    b.activate().expect("activate");
    assert_eq!(b.lifecycle(), sim_control::Lifecycle::Active);
    // A cycle the drives do not accept, a drive without torque modes, a stuck statusword.
    let s = scaling(&p.platform);
    let seg = || EmulatedSegment::new(RigPlant::new(rig(&p)), s);
    let mut bad = DriveBackend::new(
        seg(),
        AdapterConfig {
            scaling: s,
            period_s: 0.3e-3,
            supported_modes: 1 << 9,
        },
        "x",
    );
    assert!(
        bad.configure()
            .expect_err("0.3 ms")
            .to_string()
            .contains("62.5 us")
    );
    let mut bad = DriveBackend::new(
        seg(),
        AdapterConfig {
            scaling: s,
            period_s: 0.5e-3,
            supported_modes: 1,
        },
        "x",
    );
    assert!(
        bad.configure()
            .expect_err("no torque mode")
            .to_string()
            .contains("0x6502")
    );
    let mut stuck = emulated(&p);
    stuck.process().drives[4].stuck_statusword = Some(0x0040);
    stuck.configure().expect("configure");
    let e = stuck
        .activate()
        .expect_err("drive 5 never enables")
        .to_string();
    assert!(
        e.contains("drive 5 did not follow") && e.contains("0x0040"),
        "{e}"
    );
    // Safe torque off keeps a drive from enabling.
    let mut sto = emulated(&p);
    sto.process().drives[0].safe_torque_off = true;
    sto.configure().expect("configure");
    assert!(
        sto.activate()
            .expect_err("STO")
            .to_string()
            .contains("drive 1")
    );
}

/// PID through the adapter and six emulated drives against PID on the simulated rig directly. The
/// command reaches the emulated drives in steps of one per mille (0.15 N): a rounding error of RMS
/// 0.15 N / sqrt(12) = 0.043 N, white up to 1 kHz. The loop (kp = 2.27e5 N/m, 40 Hz) lets through
/// about sqrt(40 / 1000) of it: 0.043 N / 2.27e5 N/m x 0.2 = 0.04 um of RMS error; 0.05 um bounds
/// the difference of the two runs' RMS errors.
#[test]
fn the_emulated_drives_match_the_direct_simulation_within_the_quantisation() {
    let p = plan(0.01);
    let limits = Limits::for_platform(&p.platform);
    let mut via_drives = Supervisor::new(emulated(&p), limits.clone(), Some(p.clone()));
    let mut direct = Supervisor::new(SimBackend::new(rig(&p), "rapier"), limits, Some(p.clone()));
    let (a, ea) = run(&mut via_drives, &p, 4000, |_, _| {});
    let (b, eb) = run(&mut direct, &p, 4000, |_, _| {});
    assert!(ea.is_none() && eb.is_none(), "{ea:?} {eb:?}");
    let (ra, rb) = (rms(&a[1000..]), rms(&b[1000..]));
    eprintln!("RMS following error, slider 1: emulated drives {ra:e} m, direct {rb:e} m");
    assert!((ra - rb).abs() < 0.05e-6, "{ra:e} vs {rb:e}");
    assert!(via_drives.trips.is_empty() && direct.trips.is_empty());
}

/// Process data stops mid-run: the adapter reports the lost frames, the supervisor trips; the drives'
/// watchdog faults them (0x8130) once the frames stay away; the trip is on record.
#[test]
fn losing_process_data_trips_and_the_drives_watchdog_faults() {
    let p = plan(0.01);
    let mut s = Supervisor::new(
        emulated(&p),
        Limits::for_platform(&p.platform),
        Some(p.clone()),
    );
    let (errors, stopped) = run(&mut s, &p, 3000, |k, s| {
        if k == 1600 {
            s.inner().process().drop_frames = 30;
        }
    });
    assert_eq!(errors.len(), 1600, "stopped at the loss");
    assert!(stopped.expect("stopped").contains("no process data"));
    let trip = s.trips.last().expect("a trip");
    assert!(
        matches!(&trip.reason, TripReason::Backend { message } if message.contains("no process data"))
    );
    // Tick 1600 at 0.5 ms: the run's time starts when the drives are enabled, whatever the walk
    // through their states took.
    assert!((trip.time_s - 0.8).abs() < 1e-9, "at t = {}", trip.time_s);
    assert!(s.is_latched());
    // The frames stay away: the master keeps cycling, and past the drives' watchdog (10 cycles)
    // every drive faults with the watchdog's code.
    let segment = s.inner().process();
    for _ in 0..30 {
        // The last of the 30 lost frames run out within these cycles, and frames come back:
        // what matters is that the watchdog faulted the drives while they were away.
        sim_drive::ProcessImage::exchange(segment, &[sim_drive::RxPdo::default(); 6]).ok();
    }
    assert!(
        segment
            .drives
            .iter()
            .all(|d| d.state == DriveState::Fault && d.error_code == error_code::WATCHDOG)
    );
}

/// A drive faults mid-run (error code 0x2310, over-current): the supervisor trips with the drive and
/// the code, ramps the others down and disables them.
#[test]
fn a_drive_fault_mid_run_trips_with_the_drive_and_its_code() {
    let p = plan(0.01);
    let mut s = Supervisor::new(
        emulated(&p),
        Limits::for_platform(&p.platform),
        Some(p.clone()),
    );
    let (_, stopped) = run(&mut s, &p, 3000, |k, s| {
        if k == 1500 {
            s.inner().process().drives[2].fault(0x2310);
        }
    });
    let msg = stopped.expect("stopped");
    assert!(
        msg.contains("drive 3 is in fault, error code 0x2310"),
        "{msg}"
    );
    assert!(s.is_latched());
    assert!(s.write(&Command::default()).is_err(), "latched until reset");
}

/// Soft stroke limits with a braking margin: a 40 mm motion against limits 20 mm either side of the
/// start trips before the slider reaches them; the forces ramp from the last good command to zero;
/// the fault stays latched until reset.
#[test]
fn a_limit_breach_trips_before_the_limit_and_ramps_down() {
    let p = plan(0.04);
    let start_q = p.at(0.0).expect("start").q_m;
    let mut limits = Limits::for_platform(&p.platform);
    for i in 0..6 {
        limits.stroke_m[i] = [start_q[i] - 0.02, start_q[i] + 0.02];
    }
    let mut s = Supervisor::new(SimBackend::new(rig(&p), "rapier"), limits, Some(p.clone()));
    let (errors, stopped) = run(&mut s, &p, 10_000, |_, _| {});
    assert!(stopped.is_some() && errors.len() < 10_000);
    let trip = s.trips.last().expect("trip");
    let TripReason::Stroke { slider, stop_at_m } = trip.reason.clone() else {
        panic!("{:?}", trip.reason);
    };
    let q_at_trip = p.at(trip.time_s).expect("ref").q_m[slider - 1];
    assert!(
        (q_at_trip - start_q[slider - 1]).abs() < 0.02,
        "tripped before reaching the limit"
    );
    assert!((stop_at_m - start_q[slider - 1]).abs() >= 0.02);
    let n = trip.ramp.len();
    assert_eq!(n, 40, "20 ms at 0.5 ms");
    assert!(trip.ramp[n - 1].1.total_n().amax() < 1e-12);
    assert!(trip.ramp[0].1.total_n().amax() > trip.ramp[n / 2].1.total_n().amax());
    assert!(s.configure().is_err(), "latched");
    assert_eq!(s.lifecycle(), sim_control::Lifecycle::Error);
    s.reset().expect("reset");
    assert_eq!(s.lifecycle(), sim_control::Lifecycle::Inactive);
    assert!(s.read().is_ok());
}

/// A NaN or an over-limit force is never sent: the supervisor trips and ramps from the last good
/// command instead.
#[test]
fn a_nan_or_an_over_limit_command_is_never_sent() {
    let p = plan(0.0);
    let statics =
        sim_model::dynamics::static_forces(&p.platform, &p.platform.home()).expect("statics");
    let good = Command {
        feedback_n: statics,
        feedforward_n: Vector6::zeros(),
    };
    for (bad, expect) in [
        (Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0), "NonFinite"),
        (Vector6::new(0.0, 0.0, 0.0, 0.0, 200.0, 0.0), "Force"),
    ] {
        let mut s = Supervisor::new(
            SimBackend::new(rig(&p), "rapier"),
            Limits::for_platform(&p.platform),
            None,
        );
        s.configure().expect("configure");
        s.activate().expect("activate");
        s.read().expect("read");
        s.write(&good).expect("good");
        s.read().expect("read");
        let e = s.write(&Command {
            feedback_n: statics + bad,
            feedforward_n: Vector6::zeros(),
        });
        assert!(e.is_err());
        // The caller stops here: disabling finishes the ramp the trip started.
        s.deactivate().expect("the ramp finishes");
        assert_eq!(s.lifecycle(), sim_control::Lifecycle::Error);
        let trip = s.trips.last().expect("trip");
        assert!(
            format!("{:?}", trip.reason).starts_with(expect),
            "{:?}",
            trip.reason
        );
        assert!((trip.ramp[0].1.feedback_n - good.feedback_n * (1.0 - 1.0 / 40.0)).amax() < 1e-12);
    }
}

struct FakeClock(Arc<Mutex<f64>>);

impl Clock for FakeClock {
    fn now_s(&self) -> f64 {
        *self.0.lock().expect("clock")
    }
}

/// A controller that answers later than the deadline trips the supervisor.
#[test]
fn a_deadline_miss_trips() {
    let p = plan(0.0);
    let now = Arc::new(Mutex::new(0.0));
    let mut limits = Limits::for_platform(&p.platform);
    limits.deadline_s = Some(0.3e-3);
    let mut s = Supervisor::new(SimBackend::new(rig(&p), "rapier"), limits, None)
        .with_clock(Box::new(FakeClock(now.clone())));
    s.configure().expect("configure");
    s.activate().expect("activate");
    s.read().expect("read");
    *now.lock().expect("clock") += 0.1e-3;
    s.write(&Command::default()).expect("in time");
    s.read().expect("read");
    *now.lock().expect("clock") += 0.5e-3;
    assert!(s.write(&Command::default()).is_err());
    assert!(
        matches!(s.trips[0].reason, TripReason::Deadline { elapsed_s } if (elapsed_s - 0.5e-3).abs() < 1e-12)
    );
}

/// A frame comes back with drive 6 missing from the working counter (it neither read nor wrote its
/// process data): the cycle's data are not fresh, the supervisor trips at once, ramps down and keeps
/// the record, naming the counter found and expected.
#[test]
fn a_short_working_counter_trips_as_stale_process_data() {
    let p = plan(0.01);
    let mut s = Supervisor::new(
        emulated(&p),
        Limits::for_platform(&p.platform),
        Some(p.clone()),
    );
    let (errors, stopped) = run(&mut s, &p, 3000, |k, s| {
        if k == 1200 {
            s.inner().process().short_wkc = 1;
        }
    });
    assert_eq!(errors.len(), 1200, "stopped on the first short counter");
    let msg = stopped.expect("stopped");
    assert!(msg.contains("working counter 15, expected 18"), "{msg}");
    let trip = s.trips.last().expect("a trip");
    assert!(
        matches!(&trip.reason, TripReason::Backend { message } if message.contains("working counter 15")),
        "{:?}",
        trip.reason
    );
    assert!((trip.time_s - 0.6).abs() < 1e-9, "at t = {}", trip.time_s);
    assert_eq!(trip.ramp.len(), 40, "20 ms of ramp at 0.5 ms");
    assert!(trip.ramp.last().expect("ramp").1.total_n().amax() < 1e-12);
    assert!(s.is_latched());
    assert_disabled_and_latched(&s);
}

/// A back end whose readings stop advancing after `freeze_at` writes: the data it returns are old.
struct Freezing {
    inner: SimBackend,
    writes: usize,
    freeze_at: usize,
    frozen: Option<sim_control::BackendState>,
}

impl Backend for Freezing {
    fn name(&self) -> &str {
        "freezing"
    }
    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }
    fn chain_limits(&self) -> sim_control::ChainLimits {
        self.inner.chain_limits()
    }
    fn lifecycle(&self) -> sim_control::Lifecycle {
        self.inner.lifecycle()
    }
    fn configure(&mut self) -> Result<(), sim_control::BackendError> {
        self.inner.configure()
    }
    fn activate(&mut self) -> Result<(), sim_control::BackendError> {
        self.inner.activate()
    }
    fn deactivate(&mut self) -> Result<(), sim_control::BackendError> {
        self.inner.deactivate()
    }
    fn read(&mut self) -> Result<sim_control::BackendState, sim_control::BackendError> {
        let s = self.inner.read()?;
        if self.writes >= self.freeze_at {
            return Ok(*self.frozen.get_or_insert(s));
        }
        Ok(s)
    }
    fn write(&mut self, c: &Command) -> Result<(), sim_control::BackendError> {
        self.writes += 1;
        self.inner.write(c)
    }
}

/// Readings that stop advancing after a write (process data that no longer arrive, silently) trip
/// the supervisor's freshness check on the second frozen reading: the first is the last fresh one.
#[test]
fn a_reading_that_does_not_advance_after_a_write_trips_as_stale() {
    let p = plan(0.01);
    let backend = Freezing {
        inner: SimBackend::new(rig(&p), "rapier"),
        writes: 0,
        freeze_at: 1000,
        frozen: None,
    };
    let mut s = Supervisor::new(backend, Limits::for_platform(&p.platform), Some(p.clone()));
    let (errors, stopped) = run(&mut s, &p, 3000, |_, _| {});
    assert!(stopped.is_some());
    assert_eq!(
        errors.len(),
        1001,
        "the frozen reading is caught at the next tick"
    );
    let trip = s.trips.last().expect("a trip");
    let TripReason::Stale { time_s, previous_s } = trip.reason else {
        panic!("{:?}", trip.reason);
    };
    assert_eq!(time_s, previous_s, "the time did not advance");
    assert!(
        (time_s - 1000.0 * PERIOD_S).abs() < 1e-9,
        "frozen at t = {time_s}"
    );
    assert!(s.is_latched());
}

/// The heartbeat: readings more than the bound apart (a stalled controller, a skipped cycle) trip
/// the supervisor, which ramps down and disables; readings within it do not.
#[test]
fn a_loop_that_misses_its_heartbeat_trips() {
    let p = plan(0.0);
    let now = Arc::new(Mutex::new(0.0));
    let limits = Limits::for_platform(&p.platform).real_time(PERIOD_S);
    assert_eq!(limits.heartbeat_s, Some(2.0 * PERIOD_S));
    let mut s = Supervisor::new(SimBackend::new(rig(&p), "rapier"), limits, None)
        .with_clock(Box::new(FakeClock(now.clone())));
    s.configure().expect("configure");
    s.activate().expect("activate");
    let statics =
        sim_model::dynamics::static_forces(&p.platform, &p.platform.home()).expect("statics");
    let hold = Command {
        feedback_n: statics,
        feedforward_n: Vector6::zeros(),
    };
    for _ in 0..10 {
        s.read().expect("in time");
        *now.lock().expect("clock") += 0.1e-3;
        s.write(&hold).expect("within the deadline");
        *now.lock().expect("clock") += 0.4e-3;
    }
    // The controller stalls for 2.5 ms: the next reading is 2.6 ms after the last.
    *now.lock().expect("clock") += 2.5e-3;
    let e = s.read().expect_err("heartbeat missed").to_string();
    assert!(e.contains("missed heartbeat"), "{e}");
    s.deactivate().expect("the ramp finishes");
    let trip = s.trips.last().expect("a trip");
    let TripReason::Heartbeat { gap_s, limit_s } = trip.reason else {
        panic!("{:?}", trip.reason);
    };
    assert!(
        (gap_s - 3.0e-3).abs() < 1e-12 && limit_s == 1e-3,
        "{gap_s} {limit_s}"
    );
    assert_eq!(trip.ramp.len(), 40);
    assert!((trip.ramp[0].1.feedback_n - statics * (1.0 - 1.0 / 40.0)).amax() < 1e-12);
    assert_disabled_and_latched(&s);
    assert!(s.is_latched());
}

/// Drives whose own process-data watchdog is off would keep their last torque if the host hung:
/// the adapter refuses to configure them, naming the watchdog.
#[test]
fn the_adapter_refuses_drives_without_a_watchdog() {
    let p = plan(0.0);
    let mut b = emulated(&p);
    b.process().watchdog_cycles = 0;
    let e = b.configure().expect_err("no watchdog").to_string();
    assert!(e.contains("watchdog is off"), "{e}");
    let mut b = emulated(&p);
    assert_eq!(
        sim_drive::ProcessImage::watchdog_cycles(b.process_ref()),
        Some(10)
    );
    b.configure().expect("with the watchdog");
}

/// Behind the emulated EtherCAT drives the rig's drive chain is the fieldbus one (no DAC): the
/// controller reads the peak current's force limit (6 A x 75 N/A = 450 N) in steps of one per
/// mille of the rated 2 A (0.15 N), and the rig itself limits at the same 450 N, not at the
/// analogue chain's 108.75 N. The direct simulation keeps the paper's analogue chain.
#[test]
fn the_emulated_drives_run_the_rig_on_the_fieldbus_chain() {
    let p = plan(0.01);
    let drives = emulated(&p);
    let limits = drives.chain_limits();
    assert!((limits.force_limit_n - 450.0).abs() < 1e-9, "{limits:?}");
    assert!((limits.force_step_n - 0.15).abs() < 1e-12, "{limits:?}");
    let (limit_n, step_n) = drives.process_ref().plant.0.chain_limits();
    assert!((limit_n - 450.0).abs() < 1e-9 && (step_n - 0.15).abs() < 1e-12);
    let direct = SimBackend::new(rig(&p), "rapier").chain_limits();
    assert!((direct.force_limit_n - 108.75).abs() < 1e-9, "{direct:?}");
}
