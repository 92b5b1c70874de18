//! One emulated AKD on the wire: its ESC (register space, SII, sync managers, FMMUs, distributed
//! clock, watchdog: [`super::esc`]), its AL state machine ([`super::al`]), its CoE mailbox
//! ([`super::coe`]) and its application: the object dictionary ([`super::dictionary`]) and the
//! CiA 402 state machine of `sim_drive::EmulatedDrive`, the same drive model the adapter's
//! emulated segment uses. Process data move between the sync managers' buffers and the
//! dictionary in mapping order.

use sim_drive::EmulatedDrive;
use sim_drive::cia402::object;
use sim_drive::emulated::error_code;

use super::dictionary::{Dictionary, Mapped};
use super::sii;

/// Bytes of the ESC's address space: registers 0x0000-0x0FFF, process RAM 0x1000-0x1FFF.
pub const MEMORY: usize = 0x2000;

/// AL states (register 0x0130, low nibble).
pub mod state {
    /// INIT: the state at power-on, where the MainDevice sets up the mailbox sync managers.
    pub const INIT: u8 = 0x01;
    /// PRE-OP: the mailbox (CoE SDO) in use, no process data; the PDO mapping is written here.
    pub const PRE_OP: u8 = 0x02;
    /// BOOT (firmware update): the emulated drive refuses it.
    pub const BOOT: u8 = 0x03;
    /// SAFE-OP: the inputs are valid, the outputs not taken.
    pub const SAFE_OP: u8 = 0x04;
    /// OP: the outputs are taken too.
    pub const OP: u8 = 0x08;

    /// The state's name.
    pub fn name(s: u8) -> &'static str {
        match s {
            INIT => "INIT",
            PRE_OP => "PRE-OP",
            BOOT => "BOOT",
            SAFE_OP => "SAFE-OP",
            OP => "OP",
            _ => "unknown",
        }
    }
}

/// AL status codes (ETG.1000.6 table 11) the emulated drive refuses with.
pub mod al_code {
    /// Invalid requested state change: BOOT, or a step up that skips a state.
    pub const INVALID_STATE_CHANGE: u16 = 0x0011;
    /// Unknown requested state: a state number that is none of the five.
    pub const UNKNOWN_STATE: u16 = 0x0012;
    /// Invalid mailbox configuration: INIT to PRE-OP with sync managers 0 and 1 not set up as the
    /// EEPROM's mailbox.
    pub const INVALID_MAILBOX_CONFIG: u16 = 0x0016;
    /// Sync manager watchdog: in OP, no outputs for longer than the process-data watchdog time.
    pub const SM_WATCHDOG: u16 = 0x001B;
    /// Invalid output configuration: PRE-OP to SAFE-OP with sync manager 2 not matching the
    /// assigned RxPDO.
    pub const INVALID_OUTPUT_CONFIG: u16 = 0x001D;
    /// Invalid input configuration: PRE-OP to SAFE-OP with sync manager 3 not matching the
    /// assigned TxPDO.
    pub const INVALID_INPUT_CONFIG: u16 = 0x001E;
    /// Synchronization error: in OP with SYNC0, the clock further than [`super::SYNC_TOLERANCE_NS`]
    /// off the reference.
    pub const SYNCHRONIZATION: u16 = 0x001A;
    /// Invalid DC SYNC configuration: SAFE-OP or OP requested with SYNC0 not active (register
    /// 0x0981).
    pub const INVALID_DC_SYNC: u16 = 0x0030;
    /// Invalid sync cycle time: the interpolation time 0x60C2 differs from the SYNC0 cycle.
    pub const INVALID_SYNC_CYCLE: u16 = 0x0035;
    /// Invalid SYNC0 cycle time: the cycle in register 0x09A0 is not one the drives run
    /// (`sim_drive::cycle`).
    pub const INVALID_SYNC0_CYCLE: u16 = 0x0036;
}

/// One SDO access the drive served, in the order received.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SdoRecord {
    /// A download (write) or an upload (read).
    pub download: bool,
    /// The object's index.
    pub index: u16,
    /// The object's sub-index.
    pub sub: u8,
    /// The bytes written (download) or returned (upload).
    pub data: Vec<u8>,
    /// The abort code, when the access was refused.
    pub abort: Option<u32>,
}

