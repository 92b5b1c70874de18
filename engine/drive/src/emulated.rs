//! Six emulated AKD drives on an emulated segment, for testing the adapter without hardware: the
//! CiA 402 state machine, the PDO layout, and fault behaviour (watchdog when process data stops, safe
//! torque off, a stuck statusword, an error code). Their motion comes from the simulated rig: the
//! torque commands of enabled drives become the rig's force commands, its encoders their positions.

use crate::cia402::{DriveState, controlword};
use crate::process::{ProcessImage, RxPdo, TransportError, TxPdo};
use crate::scaling::Scaling;

/// Error codes (0x603F) the emulator raises; from CiA 301/402 where one fits.
pub mod error_code {
    /// Process data stopped for longer than the watchdog (sync manager watchdog).
    pub const WATCHDOG: u16 = 0x8130;
    /// Safe torque off was opened while enabled.
    pub const SAFE_TORQUE_OFF: u16 = 0x5441;
}

/// One emulated drive's state machine.
#[derive(Clone, Debug)]
pub struct EmulatedDrive {
    /// The drive's state in the CiA 402 state machine; "switch on disabled" at start.
    pub state: DriveState,
    /// What 0x603F reports: the last fault's code ([`error_code`]), 0 at start and after a fault
    /// reset.
    pub error_code: u16,
    mode: i8,
    last_controlword: u16,
    /// Safe torque off: while set, the drive cannot be enabled, and opening it while enabled faults.
    pub safe_torque_off: bool,
    /// A stuck statusword: the drive stops reporting its state (frozen at the current word).
    pub stuck_statusword: Option<u16>,
}

impl Default for EmulatedDrive {
    fn default() -> Self {
        EmulatedDrive {
            state: DriveState::SwitchOnDisabled,
            error_code: 0,
            mode: 0,
            last_controlword: 0,
            safe_torque_off: false,
            stuck_statusword: None,
        }
    }
}

impl EmulatedDrive {
    /// Raises a fault with `code` (a drive fault mid-run).
    pub fn fault(&mut self, code: u16) {
        self.state = DriveState::Fault;
        self.error_code = code;
    }

    /// Applies one cycle's controlword (CiA 402 transitions 2-12 and 15).
    pub fn command(&mut self, cw: u16, mode: i8) {
        use DriveState::*;
        let rising_reset = cw & controlword::FAULT_RESET != 0
            && self.last_controlword & controlword::FAULT_RESET == 0;
        self.last_controlword = cw;
        self.mode = mode;
        if self.safe_torque_off && self.state == OperationEnabled {
            self.fault(error_code::SAFE_TORQUE_OFF);
            return;
        }
        let low = cw & 0x0F;
        self.state = match self.state {
            Fault if rising_reset => {
                self.error_code = 0;
                SwitchOnDisabled
            }
            Fault | FaultReactionActive => Fault,
            _ if low & 0x02 == 0 => SwitchOnDisabled,
            QuickStopActive => {
                if low == controlword::QUICK_STOP {
                    SwitchOnDisabled
                } else {
                    QuickStopActive
                }
            }
            OperationEnabled if low & 0x04 == 0 => QuickStopActive,
            ReadyToSwitchOn | SwitchedOn if low & 0x04 == 0 => SwitchOnDisabled,
            SwitchOnDisabled | NotReadyToSwitchOn if low & 0x07 == controlword::SHUTDOWN => {
                ReadyToSwitchOn
            }
            ReadyToSwitchOn if low & 0x07 == controlword::SWITCH_ON && !self.safe_torque_off => {
                SwitchedOn
            }
            SwitchedOn if low == controlword::ENABLE_OPERATION && !self.safe_torque_off => {
                OperationEnabled
            }
            OperationEnabled if low == controlword::SWITCH_ON => SwitchedOn,
            SwitchedOn | OperationEnabled if low & 0x07 == controlword::SHUTDOWN => ReadyToSwitchOn,
            s => s,
        };
    }

    /// The statusword the drive reports (0x6041): its state's bits with bit 9 (remote) set, or the
    /// stuck word while [`EmulatedDrive::stuck_statusword`] is set.
    pub fn statusword(&self) -> u16 {
        self.stuck_statusword
            .unwrap_or(self.state.statusword() | 0x0200)
    }

