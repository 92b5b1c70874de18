//! The EtherCAT master over ethercrab: bring-up of six drives to OP with distributed clocks, and the
//! cyclic exchange behind `sim_drive::ProcessImage`. This is the glue that needs a segment to run: a
//! rig's behind a raw socket ([`EthercatSegment::open`]) or the emulated one in-process
//! ([`EthercatSegment::open_emulated`]). Every rule it applies is a pure function in `pdo` or
//! `cycle`, tested there; a drive that refuses a step is named with its AL status code.
//!
//! Drive order is ring order: the first drive after the master's port is slider 1.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ethercrab::error::Error as BusError;
use ethercrab::std::{ethercat_now, tx_rx_task};
use ethercrab::subdevice_group::{DcConfiguration, HasDc, NoDc, Op, PreOp, PreOpPdi};
use ethercrab::{
    AlStatusCode, Command, DcSync, DefaultLock, EtherCrabWireRead, MainDevice, MainDeviceConfig,
    PduLoop, PduStorage, RegisterAddress, SubDevice, SubDeviceGroup, SubDeviceRef, SubDeviceState,
    Timeouts,
};
use sim_drive::{ProcessImage, RxPdo, TransportError, TxPdo};

use crate::cycle::{
    REG_WATCHDOG_DIVIDER, REG_WATCHDOG_TIME_PD, WATCHDOG_DIVIDER, WATCHDOG_TICK_S, check_wkc,
    dc_difference_ns, expected_wkc, inputs_read_by_all, interpolation_time, sync0_cycle,
    watchdog_ticks,
};
use crate::emulated::EmulatedRing;
use crate::emulated::link::Link;
use crate::pdo::{SdoValue, check_layout, mapping_writes, pack_rx, unpack_tx};
use crate::{EthercatError, check_interface, socket_error};

/// Devices the group can hold: the six drives, with room to report a seventh that should not be
/// there (a power of two, as ethercrab's storage wants).
const MAX_SUBDEVICES: usize = 8;
/// Bytes of the process data image: 6 x (15 + 7) = 132 used.
const MAX_PDI: usize = 256;
/// Frames in flight and their size (one Ethernet frame).
const MAX_FRAMES: usize = 16;
const MAX_PDU_DATA: usize = PduStorage::element_size(1100);
/// The drives the adapter drives.
const DRIVES: usize = 6;
/// Interpolation time period (CiA 402): the drives' cyclic-synchronous sample period.
const INTERPOLATION_TIME: u16 = 0x60C2;
/// The configured station address ethercrab gives the first device (the next get +1).
const FIRST_STATION_ADDRESS: u16 = 0x1000;

type Group<S, DC> = SubDeviceGroup<MAX_SUBDEVICES, MAX_PDI, DefaultLock, S, DC>;

/// How to bring the segment up.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentConfig {
    /// The network interface the drives hang off, e.g. `eth0`.
    pub interface: String,
    /// Servo period (s): the SYNC0 cycle.
    pub period_s: f64,
    /// The drives' process-data watchdog (s): without a frame for this long they fault and stop.
    pub watchdog_s: f64,
    /// A frame not back within this is lost (s). A round trip over six drives takes tens of us.
    pub frame_timeout_s: f64,
    /// The DC clocks count as aligned when every drive is within this of the reference (ns).
    pub dc_settled_ns: i64,
    /// Time the clocks get to align, and the drives to reach OP (s).
    pub settle_s: f64,
    /// The emulated segment only: the cyclic exchange in lockstep once the drives are in OP
    /// ([`EthercatSegment::enter_lockstep`]). A real segment refuses it.
    pub lockstep: bool,
}