/// Faults a test injects into one drive.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// Abort the next download to this object (index, sub-index) with this code.
    pub sdo_abort: Option<(u16, u8, u32)>,
    /// Refuse the request for this AL state with this AL status code.
    pub refuse_state: Option<(u8, u16)>,
    /// Ignore the process data of the next `n` logical datagrams (its FMMUs do not answer): the
    /// working counter comes back short by this drive's count.
    pub skip_process_data: u32,
    /// The SII EEPROM interface stays busy (0x0502 bit 15) after a read command: the MainDevice
    /// waits for it until its EEPROM timeout.
    pub sii_busy: bool,
}

/// The drive's local clock: it boots at its own time and runs at its own rate. Writes of the
/// system time steer it (the ESC's drift compensation): half the difference is corrected per write,
/// and once the difference is under 1 us the clock runs at the reference's rate (an ideal rate
/// compensation, so that a pause in the frames does not let it drift off). A stuck clock keeps its
/// own rate and takes no correction.
#[derive(Clone, Debug, PartialEq)]
pub struct Clock {
    /// Rate error (parts per million) while the clock is not locked to the reference.
    pub drift_ppm: f64,
    /// The drift compensation does not act (a fault: the clock runs away from the reference).
    pub stuck: bool,
    /// Correction the compensation applied (ns).
    pub(super) correction_ns: i64,
    /// The reference's rate error (ppm) once locked to it.
    pub(super) locked_ppm: Option<f64>,
    /// The clock is piecewise linear from (host time, local time).
    pub(super) base: (u64, u64),
}

impl Clock {
    /// The rate (ppm) the clock runs at now.
    fn rate_ppm(&self) -> f64 {
        match self.locked_ppm {
            Some(r) if !self.stuck => r,
            _ => self.drift_ppm,
        }
    }

    /// Local time (ns) at host time `host_ns` (ns since the segment started).
    pub fn local_ns(&self, host_ns: u64) -> u64 {
        let dt = host_ns as i64 - self.base.0 as i64;
        let run = dt as f64 * (1.0 + self.rate_ppm() * 1e-6);
        self.base.1.wrapping_add_signed(run as i64)
    }

    /// Starts a new linear piece at `host_ns` (before the rate changes).
    pub(super) fn rebase(&mut self, host_ns: u64) {
        self.base = (host_ns, self.local_ns(host_ns));
    }
}

/// Times (ns since the segment started) of one frame at this drive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Times {
    /// The frame reaches port 0.
    pub arrive_ns: u64,
    /// The frame comes back through port 1 (from the drives after this one).
    pub back_ns: u64,
    /// Whether port 1 has a link (a drive after this one).
    pub port1: bool,
    /// The rate error (ppm) of the reference clock (drive 1), the rate a compensated clock locks to.
    pub reference_ppm: f64,
}

/// One emulated AKD.
pub struct SubDevice {
    /// Ring position, 1 for the drive after the MainDevice.
    pub number: usize,
    pub(super) mem: Vec<u8>,
    pub(super) sii: Vec<u8>,
    pub(super) al_state: u8,
    pub(super) al_error: bool,
    pub(super) al_code: u16,
    /// SM1 holds a response the MainDevice has not read.
    pub(super) mbx_in_full: bool,
    pub(super) clock: Clock,
    /// Host time of the last outputs in OP (the watchdog's trigger).
    pub(super) last_outputs_ns: Option<u64>,
    /// Outputs arrived in the frame being processed.
    pub(super) outputs_written: bool,
    pub(super) watchdog_expired: bool,
    pub(super) rx_map: Vec<Mapped>,
    pub(super) tx_map: Vec<Mapped>,
    pub(super) scratch: Vec<u8>,
    /// The object dictionary.
    pub od: Dictionary,
    /// The CiA 402 state machine (the same model as `sim_drive::EmulatedSegment`'s drives).
    pub drive: EmulatedDrive,
    /// Every SDO access served.
    pub sdo_log: Vec<SdoRecord>,
    /// Injected faults.
    pub faults: Faults,
}

