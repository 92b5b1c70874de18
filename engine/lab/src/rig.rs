//! A run on the rig: six EtherCAT drives, real or emulated at the frame level, brought up and
//! checked against the platform, the controller behind the adapter and the supervisor, and the same
//! record as a simulated run. The dry-run gate ([`crate::gate`]) decides whether it may start; the
//! command line only parses and prints.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use sim_drive::{AdapterConfig, DriveBackend, Limits, Supervisor};
use sim_ethercat::emulated::Ring;
use sim_ethercat::{EmulatedRing, EthercatError, EthercatSegment, SegmentConfig};
use sim_plant::drive::CommandInput;

use crate::RunRecord;
use crate::emulated::{RigPlant, akd_scaling};
use crate::run::{LabError, Prepared, RunSpec};

/// The interface name that stands for the emulated segment: six AKDs emulated at the frame level
/// (`sim_ethercat::emulated`) moving the simulated rig, reached through the same transport,
/// adapter, supervisor and gate as the real drives; no hardware, no privileges.
pub const EMULATED_INTERFACE: &str = "emulated";

/// The 0x603F error code an injected drive fault raises (CiA 402: "motor blocked").
const INJECTED_FAULT_CODE: u16 = 0x7305;

/// The transport's settings for `interface` at `period_s`. On the emulated segment the frame
/// timeout is 50 ms instead of 2 ms: its frames are answered within the poll that sends them, so
/// the timeout only has the host's scheduling to absorb (a loaded machine stalled the bring-up past
/// 2 ms); the drives' watchdog and the supervisor's real-time checks stay the rig's.
pub fn segment_config(interface: &str, period_s: f64) -> SegmentConfig {
    let mut cfg = SegmentConfig::new(interface, period_s);
    if interface == EMULATED_INTERFACE {
        cfg.frame_timeout_s = 50e-3;
    }
    cfg
}

/// A fault injected on the emulated wire.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WireFault {
    /// One frame does not come back.
    LostFrame,
    /// The drive skips one frame's process data: a short working counter.
    ShortWorkingCounter(usize),
    /// The cable is cut before the drive: it and the drives after it leave the segment.
    Leave(usize),
    /// The drive faults with error code 0x7305.
    DriveFault(usize),
    /// The drive's clock runs away from the reference (5000 ppm, no compensation).
    Drift(usize),
    /// The drive aborts the first SDO download of the mapping (at bring-up).
    SdoAbort(usize),
}

/// A fault and when it strikes: at a time of the run (s), or at bring-up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedFault {
    /// What goes wrong on the wire.
    pub fault: WireFault,
    /// When, in the run's time from the drives' enabling (s); None for a fault at bring-up
    /// (`sdo-abort`).
    pub at_s: Option<f64>,
}

/// A fault specification that does not read.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[error("emulated fault `{spec}`: {problem}")]
pub struct FaultSpecError {
    /// The specification as given (`--emulated-fault`).
    pub spec: String,
    /// What is wrong with it, and the notation expected.
    pub problem: String,
}