impl SegmentConfig {
    /// Defaults for `interface` at `period_s`: a watchdog of 10 periods (the emulated drives' too),
    /// frames lost after 2 ms, clocks aligned within 1 us in 5 s.
    pub fn new(interface: &str, period_s: f64) -> SegmentConfig {
        SegmentConfig {
            interface: interface.to_string(),
            period_s,
            watchdog_s: 10.0 * period_s,
            frame_timeout_s: 2e-3,
            dc_settled_ns: 1000,
            settle_s: 5.0,
            lockstep: false,
        }
    }
}

/// What a drive reported at PRE-OP.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveInfo {
    /// The name in its EEPROM.
    pub name: String,
    /// 0x6502, supported drive modes.
    pub supported_modes: u32,
    /// 0x6075, motor rated current (A): what 1000 per mille of torque stands for.
    pub rated_current_a: f64,
}

/// Register of sync manager 2's control byte (0x0800 + 8 x 2 + 4), and its watchdog trigger bit.
const REG_SM2_CONTROL: u16 = 0x0814;
const SM_WATCHDOG_TRIGGER: u8 = 0x40;

/// Six drives in OP with distributed clocks, exchanging process data once per call.
pub struct EthercatSegment {
    maindevice: Arc<MainDevice<'static>>,
    /// Taken on drop, to bring the drives back to INIT.
    group: Option<Group<Op, HasDc>>,
    cycle: Duration,
    next_at: Instant,
    expected_wkc: u16,
    missed: u32,
    watchdog_cycles: u32,
    /// What each drive reported at PRE-OP, slider order.
    pub drives: Vec<DriveInfo>,
    /// The interface, or `emulated` for the emulated segment.
    pub interface: String,
    /// The emulated segment's wire, pumped from within every exchange.
    link: Option<Link>,
    /// The emulated segment in lockstep: no waiting for a cycle's slot ([`Self::enter_lockstep`]).
    lockstep: bool,
    /// Why the last exchange's inputs are not those every drive latched (a lost frame, a working
    /// counter short of some drive's inputs); `None` when they are.
    stale: Option<TransportError>,
}

/// The servo cycle, the interpolation time and the watchdog ticks a configuration asks for, or the
/// rule it breaks.
fn rules(cfg: &SegmentConfig) -> Result<(Duration, (u8, i8), u16), EthercatError> {
    timing_rules(cfg)?;
    let cycle = sync0_cycle(cfg.period_s)?;
    let interpolation = interpolation_time(cycle)?;
    let watchdog = watchdog_ticks(cfg.watchdog_s, cfg.period_s)?;
    Ok((cycle, interpolation, watchdog))
}

/// The bring-up's own times and limit in range, before any becomes a `Duration` (which a NaN, a
/// negative or a huge time would panic) or a never-met alignment.
fn timing_rules(cfg: &SegmentConfig) -> Result<(), EthercatError> {
    for (field, v, max_s, expected) in [
        (
            "frame_timeout_s",
            cfg.frame_timeout_s,
            1.0,
            "a time above 0 s and at most 1 s",
        ),
        (
            "settle_s",
            cfg.settle_s,
            600.0,
            "a time above 0 s and at most 600 s",
        ),
    ] {
        if !(v > 0.0 && v <= max_s) {
            return Err(EthercatError::Setting {
                field,
                expected,
                found: format!("{v} s"),
            });
        }
    }
    if cfg.dc_settled_ns < 1 {
        return Err(EthercatError::Setting {
            field: "dc_settled_ns",
            expected: "at least 1 ns",
            found: format!("{} ns", cfg.dc_settled_ns),
        });
    }
    Ok(())
}

/// Lockstep asked of a real segment.
fn lockstep_refused(interface: &str) -> EthercatError {
    EthercatError::Bus {
        step: "lockstep",
        message: format!(
            "{interface} is a real segment: its drives keep the wall clock's time; lockstep is for the emulated one"
        ),
    }
}

fn bus(step: &'static str) -> impl Fn(BusError) -> EthercatError {
    move |e| EthercatError::Bus {
        step,
        message: e.to_string(),
    }
}

