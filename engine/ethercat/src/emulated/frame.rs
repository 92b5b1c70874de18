//! EtherCAT frames as a SubDevice sees them: the Ethernet header, the EtherCAT header and the
//! datagrams behind it (command, index, address, length, data, working counter), checked once per
//! frame so that a malformed frame is refused with its reason before any SubDevice touches it.

/// The EtherCAT ethertype.
pub const ETHERTYPE: u16 = 0x88A4;
/// Destination, source and ethertype.
pub const ETHERNET_HEADER: usize = 14;
/// The EtherCAT header: length (11 bits), reserved, type (4 bits).
pub const ECAT_HEADER: usize = 2;
/// Command, index, address (4), length (2), interrupt (2).
pub const DATAGRAM_HEADER: usize = 10;
/// The working counter after each datagram's data.
pub const WKC_LEN: usize = 2;

/// The datagram commands (ETG.1000.4 table 12).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// No operation (code 0): the SubDevices ignore it.
    Nop,
    /// Auto-increment physical read (code 1): the SubDevice that receives it with ADP 0 (each one
    /// counts the ADP up).
    Aprd,
    /// Auto-increment physical write (code 2).
    Apwr,
    /// Auto-increment physical read-write (code 3).
    Aprw,
    /// Configured-address physical read (code 4): the SubDevice whose station address is the ADP.
    Fprd,
    /// Configured-address physical write (code 5).
    Fpwr,
    /// Configured-address physical read-write (code 6).
    Fprw,
    /// Broadcast read (code 7): every SubDevice ORs its bytes into the data.
    Brd,
    /// Broadcast write (code 8).
    Bwr,
    /// Broadcast read-write (code 9).
    Brw,
    /// Logical read (code 10): through the FMMUs, at a 32-bit logical address.
    Lrd,
    /// Logical write (code 11).
    Lwr,
    /// Logical read-write (code 12): the cyclic process-data exchange.
    Lrw,
    /// Auto-increment physical read, multiple write (code 13): the addressed SubDevice reads, every
    /// other one writes what the datagram carries.
    Armw,
    /// Configured-address physical read, multiple write (code 14): [`Command::Armw`] addressed by
    /// station address; ethercrab spreads the reference clock's system time with it.
    Frmw,
}

impl Command {
    /// The command of a code, or `None` for a code the standard does not define.
    pub fn from_code(code: u8) -> Option<Command> {
        use Command::*;
        Some(match code {
            0 => Nop,
            1 => Aprd,
            2 => Apwr,
            3 => Aprw,
            4 => Fprd,
            5 => Fpwr,
            6 => Fprw,
            7 => Brd,
            8 => Bwr,
            9 => Brw,
            10 => Lrd,
            11 => Lwr,
            12 => Lrw,
            13 => Armw,
            14 => Frmw,
            _ => return None,
        })
    }

    /// The command's mnemonic, for logs and errors.
    pub fn name(self) -> &'static str {
        use Command::*;
        match self {
            Nop => "NOP",
            Aprd => "APRD",
            Apwr => "APWR",
            Aprw => "APRW",
            Fprd => "FPRD",
            Fpwr => "FPWR",
            Fprw => "FPRW",
            Brd => "BRD",
            Bwr => "BWR",
            Brw => "BRW",
            Lrd => "LRD",
            Lwr => "LWR",
            Lrw => "LRW",
            Armw => "ARMW",
            Frmw => "FRMW",
        }
    }
}