    /// The mode the drive reports (0x6061): the mode of operation of the last controlword's cycle,
    /// whichever it is.
    pub fn mode_display(&self) -> i8 {
        self.mode
    }

    /// Whether the drive is in "operation enabled", so that its torque command acts.
    pub fn torque_enabled(&self) -> bool {
        self.state == DriveState::OperationEnabled
    }
}

/// Why the plant behind emulated drives could not take a period (a simulated rig refusing a
/// non-finite force, say): the plant's own error, kept whole as the source, shared so that the
/// transport errors that carry it stay `Clone`.
#[derive(Clone, Debug)]
pub struct PlantError(std::sync::Arc<dyn std::error::Error + Send + Sync>);

impl PlantError {
    /// The plant's error `e`, kept whole.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> PlantError {
        PlantError(std::sync::Arc::new(e))
    }
    /// The plant's error.
    pub fn inner(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.0
    }
}

impl std::fmt::Display for PlantError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for PlantError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// Two plant errors are equal when they say the same (the transport's errors compare).
impl PartialEq for PlantError {
    fn eq(&self, other: &PlantError) -> bool {
        std::sync::Arc::ptr_eq(&self.0, &other.0) || self.0.to_string() == other.0.to_string()
    }
}

/// The plant behind the emulated drives: six forces in, encoder readings out, one period per call.
pub trait EmulatedPlant {
    /// Applies the six forces (N) for one servo period and returns the encoder positions (m) and
    /// velocity estimates (m/s) after it.
    fn step(&mut self, forces_n: &[f64; 6]) -> Result<([f64; 6], [f64; 6]), PlantError>;
    /// The encoder positions and velocities now, without stepping.
    fn read(&self) -> ([f64; 6], [f64; 6]);
}

/// One servo period of the plant behind emulated drives. The plant stays parked where it starts
/// (the platform on its supports, time not running) until a drive is first enabled: a run begins
/// when the drives take the platform, however many frames the bring-up took, so two transports
/// with different bring-ups start their runs from the same state. From then on every period steps
/// it, enabled or not (a drive disabled after a trip lets the platform sag).
pub fn plant_period<P: EmulatedPlant + ?Sized>(
    plant: &mut P,
    forces_n: &[f64; 6],
    any_enabled: bool,
    moving: &mut bool,
) -> Result<([f64; 6], [f64; 6]), PlantError> {
    *moving |= any_enabled;
    if *moving {
        plant.step(forces_n)
    } else {
        Ok(plant.read())
    }
}

/// Six emulated drives and the plant they move, as a process image.
pub struct EmulatedSegment<P: EmulatedPlant> {
    /// The six drives, index 0 to 5 for drives 1 to 6; tests inject faults through them.
    pub drives: [EmulatedDrive; 6],
    /// The plant the drives move.
    pub plant: P,
    /// The drives' scaling: per mille to force, metres to counts, velocity units.
    pub scaling: Scaling,
    /// Cycles without process data after which every drive faults; 0 turns the watchdog off (the
    /// adapter then refuses to configure).
    pub watchdog_cycles: u32,
    /// The transport drops the next `n` exchanges (no frame comes back): process data stop.
    pub drop_frames: u32,
    /// The next `n` frames come back with drive 6 not counted in the working counter (it neither
    /// read nor wrote its process data): the data are not fresh.
    pub short_wkc: u32,
    /// Cycles the emulator counted without a process-data exchange.
    missed: u32,
    /// Forces (N) of the last cycle, for tests.
    pub last_forces_n: [f64; 6],
    /// Cycles between a drive latching its inputs and the MainDevice reading them. On an EtherCAT
    /// segment this is 1: the frame that carries cycle k's outputs brings back the inputs the
    /// drives latched at the end of cycle k-1 (so does `sim_ethercat`'s emulated wire). 0 is the
    /// ideal sampled loop (inputs of the period just ended), as the direct `--backend sim` runs.
    pub input_latency_cycles: usize,
    /// The inputs latched but not yet read, oldest first.
    latched: std::collections::VecDeque<[TxPdo; 6]>,
    /// A drive was enabled: the plant moves ([`plant_period`]).
    moving: bool,
}

