//! The CoE object dictionary of an emulated AKD, as far as the transport and the adapter use it:
//! identity, the PDO mapping (0x1600, 0x1A00) and assignment (0x1C12, 0x1C13) objects with the
//! rules CiA 301 gives their writes, the CiA 402 objects of cyclic synchronous torque, 0x6502,
//! 0x6075 and the interpolation time 0x60C2. Every refused access has its SDO abort code.

use std::collections::BTreeMap;

use sim_drive::cia402::object;

/// SDO abort codes (ETG.1000.6 table 41) the dictionary answers with.
pub mod abort {
    /// Client/server command specifier not valid or unknown.
    pub const COMMAND: u32 = 0x0504_0001;
    /// Unsupported access to an object (e.g. complete access, a segmented transfer).
    pub const UNSUPPORTED_ACCESS: u32 = 0x0601_0000;
    /// Attempt to write a read-only object.
    pub const READ_ONLY: u32 = 0x0601_0002;
    /// Sub-index cannot be written, sub-index 0 must be 0 for write access.
    pub const SUB0_NOT_ZERO: u32 = 0x0601_0003;
    /// The object does not exist.
    pub const NO_OBJECT: u32 = 0x0602_0000;
    /// The object cannot be mapped into the PDO.
    pub const NOT_MAPPABLE: u32 = 0x0604_0041;
    /// The mapped objects would exceed the PDO length.
    pub const PDO_TOO_LONG: u32 = 0x0604_0042;
    /// Data type does not match, length of service parameter does not match.
    pub const LENGTH: u32 = 0x0607_0010;
    /// The sub-index does not exist.
    pub const NO_SUB_INDEX: u32 = 0x0609_0011;
    /// Value range of parameter exceeded.
    pub const VALUE_RANGE: u32 = 0x0609_0030;
    /// Value of parameter written too high.
    pub const VALUE_TOO_HIGH: u32 = 0x0609_0031;
    /// Data cannot be transferred because of the present device state (the AL state).
    pub const DEVICE_STATE: u32 = 0x0800_0022;
}

/// Who may write an object.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Read only: an SDO download is refused with [`abort::READ_ONLY`].
    ReadOnly,
    /// Writable in any AL state.
    ReadWrite,
    /// Writable in PRE-OP only (the PDO mapping and assignment).
    ReadWritePreOp,
}

/// Which PDO an object may be mapped into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mappable {
    /// Into no PDO: a mapping entry naming it is refused with [`abort::NOT_MAPPABLE`].
    No,
    /// Into an RxPDO (outputs of the MainDevice).
    Rx,
    /// Into a TxPDO (inputs of the MainDevice).
    Tx,
}

/// One object (an index and sub-index) of at most 4 bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Object {
    /// The value, little endian, in the first `len` bytes; the rest are zero.
    pub value: [u8; 4],
    /// Bytes: 1, 2 or 4.
    pub len: u8,
    /// Who may write it by SDO.
    pub access: Access,
    /// Which PDO it may be mapped into.
    pub mappable: Mappable,
}

/// A mapped object: index, sub-index and bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mapped {
    /// The mapped object's index.
    pub index: u16,
    /// The mapped object's sub-index.
    pub sub: u8,
    /// The mapped object's length in bits, as the mapping entry gives it.
    pub bits: u8,
}

/// Entries a PDO mapping object holds at most.
pub const MAX_ENTRIES: u8 = 8;
/// Bytes a PDO may carry at most.
pub const MAX_PDO_BYTES: usize = 32;
/// Interpolation time period.
pub const INTERPOLATION_TIME: u16 = 0x60C2;
/// Device type.
pub const DEVICE_TYPE: u16 = 0x1000;
/// Identity object.
pub const IDENTITY: u16 = 0x1018;

/// The object dictionary of one drive.
#[derive(Clone, Debug)]
pub struct Dictionary {
    objects: BTreeMap<(u16, u8), Object>,
}

fn obj(len: u8, access: Access, mappable: Mappable, v: u32) -> Object {
    Object {
        value: v.to_le_bytes(),
        len,
        access,
        mappable,
    }
}

