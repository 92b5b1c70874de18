//! The ESC of an emulated drive: how it answers each datagram (addressing, the working counter),
//! its register space (identity and features, station address, DL status, AL control and status,
//! the watchdog, the SII interface, FMMUs, sync managers with their mailbox and buffer semantics,
//! the distributed clock) and logical addressing through its FMMUs.

use super::frame::{self, Command, Datagram};
use super::sii;
use super::subdevice::{MEMORY, SubDevice, Times, state};

const STATION: usize = 0x0010;
const DL_STATUS: usize = 0x0110;
const AL_CONTROL: usize = 0x0120;
const AL_STATUS: usize = 0x0130;
const AL_CODE: usize = 0x0134;
const WD_DIVIDER: usize = 0x0400;
const WD_TIME_PD: usize = 0x0420;
const WD_STATUS: usize = 0x0440;
const SII_CONTROL: usize = 0x0502;
const SII_ADDRESS: usize = 0x0504;
const SII_DATA: usize = 0x0508;
const FMMU: usize = 0x0600;
const SM: usize = 0x0800;
const DC_PORT0: usize = 0x0900;
const DC_SYSTEM_TIME: usize = 0x0910;
const DC_RECEIVE_TIME: usize = 0x0918;
const DC_OFFSET: usize = 0x0920;
const DC_DELAY: usize = 0x0928;
const DC_DIFFERENCE: usize = 0x092C;
/// SII control: 8-byte reads, 2-byte addresses (read-only bits of 0x0502).
const SII_CONTROL_IDLE: u16 = 0x00C0;
/// FMMUs and sync managers the ESC has (an ET1100: 8 each).
const FMMUS: usize = 8;
const SMS: usize = 8;

fn overlaps(addr: usize, len: usize, reg: usize, reg_len: usize) -> bool {
    addr < reg + reg_len && reg < addr + len
}

fn u16_at(mem: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([mem[at], mem[at + 1]])
}

fn u32_at(mem: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([mem[at], mem[at + 1], mem[at + 2], mem[at + 3]])
}

fn u64_at(mem: &[u8], at: usize) -> u64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&mem[at..at + 8]);
    u64::from_le_bytes(b)
}

/// Registers a MainDevice cannot write: identity and features, DL status, AL status and code, the
/// SM status bytes, the watchdog status, the DC receive times.
fn read_only(a: usize) -> bool {
    a < 0x0010
        || (DL_STATUS..DL_STATUS + 2).contains(&a)
        || (AL_STATUS..AL_STATUS + 6).contains(&a)
        || (WD_STATUS..WD_STATUS + 2).contains(&a)
        || (SM..SM + 8 * SMS).contains(&a) && (a - SM) % 8 == 5
        || (DC_PORT0..DC_PORT0 + 16).contains(&a)
        || (DC_RECEIVE_TIME..DC_RECEIVE_TIME + 8).contains(&a)
}

/// One sync manager's configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct SyncManager {
    pub start: usize,
    pub len: usize,
    pub control: u8,
    pub enabled: bool,
}

impl SubDevice {
    pub(super) fn power_on_registers(&mut self) {
        let m = &mut self.mem;
        m[0x0000] = 0x11; // ET1100
        m[0x0001] = 0x00;
        m[0x0004] = FMMUS as u8;
        m[0x0005] = SMS as u8;
        m[0x0006] = 8; // KiB of process RAM
        m[0x0007] = 0x0F; // ports 0 and 1: MII
        // Features: FMMU bit operation, DC, 64-bit DC, enhanced DC sync activation.
        m[0x0008..0x000A].copy_from_slice(&0x010Du16.to_le_bytes());
        m[WD_DIVIDER..WD_DIVIDER + 2].copy_from_slice(&2498u16.to_le_bytes());
        m[WD_TIME_PD..WD_TIME_PD + 2].copy_from_slice(&1000u16.to_le_bytes());
        m[SII_CONTROL..SII_CONTROL + 2].copy_from_slice(&SII_CONTROL_IDLE.to_le_bytes());
        self.sync_al_registers();
    }

    /// The AL status and code registers from the state machine's state.
    pub(super) fn sync_al_registers(&mut self) {
        let status = u16::from(self.al_state) | if self.al_error { 0x10 } else { 0 };
        self.mem[AL_STATUS..AL_STATUS + 2].copy_from_slice(&status.to_le_bytes());
        self.mem[AL_CODE..AL_CODE + 2].copy_from_slice(&self.al_code.to_le_bytes());
        let wd = if self.watchdog_expired { 0u16 } else { 1 };
        self.mem[WD_STATUS..WD_STATUS + 2].copy_from_slice(&wd.to_le_bytes());
    }