/// A frame the SubDevices refuse, with the reason; nothing of it is processed.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
pub enum FrameError {
    /// The frame is shorter than the Ethernet and EtherCAT headers.
    #[error("frame of {len} bytes: shorter than the Ethernet and EtherCAT headers (16 bytes)")]
    Short {
        /// The frame's length in bytes.
        len: usize,
    },
    /// The frame's ethertype is not EtherCAT's ([`ETHERTYPE`]).
    #[error("ethertype 0x{ethertype:04X}: expected EtherCAT (0x88A4)")]
    Ethertype {
        /// The ethertype found.
        ethertype: u16,
    },
    /// The EtherCAT header's type is not 1 (datagrams).
    #[error("EtherCAT header type {kind}: expected 1 (datagrams)")]
    HeaderType {
        /// The type found (the header's top 4 bits).
        kind: u8,
    },
    /// The EtherCAT header declares more bytes of datagrams than follow it in the frame.
    #[error("EtherCAT header says {declared} bytes of datagrams, the frame holds {available}")]
    HeaderLength {
        /// The length the header declares (its low 11 bits).
        declared: usize,
        /// The bytes after the EtherCAT header.
        available: usize,
    },
    /// A datagram is malformed: its header or its data and working counter run past the declared
    /// length, or its command code is unknown.
    #[error("datagram {number} at byte {offset}: {reason}")]
    Datagram {
        /// The datagram's position in the frame, from 1.
        number: usize,
        /// Offset of its header from the frame's start.
        offset: usize,
        /// What is wrong with it.
        reason: String,
    },
}

/// Where one datagram lies in the frame (byte offsets from the frame's start).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Datagram {
    /// The datagram's command.
    pub command: Command,
    /// Offset of the datagram header.
    pub header: usize,
    /// Offset of its data.
    pub data: usize,
    /// Length of its data.
    pub len: usize,
}

impl Datagram {
    /// Offset of its working counter.
    pub fn wkc_at(&self) -> usize {
        self.data + self.len
    }
}

/// Checks a frame and lists its datagrams.
pub fn datagrams(frame: &[u8]) -> Result<Vec<Datagram>, FrameError> {
    if frame.len() < ETHERNET_HEADER + ECAT_HEADER {
        return Err(FrameError::Short { len: frame.len() });
    }
    let ethertype = u16::from_be_bytes([frame[12], frame[13]]);
    if ethertype != ETHERTYPE {
        return Err(FrameError::Ethertype { ethertype });
    }
    let header = u16::from_le_bytes([frame[14], frame[15]]);
    let kind = (header >> 12) as u8;
    if kind != 1 {
        return Err(FrameError::HeaderType { kind });
    }
    let declared = usize::from(header & 0x07FF);
    let start = ETHERNET_HEADER + ECAT_HEADER;
    let available = frame.len() - start;
    if declared > available {
        return Err(FrameError::HeaderLength {
            declared,
            available,
        });
    }
    let end = start + declared;
    let mut out = Vec::with_capacity(4);
    let mut at = start;
    loop {
        let number = out.len() + 1;
        let bad = |reason: String| FrameError::Datagram {
            number,
            offset: at,
            reason,
        };
        if at + DATAGRAM_HEADER > end {
            return Err(bad(format!(
                "its header needs {DATAGRAM_HEADER} bytes, {} remain",
                end - at
            )));
        }
        let code = frame[at];
        let command =
            Command::from_code(code).ok_or_else(|| bad(format!("unknown command code {code}")))?;
        let len_word = u16::from_le_bytes([frame[at + 6], frame[at + 7]]);
        let len = usize::from(len_word & 0x07FF);
        let data = at + DATAGRAM_HEADER;
        if data + len + WKC_LEN > end {
            return Err(bad(format!(
                "{len} bytes of data and the working counter do not fit in the {} bytes that remain",
                end - data
            )));
        }
        out.push(Datagram {
            command,
            header: at,
            data,
            len,
        });
        at = data + len + WKC_LEN;
        if len_word & 0x8000 == 0 {
            break;
        }
    }
    Ok(out)
}

/// The auto-increment or configured address (ADP) of a datagram.
pub fn adp(frame: &[u8], d: &Datagram) -> u16 {
    u16::from_le_bytes([frame[d.header + 2], frame[d.header + 3]])
}

/// Sets the ADP (auto-increment addressing counts it up at each SubDevice).
pub fn set_adp(frame: &mut [u8], d: &Datagram, v: u16) {
    frame[d.header + 2..d.header + 4].copy_from_slice(&v.to_le_bytes());
}

/// The register address (ADO) of a physical datagram.
pub fn ado(frame: &[u8], d: &Datagram) -> u16 {
    u16::from_le_bytes([frame[d.header + 4], frame[d.header + 5]])
}