impl<P: EmulatedPlant> EmulatedSegment<P> {
    /// Six drives in "switch on disabled" on `plant` with `scaling`: a watchdog of 10 cycles, an
    /// input latency of one cycle, no frames dropped or short, the plant parked until a drive is
    /// enabled.
    pub fn new(plant: P, scaling: Scaling) -> Self {
        EmulatedSegment {
            drives: Default::default(),
            plant,
            scaling,
            watchdog_cycles: 10,
            drop_frames: 0,
            short_wkc: 0,
            missed: 0,
            last_forces_n: [0.0; 6],
            input_latency_cycles: 1,
            latched: std::collections::VecDeque::new(),
            moving: false,
        }
    }

    /// The inputs a frame brings back once the drives latched `now`: those of
    /// [`EmulatedSegment::input_latency_cycles`] cycles ago (the oldest there are, in the first
    /// cycles).
    fn delayed(&mut self, now: [TxPdo; 6]) -> [TxPdo; 6] {
        self.latched.push_back(now);
        while self.latched.len() > self.input_latency_cycles + 1 {
            self.latched.pop_front();
        }
        self.latched[0]
    }

    fn tx(&self, q: &[f64; 6], v: &[f64; 6], torque_pm: &[i16; 6]) -> [TxPdo; 6] {
        std::array::from_fn(|i| TxPdo {
            statusword: self.drives[i].statusword(),
            mode_display: self.drives[i].mode_display(),
            position_counts: self.scaling.counts(q[i]),
            velocity_units: (v[i] / self.scaling.m_per_s_per_unit).round() as i32,
            torque_actual_pm: torque_pm[i],
            error_code: self.drives[i].error_code,
        })
    }
}

impl<P: EmulatedPlant> ProcessImage for EmulatedSegment<P> {
    fn slaves(&self) -> usize {
        6
    }

    fn exchange(&mut self, rx: &[RxPdo; 6]) -> Result<[TxPdo; 6], TransportError> {
        // The plant's time goes on whether or not the frame arrives. A short working counter: five
        // drives take their outputs, drive 6 misses the cycle as if the frame had not reached it.
        let (lost, short) = (
            self.drop_frames > 0,
            self.drop_frames == 0 && self.short_wkc > 0,
        );
        let reached = if lost {
            self.drop_frames -= 1;
            0
        } else if short {
            self.short_wkc -= 1;
            5
        } else {
            6
        };
        if reached < 6 {
            self.missed += 1;
            if self.missed > self.watchdog_cycles {
                for d in &mut self.drives[reached..] {
                    if d.state != DriveState::Fault {
                        d.fault(error_code::WATCHDOG);
                    }
                }
            }
        } else {
            self.missed = 0;
        }
        for (d, r) in self.drives.iter_mut().zip(rx).take(reached) {
            d.command(r.controlword, r.mode);
        }
        let mut forces = [0.0; 6];
        let mut torque = [0i16; 6];
        for i in 0..6 {
            if self.drives[i].torque_enabled() {
                let pm = rx[i]
                    .target_torque_pm
                    .saturating_add(rx[i].torque_offset_pm);
                torque[i] = pm;
                forces[i] = self.scaling.force_n(pm);
            }
        }
        self.last_forces_n = forces;
        let enabled = self.drives.iter().any(EmulatedDrive::torque_enabled);
        let (q, v) = plant_period(&mut self.plant, &forces, enabled, &mut self.moving)
            .map_err(TransportError::Plant)?;
        // The drives latch their inputs every cycle, whether or not a frame reads them.
        let now = self.tx(&q, &v, &torque);
        let inputs = self.delayed(now);
        if lost {
            return Err(TransportError::NoFrame {
                missed: self.missed,
            });
        }
        if short {
            // Each drive counts 1 for its inputs and 2 for its outputs: 6 x 3 = 18 expected.
            return Err(TransportError::WorkingCounter {
                expected: 18,
                found: 15,
                missed: self.missed,
            });
        }
        Ok(inputs)
    }

    fn read_only(&mut self) -> Result<[TxPdo; 6], TransportError> {
        let latest = match self.latched.front() {
            Some(t) => *t,
            None => {
                let (q, v) = self.plant.read();
                self.tx(&q, &v, &[0; 6])
            }
        };
        Ok(latest)
    }

    fn watchdog_cycles(&self) -> Option<u32> {
        (self.watchdog_cycles > 0).then_some(self.watchdog_cycles)
    }
}