/// A drive in OP, synchronised to SYNC0, whose clock is further than this from the reference's
/// (register 0x092C) loses synchronisation: it drops to SAFE-OP with AL status code 0x001A (ns).
pub const SYNC_TOLERANCE_NS: i64 = 10_000;

/// Modes an AKD reports in 0x6502: pp, pv, tq, hm, ip, csp, csv, cst.
pub const AKD_SUPPORTED_MODES: u32 = 0x0000_03ED;

impl SubDevice {
    /// Replaces the sync managers' control bytes in this drive's EEPROM (before the bring-up reads
    /// it), e.g. [`sii::SM_CONTROL_AS_DUMPED`], the AKD's own, whose SM2 does not trigger the
    /// process-data watchdog.
    pub fn set_eeprom_sm_control(&mut self, control: [u8; 4]) {
        self.sii = sii::image(0x4B44_0000 + self.number as u32, control);
    }

    /// Drive `number` (1-6) at power-on: INIT, its EEPROM, a dictionary reporting
    /// `rated_current_ma`, and a local clock booted 10 s + `number` x 0.7 s before the segment
    /// started, running `number` x 7 ppm fast.
    pub fn new(number: usize, rated_current_ma: u32) -> SubDevice {
        let serial = 0x4B44_0000 + number as u32;
        let mut d = SubDevice {
            number,
            mem: vec![0; MEMORY],
            sii: sii::akd_image(serial),
            al_state: state::INIT,
            al_error: false,
            al_code: 0,
            mbx_in_full: false,
            clock: Clock {
                drift_ppm: number as f64 * 7.0,
                stuck: false,
                correction_ns: 0,
                locked_ppm: None,
                base: (0, 10_000_000_000 + number as u64 * 700_000_000),
            },
            last_outputs_ns: None,
            outputs_written: false,
            watchdog_expired: false,
            rx_map: Vec::new(),
            tx_map: Vec::new(),
            scratch: Vec::with_capacity(2048),
            od: Dictionary::akd(rated_current_ma, AKD_SUPPORTED_MODES, serial),
            drive: EmulatedDrive::default(),
            sdo_log: Vec::new(),
            faults: Faults::default(),
        };
        d.power_on_registers();
        d.update_inputs(0, 0, 0);
        d
    }

    /// The AL state (register 0x0130's low nibble).
    pub fn al_state(&self) -> u8 {
        self.al_state
    }

    /// The AL status code (register 0x0134); 0 when the last request was accepted.
    pub fn al_status_code(&self) -> u16 {
        self.al_code
    }

    /// Whether the AL status shows an error (a refused request or a watchdog).
    pub fn al_error(&self) -> bool {
        self.al_error
    }

    /// The drive's clock (for fault injection: drift, a stuck compensation).
    pub fn clock_mut(&mut self) -> &mut Clock {
        &mut self.clock
    }

    /// The drive's clock.
    pub fn clock(&self) -> &Clock {
        &self.clock
    }

    /// The SDO downloads it accepted, as (index, sub-index, bytes), in order.
    pub fn downloads(&self) -> Vec<(u16, u8, Vec<u8>)> {
        self.sdo_log
            .iter()
            .filter(|r| r.download && r.abort.is_none())
            .map(|r| (r.index, r.sub, r.data.clone()))
            .collect()
    }

    /// A register as little-endian bytes (for tests).
    pub fn register(&self, addr: u16, len: usize) -> &[u8] {
        let a = usize::from(addr);
        &self.mem[a.min(MEMORY)..(a + len).min(MEMORY)]
    }

    /// Applies the outputs that arrived in this frame: the mapped objects from SM2's buffer into
    /// the dictionary, then the controlword and mode to the CiA 402 state machine.
    pub(super) fn end_of_frame(&mut self) {
        if !self.outputs_written {
            return;
        }
        self.outputs_written = false;
        let start = usize::from(sii::SM2_ADDR);
        let n: usize = self.rx_map.iter().map(|m| usize::from(m.bits) / 8).sum();
        let bytes = self.mem[start..start + n].to_vec();
        let map = std::mem::take(&mut self.rx_map);
        self.od.unpack(&map, &bytes);
        self.rx_map = map;
        let cw = self.od.u32(object::CONTROLWORD, 0) as u16;
        let mode = self.od.i32(object::MODES_OF_OPERATION, 0) as i8;
        self.drive.command(cw, mode);
    }

