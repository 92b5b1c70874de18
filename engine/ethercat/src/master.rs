//! The EtherCAT master over ethercrab: bring-up of six drives to OP with distributed clocks, and the
//! cyclic exchange behind `sim_drive::ProcessImage`. This is the glue that needs a segment to run;
//! every rule it applies is a pure function in `pdo` or `cycle`, tested there.
//!
//! Drive order is ring order: the first drive after the master's port is slider 1.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ethercrab::error::Error as BusError;
use ethercrab::std::{ethercat_now, tx_rx_task};
use ethercrab::subdevice_group::{DcConfiguration, HasDc, Op, PreOpPdi};
use ethercrab::{
    DcSync, DefaultLock, MainDevice, MainDeviceConfig, PduStorage, RegisterAddress, SubDeviceGroup,
    Timeouts,
};
use sim_drive::{ProcessImage, RxPdo, TransportError, TxPdo};

use crate::cycle::{
    REG_WATCHDOG_DIVIDER, REG_WATCHDOG_TIME_PD, WATCHDOG_DIVIDER, WATCHDOG_TICK_S, check_wkc,
    dc_difference_ns, expected_wkc, interpolation_time, sync0_cycle, watchdog_ticks,
};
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
    pub interface: String,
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
        let cycle = sync0_cycle(cfg.period_s)?;
        let interpolation = interpolation_time(cycle)?;
        let watchdog = watchdog_ticks(cfg.watchdog_s, cfg.period_s)?;
        check_interface(&cfg.interface)?;
        // The frame storage lives as long as the process: the frame task holds it.
        let storage: &'static PduStorage<MAX_FRAMES, MAX_PDU_DATA> =
            Box::leak(Box::new(PduStorage::new()));
        let (tx, rx, pdu_loop) = storage.try_split().map_err(|()| EthercatError::Bus {
            step: "frame storage",
            message: "already in use".into(),
        })?;
        let task =
            tx_rx_task(&cfg.interface, tx, rx).map_err(|e| socket_error(&cfg.interface, &e))?;
        std::thread::Builder::new()
            .name("ethercat-frames".into())
            .spawn(move || pollster::block_on(task))
            .map_err(|e| EthercatError::Bus {
                step: "frame task",
                message: e.to_string(),
            })?;
        let maindevice = Arc::new(MainDevice::new(
            pdu_loop,
            Timeouts {
                pdu: Duration::from_secs_f64(cfg.frame_timeout_s),
                state_transition: Duration::from_secs_f64(cfg.settle_s),
                ..Timeouts::default()
            },
            MainDeviceConfig::default(),
        ));
        let (group, drives, expected_wkc) =
            pollster::block_on(bring_up(&maindevice, cfg, cycle, interpolation, watchdog))?;
        Ok(EthercatSegment {
            maindevice,
            group: Some(group),
            cycle,
            next_at: Instant::now(),
            expected_wkc,
            missed: 0,
            watchdog_cycles: (f64::from(watchdog) * WATCHDOG_TICK_S / cfg.period_s).ceil() as u32,
            drives,
            interface: cfg.interface.clone(),
        })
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
            out[i] = unpack_tx(i + 1, &sd.inputs_raw()).map_err(segment)?;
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
        let _ = pollster::block_on(async {
            let g = group.into_safe_op(md).await?;
            let g = g.into_pre_op(md).await?;
            g.into_init(md).await
        });
    }
}

