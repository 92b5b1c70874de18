//! The SII EEPROM of an emulated AKD: identity (vendor 0x6A Kollmorgen, product 0x00414B44, revision
//! 2), the standard mailbox (0x1800 and 0x1C00, 1024 bytes each, CoE), and the categories a
//! MainDevice reads: strings, general (the name "AKD"), FMMUs and sync managers. The layout of the
//! sync managers and the strings follow the AKD's EEPROM as ethercrab's tests dump it, with one
//! deviation: SM2 here has its watchdog trigger enabled (control 0x64, the AKD dump has 0x24), so
//! that the process-data watchdog the transport writes (0x0420) is armed by its outputs; the
//! transport refuses a drive without it ([`SM_CONTROL_AS_DUMPED`] shows that refusal).

/// Kollmorgen's EtherCAT vendor id.
pub const VENDOR_KOLLMORGEN: u32 = 0x0000_006A;
/// The AKD's product code ("AKD" in ASCII).
pub const PRODUCT_AKD: u32 = 0x0041_4B44;
/// The AKD's revision number.
pub const REVISION_AKD: u32 = 2;
/// The name a MainDevice reports (the order string of the general category).
pub const NAME: &str = "AKD";
/// The long name (the name string of the general category).
pub const DESCRIPTION: &str = "AKD EtherCAT Drive (CoE)";

/// Sync manager 0: the mailbox the MainDevice writes.
pub const MBX_OUT_ADDR: u16 = 0x1800;
/// Sync manager 1: the mailbox the MainDevice reads.
pub const MBX_IN_ADDR: u16 = 0x1C00;
/// Both mailboxes' size (bytes).
pub const MBX_LEN: u16 = 0x0400;
/// Sync manager 2: outputs (RxPDO).
pub const SM2_ADDR: u16 = 0x1100;
/// Sync manager 3: inputs (TxPDO).
pub const SM3_ADDR: u16 = 0x1140;
/// SM control bytes: mailbox write, mailbox read, buffered write with watchdog trigger, buffered read.
pub const SM_CONTROL: [u8; 4] = [0x26, 0x22, 0x64, 0x20];

const CAT_STRINGS: u16 = 10;
const CAT_GENERAL: u16 = 30;
const CAT_FMMU: u16 = 40;
const CAT_SYNC_MANAGER: u16 = 41;
const CAT_END: u16 = 0xFFFF;

/// CRC-8 of the first seven words (polynomial 0x07, initial 0xFF), as word 7 holds it.
fn checksum(bytes: &[u8]) -> u8 {
    let mut crc = 0xFFu8;
    for &b in bytes {
        crc ^= b;
        for _ in 0..8 {
            crc = if crc & 0x80 != 0 {
                (crc << 1) ^ 0x07
            } else {
                crc << 1
            };
        }
    }
    crc
}

fn category(out: &mut Vec<u8>, kind: u16, mut data: Vec<u8>) {
    if data.len() % 2 == 1 {
        data.push(0);
    }
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&((data.len() / 2) as u16).to_le_bytes());
    out.extend_from_slice(&data);
}

/// The EEPROM image of one AKD with serial number `serial`, as bytes (word 0 first).
pub fn akd_image(serial: u32) -> Vec<u8> {
    image(serial, SM_CONTROL)
}

/// SM control bytes of the AKD's EEPROM as ethercrab's tests dump it: SM2 without the watchdog
/// trigger (0x24).
pub const SM_CONTROL_AS_DUMPED: [u8; 4] = [0x26, 0x22, 0x24, 0x20];

