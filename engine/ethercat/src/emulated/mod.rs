//! Six emulated AKD drives on a line, at the level of EtherCAT frames, so that the transport's own
//! bring-up and cyclic exchange run in CI without hardware.
//!
//! Each drive ([`SubDevice`]) processes the datagrams of every frame the MainDevice sends, in ring
//! order, as an ESC does: register space, SII EEPROM, AL state machine, CoE mailbox with SDO
//! aborts, sync managers, FMMUs, the distributed clock and the process-data watchdog, with working
//! counters counted per datagram. Behind the ESC is the AKD's object dictionary and the CiA 402
//! state machine of `sim_drive::EmulatedDrive`. The drives move an [`EmulatedPlant`]: the plant
//! advances one servo period per frame that carries process data (LRW), with the torques the
//! enabled drives command, and its encoders are the drives' positions; the inputs a frame reads are
//! those latched after the previous frame's period, as on a rig.
//!
//! The segment is shared ([`EmulatedRing`]) between the wire that connects it to ethercrab
//! ([`link`], pumped from the MainDevice's own polls) and a test that injects faults and inspects
//! the drives. Captures of the frames that crossed the wire are written as pcapng ([`pcap`]).

pub mod al;
pub mod coe;
pub mod dictionary;
pub mod esc;
pub mod frame;
pub mod link;
pub mod pcap;
pub mod sii;
pub mod subdevice;

use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use sim_drive::{EmulatedPlant, Scaling};

pub use frame::FrameError;
pub use pcap::Packet;
pub use subdevice::{Clock, Faults, SdoRecord, SubDevice, al_code, state};

/// Drives on the emulated segment.
pub const DRIVES: usize = 6;
/// Time a frame takes from one drive to the next (ns): cable, PHYs and the ESC's forwarding.
pub const HOP_NS: u64 = 1000;
/// Refusal reasons kept (the oldest are dropped).
const MAX_REASONS: usize = 64;

/// The emulated segment: six drives in a line and the plant they move.
pub struct Ring {
    /// The drives in ring order (drive 1 first).
    pub drives: Vec<SubDevice>,
    plant: Box<dyn EmulatedPlant + Send>,
    scaling: Scaling,
    start: Instant,
    start_unix_ns: u64,
    /// The next `n` frames are lost on their way back to the MainDevice (after the drives processed
    /// them).
    pub lose_frames: u32,
    /// The cable is cut before this drive (1-6): it and the drives after it no longer see frames.
    pub cut_before: Option<usize>,
    /// Frames processed.
    pub frames: u64,
    /// Frames refused, with the reason.
    pub refused: Vec<String>,
    /// The plant's last error, if it failed to step.
    pub plant_error: Option<sim_drive::PlantError>,
    /// A drive was enabled: the plant moves (`sim_drive::plant_period`).
    moving: bool,
    /// The segment's time of the run's start ([`Ring::started_ns`]).
    started_ns: Option<u64>,
    /// Frames since the one in which the plant began to move, up to the run's start.
    frames_moving: u32,
    capture: Option<Vec<Packet>>,
    /// In lockstep the segment's time is its own: it advances one cycle per process-data frame
    /// instead of with the wall clock ([`Ring::enter_lockstep`]).
    lockstep: Option<Lockstep>,
    /// What is to happen to the segment at a time of its own ([`Ring::schedule_at`]).
    scheduled: Vec<Scheduled>,
}

/// An action on the segment at `at_ns` of its time (a fault injected, for instance).
struct Scheduled {
    when: When,
    action: Box<dyn FnOnce(&mut Ring) + Send>,
}

/// When a scheduled action is due.
#[derive(Clone, Copy, Debug)]
enum When {
    /// At this time of the segment ([`Ring::now_ns`]).
    At(u64),
    /// This long after the drives first took the rig ([`Ring::started_ns`]): the run's time.
    AfterStart(u64),
}