    /// DL status for this position in the line: port 0 linked, port 1 linked if a drive follows.
    pub(super) fn set_links(&mut self, port1: bool) {
        // PDI operational, PDI watchdog ok, link and signal on port 0; ports 2 and 3 closed.
        let mut v: u16 = 0x0001 | 0x0002 | 0x0010 | 0x0200 | 0x1000 | 0x4000;
        if port1 {
            v |= 0x0020 | 0x0800;
        } else {
            v |= 0x0400;
        }
        self.mem[DL_STATUS..DL_STATUS + 2].copy_from_slice(&v.to_le_bytes());
    }

    pub(super) fn station_address(&self) -> u16 {
        u16_at(&self.mem, STATION)
    }

    pub(super) fn sync_manager(&self, n: usize) -> SyncManager {
        let at = SM + 8 * n;
        SyncManager {
            start: usize::from(u16_at(&self.mem, at)),
            len: usize::from(u16_at(&self.mem, at + 2)),
            control: self.mem[at + 4],
            enabled: self.mem[at + 6] & 0x01 != 0,
        }
    }

    fn local_time(&self, host_ns: u64) -> u64 {
        self.clock.local_ns(host_ns)
    }

    fn system_time(&self, host_ns: u64) -> u64 {
        self.local_time(host_ns)
            .wrapping_add(u64_at(&self.mem, DC_OFFSET))
            .wrapping_add_signed(self.clock.correction_ns)
    }

    /// This drive's clock minus the reference's (ns) at the last system-time write it compared.
    pub fn dc_difference_ns(&self) -> i64 {
        crate::cycle::dc_difference_ns(u32_at(&self.mem, DC_DIFFERENCE))
    }

    /// Processes one datagram as the frame passes: addressing, the access, the working counter.
    pub(super) fn datagram(&mut self, f: &mut [u8], d: &Datagram, t: &Times) {
        let adp = frame::adp(f, d);
        let ado = usize::from(frame::ado(f, d));
        let station = self.station_address();
        let (addressed, increment) = match d.command {
            Command::Nop => return,
            Command::Aprd | Command::Apwr | Command::Aprw | Command::Armw => (adp == 0, true),
            Command::Brd | Command::Bwr | Command::Brw => (true, true),
            Command::Fprd | Command::Fpwr | Command::Fprw | Command::Frmw => {
                (adp == station, false)
            }
            Command::Lrd | Command::Lwr | Command::Lrw => {
                if self.faults.skip_process_data > 0 {
                    self.faults.skip_process_data -= 1;
                    return;
                }
                let addr = frame::logical(f, d);
                let n = self.logical(d.command, addr, &mut f[d.data..d.data + d.len], t);
                frame::add_wkc(f, d, n);
                return;
            }
        };
        if increment {
            frame::set_adp(f, d, adp.wrapping_add(1));
        }
        let data = d.data..d.data + d.len;
        let mut wkc = 0;
        match d.command {
            Command::Aprd | Command::Fprd if addressed && self.read_into_scratch(ado, d.len, t) => {
                f[data].copy_from_slice(&self.scratch);
                wkc = 1;
            }
            Command::Apwr | Command::Fpwr | Command::Bwr if addressed => {
                let bytes = f[data].to_vec();
                if self.write(ado, &bytes, t) {
                    wkc = 1;
                }
            }
            Command::Aprw | Command::Fprw | Command::Brw if addressed => {
                let bytes = f[data.clone()].to_vec();
                let read = self.read_into_scratch(ado, d.len, t);
                let old = std::mem::take(&mut self.scratch);
                if self.write(ado, &bytes, t) {
                    wkc += 2;
                }
                if read {
                    if d.command == Command::Brw {
                        for (o, v) in f[data].iter_mut().zip(&old) {
                            *o |= *v;
                        }
                    } else {
                        f[data].copy_from_slice(&old);
                    }
                    wkc += 1;
                }
                self.scratch = old;
            }
            Command::Brd if self.read_into_scratch(ado, d.len, t) => {
                for (o, v) in f[data].iter_mut().zip(&self.scratch) {
                    *o |= *v;
                }
                wkc = 1;
            }
            Command::Armw | Command::Frmw => {
                if addressed {
                    if self.read_into_scratch(ado, d.len, t) {
                        f[data].copy_from_slice(&self.scratch);
                        wkc = 1;
                    }
                } else {
                    let bytes = f[data].to_vec();
                    if self.write(ado, &bytes, t) {
                        wkc = 1;
                    }
                }
            }
            _ => {}
        }
        frame::add_wkc(f, d, wkc);
    }