fn segment(e: EthercatError) -> TransportError {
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

async fn bring_up(
    md: &MainDevice<'_>,
    cfg: &SegmentConfig,
    cycle: Duration,
    interpolation: (u8, i8),
    watchdog_ticks: u16,
) -> Result<(Group<Op, HasDc>, Vec<DriveInfo>, u16), EthercatError> {
    let mut group = md
        .init_single_group::<MAX_SUBDEVICES, MAX_PDI>(ethercat_now)
        .await
        .map_err(|e| match e {
            BusError::Timeout(_) => EthercatError::Bus {
                step: "INIT to PRE-OP",
                message: format!(
                    "no EtherCAT device answered on {} within {} ms; check the cable to the first drive's IN port and that the drives have logic power",
                    cfg.interface,
                    cfg.frame_timeout_s * 1e3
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
    let mut drives = Vec::with_capacity(DRIVES);
    for (i, mut sd) in group.iter_mut(md).enumerate() {
        let drive = i + 1;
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
        drives.push(DriveInfo {
            name: sd.name().to_string(),
            supported_modes: modes,
            rated_current_a: f64::from(rated_ma) / 1000.0,
        });
    }
    let group = group
        .into_pre_op_pdi(md)
        .await
        .map_err(bus("process data image at PRE-OP"))?;
    let mut sizes = Vec::with_capacity(DRIVES);
    for (i, sd) in group.iter(md).enumerate() {
        let (inputs, outputs) = (sd.inputs_raw().len(), sd.outputs_raw().len());
        check_layout(i + 1, inputs, outputs)?;
        sizes.push((inputs, outputs));
    }
    align_clocks(&group, md, cfg, cycle).await?;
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
    let group = group
        .into_safe_op(md)
        .await
        .map_err(bus("PRE-OP to SAFE-OP"))?;
    let group = group
        .request_into_op(md)
        .await
        .map_err(bus("SAFE-OP to OP"))?;
    // The drives reach OP only while process data flow at the DC cycle.
    let deadline = Instant::now() + Duration::from_secs_f64(cfg.settle_s);
    loop {
        let t = Instant::now();
        let r = group.tx_rx_dc(md).await.map_err(bus("SAFE-OP to OP"))?;
        if r.all_op() {
            break;
        }
        if t > deadline {
            return Err(EthercatError::Bus {
                step: "SAFE-OP to OP",
                message: format!(
                    "not all drives in OP after {} s: {:?}",
                    cfg.settle_s, r.subdevice_states
                ),
            });
        }
        wait_until(t + r.extra.next_cycle_wait);
    }
    Ok((group, drives, expected_wkc(&sizes)))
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
        let mut worst = 0i64;
        for sd in group.iter(md) {
            let raw: u32 = sd
                .register_read(RegisterAddress::DcSystemTimeDifference)
                .await
                .map_err(bus("distributed clock alignment"))?;
            worst = worst.max(dc_difference_ns(raw).abs());
        }
        if worst < cfg.dc_settled_ns {
            return Ok(());
        }
        if start.elapsed().as_secs_f64() > cfg.settle_s {
            return Err(EthercatError::Bus {
                step: "distributed clock alignment",
                message: format!(
                    "the drives' clocks are still {worst} ns apart after {} s (expected under {} ns)",
                    cfg.settle_s, cfg.dc_settled_ns
                ),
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
        wait_until(self.next_at);
        let started = Instant::now();
        for (i, sd) in self
            .group()?
            .iter(&self.maindevice)
            .take(DRIVES)
            .enumerate()
        {
            pack_rx(i + 1, &rx[i], &mut sd.outputs_raw_mut()).map_err(segment)?;
        }
        let r = match pollster::block_on(self.group()?.tx_rx_dc(&self.maindevice)) {
            Ok(r) => r,
            Err(e) => {
                self.missed += 1;
                self.next_at = started + self.cycle;
                return Err(match e {
                    BusError::Timeout(_) => TransportError::NoFrame {
                        missed: self.missed,
                    },
                    e => TransportError::Segment {
                        message: e.to_string(),
                    },
                });
            }
        };
        self.next_at = started + r.extra.next_cycle_wait;
        check_wkc(r.working_counter, self.expected_wkc, &mut self.missed)?;
        self.inputs()
    }

    /// The inputs of the last exchange (the bring-up's, at configuration).
    fn read_only(&mut self) -> [TxPdo; 6] {
        self.inputs().unwrap_or_default()
    }

    /// The watchdog written at PRE-OP (register 0x0420), in whole cycles.
    fn watchdog_cycles(&self) -> Option<u32> {
        Some(self.watchdog_cycles)
    }
}