/// The segment's own time in lockstep: `base_ns` when it began, `cycles` process-data frames
/// of `cycle_ns` since.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Lockstep {
    base_ns: u64,
    cycle_ns: u64,
    cycles: u64,
}

impl Ring {
    /// Six drives at power-on, reporting the rated current of `scaling` in 0x6075, and the plant.
    pub fn new(plant: Box<dyn EmulatedPlant + Send>, scaling: Scaling) -> Ring {
        let rated_ma = (scaling.rated_current_a * 1000.0).round() as u32;
        let mut ring = Ring {
            drives: (1..=DRIVES).map(|n| SubDevice::new(n, rated_ma)).collect(),
            plant,
            scaling,
            start: Instant::now(),
            start_unix_ns: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64),
            lose_frames: 0,
            cut_before: None,
            frames: 0,
            refused: Vec::new(),
            plant_error: None,
            moving: false,
            started_ns: None,
            frames_moving: 0,
            capture: None,
            lockstep: None,
            scheduled: Vec::new(),
        };
        let (q, v) = ring.plant.read();
        for (i, d) in ring.drives.iter_mut().enumerate() {
            let counts = ring.scaling.counts(q[i]);
            let vel = (v[i] / ring.scaling.m_per_s_per_unit).round() as i32;
            d.update_inputs(counts, vel, 0);
        }
        ring
    }

    /// Drive `n` (1-6), for a test to inject faults or inspect it. Panics, naming `n`, for a drive
    /// the segment does not have.
    pub fn drive(&mut self, n: usize) -> &mut SubDevice {
        assert!(
            (1..=DRIVES).contains(&n),
            "drive {n}: the emulated segment has drives 1 to {DRIVES}"
        );
        &mut self.drives[n - 1]
    }

    /// Starts (or restarts) recording every frame sent and every frame returned.
    pub fn start_capture(&mut self) {
        self.capture = Some(Vec::new());
    }

    /// The frames recorded since [`Ring::start_capture`], the capture going on.
    pub fn captured(&self) -> &[Packet] {
        self.capture.as_deref().unwrap_or(&[])
    }

    /// Writes the capture as a pcapng file Wireshark reads.
    pub fn write_capture(&self, path: &std::path::Path) -> std::io::Result<()> {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        pcap::write(&mut f, self.captured())?;
        std::io::Write::flush(&mut f)
    }

    fn record(&mut self, now_ns: u64, frame: &[u8]) {
        if let Some(c) = self.capture.as_mut() {
            c.push(Packet {
                time_ns: self.start_unix_ns + now_ns,
                data: frame.to_vec(),
            });
        }
    }

    /// Nanoseconds since the segment was created: on the wall clock, or in lockstep the time the
    /// process data have advanced it to.
    pub fn now_ns(&self) -> u64 {
        match self.lockstep {
            Some(l) => l.base_ns + l.cycles * l.cycle_ns,
            None => self.start.elapsed().as_nanos() as u64,
        }
    }

    /// From now on the segment keeps its own time: each process-data frame is one cycle of
    /// `cycle_ns` later than the one before, however long the host took between them. The
    /// drives' watchdog and clocks then see a MainDevice that is exactly on time, and a run is
    /// the same on a loaded machine as on an idle one (and as fast as the host allows). What
    /// depends on the host's timing (a MainDevice that stops sending) cannot happen in it.
    pub fn enter_lockstep(&mut self, cycle_ns: u64) {
        if self.lockstep.is_none() {
            self.lockstep = Some(Lockstep {
                base_ns: self.now_ns(),
                cycle_ns,
                cycles: 0,
            });
        }
    }

    /// Whether the segment keeps its own time ([`Ring::enter_lockstep`]).
    pub fn in_lockstep(&self) -> bool {
        self.lockstep.is_some()
    }

    /// Keeps why a frame was refused, on either side of the wire ([`Ring::refused`]); the latest
    /// 64 reasons are kept.
    pub fn note_refused(&mut self, reason: String) {
        if self.refused.len() >= MAX_REASONS {
            self.refused.remove(0);
        }
        self.refused.push(reason);
    }

    /// Runs `action` on the segment when the first frame at or after `at_ns` of its time
    /// ([`Ring::now_ns`]) arrives, before any drive sees that frame: in lockstep a fault then
    /// strikes at the same cycle of every run.
    pub fn schedule_at(&mut self, at_ns: u64, action: impl FnOnce(&mut Ring) + Send + 'static) {
        self.scheduled.push(Scheduled {
            when: When::At(at_ns),
            action: Box::new(action),
        });
    }

    /// Runs `action` on the first frame at least `after_ns` after the drives first took the rig
    /// ([`Ring::started_ns`]), before any drive sees that frame: a fault at a time of the run,
    /// however long the bring-up and the walk to "operation enabled" took.
    pub fn schedule_after_start(
        &mut self,
        after_ns: u64,
        action: impl FnOnce(&mut Ring) + Send + 'static,
    ) {
        self.scheduled.push(Scheduled {
            when: When::AfterStart(after_ns),
            action: Box::new(action),
        });
    }

    /// The segment's time ([`Ring::now_ns`]) of the run's start: the frame that carries the
    /// commands of the run's first tick (time zero). A drive was first enabled, and the rig began
    /// to move, two frames before; the frame between brought back the run's first reading, the
    /// inputs latched in the rig's first period. `None` before.
    pub fn started_ns(&self) -> Option<u64> {
        self.started_ns
    }

    /// Processes one frame now; see [`Ring::process_at`].
    pub fn process(&mut self, frame: &mut [u8]) -> Result<bool, FrameError> {
        let now = self.now_ns();
        self.process_at(frame, now)
    }

    /// Passes `frame` through the reachable drives in ring order at time `now_ns` (ns since the
    /// segment was created) and turns it into the frame that comes back. Returns whether it comes
    /// back (a lost frame does not); a malformed frame is refused, with the reason kept in
    /// [`Ring::refused`], before any drive processes it.
    pub fn process_at(&mut self, frame: &mut [u8], now_ns: u64) -> Result<bool, FrameError> {
        if self.moving && self.started_ns.is_none() {
            // The frame after the enabling one brings the first reading back; the one after that
            // carries the commands of the run's first tick.
            self.frames_moving += 1;
            if self.frames_moving == 2 {
                self.started_ns = Some(now_ns);
            }
        }
        let started = self.started_ns;
        let due = |s: &Scheduled| match s.when {
            When::At(t) => t <= now_ns,
            When::AfterStart(d) => started.is_some_and(|t0| t0 + d <= now_ns),
        };
        if self.scheduled.iter().any(due) {
            let (due, later): (Vec<Scheduled>, Vec<Scheduled>) =
                std::mem::take(&mut self.scheduled)
                    .into_iter()
                    .partition(due);
            self.scheduled = later;
            for s in due {
                (s.action)(self);
            }
        }
        self.record(now_ns, frame);
        let datagrams = match frame::datagrams(frame) {
            Ok(d) => d,
            Err(e) => {
                self.note_refused(e.to_string());
                return Err(e);
            }
        };
        for d in &mut self.drives {
            d.supervise(now_ns);
        }
        let reachable = self
            .cut_before
            .map_or(DRIVES, |c| c.clamp(1, DRIVES + 1) - 1);
        let reference_ppm = self.drives[0].clock().drift_ppm;
        for (k, d) in self.drives[..reachable].iter_mut().enumerate() {
            let port1 = k + 1 < reachable;
            d.set_links(port1);
            let t = subdevice::Times {
                arrive_ns: now_ns + k as u64 * HOP_NS,
                back_ns: now_ns + (2 * (reachable - 1) - k) as u64 * HOP_NS,
                port1,
                reference_ppm,
            };
            for dg in &datagrams {
                d.datagram(frame, dg, &t);
            }
        }
        if reachable > 0 {
            frame::mark_returned(frame);
        }
        for d in &mut self.drives[..reachable] {
            d.end_of_frame();
        }
        let process_data = datagrams.iter().any(|d| {
            matches!(
                d.command,
                frame::Command::Lrw | frame::Command::Lwr | frame::Command::Lrd
            )
        });
        if process_data {
            self.servo_period();
            if let Some(l) = self.lockstep.as_mut() {
                l.cycles += 1;
            }
        }
        self.frames += 1;
        if self.lose_frames > 0 {
            self.lose_frames -= 1;
            return Ok(false);
        }
        if reachable == 0 {
            // Nothing answers: the frame does not come back.
            return Ok(false);
        }
        self.record(now_ns + 2 * reachable as u64 * HOP_NS, frame);
        Ok(true)
    }

    /// One servo period of the plant with the drives' torques; then the drives latch its encoders.
    fn servo_period(&mut self) {
        let torque: [i16; DRIVES] = std::array::from_fn(|i| self.drives[i].torque_pm());
        let forces: [f64; DRIVES] = std::array::from_fn(|i| self.scaling.force_n(torque[i]));
        let enabled = self.drives.iter().any(|d| d.drive.torque_enabled());
        let (q, v) = match sim_drive::plant_period(
            self.plant.as_mut(),
            &forces,
            enabled,
            &mut self.moving,
        ) {
            Ok(qv) => qv,
            Err(e) => {
                self.plant_error = Some(e);
                self.plant.read()
            }
        };
        for (i, d) in self.drives.iter_mut().enumerate() {
            let counts = self.scaling.counts(q[i]);
            let vel = (v[i] / self.scaling.m_per_s_per_unit).round() as i32;
            d.update_inputs(counts, vel, torque[i]);
        }
    }
}