    /// The torque command (per mille) the drive applies now: target plus offset while operation
    /// is enabled, else 0.
    pub(super) fn torque_pm(&self) -> i16 {
        if !self.drive.torque_enabled() || self.al_state != state::OP {
            return 0;
        }
        let t = self.od.i32(object::TARGET_TORQUE, 0) as i16;
        let o = self.od.i32(object::TORQUE_OFFSET, 0) as i16;
        t.saturating_add(o)
    }

    /// Stores the drive's feedback in the dictionary and the inputs (SM3's buffer) in mapping
    /// order: statusword, mode display, position (counts), velocity (counts/s), torque, error code.
    pub(super) fn update_inputs(&mut self, counts: i32, velocity: i32, torque_pm: i16) {
        self.od
            .set(object::STATUSWORD, 0, i64::from(self.drive.statusword()));
        self.od.set(
            object::MODES_OF_OPERATION_DISPLAY,
            0,
            i64::from(self.drive.mode_display()),
        );
        self.od.set(object::POSITION_ACTUAL, 0, i64::from(counts));
        self.od.set(object::VELOCITY_ACTUAL, 0, i64::from(velocity));
        self.od.set(object::TORQUE_ACTUAL, 0, i64::from(torque_pm));
        self.od
            .set(object::ERROR_CODE, 0, i64::from(self.drive.error_code));
        let start = usize::from(sii::SM3_ADDR);
        let n: usize = self.tx_map.iter().map(|m| usize::from(m.bits) / 8).sum();
        let mut buf = vec![0u8; n];
        self.od.pack(&self.tx_map, &mut buf);
        self.mem[start..start + n].copy_from_slice(&buf);
    }

    /// What the drive checks by itself while frames come or not: the process-data watchdog (in OP
    /// with SM2's watchdog trigger on, outputs must arrive within the time of registers
    /// 0x0400/0x0420; otherwise the drive drops to SAFE-OP with AL status code 0x001B and faults,
    /// 0x603F = 0x8130), and the synchronisation to SYNC0 (a clock off the reference by more than
    /// [`SYNC_TOLERANCE_NS`] drops it to SAFE-OP with 0x001A). Evaluated when a frame arrives,
    /// which is the first time the MainDevice could see it.
    pub(super) fn supervise(&mut self, now_ns: u64) {
        if self.al_state != state::OP {
            return;
        }
        if self.register(0x0981, 1)[0] & 0x03 == 0x03
            && self.dc_difference_ns().abs() > SYNC_TOLERANCE_NS
        {
            self.al_state = state::SAFE_OP;
            self.al_error = true;
            self.al_code = al_code::SYNCHRONIZATION;
            self.last_outputs_ns = None;
            self.sync_al_registers();
            return;
        }
        let Some(last) = self.last_outputs_ns else {
            return;
        };
        let Some(timeout) = self.watchdog_ns() else {
            return;
        };
        if now_ns.saturating_sub(last) > timeout {
            self.watchdog_expired = true;
            self.al_state = state::SAFE_OP;
            self.al_error = true;
            self.al_code = al_code::SM_WATCHDOG;
            self.last_outputs_ns = None;
            if self.drive.state != sim_drive::cia402::DriveState::Fault {
                self.drive.fault(error_code::WATCHDOG);
            }
            self.sync_al_registers();
        }
    }

    /// The process-data watchdog time (ns), or `None` when it is off (time 0, or SM2's trigger off).
    pub fn watchdog_ns(&self) -> Option<u64> {
        let sm2_control = self.mem[0x0800 + 2 * 8 + 4];
        let divider = u64::from(u16::from_le_bytes([self.mem[0x0400], self.mem[0x0401]]));
        let ticks = u64::from(u16::from_le_bytes([self.mem[0x0420], self.mem[0x0421]]));
        (sm2_control & 0x40 != 0 && ticks > 0).then_some(ticks * (divider + 2) * 40)
    }
}