impl EthercatSegment {
    /// Brings the segment up: checks the cycle and the interface, opens the raw socket, then INIT to
    /// PRE-OP, the PDO mapping and watchdog, DC alignment, SYNC0, SAFE-OP, OP.
    pub fn open(cfg: &SegmentConfig) -> Result<EthercatSegment, EthercatError> {
        rules(cfg)?;
        if cfg.lockstep {
            return Err(lockstep_refused(&cfg.interface));
        }
        check_interface(&cfg.interface)?;
        let (tx, rx, pdu_loop) = split_storage()?;
        let task =
            tx_rx_task(&cfg.interface, tx, rx).map_err(|e| socket_error(&cfg.interface, &e))?;
        std::thread::Builder::new()
            .name("ethercat-frames".into())
            .spawn(move || pollster::block_on(task))
            .map_err(|e| EthercatError::Bus {
                step: "frame task",
                message: e.to_string(),
            })?;
        EthercatSegment::start(cfg, pdu_loop, None, cfg.interface.clone())
    }

    /// Brings up the emulated segment `ring` exactly as [`EthercatSegment::open`] brings up a rig:
    /// the same frames, the same bring-up and the same cyclic exchange, the frames going to the six
    /// emulated drives in-process instead of through a raw socket (`cfg.interface` is not used).
    pub fn open_emulated(
        cfg: &SegmentConfig,
        ring: &EmulatedRing,
    ) -> Result<EthercatSegment, EthercatError> {
        rules(cfg)?;
        let (tx, rx, pdu_loop) = split_storage()?;
        let link = Link::new(ring.clone(), tx, rx);
        let mut segment = EthercatSegment::start(cfg, pdu_loop, Some(link), "emulated".into())?;
        if cfg.lockstep {
            segment.enter_lockstep()?;
        }
        Ok(segment)
    }

    fn start(
        cfg: &SegmentConfig,
        pdu_loop: PduLoop<'static>,
        mut link: Option<Link>,
        interface: String,
    ) -> Result<EthercatSegment, EthercatError> {
        let (cycle, interpolation, watchdog) = rules(cfg)?;
        let maindevice = Arc::new(MainDevice::new(
            pdu_loop,
            Timeouts {
                pdu: Duration::from_secs_f64(cfg.frame_timeout_s),
                state_transition: Duration::from_secs_f64(cfg.settle_s),
                ..Timeouts::default()
            },
            MainDeviceConfig::default(),
        ));
        let (group, drives, expected_wkc) = block_on(
            link.as_mut(),
            bring_up(&maindevice, cfg, cycle, interpolation, watchdog),
        )?;
        Ok(EthercatSegment {
            maindevice,
            group: Some(group),
            cycle,
            next_at: Instant::now(),
            expected_wkc,
            missed: 0,
            watchdog_cycles: (f64::from(watchdog) * WATCHDOG_TICK_S / cfg.period_s).ceil() as u32,
            drives,
            interface,
            link,
            lockstep: false,
            stale: None,
        })
    }

    /// On the emulated segment, runs the cyclic exchange in lockstep from now on: no exchange
    /// waits for its cycle's slot, and the segment's time advances one cycle per exchange
    /// ([`crate::emulated::Ring::enter_lockstep`]), so that a run does not depend on the host's
    /// scheduling. A segment of real drives refuses: their time is the wall clock's.
    pub fn enter_lockstep(&mut self) -> Result<(), EthercatError> {
        let Some(link) = self.link.as_ref() else {
            return Err(lockstep_refused(&self.interface));
        };
        link.ring()
            .lock()
            .enter_lockstep(self.cycle.as_nanos() as u64);
        self.lockstep = true;
        Ok(())
    }

