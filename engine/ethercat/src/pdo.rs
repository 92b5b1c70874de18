//! The PDO mapping of one drive as data: the CoE SDO writes that map RxPDO 0x1600 and TxPDO 0x1A00
//! (the layout `sim_drive::process` documents) and assign them to SM2 (0x1C12) and SM3 (0x1C13), and
//! the packing of `RxPdo`/`TxPdo` to and from the bytes of the process data image (little endian,
//! entries in mapping order, no padding). Pure: the bring-up in `master` sends what this lists.

use sim_drive::cia402::object;
use sim_drive::{RxPdo, TxPdo};

use crate::EthercatError;

/// The RxPDO mapping object (outputs to the drive).
pub const RX_PDO: u16 = 0x1600;
/// The TxPDO mapping object (inputs from the drive).
pub const TX_PDO: u16 = 0x1A00;

/// One mapped object: index, sub-index, length in bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The object's index in the drive's dictionary, e.g. 0x6071 (target torque).
    pub index: u16,
    /// The object's sub-index.
    pub sub: u8,
    /// The object's length in bits (8, 16 or 32 for the objects mapped here).
    pub bits: u8,
}

impl Entry {
    const fn new(index: u16, bits: u8) -> Entry {
        Entry {
            index,
            sub: 0,
            bits,
        }
    }

    /// The mapping entry as CiA 301 writes it into 0x16xx/0x1Axx: index, sub-index, bit length.
    pub fn mapping_word(self) -> u32 {
        (u32::from(self.index) << 16) | (u32::from(self.sub) << 8) | u32::from(self.bits)
    }
}

/// RxPDO 0x1600: controlword, mode, target torque, torque offset.
pub const RX_ENTRIES: [Entry; 4] = [
    Entry::new(object::CONTROLWORD, 16),
    Entry::new(object::MODES_OF_OPERATION, 8),
    Entry::new(object::TARGET_TORQUE, 16),
    Entry::new(object::TORQUE_OFFSET, 16),
];

/// TxPDO 0x1A00: statusword, mode display, position, velocity, torque actual, error code.
pub const TX_ENTRIES: [Entry; 6] = [
    Entry::new(object::STATUSWORD, 16),
    Entry::new(object::MODES_OF_OPERATION_DISPLAY, 8),
    Entry::new(object::POSITION_ACTUAL, 32),
    Entry::new(object::VELOCITY_ACTUAL, 32),
    Entry::new(object::TORQUE_ACTUAL, 16),
    Entry::new(object::ERROR_CODE, 16),
];

/// Bytes of one drive's outputs in the process data image.
pub const RX_BYTES: usize = bytes(&RX_ENTRIES);
/// Bytes of one drive's inputs in the process data image.
pub const TX_BYTES: usize = bytes(&TX_ENTRIES);

const fn bytes(entries: &[Entry]) -> usize {
    let mut bits = 0;
    let mut i = 0;
    while i < entries.len() {
        bits += entries[i].bits as usize;
        i += 1;
    }
    bits / 8
}

/// A value an SDO download writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoValue {
    /// One byte (in [`mapping_writes`], a PDO's entry count or a sync manager's PDO count).
    U8(u8),
    /// Two bytes (in [`mapping_writes`], the index of the PDO a sync manager is assigned).
    U16(u16),
    /// Four bytes (in [`mapping_writes`], a mapping entry: [`Entry::mapping_word`]).
    U32(u32),
}

/// One expedited SDO download: object, sub-index, value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SdoWrite {
    /// The object's index (in [`mapping_writes`], a PDO, 0x1600 or 0x1A00, or a sync manager's
    /// assignment, 0x1C12 or 0x1C13).
    pub index: u16,
    /// The sub-index (in [`mapping_writes`], 0 for a count, 1 and on for the entries).
    pub sub: u8,
    /// The value written, in the object's width.
    pub value: SdoValue,
}

const fn w(index: u16, sub: u8, value: SdoValue) -> SdoWrite {
    SdoWrite { index, sub, value }
}