/// The 32-bit logical address of a logical datagram.
pub fn logical(frame: &[u8], d: &Datagram) -> u32 {
    u32::from_le_bytes([
        frame[d.header + 2],
        frame[d.header + 3],
        frame[d.header + 4],
        frame[d.header + 5],
    ])
}

/// The working counter of a datagram.
pub fn wkc(frame: &[u8], d: &Datagram) -> u16 {
    let at = d.wkc_at();
    u16::from_le_bytes([frame[at], frame[at + 1]])
}

/// Adds to a datagram's working counter.
pub fn add_wkc(frame: &mut [u8], d: &Datagram, n: u16) {
    let at = d.wkc_at();
    let v = wkc(frame, d).wrapping_add(n);
    frame[at..at + 2].copy_from_slice(&v.to_le_bytes());
}

/// A frame returning from the segment: the first SubDevice sets the locally-administered bit of
/// the source address, which is how the MainDevice tells its own frames from returning ones.
pub fn mark_returned(frame: &mut [u8]) {
    if frame.len() > 6 {
        frame[6] |= 0x02;
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A frame of datagrams: (command code, address, data), with "more follows" set on all but
    /// the last.
    pub(crate) fn build(datagrams: &[(u8, u32, &[u8])]) -> Vec<u8> {
        let mut f = vec![0xFF; 6];
        f.extend_from_slice(&[0x10; 6]);
        f.extend_from_slice(&ETHERTYPE.to_be_bytes());
        f.extend_from_slice(&[0, 0]);
        for (i, (code, addr, data)) in datagrams.iter().enumerate() {
            f.push(*code);
            f.push(i as u8);
            f.extend_from_slice(&addr.to_le_bytes());
            let more = if i + 1 < datagrams.len() { 0x8000 } else { 0 };
            f.extend_from_slice(&((data.len() as u16) | more).to_le_bytes());
            f.extend_from_slice(&[0, 0]);
            f.extend_from_slice(data);
            f.extend_from_slice(&[0, 0]);
        }
        let len = (f.len() - 16) as u16 | 0x1000;
        f[14..16].copy_from_slice(&len.to_le_bytes());
        f
    }

    #[test]
    fn a_frame_lists_its_datagrams_in_order() {
        let f = build(&[(7, 0, &[0, 0]), (12, 0x1234, &[1, 2, 3])]);
        let d = datagrams(&f).expect("valid");
        assert_eq!(d.len(), 2);
        assert_eq!(d[0].command, Command::Brd);
        assert_eq!(d[1].command, Command::Lrw);
        assert_eq!(d[1].len, 3);
        assert_eq!(logical(&f, &d[1]), 0x1234);
        assert_eq!(&f[d[1].data..d[1].data + 3], &[1, 2, 3]);
    }

    #[test]
    fn malformed_frames_are_refused_with_the_reason() {
        assert_eq!(datagrams(&[0; 10]), Err(FrameError::Short { len: 10 }));
        let mut f = build(&[(7, 0, &[0, 0])]);
        f[12] = 0x08;
        f[13] = 0x00;
        assert!(matches!(
            datagrams(&f),
            Err(FrameError::Ethertype { ethertype: 0x0800 })
        ));
        let mut f = build(&[(7, 0, &[0, 0])]);
        f[16] = 99;
        let e = datagrams(&f).expect_err("code 99").to_string();
        assert!(e.contains("datagram 1") && e.contains("99"), "{e}");
        // A datagram that claims more data than the frame carries.
        let mut f = build(&[(7, 0, &[0, 0])]);
        f[22] = 200;
        let e = datagrams(&f).expect_err("too long").to_string();
        assert!(e.contains("200 bytes"), "{e}");
        // A header length past the end of the frame.
        let mut f = build(&[(7, 0, &[0, 0])]);
        f[14] = 0xFF;
        f[15] = 0x17;
        assert!(matches!(
            datagrams(&f),
            Err(FrameError::HeaderLength { .. })
        ));
        // Truncated after "more follows".
        let mut f = build(&[(7, 0, &[0, 0])]);
        f[23] |= 0x80;
        assert!(datagrams(&f).is_err());
    }
}