/// The emulated segment, shared between its wire and the test that drives it.
#[derive(Clone)]
pub struct EmulatedRing {
    inner: Arc<Mutex<Ring>>,
}

impl EmulatedRing {
    /// Six drives at power-on moving `plant`, with the drives' scaling (0x6075 reports its rated
    /// current).
    pub fn new(plant: impl EmulatedPlant + Send + 'static, scaling: Scaling) -> EmulatedRing {
        EmulatedRing {
            inner: Arc::new(Mutex::new(Ring::new(Box::new(plant), scaling))),
        }
    }

    /// The segment, locked: frames wait while it is held.
    pub fn lock(&self) -> MutexGuard<'_, Ring> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The segment's time as the supervisor's clock: in lockstep ([`Ring::enter_lockstep`]) the
/// deadline and the heartbeat are judged in the time the drives see, not the host's.
impl sim_drive::Clock for EmulatedRing {
    fn now_s(&self) -> f64 {
        self.lock().now_ns() as f64 * 1e-9
    }
}

#[cfg(test)]
mod tests {
    use super::dictionary::abort;
    use super::frame::tests::build;
    use super::*;

    struct Still;

    impl EmulatedPlant for Still {
        fn step(&mut self, _: &[f64; 6]) -> Result<([f64; 6], [f64; 6]), sim_drive::PlantError> {
            Ok(([0.0; 6], [0.0; 6]))
        }