/// The EEPROM image with the sync managers' control bytes `sm_control`.
pub fn image(serial: u32, sm_control: [u8; 4]) -> Vec<u8> {
    let mut e = vec![0u8; 0x80];
    let put16 = |e: &mut Vec<u8>, word: usize, v: u16| {
        e[word * 2..word * 2 + 2].copy_from_slice(&v.to_le_bytes());
    };
    let put32 = |e: &mut Vec<u8>, word: usize, v: u32| {
        e[word * 2..word * 2 + 4].copy_from_slice(&v.to_le_bytes());
    };
    // PDI control and configuration, as an ET1100 with a microcontroller PDI.
    put16(&mut e, 0x00, 0x0C08);
    put16(&mut e, 0x01, 0x0000);
    let crc = checksum(&e[0..14]);
    put16(&mut e, 0x07, u16::from(crc));
    put32(&mut e, 0x08, VENDOR_KOLLMORGEN);
    put32(&mut e, 0x0A, PRODUCT_AKD);
    put32(&mut e, 0x0C, REVISION_AKD);
    put32(&mut e, 0x0E, serial);
    put16(&mut e, 0x18, MBX_OUT_ADDR);
    put16(&mut e, 0x19, MBX_LEN);
    put16(&mut e, 0x1A, MBX_IN_ADDR);
    put16(&mut e, 0x1B, MBX_LEN);
    // Mailbox protocols: EoE, CoE, FoE.
    put16(&mut e, 0x1C, 0x000E);
    // Size: (15 + 1) x 128 bytes; version 1.
    put16(&mut e, 0x3E, 0x000F);
    put16(&mut e, 0x3F, 0x0001);

    let strings = [NAME, "Drive", "Drives", DESCRIPTION, "DRIVE"];
    let mut s = vec![strings.len() as u8];
    for t in strings {
        s.push(t.len() as u8);
        s.extend_from_slice(t.as_bytes());
    }
    category(&mut e, CAT_STRINGS, s);

    let mut g = vec![0u8; 32];
    g[0] = 2; // group: "Drive"
    g[1] = 5; // image: "DRIVE"
    g[2] = 1; // order: "AKD", the name
    g[3] = 4; // name: the description
    g[5] = 0x0D; // CoE: SDO, PDO assign, PDO configuration (no complete access)
    g[6] = 1; // FoE
    g[7] = 1; // EoE
    g[11] = 0x05; // flags: SAFE-OP enabled, mailbox data link layer
    g[14..16].copy_from_slice(&0x0003u16.to_le_bytes()); // port 0 E-bus, as the AKD dump
    g[16..18].copy_from_slice(&17u16.to_le_bytes());
    category(&mut e, CAT_GENERAL, g);

    // FMMU 0 outputs, 1 inputs, 2 mailbox status, 3 unused.
    category(&mut e, CAT_FMMU, vec![0x01, 0x02, 0x03, 0xFF]);

    let mut sm = Vec::new();
    for (i, (addr, len, kind)) in [
        (MBX_OUT_ADDR, MBX_LEN, 1u8),
        (MBX_IN_ADDR, MBX_LEN, 2),
        (SM2_ADDR, 0, 3),
        (SM3_ADDR, 0, 4),
    ]
    .into_iter()
    .enumerate()
    {
        sm.extend_from_slice(&addr.to_le_bytes());
        sm.extend_from_slice(&len.to_le_bytes());
        sm.push(sm_control[i]);
        sm.push(0);
        sm.push(0x01);
        sm.push(kind);
    }
    category(&mut e, CAT_SYNC_MANAGER, sm);
    e.extend_from_slice(&CAT_END.to_le_bytes());
    e.extend_from_slice(&[0, 0]);
    e
}

/// Eight bytes from word `word` on, as the SII interface returns them (0xFF past the image).
pub fn read8(image: &[u8], word: u32) -> [u8; 8] {
    let mut out = [0xFF; 8];
    let start = word as usize * 2;
    for (i, b) in out.iter_mut().enumerate() {
        if let Some(v) = image.get(start + i) {
            *b = *v;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_identity_and_mailbox_words_are_where_the_sii_layout_puts_them() {
        let e = akd_image(1234);
        let word32 =
            |w: usize| u32::from_le_bytes([e[w * 2], e[w * 2 + 1], e[w * 2 + 2], e[w * 2 + 3]]);
        assert_eq!(word32(0x08), 0x6A);
        assert_eq!(word32(0x0A), 0x0041_4B44);
        assert_eq!(word32(0x0C), 2);
        assert_eq!(word32(0x0E), 1234);
        assert_eq!(&read8(&e, 0x18)[0..4], &[0x00, 0x18, 0x00, 0x04]);
        // The first category starts at word 0x40: strings.
        assert_eq!(&e[0x80..0x82], &CAT_STRINGS.to_le_bytes());
        assert_eq!(read8(&e, 10_000), [0xFF; 8]);
        // The image ends with the end category.
        assert_eq!(&e[e.len() - 4..e.len() - 2], &[0xFF, 0xFF]);
    }
}
