//! Captures of what crossed the emulated wire as pcapng (one interface, link type 1 Ethernet,
//! nanosecond timestamps), which Wireshark opens and dissects as EtherCAT (ethertype 0x88A4); and
//! the reader the tests check a capture with.

use std::io::Write;

const SHB: u32 = 0x0A0D_0D0A;
const IDB: u32 = 0x0000_0001;
const EPB: u32 = 0x0000_0006;
const BYTE_ORDER_MAGIC: u32 = 0x1A2B_3C4D;
/// Link type Ethernet.
pub const LINKTYPE_ETHERNET: u16 = 1;

/// One captured frame: when (ns since the Unix epoch) and its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Packet {
    /// When the frame crossed the wire, in ns since the Unix epoch.
    pub time_ns: u64,
    /// The Ethernet frame, from the destination address on.
    pub data: Vec<u8>,
}

fn pad4(n: usize) -> usize {
    n.div_ceil(4) * 4
}

/// Writes `packets` as a pcapng file.
pub fn write(out: &mut impl Write, packets: &[Packet]) -> std::io::Result<()> {
    let mut b = Vec::with_capacity(64 + packets.len() * 128);
    // Section header: byte order, version 1.0, section length unknown.
    b.extend_from_slice(&SHB.to_le_bytes());
    b.extend_from_slice(&28u32.to_le_bytes());
    b.extend_from_slice(&BYTE_ORDER_MAGIC.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&0u16.to_le_bytes());
    b.extend_from_slice(&(-1i64).to_le_bytes());
    b.extend_from_slice(&28u32.to_le_bytes());
    // Interface: Ethernet, no snap length limit, if_tsresol = 9 (nanoseconds).
    b.extend_from_slice(&IDB.to_le_bytes());
    b.extend_from_slice(&32u32.to_le_bytes());
    b.extend_from_slice(&LINKTYPE_ETHERNET.to_le_bytes());
    b.extend_from_slice(&0u16.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&9u16.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&[9, 0, 0, 0]);
    b.extend_from_slice(&[0, 0, 0, 0]);
    b.extend_from_slice(&32u32.to_le_bytes());
    for p in packets {
        let len = 32 + pad4(p.data.len());
        b.extend_from_slice(&EPB.to_le_bytes());
        b.extend_from_slice(&(len as u32).to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&((p.time_ns >> 32) as u32).to_le_bytes());
        b.extend_from_slice(&(p.time_ns as u32).to_le_bytes());
        b.extend_from_slice(&(p.data.len() as u32).to_le_bytes());
        b.extend_from_slice(&(p.data.len() as u32).to_le_bytes());
        b.extend_from_slice(&p.data);
        b.resize(b.len() + pad4(p.data.len()) - p.data.len(), 0);
        b.extend_from_slice(&(len as u32).to_le_bytes());
    }
    out.write_all(&b)
}

/// A capture that does not read back.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
pub enum PcapError {
    /// A block is truncated or malformed: its length, a section header that is not little endian, a
    /// packet block too short or whose captured length runs past it.
    #[error("pcapng block at byte {offset}: {reason}")]
    Block {
        /// The block's offset from the file's start.
        offset: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// An interface description's link type is not Ethernet ([`LINKTYPE_ETHERNET`]); the value is the
    /// link type found.
    #[error("interface link type {0}: expected 1 (Ethernet)")]
    LinkType(u16),
}

/// Reads the packets of a pcapng file written by [`write()`] (little endian, one interface).
pub fn read(bytes: &[u8]) -> Result<Vec<Packet>, PcapError> {
    let mut at = 0;
    let mut out = Vec::new();
    let u32_at = |i: usize| -> Option<u32> {
        bytes
            .get(i..i + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    while at < bytes.len() {
        let bad = |reason: &str| PcapError::Block {
            offset: at,
            reason: reason.to_string(),
        };
        let kind = u32_at(at).ok_or_else(|| bad("truncated block type"))?;
        let len = u32_at(at + 4).ok_or_else(|| bad("truncated block length"))? as usize;
        if len < 12 || !len.is_multiple_of(4) || at + len > bytes.len() {
            return Err(bad(&format!("block length {len}")));
        }
        match kind {
            SHB if u32_at(at + 8) != Some(BYTE_ORDER_MAGIC) => {
                return Err(bad("not a little-endian section header"));
            }
            IDB => {
                let lt = u16::from_le_bytes([bytes[at + 8], bytes[at + 9]]);
                if lt != LINKTYPE_ETHERNET {
                    return Err(PcapError::LinkType(lt));
                }
            }
            EPB => {
                if len < 32 {
                    return Err(bad("enhanced packet block too short"));
                }
                let hi = u64::from(u32_at(at + 12).unwrap_or(0));
                let lo = u64::from(u32_at(at + 16).unwrap_or(0));
                let cap = u32_at(at + 20).unwrap_or(0) as usize;
                if 28 + cap > len {
                    return Err(bad("captured length past the block"));
                }
                out.push(Packet {
                    time_ns: (hi << 32) | lo,
                    data: bytes[at + 28..at + 28 + cap].to_vec(),
                });
            }
            _ => {}
        }
        at += len;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packets_round_trip_with_their_timestamps() {
        let p = vec![
            Packet {
                time_ns: 1_700_000_000_123_456_789,
                data: vec![1, 2, 3, 4, 5],
            },
            Packet {
                time_ns: 7,
                data: vec![0xAA; 60],
            },
        ];
        let mut b = Vec::new();
        write(&mut b, &p).expect("write");
        assert_eq!(b.len() % 4, 0);
        assert_eq!(read(&b).expect("read"), p);
        assert!(read(&b[..b.len() - 2]).is_err());
    }
}