        fn read(&self) -> ([f64; 6], [f64; 6]) {
            ([0.0; 6], [0.0; 6])
        }
    }

    fn ring() -> Ring {
        let scaling = Scaling {
            force_constant_n_per_a: 75.0,
            rated_current_a: 2.0,
            peak_current_a: 6.0,
            m_per_count: 1e-7,
            m_per_s_per_unit: 1e-7,
        };
        Ring::new(Box::new(Still), scaling)
    }

    /// In lockstep the segment's time is one cycle per process-data frame (LRW, code 12), however
    /// long the host takes, and other frames (a register read, code 4) do not move it.
    #[test]
    fn in_lockstep_time_is_one_cycle_per_process_data_frame() {
        let mut r = ring();
        assert!(!r.in_lockstep());
        r.enter_lockstep(500_000);
        let t0 = r.now_ns();
        std::thread::sleep(std::time::Duration::from_millis(2));
        assert_eq!(r.now_ns(), t0, "the wall clock does not move it");
        for k in 1..=3 {
            let mut f = build(&[(12, 0x0001_0000, &[0u8; 4])]);
            r.process(&mut f).expect("a frame");
            assert_eq!(r.now_ns(), t0 + k * 500_000);
        }
        let mut f = build(&[(4, 0x0130_0000, &[0u8; 2])]);
        r.process(&mut f).expect("a frame");
        assert_eq!(r.now_ns(), t0 + 3 * 500_000);
        // Entering again keeps the time it has.
        r.enter_lockstep(250_000);
        assert_eq!(r.now_ns(), t0 + 3 * 500_000);
        // An action scheduled two cycles on acts on the first frame of that time, not before:
        // the frames arrive at cycles 3, 4 and 5.
        r.schedule_at(t0 + 5 * 500_000, |ring| ring.lose_frames = 1);
        for (cycle, back) in [(3, true), (4, true), (5, false)] {
            assert_eq!(r.now_ns(), t0 + cycle * 500_000);
            let mut f = build(&[(12, 0x0001_0000, &[0u8; 4])]);
            assert_eq!(r.process(&mut f), Ok(back), "cycle {cycle}");
        }
        // An action timed from the run's start waits for the drives to take the rig: never, here.
        r.schedule_after_start(0, |ring| ring.lose_frames = 1);
        for _ in 0..3 {
            let mut f = build(&[(12, 0x0001_0000, &[0u8; 4])]);
            assert_eq!(r.process(&mut f), Ok(true), "no drive is enabled");
        }
        assert_eq!(r.started_ns(), None);
    }