    /// One exchange now, without waiting for the cycle's slot: what [`ProcessImage::exchange`] does
    /// once the slot has come (for benchmarks and tests that keep their own time).
    pub fn exchange_now(&mut self, rx: &[RxPdo; 6]) -> Result<[TxPdo; 6], TransportError> {
        let started = Instant::now();
        for (i, sd) in self
            .group()?
            .iter(&self.maindevice)
            .take(DRIVES)
            .enumerate()
        {
            pack_rx(i + 1, &rx[i], &mut sd.outputs_raw_mut()).map_err(|e| segment(&e))?;
        }
        let group = self.group.as_ref().ok_or_else(|| TransportError::Segment {
            message: "the segment is shut down".into(),
        })?;
        let r = match block_on(self.link.as_mut(), group.tx_rx_dc(&self.maindevice)) {
            Ok(r) => r,
            Err(e) => {
                self.missed += 1;
                self.next_at = started + self.cycle;
                let e = match e {
                    BusError::Timeout(_) => TransportError::NoFrame {
                        missed: self.missed,
                    },
                    e => TransportError::Segment {
                        message: e.to_string(),
                    },
                };
                self.stale = Some(e.clone());
                return Err(e);
            }
        };
        self.next_at = started + r.extra.next_cycle_wait;
        self.stale = None;
        if let Err(e) = check_wkc(r.working_counter, self.expected_wkc, &mut self.missed) {
            let count = |s| r.subdevice_states.iter().filter(|x| **x == s).count();
            let (op, safe_op) = (count(SubDeviceState::Op), count(SubDeviceState::SafeOp));
            if !inputs_read_by_all(r.working_counter, op, safe_op, DRIVES) {
                self.stale = Some(e.clone());
            }
            let not_op: Vec<(usize, SubDeviceState)> = r
                .subdevice_states
                .iter()
                .enumerate()
                .filter(|(_, s)| **s != SubDeviceState::Op)
                .map(|(i, s)| (i + 1, *s))
                .collect();
            if not_op.is_empty() {
                return Err(e);
            }
            let names = block_on(
                self.link.as_mut(),
                describe_states(&self.maindevice, &not_op),
            );
            return Err(TransportError::Segment {
                message: format!("{e}: {names}"),
            });
        }
        self.inputs()
    }

    /// The drive modes all six support (the AND of their 0x6502).
    pub fn supported_modes(&self) -> u32 {
        self.drives
            .iter()
            .fold(u32::MAX, |m, d| m & d.supported_modes)
    }

    fn group(&self) -> Result<&Group<Op, HasDc>, TransportError> {
        self.group.as_ref().ok_or_else(|| TransportError::Segment {
            message: "the segment is shut down".into(),
        })
    }

    fn inputs(&self) -> Result<[TxPdo; 6], TransportError> {
        let mut out = [TxPdo::default(); 6];
        for (i, sd) in self
            .group()?
            .iter(&self.maindevice)
            .take(DRIVES)
            .enumerate()
        {
            out[i] = unpack_tx(i + 1, &sd.inputs_raw()).map_err(|e| segment(&e))?;
        }
        Ok(out)
    }
}

impl Drop for EthercatSegment {
    /// OP to SAFE-OP to PRE-OP to INIT: the drives stop taking outputs in order, instead of running
    /// into their watchdog (and a fault to clear) when the frames stop with the process.
    fn drop(&mut self) {
        let Some(group) = self.group.take() else {
            return;
        };
        let md = &self.maindevice;
        let stepped_down = block_on(self.link.as_mut(), async {
            let g = group.into_safe_op(md).await?;
            let g = g.into_pre_op(md).await?;
            g.into_init(md).await
        });
        // A drop has no caller to return this to; the operator is told, since the drives then
        // stop on their watchdog instead (a fault to clear at the next bring-up).
        if let Err(e) = stepped_down {
            eprintln!(
                "warning: the EtherCAT drives did not step down to INIT ({e}); they stop on their watchdog instead and report a fault to clear"
            );
        }
    }
}