impl Dictionary {
    /// An AKD's dictionary: `rated_current_ma` in 0x6075, `supported_modes` in 0x6502, `serial` in
    /// 0x1018:4. The PDO mapping starts empty and unassigned.
    pub fn akd(rated_current_ma: u32, supported_modes: u32, serial: u32) -> Dictionary {
        use Access::*;
        use Mappable::*;
        let mut o = BTreeMap::new();
        // CiA 402 drive, servo.
        o.insert((DEVICE_TYPE, 0), obj(4, ReadOnly, No, 0x0002_0192));
        o.insert((IDENTITY, 0), obj(1, ReadOnly, No, 4));
        o.insert(
            (IDENTITY, 1),
            obj(4, ReadOnly, No, super::sii::VENDOR_KOLLMORGEN),
        );
        o.insert((IDENTITY, 2), obj(4, ReadOnly, No, super::sii::PRODUCT_AKD));
        o.insert(
            (IDENTITY, 3),
            obj(4, ReadOnly, No, super::sii::REVISION_AKD),
        );
        o.insert((IDENTITY, 4), obj(4, ReadOnly, No, serial));
        for pdo in [0x1600u16, 0x1A00] {
            o.insert((pdo, 0), obj(1, ReadWritePreOp, No, 0));
            for sub in 1..=MAX_ENTRIES {
                o.insert((pdo, sub), obj(4, ReadWritePreOp, No, 0));
            }
        }
        for sm in [object::SM2_PDO_ASSIGN, object::SM3_PDO_ASSIGN] {
            o.insert((sm, 0), obj(1, ReadWritePreOp, No, 0));
            o.insert((sm, 1), obj(2, ReadWritePreOp, No, 0));
        }
        o.insert((object::CONTROLWORD, 0), obj(2, ReadWrite, Rx, 0));
        o.insert((object::STATUSWORD, 0), obj(2, ReadOnly, Tx, 0x0040));
        o.insert((object::MODES_OF_OPERATION, 0), obj(1, ReadWrite, Rx, 0));
        o.insert(
            (object::MODES_OF_OPERATION_DISPLAY, 0),
            obj(1, ReadOnly, Tx, 0),
        );
        o.insert((object::POSITION_ACTUAL, 0), obj(4, ReadOnly, Tx, 0));
        o.insert((object::VELOCITY_ACTUAL, 0), obj(4, ReadOnly, Tx, 0));
        o.insert((object::TARGET_TORQUE, 0), obj(2, ReadWrite, Rx, 0));
        o.insert(
            (object::MOTOR_RATED_CURRENT, 0),
            obj(4, ReadOnly, No, rated_current_ma),
        );
        o.insert((object::TORQUE_ACTUAL, 0), obj(2, ReadOnly, Tx, 0));
        o.insert((object::TORQUE_OFFSET, 0), obj(2, ReadWrite, Rx, 0));
        o.insert((object::ERROR_CODE, 0), obj(2, ReadOnly, Tx, 0));
        o.insert(
            (object::SUPPORTED_DRIVE_MODES, 0),
            obj(4, ReadOnly, No, supported_modes),
        );
        o.insert((INTERPOLATION_TIME, 0), obj(1, ReadOnly, No, 2));
        o.insert((INTERPOLATION_TIME, 1), obj(1, ReadWrite, No, 1));
        o.insert(
            (INTERPOLATION_TIME, 2),
            obj(1, ReadWrite, No, (-3i8) as u8 as u32),
        );
        Dictionary { objects: o }
    }

    /// The object at `index:sub`, or the abort code of a missing one.
    pub fn get(&self, index: u16, sub: u8) -> Result<&Object, u32> {
        match self.objects.get(&(index, sub)) {
            Some(o) => Ok(o),
            None if self
                .objects
                .range((index, 0)..=(index, u8::MAX))
                .next()
                .is_some() =>
            {
                Err(abort::NO_SUB_INDEX)
            }
            None => Err(abort::NO_OBJECT),
        }
    }

    /// Removes an object (a drive whose firmware lacks it, for tests of refusals).
    pub fn remove(&mut self, index: u16) {
        self.objects.retain(|&(i, _), _| i != index);
    }

    /// Makes an object unmappable (a firmware that cannot map it, for tests of refusals).
    pub fn forbid_mapping(&mut self, index: u16) {
        for ((i, _), o) in self.objects.iter_mut() {
            if *i == index {
                o.mappable = Mappable::No;
            }
        }
    }

    /// The value as an unsigned integer of its length.
    pub fn u32(&self, index: u16, sub: u8) -> u32 {
        self.objects
            .get(&(index, sub))
            .map_or(0, |o| u32::from_le_bytes(o.value))
    }

    /// The value as a signed integer of its length (sign-extended).
    pub fn i32(&self, index: u16, sub: u8) -> i32 {
        let Some(o) = self.objects.get(&(index, sub)) else {
            return 0;
        };
        let v = u32::from_le_bytes(o.value);
        match o.len {
            1 => i32::from(v as u8 as i8),
            2 => i32::from(v as u16 as i16),
            _ => v as i32,
        }
    }