impl TimedFault {
    /// Parses `KIND[:DRIVE][@SECONDS]`: lost-frame, short-wkc, leave, fault and drift at a time,
    /// sdo-abort at bring-up; DRIVE 1-6.
    pub fn parse(spec: &str) -> Result<TimedFault, FaultSpecError> {
        let usage = "expected KIND[:DRIVE][@SECONDS] with KIND one of lost-frame, short-wkc, leave, fault, drift (each @SECONDS) or sdo-abort (at bring-up), DRIVE 1-6";
        let refuse = |problem: String| FaultSpecError {
            spec: spec.to_string(),
            problem,
        };
        let (head, at) = match spec.split_once('@') {
            Some((h, t)) => {
                let t: f64 = t
                    .trim_end_matches('s')
                    .parse()
                    .map_err(|_| refuse(format!("time `{t}`: {usage}")))?;
                if !(t.is_finite() && t >= 0.0) {
                    return Err(refuse("the time must be 0 s or later".into()));
                }
                (h, Some(t))
            }
            None => (spec, None),
        };
        let (kind, drive) = match head.split_once(':') {
            Some((k, d)) => {
                let d: usize = d
                    .parse()
                    .ok()
                    .filter(|d| (1..=6).contains(d))
                    .ok_or_else(|| refuse(format!("drive `{d}`: {usage}")))?;
                (k, Some(d))
            }
            None => (head, None),
        };
        let need =
            |d: Option<usize>| d.ok_or_else(|| refuse(format!("{kind} needs a drive: {usage}")));
        let fault = match kind {
            "lost-frame" => WireFault::LostFrame,
            "short-wkc" => WireFault::ShortWorkingCounter(need(drive)?),
            "leave" => WireFault::Leave(need(drive)?),
            "fault" => WireFault::DriveFault(need(drive)?),
            "drift" => WireFault::Drift(need(drive)?),
            "sdo-abort" => WireFault::SdoAbort(need(drive)?),
            _ => return Err(refuse(format!("kind `{kind}`: {usage}"))),
        };
        match (fault, at) {
            (WireFault::SdoAbort(_), Some(_)) => Err(refuse(
                "sdo-abort strikes at bring-up, without @SECONDS".into(),
            )),
            (WireFault::SdoAbort(_), None) => Ok(TimedFault { fault, at_s: None }),
            (_, None) => Err(refuse(format!("when? {usage}"))),
            (_, at) => Ok(TimedFault { fault, at_s: at }),
        }
    }

    /// Makes the fault happen on the segment.
    pub fn apply(&self, ring: &mut Ring) {
        match self.fault {
            WireFault::LostFrame => ring.lose_frames += 1,
            WireFault::ShortWorkingCounter(d) => ring.drive(d).faults.skip_process_data += 1,
            WireFault::Leave(d) => ring.cut_before = Some(d),
            WireFault::DriveFault(d) => ring.drive(d).drive.fault(INJECTED_FAULT_CODE),
            WireFault::Drift(d) => {
                let c = ring.drive(d).clock_mut();
                c.stuck = true;
                c.drift_ppm = 5000.0;
            }
            WireFault::SdoAbort(d) => {
                ring.drive(d).faults.sdo_abort = Some((0x1C12, 0, 0x0800_0021));
            }
        }
    }
}