/// Drives `fut` to completion on this thread: through the emulated wire when there is one (its
/// frames pumped from within the same poll), else with the frame task on its own thread.
fn block_on<F: std::future::Future>(link: Option<&mut Link>, fut: F) -> F::Output {
    match link {
        Some(l) => l.block_on(fut),
        None => pollster::block_on(fut),
    }
}

/// Frame storage for one MainDevice, living as long as the process (the frame task holds it).
fn split_storage() -> Result<
    (
        ethercrab::PduTx<'static>,
        ethercrab::PduRx<'static>,
        PduLoop<'static>,
    ),
    EthercatError,
> {
    let storage: &'static PduStorage<MAX_FRAMES, MAX_PDU_DATA> =
        Box::leak(Box::new(PduStorage::new()));
    storage.try_split().map_err(|()| EthercatError::Bus {
        step: "frame storage",
        message: "already in use".into(),
    })
}

/// The AL status (state, error flag) and AL status code of the drive at `station`.
async fn al_status(md: &MainDevice<'_>, station: u16) -> Option<(u16, u16)> {
    let status = Command::fprd(station, RegisterAddress::AlStatus.into())
        .receive::<u16>(md)
        .await
        .ok()?;
    let code = Command::fprd(station, RegisterAddress::AlStatusCode.into())
        .receive::<u16>(md)
        .await
        .ok()?;
    Some((status, code))
}

fn state_name(s: u16) -> String {
    match s & 0x0F {
        1 => "INIT".into(),
        2 => "PRE-OP".into(),
        3 => "BOOT".into(),
        4 => "SAFE-OP".into(),
        8 => "OP".into(),
        other => format!("state {other}"),
    }
}

fn code_text(code: u16) -> String {
    AlStatusCode::unpack_from_slice(&code.to_le_bytes())
        .map_or_else(|_| format!("{code:#06x}"), |c| c.to_string())
}

/// Why drives are not in OP, for the error of a short working counter: their AL state and code.
async fn describe_states(md: &MainDevice<'_>, not_op: &[(usize, SubDeviceState)]) -> String {
    let mut parts = Vec::new();
    for &(drive, state) in not_op {
        let station = FIRST_STATION_ADDRESS + drive as u16 - 1;
        parts.push(match al_status(md, station).await {
            Some((status, code)) if status & 0x10 != 0 => format!(
                "drive {drive} in {} with AL status code {}",
                state_name(status),
                code_text(code)
            ),
            Some((status, _)) => format!("drive {drive} in {}", state_name(status)),
            None => format!("drive {drive} does not answer ({state:?}): off the segment"),
        });
    }
    parts.join("; ")
}

/// The error of a state transition that failed: the drives that refused it, with their AL status
/// code, or the bus error if none did.
async fn refusal(
    md: &MainDevice<'_>,
    drives: usize,
    step: &'static str,
    requested: &'static str,
    e: BusError,
) -> EthercatError {
    let mut refused = Vec::new();
    for i in 0..drives {
        if let Some((status, code)) = al_status(md, FIRST_STATION_ADDRESS + i as u16).await
            && status & 0x10 != 0
        {
            refused.push((i + 1, status, code));
        }
    }
    match refused.first() {
        Some(&(drive, status, code)) => EthercatError::AlRefused {
            drive,
            requested,
            state: state_name(status),
            code,
            reason: code_text(code),
            others: refused.len() - 1,
        },
        None => bus(step)(e),
    }
}

fn segment(e: &EthercatError) -> TransportError {
    TransportError::Segment {
        message: e.to_string(),
    }
}

/// Sleeps until `t`, the last 200 us spinning: a plain sleep overshoots by up to a scheduler tick.
fn wait_until(t: Instant) {
    let spin = Duration::from_micros(200);
    let now = Instant::now();
    if t > now + spin {
        std::thread::sleep(t - now - spin);
    }
    while Instant::now() < t {
        std::hint::spin_loop();
    }
}

