//! The AL state machine of an emulated drive: INIT -> PRE-OP (mailbox sync managers configured),
//! PRE-OP -> SAFE-OP (process data sync managers as the PDO mapping says, SYNC0 active at a cycle
//! the AKD runs, the interpolation time equal to it), SAFE-OP -> OP; any state back down. A request
//! it refuses leaves the state, sets the error flag and names the reason in the AL status code.

use sim_drive::cia402::object;

use super::dictionary::INTERPOLATION_TIME;
use super::sii;
use super::subdevice::{SubDevice, al_code, state};

impl SubDevice {
    /// A write of AL control (0x0120): bit 4 acknowledges an error, bits 0-3 request a state.
    pub(super) fn al_request(&mut self, ctl: u16) {
        let req = (ctl & 0x0F) as u8;
        if ctl & 0x10 != 0 {
            self.al_error = false;
            self.al_code = 0;
        }
        let result = self.check_transition(req);
        match result {
            Ok(()) => {
                if req != self.al_state {
                    self.enter(req);
                    self.al_error = false;
                    self.al_code = 0;
                }
            }
            Err(code) => {
                self.al_error = true;
                self.al_code = code;
            }
        }
        self.sync_al_registers();
    }

    fn check_transition(&self, req: u8) -> Result<(), u16> {
        use state::*;
        if let Some((s, code)) = self.faults.refuse_state
            && s == req
            && req != self.al_state
        {
            return Err(code);
        }
        let cur = self.al_state;
        match req {
            INIT | PRE_OP | SAFE_OP | OP => {}
            BOOT => return Err(al_code::INVALID_STATE_CHANGE),
            _ => return Err(al_code::UNKNOWN_STATE),
        }
        if req <= cur {
            return Ok(());
        }
        match (cur, req) {
            (INIT, PRE_OP) => self.check_mailbox(),
            (PRE_OP, SAFE_OP) => {
                self.check_process_data()?;
                self.check_sync0()
            }
            (SAFE_OP, OP) => self.check_sync0(),
            _ => Err(al_code::INVALID_STATE_CHANGE),
        }
    }

    fn check_mailbox(&self) -> Result<(), u16> {
        let out = self.sync_manager(0);
        let inp = self.sync_manager(1);
        let ok = out.enabled
            && out.start == usize::from(sii::MBX_OUT_ADDR)
            && out.len >= 16
            && out.control & 0x0F == 0x06
            && inp.enabled
            && inp.start == usize::from(sii::MBX_IN_ADDR)
            && inp.len >= 16
            && inp.control & 0x0F == 0x02;
        if ok {
            Ok(())
        } else {
            Err(al_code::INVALID_MAILBOX_CONFIG)
        }
    }

    fn check_process_data(&self) -> Result<(), u16> {
        for (n, assign, addr, control, code) in [
            (
                2,
                object::SM2_PDO_ASSIGN,
                sii::SM2_ADDR,
                0x04,
                al_code::INVALID_OUTPUT_CONFIG,
            ),
            (
                3,
                object::SM3_PDO_ASSIGN,
                sii::SM3_ADDR,
                0x00,
                al_code::INVALID_INPUT_CONFIG,
            ),
        ] {
            let bytes = self.od.assigned_bytes(assign);
            let sm = self.sync_manager(n);
            if bytes == 0 {
                if sm.enabled {
                    return Err(code);
                }
                continue;
            }
            if !(sm.enabled
                && sm.start == usize::from(addr)
                && sm.len == bytes
                && sm.control & 0x0F == control)
            {
                return Err(code);
            }
        }
        Ok(())
    }

    fn check_sync0(&self) -> Result<(), u16> {
        let active = self.register(0x0981, 1)[0];
        if active & 0x03 != 0x03 {
            return Err(al_code::INVALID_DC_SYNC);
        }
        let c = self.register(0x09A0, 4);
        let cycle_ns = u64::from(u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
        if sim_drive::cycle::cycle_ns(cycle_ns as f64 * 1e-9).is_err() {
            return Err(al_code::INVALID_SYNC0_CYCLE);
        }
        let mantissa = u64::from(self.od.u32(INTERPOLATION_TIME, 1) as u8);
        let exp = self.od.i32(INTERPOLATION_TIME, 2);
        let interpolation_ns = if (-9..=0).contains(&exp) {
            mantissa * 10u64.pow((9 + exp) as u32)
        } else {
            0
        };
        if interpolation_ns != cycle_ns {
            return Err(al_code::INVALID_SYNC_CYCLE);
        }
        Ok(())
    }

    fn enter(&mut self, req: u8) {
        use state::*;
        match req {
            INIT => {
                self.mbx_in_full = false;
                self.rx_map.clear();
                self.tx_map.clear();
            }
            SAFE_OP if self.al_state == PRE_OP => {
                self.rx_map = self.od.assigned(object::SM2_PDO_ASSIGN);
                self.tx_map = self.od.assigned(object::SM3_PDO_ASSIGN);
                let counts = self.od.i32(object::POSITION_ACTUAL, 0);
                let vel = self.od.i32(object::VELOCITY_ACTUAL, 0);
                self.update_inputs(counts, vel, 0);
            }
            OP => {
                // The watchdog runs from the first outputs in OP.
                self.last_outputs_ns = None;
                self.watchdog_expired = false;
            }
            _ => {}
        }
        if req < OP {
            self.last_outputs_ns = None;
        }
        self.al_state = req;
    }
}