/// The SDO writes that map and assign the PDOs, in the order CiA 301 requires: unassign both sync
/// managers, clear each PDO's entry count, write its entries, set the count, then assign the PDO and
/// set the assignment count. Sent at PRE-OP, before the FMMUs are configured.
pub fn mapping_writes() -> Vec<SdoWrite> {
    let mut out = vec![
        w(object::SM2_PDO_ASSIGN, 0, SdoValue::U8(0)),
        w(object::SM3_PDO_ASSIGN, 0, SdoValue::U8(0)),
    ];
    for (pdo, entries) in [(RX_PDO, &RX_ENTRIES[..]), (TX_PDO, &TX_ENTRIES[..])] {
        out.push(w(pdo, 0, SdoValue::U8(0)));
        for (k, e) in entries.iter().enumerate() {
            out.push(w(pdo, k as u8 + 1, SdoValue::U32(e.mapping_word())));
        }
        out.push(w(pdo, 0, SdoValue::U8(entries.len() as u8)));
    }
    for (sm, pdo) in [
        (object::SM2_PDO_ASSIGN, RX_PDO),
        (object::SM3_PDO_ASSIGN, TX_PDO),
    ] {
        out.push(w(sm, 1, SdoValue::U16(pdo)));
        out.push(w(sm, 0, SdoValue::U8(1)));
    }
    out
}

/// Checks that the sync managers' sizes the drive reports after mapping are the mapped ones.
pub fn check_layout(drive: usize, inputs: usize, outputs: usize) -> Result<(), EthercatError> {
    for (direction, expected, found) in
        [("inputs", TX_BYTES, inputs), ("outputs", RX_BYTES, outputs)]
    {
        if expected != found {
            return Err(EthercatError::Layout {
                drive,
                direction,
                expected,
                found,
            });
        }
    }
    Ok(())
}

/// Writes one drive's outputs into its `RX_BYTES` of the process data image.
/// `drive` (1-6) names it in the error.
pub fn pack_rx(drive: usize, pdo: &RxPdo, out: &mut [u8]) -> Result<(), EthercatError> {
    if out.len() != RX_BYTES {
        return Err(EthercatError::Layout {
            drive,
            direction: "outputs",
            expected: RX_BYTES,
            found: out.len(),
        });
    }
    out[0..2].copy_from_slice(&pdo.controlword.to_le_bytes());
    out[2..3].copy_from_slice(&pdo.mode.to_le_bytes());
    out[3..5].copy_from_slice(&pdo.target_torque_pm.to_le_bytes());
    out[5..7].copy_from_slice(&pdo.torque_offset_pm.to_le_bytes());
    Ok(())
}

/// Reads one drive's inputs from its `TX_BYTES` of the process data image.
/// `drive` (1-6) names it in the error.
pub fn unpack_tx(drive: usize, bytes: &[u8]) -> Result<TxPdo, EthercatError> {
    let b: &[u8; TX_BYTES] = bytes.try_into().map_err(|_| EthercatError::Layout {
        drive,
        direction: "inputs",
        expected: TX_BYTES,
        found: bytes.len(),
    })?;
    Ok(TxPdo {
        statusword: u16::from_le_bytes([b[0], b[1]]),
        mode_display: i8::from_le_bytes([b[2]]),
        position_counts: i32::from_le_bytes([b[3], b[4], b[5], b[6]]),
        velocity_units: i32::from_le_bytes([b[7], b[8], b[9], b[10]]),
        torque_actual_pm: i16::from_le_bytes([b[11], b[12]]),
        error_code: u16::from_le_bytes([b[13], b[14]]),
    })
}

/// A drive's inputs as the bytes it sends, in mapping order; the inverse of [`unpack_tx`], for tests and
/// for an emulated segment.
pub fn pack_tx(pdo: &TxPdo) -> [u8; TX_BYTES] {
    let mut b = [0u8; TX_BYTES];
    b[0..2].copy_from_slice(&pdo.statusword.to_le_bytes());
    b[2..3].copy_from_slice(&pdo.mode_display.to_le_bytes());
    b[3..7].copy_from_slice(&pdo.position_counts.to_le_bytes());
    b[7..11].copy_from_slice(&pdo.velocity_units.to_le_bytes());
    b[11..13].copy_from_slice(&pdo.torque_actual_pm.to_le_bytes());
    b[13..15].copy_from_slice(&pdo.error_code.to_le_bytes());
    b
}