    /// Sets an object's value from the application side (no access check), truncated to its length.
    pub fn set(&mut self, index: u16, sub: u8, v: i64) {
        if let Some(o) = self.objects.get_mut(&(index, sub)) {
            let b = (v as u32).to_le_bytes();
            o.value = [0; 4];
            o.value[..usize::from(o.len)].copy_from_slice(&b[..usize::from(o.len)]);
        }
    }

    /// An SDO upload: the value's bytes.
    pub fn upload(&self, index: u16, sub: u8) -> Result<Vec<u8>, u32> {
        let o = self.get(index, sub)?;
        Ok(o.value[..usize::from(o.len)].to_vec())
    }

    /// An SDO download of `data` in AL state `preop` (true in PRE-OP), with CiA 301's rules for
    /// the mapping objects and the range of the mode and the interpolation time.
    pub fn download(&mut self, index: u16, sub: u8, data: &[u8], preop: bool) -> Result<(), u32> {
        let o = *self.get(index, sub)?;
        match o.access {
            Access::ReadOnly => return Err(abort::READ_ONLY),
            Access::ReadWritePreOp if !preop => return Err(abort::DEVICE_STATE),
            _ => {}
        }
        if data.len() != usize::from(o.len) {
            return Err(abort::LENGTH);
        }
        let mut raw = [0u8; 4];
        raw[..data.len()].copy_from_slice(data);
        let v = u32::from_le_bytes(raw);
        match index {
            0x1600 | 0x1A00 => self.check_mapping_write(index, sub, v)?,
            i if i == object::SM2_PDO_ASSIGN || i == object::SM3_PDO_ASSIGN => {
                let pdo: u16 = if i == object::SM2_PDO_ASSIGN {
                    0x1600
                } else {
                    0x1A00
                };
                if sub == 0 {
                    if v > 1 {
                        return Err(abort::VALUE_TOO_HIGH);
                    }
                    if v == 1 && self.u32(i, 1) != u32::from(pdo) {
                        return Err(abort::VALUE_RANGE);
                    }
                } else {
                    if self.u32(i, 0) != 0 {
                        return Err(abort::SUB0_NOT_ZERO);
                    }
                    if v != u32::from(pdo) {
                        return Err(abort::VALUE_RANGE);
                    }
                }
            }
            i if i == object::MODES_OF_OPERATION => {
                let mode = v as u8 as i8;
                let supported = self.u32(object::SUPPORTED_DRIVE_MODES, 0);
                if !(1..=10).contains(&mode) || supported & (1 << (mode - 1)) == 0 {
                    return Err(abort::VALUE_RANGE);
                }
            }
            INTERPOLATION_TIME if sub == 2 && !(-6..=-3).contains(&(v as u8 as i8)) => {
                return Err(abort::VALUE_RANGE);
            }
            _ => {}
        }
        if let Some(o) = self.objects.get_mut(&(index, sub)) {
            o.value = raw;
        }
        Ok(())
    }

    fn check_mapping_write(&self, pdo: u16, sub: u8, v: u32) -> Result<(), u32> {
        let want = if pdo == 0x1600 {
            Mappable::Rx
        } else {
            Mappable::Tx
        };
        let assigned_by = if pdo == 0x1600 {
            object::SM2_PDO_ASSIGN
        } else {
            object::SM3_PDO_ASSIGN
        };
        if self.u32(assigned_by, 0) != 0 {
            // An assigned PDO's mapping cannot change (CiA 301: unassign first).
            return Err(abort::DEVICE_STATE);
        }
        if sub == 0 {
            if v > u32::from(MAX_ENTRIES) {
                return Err(abort::VALUE_TOO_HIGH);
            }
            let mut bytes = 0usize;
            for k in 1..=v as u8 {
                let m = decode(self.u32(pdo, k));
                let o = self.get(m.index, m.sub).map_err(|_| abort::NOT_MAPPABLE)?;
                if o.mappable != want || usize::from(m.bits) != usize::from(o.len) * 8 {
                    return Err(abort::NOT_MAPPABLE);
                }
                bytes += usize::from(o.len);
            }
            if bytes > MAX_PDO_BYTES {
                return Err(abort::PDO_TOO_LONG);
            }
            return Ok(());
        }
        if self.u32(pdo, 0) != 0 {
            return Err(abort::SUB0_NOT_ZERO);
        }
        let m = decode(v);
        let o = self.get(m.index, m.sub).map_err(|_| abort::NOT_MAPPABLE)?;
        if o.mappable != want || usize::from(m.bits) != usize::from(o.len) * 8 {
            return Err(abort::NOT_MAPPABLE);
        }
        Ok(())
    }