/// What a timeout of ethercrab's waited for, in the words of its `Timeouts`.
fn timeout_name(kind: ethercrab::error::TimeoutError) -> &'static str {
    use ethercrab::error::TimeoutError as T;
    match kind {
        T::StateTransition => "state transition",
        T::Pdu => "frame (PDU)",
        T::Eeprom => "SII EEPROM",
        T::MailboxEcho => "mailbox echo",
        T::MailboxResponse => "mailbox response",
    }
}

async fn bring_up(
    md: &MainDevice<'_>,
    cfg: &SegmentConfig,
    cycle: Duration,
    interpolation: (u8, i8),
    watchdog_ticks: u16,
) -> Result<(Group<Op, HasDc>, Vec<DriveInfo>, u16), EthercatError> {
    let mut group = init_to_pre_op(md, cfg).await?;
    let mut drives = Vec::with_capacity(DRIVES);
    for (i, mut sd) in group.iter_mut(md).enumerate() {
        drives.push(configure_drive(&mut sd, i + 1, interpolation, watchdog_ticks).await?);
    }
    let group = match group.into_pre_op_pdi(md).await {
        Ok(g) => g,
        Err(e) => {
            return Err(refusal(md, DRIVES, "process data image at PRE-OP", "PRE-OP", e).await);
        }
    };
    let sizes = check_process_data(&group, md).await?;
    align_clocks(&group, md, cfg, cycle).await?;
    let group = pre_op_to_op(group, md, cfg, cycle).await?;
    Ok((group, drives, expected_wkc(&sizes)))
}

/// INIT to PRE-OP: finds the devices on the segment and refuses unless they are the six drives.
async fn init_to_pre_op(
    md: &MainDevice<'_>,
    cfg: &SegmentConfig,
) -> Result<Group<PreOp, NoDc>, EthercatError> {
    let init = md
        .init_single_group::<MAX_SUBDEVICES, MAX_PDI>(ethercat_now)
        .await;
    let init = match init {
        Err(e @ BusError::Timeout(ethercrab::error::TimeoutError::StateTransition))
        | Err(e @ BusError::StateTransition) => {
            let n = md.num_subdevices();
            return Err(refusal(md, n, "INIT to PRE-OP", "PRE-OP", e).await);
        }
        other => other,
    };
    let found = md.num_subdevices();
    let group = init.map_err(|e| match e {
            // Only a frame that nothing answered means nothing is there.
            BusError::Timeout(ethercrab::error::TimeoutError::Pdu) if found == 0 => EthercatError::Bus {
                step: "INIT to PRE-OP",
                message: format!(
                    "no EtherCAT device answered on {} within {} ms; check the cable to the first drive's IN port and that the drives have logic power",
                    cfg.interface,
                    cfg.frame_timeout_s * 1e3
                ),
            },
            BusError::Timeout(kind) => EthercatError::Bus {
                step: "INIT to PRE-OP",
                message: format!(
                    "{found} device(s) found on {}, then the {} timeout expired ({e}) while reading their configuration",
                    cfg.interface,
                    timeout_name(kind),
                ),
            },
            e => bus("INIT to PRE-OP")(e),
        })?;
    if group.len() != DRIVES {
        let names: Vec<String> = group.iter(md).map(|s| s.name().to_string()).collect();
        return Err(EthercatError::DriveCount {
            expected: DRIVES,
            found: group.len(),
            names: if names.is_empty() {
                "none answered".into()
            } else {
                names.join(", ")
            },
        });
    }
    Ok(group)
}