/// Reads one drive's outputs from the process data image; the inverse of [`pack_rx`].
pub fn unpack_rx(bytes: &[u8; RX_BYTES]) -> RxPdo {
    let b = bytes;
    RxPdo {
        controlword: u16::from_le_bytes([b[0], b[1]]),
        mode: i8::from_le_bytes([b[2]]),
        target_torque_pm: i16::from_le_bytes([b[3], b[4]]),
        torque_offset_pm: i16::from_le_bytes([b[5], b[6]]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_image_sizes_follow_from_the_entries() {
        // 16 + 8 + 16 + 16 bits out; 16 + 8 + 32 + 32 + 16 + 16 bits in.
        assert_eq!(RX_BYTES, 7);
        assert_eq!(TX_BYTES, 15);
    }

    #[test]
    fn a_mapping_word_is_index_sub_and_bits() {
        let e = Entry {
            index: 0x6064,
            sub: 0,
            bits: 32,
        };
        assert_eq!(e.mapping_word(), 0x6064_0020);
        assert_eq!(RX_ENTRIES[0].mapping_word(), 0x6040_0010);
        assert_eq!(TX_ENTRIES[1].mapping_word(), 0x6061_0008);
    }

    /// The order CiA 301 requires: a PDO's entries are written only while its count is 0 and it is
    /// not assigned; the counts are set after the entries; the assignment comes last.
    #[test]
    fn the_mapping_writes_follow_the_cia_301_order() {
        let writes = mapping_writes();
        let pos = |index: u16, sub: u8, value: SdoValue| {
            writes
                .iter()
                .position(|x| *x == w(index, sub, value))
                .unwrap_or_else(|| panic!("{index:04X}:{sub} = {value:?} missing"))
        };
        let unassign_rx = pos(0x1C12, 0, SdoValue::U8(0));
        let unassign_tx = pos(0x1C13, 0, SdoValue::U8(0));
        for (pdo, entries) in [(RX_PDO, &RX_ENTRIES[..]), (TX_PDO, &TX_ENTRIES[..])] {
            let clear = pos(pdo, 0, SdoValue::U8(0));
            let count = pos(pdo, 0, SdoValue::U8(entries.len() as u8));
            assert!(unassign_rx < clear && unassign_tx < clear);
            for (k, e) in entries.iter().enumerate() {
                let at = pos(pdo, k as u8 + 1, SdoValue::U32(e.mapping_word()));
                assert!(clear < at && at < count, "{pdo:04X}:{}", k + 1);
            }
        }
        let assign_rx = pos(0x1C12, 1, SdoValue::U16(0x1600));
        let assign_tx = pos(0x1C13, 1, SdoValue::U16(0x1A00));
        let count_rx = pos(0x1C12, 0, SdoValue::U8(1));
        let count_tx = pos(0x1C13, 0, SdoValue::U8(1));
        let last_count = pos(TX_PDO, 0, SdoValue::U8(6));
        assert!(last_count < assign_rx && assign_rx < count_rx);
        assert!(last_count < assign_tx && assign_tx < count_tx);
        // 2 unassignments, (1 + 4 + 1) + (1 + 6 + 1) mapping writes, 2 x 2 assignment writes.
        assert_eq!(writes.len(), 2 + 6 + 8 + 4);
    }

    #[test]
    fn outputs_pack_little_endian_in_mapping_order() {
        let pdo = RxPdo {
            controlword: 0x000F,
            mode: 10,
            target_torque_pm: -2,
            torque_offset_pm: 0x0102,
        };
        let mut b = [0u8; RX_BYTES];
        pack_rx(1, &pdo, &mut b).expect("7 bytes");
        assert_eq!(b, [0x0F, 0x00, 10, 0xFE, 0xFF, 0x02, 0x01]);
        assert_eq!(unpack_rx(&b), pdo);
    }

    #[test]
    fn inputs_unpack_little_endian_in_mapping_order() {
        let b = [
            0x37, 0x02, 10, 0x01, 0x00, 0x00, 0x80, 0xFF, 0xFF, 0xFF, 0xFF, 0x18, 0xFC, 0x30, 0x81,
        ];
        let pdo = unpack_tx(1, &b).expect("15 bytes");
        assert_eq!(
            pdo,
            TxPdo {
                statusword: 0x0237,
                mode_display: 10,
                position_counts: i32::MIN + 1,
                velocity_units: -1,
                torque_actual_pm: -1000,
                error_code: 0x8130,
            }
        );
        assert_eq!(pack_tx(&pdo), b);
    }

    #[test]
    fn a_wrong_image_length_names_the_direction_and_both_sizes() {
        let e = unpack_tx(2, &[0; 14]).expect_err("14 bytes").to_string();
        assert!(
            e.contains("drive 2 inputs") && e.contains("15") && e.contains("14"),
            "{e}"
        );
        let e = pack_rx(4, &RxPdo::default(), &mut [0; 8])
            .expect_err("8 bytes")
            .to_string();
        assert!(
            e.contains("drive 4 outputs") && e.contains('7') && e.contains('8'),
            "{e}"
        );
        assert!(check_layout(3, TX_BYTES, RX_BYTES).is_ok());
        let e = check_layout(3, 12, RX_BYTES)
            .expect_err("short")
            .to_string();
        assert!(e.contains("drive 3"), "{e}");
    }
}