    /// Sends one datagram and returns (data, working counter, ADP) as they came back.
    fn one(r: &mut Ring, code: u8, adp: u16, ado: u16, data: &[u8]) -> (Vec<u8>, u16, u16) {
        let addr = u32::from(adp) | (u32::from(ado) << 16);
        let mut f = build(&[(code, addr, data)]);
        assert_eq!(r.process_at(&mut f, 1000), Ok(true));
        let d = frame::datagrams(&f).expect("valid")[0];
        (
            f[d.data..d.data + d.len].to_vec(),
            frame::wkc(&f, &d),
            frame::adp(&f, &d),
        )
    }

    const APRD: u8 = 1;
    const APWR: u8 = 2;
    const FPRD: u8 = 4;
    const FPWR: u8 = 5;
    const FPRW: u8 = 6;
    const BRD: u8 = 7;
    const BWR: u8 = 8;
    const BRW: u8 = 9;
    const FRMW: u8 = 14;

    #[test]
    fn working_counters_count_reads_once_writes_once_and_read_writes_three_times() {
        let mut r = ring();
        // Broadcasts reach all six; the ADP counts them.
        let (d, wkc, adp) = one(&mut r, BRD, 0, 0x0000, &[0]);
        assert_eq!((d[0], wkc, adp), (0x11, 6, 6));
        assert_eq!(one(&mut r, BWR, 0, 0x0012, &[0, 0]).1, 6);
        // Auto-increment: ADP -2 is the third drive.
        let (_, wkc, adp) = one(&mut r, APWR, 0u16.wrapping_sub(2), 0x0010, &[0x03, 0x10]);
        assert_eq!((wkc, adp), (1, 4));
        assert_eq!(r.drives[2].register(0x0010, 2), &[0x03, 0x10]);
        assert_eq!(r.drives[1].register(0x0010, 2), &[0, 0]);
        let (d, wkc, _) = one(&mut r, APRD, 0u16.wrapping_sub(2), 0x0010, &[0, 0]);
        assert_eq!((d, wkc), (vec![0x03, 0x10], 1));
        // Configured address: only the drive with station address 0x1003.
        assert_eq!(
            one(&mut r, FPRD, 0x1003, 0x0130, &[0, 0]),
            (vec![1, 0], 1, 0x1003)
        );
        assert_eq!(one(&mut r, FPRD, 0x1009, 0x0130, &[0, 0]).1, 0);
        // A read-write: +1 for the read, +2 for the write; the old value comes back.
        let (d, wkc, _) = one(&mut r, FPRW, 0x1003, 0x0012, &[0x34, 0x12]);
        assert_eq!((d, wkc), (vec![0, 0], 3));
        assert_eq!(r.drives[2].register(0x0012, 2), &[0x34, 0x12]);
        assert_eq!(one(&mut r, BRW, 0, 0x0012, &[0, 0]).1, 18);
        // FPWR to a register the master cannot write still counts (the ESC takes the access).
        assert_eq!(one(&mut r, FPWR, 0x1003, 0x0000, &[0xFF]).1, 1);
        assert_eq!(r.drives[2].register(0x0000, 1), &[0x11]);
        // FRMW: the addressed drive reads, the five others write.
        assert_eq!(one(&mut r, FRMW, 0x1003, 0x0910, &[0; 8]).1, 6);
        // With SM1 a read mailbox, a read of it while empty is refused (no working counter).
        let sm1 = [0x00, 0x1C, 0x00, 0x04, 0x22, 0x00, 0x01, 0x00];
        assert_eq!(one(&mut r, FPWR, 0x1003, 0x0808, &sm1).1, 1);
        let mut f = build(&[(FPRD, 0x1C00_1003, &[0; 4])]);
        r.process_at(&mut f, 2000).expect("valid");
        let d = frame::datagrams(&f).expect("valid")[0];
        assert_eq!(frame::wkc(&f, &d), 0);
    }