/// A rig run that could not start.
#[derive(Debug, thiserror::Error)]
pub enum RigRunError {
    /// The run itself is refused (its motion, controller, parameters or period), as in simulation.
    #[error(transparent)]
    Lab(#[from] LabError),
    /// The segment did not come up, or refused a drive (bring-up, cycle, watchdog trigger).
    #[error(transparent)]
    Ethercat(#[from] EthercatError),
    /// The simulated rig behind the emulated segment could not be built.
    #[error(transparent)]
    Rig(#[from] sim_plant::RigError),
    /// A drive's rated current (0x6075) is not the one the platform's per-mille scaling uses.
    #[error(
        "drive {drive} ({name}): motor rated current 0x6075 is {found_a} A, the platform's scaling expects {expected_a} A; set the drive's motor data or the platform's currents"
    )]
    RatedCurrent {
        /// The drive's position on the segment, 1 to 6.
        drive: usize,
        /// The name the drive gives itself (its EEPROM's).
        name: String,
        /// Its rated current as read from 0x6075 (A).
        found_a: f64,
        /// The rated current the platform's per-mille scaling uses (A): the lower of the
        /// drive's and the motor's continuous currents.
        expected_a: f64,
    },
}

/// The rig run of `spec` under `limits` at `period_s` on the segment `segment_cfg` describes (the
/// emulated one at [`EMULATED_INTERFACE`], with `faults` injected): everything checked and the
/// controller compiled first, the segment brought up, every drive's rated current checked against
/// the platform's scaling, then the run behind the supervisor. A failure while running is in the
/// record, as in a simulated run; `note` hears what happens along the way (the segment, the
/// lockstep, the faults injected, each trip).
pub fn run_on_rig(
    spec: &RunSpec,
    limits: &Limits,
    period_s: f64,
    segment_cfg: &SegmentConfig,
    faults: &[TimedFault],
    note: &(dyn Fn(String) + Sync),
) -> Result<RunRecord, RigRunError> {
    // EtherCAT drives take the command as a number: no DAC, no analogue full scale (the
    // emulated segment's rig and the record say so too).
    let spec = &spec.with_command_input(CommandInput::Fieldbus);
    // Everything slow (checks, the controller's compilation) before the bring-up: the drives'
    // watchdog expects cyclic frames within a few periods of OP.
    let prepared = Prepared::new(spec, period_s)?;
    let scaling = akd_scaling(&spec.platform, spec.rig.instruments.encoder.resolution_m);
    let mut emulated_ring = None;
    let segment = if segment_cfg.interface == EMULATED_INTERFACE {
        // The simulated rig behind six drives emulated at the frame level: every frame the
        // transport sends is processed as the AKDs would, and the drives move the rig.
        let rig = spec.rig_at_start(prepared.plan())?;
        let ring = EmulatedRing::new(RigPlant::new(rig), scaling);
        note("EtherCAT segment: six AKDs emulated at the frame level on the simulated rig".into());
        for f in faults.iter().filter(|f| f.at_s.is_none()) {
            f.apply(&mut ring.lock());
        }
        let segment = EthercatSegment::open_emulated(segment_cfg, &ring)?;
        emulated_ring = Some(ring);
        segment
    } else {
        EthercatSegment::open(segment_cfg)?
    };
    for (i, d) in segment.drives.iter().enumerate() {
        // 1 mA of 0x6075 against the platform's rated current: the per-mille scaling must agree.
        if (d.rated_current_a - scaling.rated_current_a).abs() > 1e-3 {
            return Err(RigRunError::RatedCurrent {
                drive: i + 1,
                name: d.name.clone(),
                found_a: d.rated_current_a,
                expected_a: scaling.rated_current_a,
            });
        }
    }
    let supported_modes = segment.supported_modes();
    let name = format!("EtherCAT {}", segment.interface);
    let drives = DriveBackend::new(
        segment,
        AdapterConfig {
            scaling,
            period_s,
            supported_modes,
        },
        &name,
    );
    let mut b = Supervisor::new(drives, limits.clone(), Some(prepared.plan().clone()));
    if let Some(ring) = emulated_ring.as_ref().filter(|_| segment_cfg.lockstep) {
        // In lockstep the deadline and the heartbeat are judged in the segment's own time.
        b = b.with_clock(Box::new(ring.clone()));
        note(
            "in lockstep: the segment's time advances one cycle per exchange, not with the wall clock"
                .into(),
        );
    }
    let stop = AtomicBool::new(false);
    let mut struck = None;
    let record = std::thread::scope(|scope| {
        if let Some(ring) = &emulated_ring {
            let mut timed: Vec<TimedFault> = faults
                .iter()
                .filter(|f| f.at_s.is_some())
                .copied()
                .collect();
            timed.sort_by(|a, b| {
                a.at_s
                    .partial_cmp(&b.at_s)
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
            if segment_cfg.lockstep {
                struck = Some(schedule_in_lockstep(&mut ring.lock(), timed));
            } else {
                let stop = &stop;
                scope.spawn(move || inject_in_real_time(ring, timed, stop, note));
            }
        }
        let r = prepared.run(spec, &mut b);
        stop.store(true, Ordering::Release);
        r
    })?;
    for m in struck.iter().flat_map(|s| {
        std::mem::take(&mut *s.lock().unwrap_or_else(std::sync::PoisonError::into_inner))
    }) {
        note(m);
    }
    for t in &b.trips {
        note(format!("trip at t = {:.4} s: {}", t.time_s, t.reason));
    }
    Ok(record)
}

/// In lockstep the timed faults strike in the segment's own time since the drives took the rig
/// (the run's time zero): on the same cycle of every run. Each one that struck is noted after the
/// run (the segment's actions outlive the caller's `note`).
fn schedule_in_lockstep(ring: &mut Ring, timed: Vec<TimedFault>) -> Arc<Mutex<Vec<String>>> {
    let struck = Arc::new(Mutex::new(Vec::new()));
    for f in timed {
        let at_s = f.at_s.unwrap_or(0.0);
        let struck = struck.clone();
        ring.schedule_after_start((at_s * 1e9).round() as u64, move |ring| {
            f.apply(ring);
            struck
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .push(format!(
                    "injected on the wire at t = {at_s:.3} s: {:?}",
                    f.fault
                ));
        });
    }
    struck
}

/// In real time the timed faults strike on the wall clock since the run started, from a thread of
/// their own, until `stop`.
fn inject_in_real_time(
    ring: &EmulatedRing,
    timed: Vec<TimedFault>,
    stop: &AtomicBool,
    note: &(dyn Fn(String) + Sync),
) {
    let start = Instant::now();
    for f in timed {
        let at = Duration::from_secs_f64(f.at_s.unwrap_or(0.0));
        while start.elapsed() < at {
            if stop.load(Ordering::Acquire) {
                return;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        note(format!(
            "injected on the wire at t = {:.3} s: {:?}",
            start.elapsed().as_secs_f64(),
            f.fault
        ));
        f.apply(&mut ring.lock());
    }
}

/// The rules a servo period must meet on EtherCAT drives: the SYNC0 cycle (a multiple of 62.5 us,
/// at least 250 us) and an interpolation time 0x60C2 that states it exactly.
pub fn check_rig_period(period_s: f64) -> Result<(), EthercatError> {
    let cycle = sim_ethercat::cycle::sync0_cycle(period_s)?;
    sim_ethercat::cycle::interpolation_time(cycle)?;
    Ok(())
}

/// Writes the gate record of a simulated run into `dir`: the file and the record, or `None` at a
/// cycle the drives do not accept (such a run can never be repeated on the rig).
pub fn write_point_gate(
    spec: &RunSpec,
    controller: &str,
    record: &RunRecord,
    dir: &std::path::Path,
) -> Result<Option<(std::path::PathBuf, crate::gate::GateRecord)>, crate::gate::GateError> {
    let gate = crate::gate::SpecGate::of(spec, controller)?;
    if check_rig_period(gate.servo_period_s).is_err() {
        return Ok(None);
    }
    let r = crate::gate::gate_record(&gate.inputs(spec), record);
    let path = crate::gate::write_gate(dir, &r)?;
    Ok(Some((path, r)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_reads_with_its_drive_and_time_or_is_refused_naming_what() {
        assert_eq!(
            TimedFault::parse("fault:5@0.3"),
            Ok(TimedFault {
                fault: WireFault::DriveFault(5),
                at_s: Some(0.3)
            })
        );
        assert_eq!(TimedFault::parse("sdo-abort:2").map(|f| f.at_s), Ok(None));
        for (bad, says) in [
            ("fault:7@0.1", "drive `7`"),
            ("fault@0.1", "needs a drive"),
            ("lost-frame", "when?"),
            ("sdo-abort:2@1", "at bring-up"),
            ("melt:1@1", "kind `melt`"),
            ("leave:2@-1", "0 s or later"),
            ("leave:2@nan", "0 s or later"),
        ] {
            let e = TimedFault::parse(bad).expect_err(bad).to_string();
            assert!(e.contains(says) && e.contains(bad), "{bad}: {e}");
        }
    }
}