    /// The entries of the PDOs assigned to `assign` (0x1C12 or 0x1C13), in order.
    pub fn assigned(&self, assign: u16) -> Vec<Mapped> {
        let mut out = Vec::new();
        for k in 1..=self.u32(assign, 0) as u8 {
            let pdo = self.u32(assign, k) as u16;
            for e in 1..=self.u32(pdo, 0) as u8 {
                out.push(decode(self.u32(pdo, e)));
            }
        }
        out
    }

    /// Bytes of the assigned entries.
    pub fn assigned_bytes(&self, assign: u16) -> usize {
        self.assigned(assign)
            .iter()
            .map(|m| usize::from(m.bits) / 8)
            .sum()
    }

    /// The mapped objects' values, in mapping order, into `out` (as long as the mapping).
    pub fn pack(&self, entries: &[Mapped], out: &mut [u8]) {
        let mut at = 0;
        for m in entries {
            let n = usize::from(m.bits) / 8;
            if let (Some(o), Some(dst)) =
                (self.objects.get(&(m.index, m.sub)), out.get_mut(at..at + n))
            {
                dst.copy_from_slice(&o.value[..n]);
            }
            at += n;
        }
    }

    /// Stores the mapped objects' values from `bytes`, in mapping order.
    pub fn unpack(&mut self, entries: &[Mapped], bytes: &[u8]) {
        let mut at = 0;
        for m in entries {
            let n = usize::from(m.bits) / 8;
            if let (Some(o), Some(src)) = (
                self.objects.get_mut(&(m.index, m.sub)),
                bytes.get(at..at + n),
            ) {
                o.value = [0; 4];
                o.value[..n].copy_from_slice(src);
            }
            at += n;
        }
    }
}

/// A mapping entry's word: index (16 bits), sub-index (8), bits (8).
pub fn decode(word: u32) -> Mapped {
    Mapped {
        index: (word >> 16) as u16,
        sub: (word >> 8) as u8,
        bits: word as u8,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn od() -> Dictionary {
        Dictionary::akd(2000, (1 << 9) | (1 << 7) | (1 << 2), 1)
    }

    #[test]
    fn the_mapping_follows_the_cia_301_order_or_is_aborted() {
        let mut d = od();
        // An entry while the count is not 0.
        d.download(0x1600, 0, &[0], true).expect("clear");
        d.download(0x1600, 1, &0x6040_0010u32.to_le_bytes(), true)
            .expect("controlword");
        d.download(0x1600, 0, &[1], true).expect("count");
        assert_eq!(
            d.download(0x1600, 2, &0x6071_0010u32.to_le_bytes(), true),
            Err(abort::SUB0_NOT_ZERO)
        );
        d.download(0x1600, 0, &[0], true).expect("clear");
        // A TxPDO object in the RxPDO, a wrong bit length, a missing object.
        for bad in [0x6041_0010u32, 0x6071_0020, 0x7000_0010] {
            assert_eq!(
                d.download(0x1600, 2, &bad.to_le_bytes(), true),
                Err(abort::NOT_MAPPABLE),
                "{bad:08X}"
            );
        }
        // Only in PRE-OP; a wrong length; a read-only object; a missing one.
        assert_eq!(d.download(0x1600, 0, &[1], false), Err(abort::DEVICE_STATE));
        assert_eq!(d.download(0x1600, 0, &[1, 0], true), Err(abort::LENGTH));
        assert_eq!(d.download(0x6041, 0, &[0, 0], true), Err(abort::READ_ONLY));
        assert_eq!(d.download(0x2000, 0, &[0], true), Err(abort::NO_OBJECT));
        assert_eq!(
            d.download(0x6040, 1, &[0, 0], true),
            Err(abort::NO_SUB_INDEX)
        );
        // The assignment names the PDO of its sync manager.
        d.download(0x1600, 0, &[1], true).expect("count again");
        assert_eq!(
            d.download(0x1C12, 1, &0x1A00u16.to_le_bytes(), true),
            Err(abort::VALUE_RANGE)
        );
        d.download(0x1C12, 1, &0x1600u16.to_le_bytes(), true)
            .expect("assign");
        d.download(0x1C12, 0, &[1], true).expect("count");
        assert_eq!(d.assigned(0x1C12).len(), 1);
        assert_eq!(d.assigned_bytes(0x1C12), 2);
    }

    #[test]
    fn the_mode_must_be_one_the_drive_supports() {
        let mut d = od();
        d.download(0x6060, 0, &[10], true).expect("CST");
        assert_eq!(d.download(0x6060, 0, &[4], true), Err(abort::VALUE_RANGE));
        assert_eq!(d.i32(0x6060, 0), 10);
        d.set(0x6064, 0, -5);
        assert_eq!(d.i32(0x6064, 0), -5);
        assert_eq!(d.upload(0x6075, 0), Ok(2000u32.to_le_bytes().to_vec()));
    }
}