    fn read_into_scratch(&mut self, addr: usize, len: usize, t: &Times) -> bool {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        buf.resize(len, 0);
        let ok = self.read(addr, &mut buf, t);
        self.scratch = buf;
        ok
    }

    /// A physical read of `out.len()` bytes at `addr`; false when the ESC refuses it (the read
    /// mailbox is empty, the inputs are not valid in this AL state), which counts no working counter.
    pub(super) fn read(&mut self, addr: usize, out: &mut [u8], t: &Times) -> bool {
        let len = out.len();
        let mbx_in = self.sync_manager(1);
        if mbx_in.enabled && overlaps(addr, len, mbx_in.start, mbx_in.len) && !self.mbx_in_full {
            return false;
        }
        let inputs = self.sync_manager(3);
        if inputs.len > 0
            && overlaps(addr, len, inputs.start, inputs.len)
            && !(inputs.enabled && self.al_state >= state::SAFE_OP && self.al_state != state::BOOT)
        {
            return false;
        }
        // Registers that are computed when read.
        for n in 0..SMS {
            let at = SM + 8 * n + 5;
            let sm = self.sync_manager(n);
            let full = n == 1 && self.mbx_in_full;
            let mailbox = sm.control & 0x03 == 0x02;
            self.mem[at] = if mailbox && full { 0x08 } else { 0 };
        }
        if overlaps(addr, len, DC_SYSTEM_TIME, 8) {
            let st = self.system_time(t.arrive_ns);
            self.mem[DC_SYSTEM_TIME..DC_SYSTEM_TIME + 8].copy_from_slice(&st.to_le_bytes());
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.mem.get(addr + i).copied().unwrap_or(0);
        }
        // Reading the last byte of the read mailbox empties it.
        if mbx_in.enabled
            && self.mbx_in_full
            && mbx_in.len > 0
            && overlaps(addr, len, mbx_in.start + mbx_in.len - 1, 1)
        {
            self.mbx_in_full = false;
        }
        true
    }

    /// A physical write; false when the ESC refuses it (the write mailbox is full or disabled,
    /// outputs outside OP).
    pub(super) fn write(&mut self, addr: usize, data: &[u8], t: &Times) -> bool {
        let len = data.len();
        let mbx_out = self.sync_manager(0);
        let to_mailbox = mbx_out.len > 0 && overlaps(addr, len, mbx_out.start, mbx_out.len);
        if to_mailbox && !mbx_out.enabled {
            return false;
        }
        let outputs = self.sync_manager(2);
        let to_outputs = outputs.len > 0 && overlaps(addr, len, outputs.start, outputs.len);
        if to_outputs && !(outputs.enabled && self.al_state == state::OP) {
            return false;
        }
        for (i, &v) in data.iter().enumerate() {
            let a = addr + i;
            if a >= MEMORY || read_only(a) || (SII_CONTROL..SII_CONTROL + 2).contains(&a) {
                continue;
            }
            if (DC_SYSTEM_TIME..DC_SYSTEM_TIME + 8).contains(&a) {
                continue;
            }
            self.mem[a] = v;
        }
        if overlaps(addr, len, AL_CONTROL, 2) && addr <= AL_CONTROL {
            let ctl = u16_at(&self.mem, AL_CONTROL);
            self.al_request(ctl);
        }
        if overlaps(addr, len, SII_CONTROL, 2) && addr <= SII_CONTROL {
            let i = SII_CONTROL - addr;
            let ctl = u16::from_le_bytes([data[i], data.get(i + 1).copied().unwrap_or(0)]);
            self.sii_command(ctl);
        }
        if overlaps(addr, len, DC_PORT0, 4) {
            self.latch_receive_times(t);
        }
        if addr == DC_SYSTEM_TIME && (len == 4 || len == 8) {
            self.compare_system_time(data, t);
        }
        if overlaps(addr, len, DC_OFFSET, 8) {
            self.clock.correction_ns = 0;
            self.clock.rebase(t.arrive_ns);
            self.clock.locked_ppm = None;
        }
        if overlaps(addr, len, SM + 8, 8) {
            // Reconfiguring the read mailbox empties it.
            self.mbx_in_full = false;
        }
        if to_mailbox && overlaps(addr, len, mbx_out.start + mbx_out.len - 1, 1) {
            self.mailbox_received(mbx_out.start, mbx_out.len);
        }
        if to_outputs && overlaps(addr, len, outputs.start + outputs.len - 1, 1) {
            self.outputs_written = true;
            self.last_outputs_ns = Some(t.arrive_ns);
            self.watchdog_expired = false;
        }
        true
    }

