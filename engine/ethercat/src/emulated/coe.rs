//! The CoE mailbox of an emulated drive: a request written to SM0 is served at once and its
//! response put in SM1 (the read mailbox reports full until the MainDevice has read it). Expedited
//! SDO download and upload of the dictionary's objects; a refused access is answered with an SDO
//! abort (and recorded), a request that is not CoE with a mailbox error.

use super::dictionary::abort;
use super::sii;
use super::subdevice::{SdoRecord, SubDevice, state};

const MAILBOX_HEADER: usize = 6;
const TYPE_ERROR: u8 = 0x00;
const TYPE_COE: u8 = 0x03;
const SERVICE_SDO_REQUEST: u8 = 0x02;
const SERVICE_SDO_RESPONSE: u8 = 0x03;
/// Mailbox error codes (ETG.1000.4 table 29).
const MBX_ERR_UNSUPPORTED_PROTOCOL: u16 = 0x0002;
const MBX_ERR_SERVICE_NOT_SUPPORTED: u16 = 0x0004;
const MBX_ERR_SIZE_TOO_SHORT: u16 = 0x0006;

fn coe_reply(counter: u8, service: u8, sdo: u8, index: u16, sub: u8, data: [u8; 4]) -> Vec<u8> {
    let mut r = vec![
        10,
        0,
        0,
        0,
        0,
        TYPE_COE | (counter << 4),
        0,
        service << 4,
        sdo,
    ];
    r.extend_from_slice(&index.to_le_bytes());
    r.push(sub);
    r.extend_from_slice(&data);
    r
}

fn mailbox_error(counter: u8, code: u16) -> Vec<u8> {
    let mut r = vec![4, 0, 0, 0, 0, TYPE_ERROR | (counter << 4)];
    r.extend_from_slice(&0x0001u16.to_le_bytes());
    r.extend_from_slice(&code.to_le_bytes());
    r
}

impl SubDevice {
    /// The MainDevice wrote the last byte of the write mailbox: serve the request.
    pub(super) fn mailbox_received(&mut self, start: usize, len: usize) {
        // SM0 as the MainDevice configured it; a buffer past the ESC's memory is cut at its end.
        let end = (start + len).min(self.mem.len());
        let Some(request) = self.mem.get(start..end).map(<[u8]>::to_vec) else {
            return;
        };
        let response = self.serve(&request);
        let inp = usize::from(sii::MBX_IN_ADDR);
        let n = usize::from(sii::MBX_LEN).min(self.mem.len() - inp);
        self.mem[inp..inp + n].fill(0);
        let m = response.len().min(n);
        self.mem[inp..inp + m].copy_from_slice(&response[..m]);
        self.mbx_in_full = true;
    }

    fn serve(&mut self, m: &[u8]) -> Vec<u8> {
        if m.len() < MAILBOX_HEADER {
            return mailbox_error(0, MBX_ERR_SIZE_TOO_SHORT);
        }
        let length = usize::from(u16::from_le_bytes([m[0], m[1]]));
        let kind = m[5] & 0x0F;
        let counter = (m[5] >> 4) & 0x07;
        if kind != TYPE_COE {
            return mailbox_error(counter, MBX_ERR_UNSUPPORTED_PROTOCOL);
        }
        if length < 10 || m.len() < MAILBOX_HEADER + 10 {
            return mailbox_error(counter, MBX_ERR_SIZE_TOO_SHORT);
        }
        let service = m[7] >> 4;
        if service != SERVICE_SDO_REQUEST {
            return mailbox_error(counter, MBX_ERR_SERVICE_NOT_SUPPORTED);
        }
        let sdo = m[8];
        let index = u16::from_le_bytes([m[9], m[10]]);
        let sub = m[11];
        let ccs = sdo >> 5;
        let abort_reply = |code: u32| {
            coe_reply(
                counter,
                SERVICE_SDO_REQUEST,
                0x80,
                index,
                sub,
                code.to_le_bytes(),
            )
        };
        if sdo & 0x10 != 0 {
            return abort_reply(abort::UNSUPPORTED_ACCESS);
        }
        let preop = self.al_state == state::PRE_OP;
        match ccs {
            1 => {
                // Download; only expedited transfers (at most 4 bytes) are emulated.
                if sdo & 0x03 != 0x03 {
                    return abort_reply(abort::UNSUPPORTED_ACCESS);
                }
                let n = 4 - usize::from((sdo >> 2) & 0x03);
                let data = m[12..12 + n].to_vec();
                let injected = match self.faults.sdo_abort {
                    Some((i, s, code)) if i == index && s == sub => {
                        self.faults.sdo_abort = None;
                        Some(code)
                    }
                    _ => None,
                };
                let result = match injected {
                    Some(code) => Err(code),
                    None => self.od.download(index, sub, &data, preop),
                };
                self.sdo_log.push(SdoRecord {
                    download: true,
                    index,
                    sub,
                    data,
                    abort: result.err(),
                });
                match result {
                    Ok(()) => coe_reply(counter, SERVICE_SDO_RESPONSE, 0x60, index, sub, [0; 4]),
                    Err(code) => abort_reply(code),
                }
            }
            2 => {
                let result = self.od.upload(index, sub);
                self.sdo_log.push(SdoRecord {
                    download: false,
                    index,
                    sub,
                    data: result.clone().unwrap_or_default(),
                    abort: result.clone().err(),
                });
                match result {
                    Ok(v) => {
                        let mut d = [0u8; 4];
                        d[..v.len()].copy_from_slice(&v);
                        let size = ((4 - v.len()) as u8) << 2;
                        coe_reply(
                            counter,
                            SERVICE_SDO_RESPONSE,
                            0x40 | 0x03 | size,
                            index,
                            sub,
                            d,
                        )
                    }
                    Err(code) => abort_reply(code),
                }
            }
            _ => abort_reply(abort::COMMAND),
        }
    }
}