    #[test]
    fn a_state_the_drive_cannot_reach_from_its_own_is_refused_with_its_code_until_acknowledged() {
        let mut r = ring();
        // INIT to OP directly; then PRE-OP without mailbox sync managers.
        one(&mut r, BWR, 0, 0x0120, &[0x08, 0x00]);
        let (d, _, _) = one(&mut r, BRD, 0, 0x0130, &[0; 6]);
        assert_eq!(d[0], 0x11, "INIT with the error flag");
        assert_eq!(
            &d[4..6],
            &[0x11, 0x00],
            "0x0011: invalid requested state change"
        );
        one(&mut r, BWR, 0, 0x0120, &[0x02, 0x00]);
        assert_eq!(
            r.drives[0].al_status_code(),
            al_code::INVALID_MAILBOX_CONFIG
        );
        assert_eq!(r.drives[0].al_state(), state::INIT);
        // Acknowledged: the error clears, the state stays.
        one(&mut r, BWR, 0, 0x0120, &[0x11, 0x00]);
        assert!(!r.drives[0].al_error());
        assert_eq!(r.drives[0].al_status_code(), 0);
        // Unknown states.
        one(&mut r, BWR, 0, 0x0120, &[0x05, 0x00]);
        assert_eq!(r.drives[5].al_status_code(), al_code::UNKNOWN_STATE);
    }

    /// Writes a mailbox request to drive 1 and returns its response (the first 16 bytes).
    fn mailbox(r: &mut Ring, request: &[u8]) -> Vec<u8> {
        let mut m = vec![0u8; usize::from(sii::MBX_LEN)];
        m[..request.len()].copy_from_slice(request);
        assert_eq!(one(r, APWR, 0, sii::MBX_OUT_ADDR, &m).1, 1, "written");
        let (status, _, _) = one(r, APRD, 0, 0x080D, &[0]);
        assert_eq!(status[0] & 0x08, 0x08, "the read mailbox is full");
        let (d, wkc, _) = one(r, APRD, 0, sii::MBX_IN_ADDR, &m);
        assert_eq!(wkc, 1);
        let (status, _, _) = one(r, APRD, 0, 0x080D, &[0]);
        assert_eq!(status[0] & 0x08, 0, "read, so empty");
        d[..16].to_vec()
    }