/// Configures drive `drive` (1-based) at PRE-OP: reads its supported modes (0x6502) and rated
/// current (0x6075), writes the PDO mapping, the interpolation time (0x60C2) and the process-data
/// watchdog (0x0400, 0x0420), and selects SYNC0; returns what it reported.
async fn configure_drive(
    sd: &mut SubDeviceRef<'_, &mut SubDevice>,
    drive: usize,
    interpolation: (u8, i8),
    watchdog_ticks: u16,
) -> Result<DriveInfo, EthercatError> {
    let sdo = |what, index, sub| {
        move |e: BusError| EthercatError::Sdo {
            drive,
            what,
            index,
            sub,
            message: e.to_string(),
        }
    };
    let modes: u32 = sd
        .sdo_read(0x6502, 0)
        .await
        .map_err(sdo("upload", 0x6502, 0))?;
    let rated_ma: u32 = sd
        .sdo_read(0x6075, 0)
        .await
        .map_err(sdo("upload", 0x6075, 0))?;
    for w in mapping_writes() {
        let r = match w.value {
            SdoValue::U8(v) => sd.sdo_write(w.index, w.sub, v).await,
            SdoValue::U16(v) => sd.sdo_write(w.index, w.sub, v).await,
            SdoValue::U32(v) => sd.sdo_write(w.index, w.sub, v).await,
        };
        r.map_err(sdo("download", w.index, w.sub))?;
    }
    sd.sdo_write(INTERPOLATION_TIME, 1, interpolation.0)
        .await
        .map_err(sdo("download", INTERPOLATION_TIME, 1))?;
    sd.sdo_write(INTERPOLATION_TIME, 2, interpolation.1)
        .await
        .map_err(sdo("download", INTERPOLATION_TIME, 2))?;
    sd.register_write(REG_WATCHDOG_DIVIDER, WATCHDOG_DIVIDER)
        .await
        .map_err(bus("watchdog divider (0x0400)"))?;
    sd.register_write(REG_WATCHDOG_TIME_PD, watchdog_ticks)
        .await
        .map_err(bus("process-data watchdog (0x0420)"))?;
    sd.set_dc_sync(DcSync::Sync0);
    Ok(DriveInfo {
        name: sd.name().to_string(),
        supported_modes: modes,
        rated_current_a: f64::from(rated_ma) / 1000.0,
    })
}

/// Checks each drive's process data at PRE-OP: its input and output sizes (bytes), and the
/// watchdog trigger in sync manager 2's control byte (0x0814); returns the sizes, drive order.
async fn check_process_data(
    group: &Group<PreOpPdi, NoDc>,
    md: &MainDevice<'_>,
) -> Result<Vec<(usize, usize)>, EthercatError> {
    let mut sizes = Vec::with_capacity(DRIVES);
    for (i, sd) in group.iter(md).enumerate() {
        let (inputs, outputs) = (sd.inputs_raw().len(), sd.outputs_raw().len());
        check_layout(i + 1, inputs, outputs)?;
        sizes.push((inputs, outputs));
        // ethercrab configures SM2 with the control byte of the drive's EEPROM: without its
        // watchdog trigger the watchdog of 0x0420 is never armed by the outputs.
        let control: u8 = sd
            .register_read(REG_SM2_CONTROL)
            .await
            .map_err(bus("sync manager 2 control (0x0814)"))?;
        if control & SM_WATCHDOG_TRIGGER == 0 {
            return Err(EthercatError::WatchdogTrigger {
                drive: i + 1,
                control,
            });
        }
    }
    Ok(sizes)
}