    fn sii_command(&mut self, ctl: u16) {
        let mut status = SII_CONTROL_IDLE;
        if ctl & 0x0100 != 0 && self.faults.sii_busy {
            status |= 0x8000;
        } else if ctl & 0x0100 != 0 {
            let word = u32_at(&self.mem, SII_ADDRESS);
            let data = sii::read8(&self.sii, word);
            self.mem[SII_DATA..SII_DATA + 8].copy_from_slice(&data);
        } else if ctl & 0x0200 != 0 {
            // Writing the EEPROM is not emulated: command error.
            status |= 0x2000;
        }
        self.mem[SII_CONTROL..SII_CONTROL + 2].copy_from_slice(&status.to_le_bytes());
    }

    fn latch_receive_times(&mut self, t: &Times) {
        let p0 = self.local_time(t.arrive_ns);
        let p1 = if t.port1 {
            self.local_time(t.back_ns) as u32
        } else {
            0
        };
        self.mem[DC_PORT0..DC_PORT0 + 4].copy_from_slice(&(p0 as u32).to_le_bytes());
        self.mem[DC_PORT0 + 4..DC_PORT0 + 8].copy_from_slice(&p1.to_le_bytes());
        self.mem[DC_PORT0 + 8..DC_PORT0 + 16].fill(0);
        self.mem[DC_RECEIVE_TIME..DC_RECEIVE_TIME + 8].copy_from_slice(&p0.to_le_bytes());
    }

    /// A write of the system time: the written time plus the transmission delay is compared with
    /// this drive's copy; the difference goes to 0x092C and steers the clock (half of it per write,
    /// differences of more than 2^31 ns are not compensated, as after a reset).
    fn compare_system_time(&mut self, data: &[u8], t: &Times) {
        let own = self.system_time(t.arrive_ns);
        let delay = u64::from(u32_at(&self.mem, DC_DELAY));
        let diff = if data.len() == 8 {
            let mut b = [0u8; 8];
            b.copy_from_slice(data);
            own.wrapping_sub(u64::from_le_bytes(b).wrapping_add(delay)) as i64
        } else {
            let v = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
            i64::from((own as u32).wrapping_sub(v.wrapping_add(delay as u32)) as i32)
        };
        if diff.unsigned_abs() >= 1 << 31 {
            return;
        }
        let raw = if diff < 0 {
            0x8000_0000 | diff.unsigned_abs() as u32
        } else {
            diff as u32
        };
        self.mem[DC_DIFFERENCE..DC_DIFFERENCE + 4].copy_from_slice(&raw.to_le_bytes());
        if !self.clock.stuck {
            self.clock.correction_ns -= diff / 2;
            if self.clock.locked_ppm.is_none() && diff.abs() < 1000 {
                self.clock.rebase(t.arrive_ns);
                self.clock.locked_ppm = Some(t.reference_ppm);
            }
        }
    }

    /// A logical datagram through the FMMUs: writes for write FMMUs (+2 to the working counter in
    /// an LRW, +1 in an LWR), reads for read FMMUs (+1).
    fn logical(&mut self, cmd: Command, addr: u32, data: &mut [u8], t: &Times) -> u16 {
        let (reads, writes) = match cmd {
            Command::Lrd => (true, false),
            Command::Lwr => (false, true),
            _ => (true, true),
        };
        let (mut read_ok, mut write_ok) = (false, false);
        let start = u64::from(addr);
        let end = start + data.len() as u64;
        for i in 0..FMMUS {
            let at = FMMU + 16 * i;
            if self.mem[at + 12] & 0x01 == 0 {
                continue;
            }
            let log = u64::from(u32_at(&self.mem, at));
            let len = u64::from(u16_at(&self.mem, at + 4));
            let phys = usize::from(u16_at(&self.mem, at + 8));
            let kind = self.mem[at + 11];
            let (lo, hi) = (start.max(log), end.min(log + len));
            if lo >= hi {
                continue;
            }
            let p = phys + (lo - log) as usize;
            let range = (lo - start) as usize..(hi - start) as usize;
            if kind & 0x02 != 0 && writes {
                let bytes = data[range.clone()].to_vec();
                write_ok |= self.write(p, &bytes, t);
            }
            if kind & 0x01 != 0 && reads {
                let mut buf = vec![0u8; range.len()];
                if self.read(p, &mut buf, t) {
                    data[range].copy_from_slice(&buf);
                    read_ok = true;
                }
            }
        }
        match cmd {
            Command::Lrw => u16::from(read_ok) + 2 * u16::from(write_ok),
            _ => u16::from(read_ok || write_ok),
        }
    }
}