    #[test]
    fn the_coe_mailbox_serves_sdo_uploads_and_downloads_and_aborts_bad_ones() {
        let mut r = ring();
        let sms = [
            0x00, 0x18, 0x00, 0x04, 0x26, 0x00, 0x01, 0x00, 0x00, 0x1C, 0x00, 0x04, 0x22, 0x00,
            0x01, 0x00,
        ];
        assert_eq!(one(&mut r, BWR, 0, 0x0800, &sms).1, 6);
        one(&mut r, BWR, 0, 0x0120, &[0x02, 0x00]);
        assert_eq!(r.drives[0].al_state(), state::PRE_OP);
        let sdo = |ccs: u8, index: u16, sub: u8, data: [u8; 4]| {
            let [lo, hi] = index.to_le_bytes();
            vec![
                10, 0, 0, 0, 0, 0x13, 0x00, 0x20, ccs, lo, hi, sub, data[0], data[1], data[2],
                data[3],
            ]
        };
        // Upload of 0x6075 (u32, 2000 mA): expedited, size indicated, 4 bytes.
        let resp = mailbox(&mut r, &sdo(0x40, 0x6075, 0, [0; 4]));
        assert_eq!(resp[5] & 0x0F, 0x03, "CoE");
        assert_eq!(resp[7] >> 4, 0x03, "SDO response");
        assert_eq!(resp[8], 0x43);
        assert_eq!(&resp[12..16], &2000u32.to_le_bytes());
        // Download of 0x6060 = 10 (one byte: size field 3).
        let resp = mailbox(&mut r, &sdo(0x2F, 0x6060, 0, [10, 0, 0, 0]));
        assert_eq!(resp[8], 0x60);
        assert_eq!(r.drives[0].od.i32(0x6060, 0), 10);
        // Aborts: a missing object, a read-only one, a wrong length; each with its code.
        for (req, code) in [
            (sdo(0x40, 0x2000, 0, [0; 4]), abort::NO_OBJECT),
            (sdo(0x2B, 0x6041, 0, [0; 4]), abort::READ_ONLY),
            (sdo(0x23, 0x6060, 0, [0; 4]), abort::LENGTH),
            (sdo(0xE0, 0x6060, 0, [0; 4]), abort::COMMAND),
        ] {
            let resp = mailbox(&mut r, &req);
            assert_eq!(resp[8], 0x80, "{req:02X?}");
            assert_eq!(&resp[9..12], &req[9..12]);
            assert_eq!(&resp[12..16], &code.to_le_bytes());
        }
        assert_eq!(r.drives[0].sdo_log.len(), 5);
        // Not CoE: a mailbox error (type 0), unsupported protocol.
        let mut eoe = sdo(0x40, 0x6075, 0, [0; 4]);
        eoe[5] = 0x12;
        let resp = mailbox(&mut r, &eoe);
        assert_eq!(resp[5] & 0x0F, 0x00);
        assert_eq!(&resp[6..10], &[0x01, 0x00, 0x02, 0x00]);
    }

    #[test]
    fn the_sii_interface_reads_the_eeprom_eight_bytes_at_a_time() {
        let mut r = ring();
        // Read request of word 0x0008 (vendor id), then the data register.
        one(
            &mut r,
            BWR,
            0,
            0x0502,
            &[0x00, 0x01, 0x08, 0x00, 0x00, 0x00],
        );
        let (d, wkc, _) = one(&mut r, BRD, 0, 0x0502, &[0; 2]);
        assert_eq!(wkc, 6);
        assert_eq!(d[1] & 0x80, 0, "not busy");
        assert_eq!(d[0] & 0x40, 0x40, "8-byte reads");
        let (d, _, _) = one(&mut r, APRD, 0, 0x0508, &[0; 8]);
        assert_eq!(&d[0..4], &sii::VENDOR_KOLLMORGEN.to_le_bytes());
        assert_eq!(&d[4..8], &sii::PRODUCT_AKD.to_le_bytes());
    }
}