/// PRE-OP to OP with the clocks aligned: configures SYNC0 at `cycle`, then SAFE-OP, then OP, with
/// process data flowing at the DC cycle until every drive is in OP or `settle_s` has passed.
async fn pre_op_to_op(
    group: Group<PreOpPdi, NoDc>,
    md: &MainDevice<'_>,
    cfg: &SegmentConfig,
    cycle: Duration,
) -> Result<Group<Op, HasDc>, EthercatError> {
    let group = group
        .configure_dc_sync(
            md,
            DcConfiguration {
                start_delay: Duration::from_millis(100),
                sync0_period: cycle,
                // Frames go out half a cycle away from SYNC0, where the drives latch them.
                sync0_shift: cycle / 2,
            },
        )
        .await
        .map_err(bus("SYNC0 configuration"))?;
    let group = match group.into_safe_op(md).await {
        Ok(g) => g,
        Err(e) => return Err(refusal(md, DRIVES, "PRE-OP to SAFE-OP", "SAFE-OP", e).await),
    };
    let group = match group.request_into_op(md).await {
        Ok(g) => g,
        Err(e) => return Err(refusal(md, DRIVES, "SAFE-OP to OP", "OP", e).await),
    };
    // The drives reach OP only while process data flow at the DC cycle.
    let deadline = Instant::now() + Duration::from_secs_f64(cfg.settle_s);
    loop {
        let t = Instant::now();
        let r = group.tx_rx_dc(md).await.map_err(bus("SAFE-OP to OP"))?;
        if r.all_op() {
            break;
        }
        if t > deadline {
            let e = BusError::Timeout(ethercrab::error::TimeoutError::StateTransition);
            return Err(refusal(md, DRIVES, "SAFE-OP to OP", "OP", e).await);
        }
        wait_until(t + r.extra.next_cycle_wait);
    }
    Ok(group)
}

/// Sends process data with the reference clock's time until every drive's clock is within
/// `dc_settled_ns` of it (register 0x092C), or refuses after `settle_s`.
async fn align_clocks(
    group: &Group<PreOpPdi, ethercrab::subdevice_group::NoDc>,
    md: &MainDevice<'_>,
    cfg: &SegmentConfig,
    cycle: Duration,
) -> Result<(), EthercatError> {
    let start = Instant::now();
    loop {
        let t = Instant::now();
        group
            .tx_rx_sync_system_time(md)
            .await
            .map_err(bus("distributed clock alignment"))?;
        let (mut worst, mut worst_drive) = (0i64, 0usize);
        for (i, sd) in group.iter(md).enumerate() {
            let raw: u32 = sd
                .register_read(RegisterAddress::DcSystemTimeDifference)
                .await
                .map_err(bus("distributed clock alignment"))?;
            let d = dc_difference_ns(raw);
            if d.abs() > worst.abs() {
                (worst, worst_drive) = (d, i + 1);
            }
        }
        if worst.abs() < cfg.dc_settled_ns {
            return Ok(());
        }
        if start.elapsed().as_secs_f64() > cfg.settle_s {
            return Err(EthercatError::DcDrift {
                drive: worst_drive,
                difference_ns: worst,
                limit_ns: cfg.dc_settled_ns,
                settle_s: cfg.settle_s,
            });
        }
        wait_until(t + cycle);
    }
}

impl ProcessImage for EthercatSegment {
    fn slaves(&self) -> usize {
        self.group.as_ref().map_or(0, |g| g.len())
    }

    /// Waits for this cycle's slot, writes the outputs, sends one frame (LRW with the DC time) and
    /// returns the inputs it brought back. A lost frame or a wrong working counter is an error.
    fn exchange(&mut self, rx: &[RxPdo; 6]) -> Result<[TxPdo; 6], TransportError> {
        if !self.lockstep {
            wait_until(self.next_at);
        }
        self.exchange_now(rx)
    }

    /// The inputs of the last exchange (the bring-up's, at configuration); refused when that
    /// exchange did not bring back every drive's inputs (a lost frame, a short working counter),
    /// since the process image then holds what was sent, not what the drives latched.
    fn read_only(&mut self) -> Result<[TxPdo; 6], TransportError> {
        match &self.stale {
            Some(e) => Err(e.clone()),
            None => self.inputs(),
        }
    }

    /// The watchdog written at PRE-OP (register 0x0420), in whole cycles.
    fn watchdog_cycles(&self) -> Option<u32> {
        Some(self.watchdog_cycles)
    }
}
