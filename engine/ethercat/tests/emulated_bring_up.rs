//! The transport's own bring-up against six emulated AKDs on the wire: INIT to OP, the SDO sequence
//! each drive received, and what the drives report.

mod common;

use sim_ethercat::EthercatSegment;
use sim_ethercat::emulated::state;
use sim_ethercat::pdo::{SdoValue, mapping_writes};

/// What the transport is meant to write to every drive, in order: the mapping of `pdo.rs`, then the
/// interpolation time (0x60C2:1 = 50, :2 = -5 for 500 us).
fn expected_downloads() -> Vec<(u16, u8, Vec<u8>)> {
    let mut out: Vec<(u16, u8, Vec<u8>)> = mapping_writes()
        .into_iter()
        .map(|w| {
            let bytes = match w.value {
                SdoValue::U8(v) => v.to_le_bytes().to_vec(),
                SdoValue::U16(v) => v.to_le_bytes().to_vec(),
                SdoValue::U32(v) => v.to_le_bytes().to_vec(),
            };
            (w.index, w.sub, bytes)
        })
        .collect();
    out.push((0x60C2, 1, vec![50]));
    out.push((0x60C2, 2, vec![(-5i8) as u8]));
    out
}

#[test]
fn the_segment_comes_up_to_op_with_the_mapping_written_to_every_drive() {
    let ring = common::ring();
    let seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    assert_eq!(seg.drives.len(), 6);
    for d in &seg.drives {
        assert_eq!(d.name, "AKD");
        assert_eq!(d.rated_current_a, 2.0);
        assert_eq!(d.supported_modes, 0x03ED);
    }
    assert_eq!(seg.supported_modes() & (1 << 9), 1 << 9, "CST");
    let r = ring.lock();
    let expected = expected_downloads();
    assert_eq!(expected.len(), 22);
    for d in &r.drives {
        assert_eq!(d.al_state(), state::OP, "drive {}", d.number);
        assert!(!d.al_error(), "drive {}", d.number);
        assert_eq!(d.downloads(), expected, "drive {}", d.number);
        // No access was refused, and the reads of the bring-up came first: 0x6502, 0x6075.
        assert!(
            d.sdo_log.iter().all(|s| s.abort.is_none()),
            "drive {}",
            d.number
        );
        assert_eq!(
            (d.sdo_log[0].index, d.sdo_log[1].index),
            (0x6502, 0x6075),
            "drive {}",
            d.number
        );
        // The watchdog of 200 ms in 100 us ticks, SYNC0 at 500 us, activated.
        assert_eq!(d.register(0x0420, 2), &2000u16.to_le_bytes());
        assert_eq!(d.register(0x0400, 2), &2498u16.to_le_bytes());
        assert_eq!(d.register(0x09A0, 4), &500_000u32.to_le_bytes());
        assert_eq!(d.register(0x0981, 1), &[0x03]);
        assert_eq!(d.watchdog_ns(), Some(200_000_000));
        // The clocks are aligned within the transport's 1 us.
        assert!(
            d.dc_difference_ns().abs() < 1000,
            "drive {}: {}",
            d.number,
            d.dc_difference_ns()
        );
        // Station addresses in ring order.
        assert_eq!(
            d.register(0x0010, 2),
            &(0x1000 + d.number as u16 - 1).to_le_bytes()
        );
    }
    assert!(r.refused.is_empty(), "{:?}", r.refused);
    drop(r);
    drop(seg);
    // Dropping the segment takes the drives back to INIT.
    for d in &ring.lock().drives {
        assert_eq!(d.al_state(), state::INIT, "drive {}", d.number);
    }
}

/// The segment (and the emulated one with its wire) can move to another thread.
#[test]
fn the_segment_is_send() {
    fn send<T: Send>() {}
    send::<EthercatSegment>();
    send::<sim_ethercat::EmulatedRing>();
}
