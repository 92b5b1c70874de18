//! Refusals and faults on the emulated wire, each reported by the transport naming the drive and
//! the cause: SDO aborts during the mapping, a refused AL state change, DC drift, a short working
//! counter, a lost frame, a drive leaving the segment, the process-data watchdog, malformed frames,
//! an EEPROM that does not answer.

mod common;

use std::time::Duration;

use sim_drive::cia402::DriveState;
use sim_drive::{ProcessImage, RxPdo, TransportError};
use sim_ethercat::emulated::{Ring, al_code, dictionary::abort, state};
use sim_ethercat::{EthercatError, EthercatSegment, SegmentConfig};

fn quick() -> SegmentConfig {
    let mut cfg = common::config();
    cfg.settle_s = 0.3;
    cfg
}

#[test]
fn a_pdo_entry_the_drive_cannot_map_is_aborted_and_named_with_the_drive_and_object() {
    let ring = common::ring();
    ring.lock().drive(4).od.forbid_mapping(0x60B2);
    let e = EthercatSegment::open_emulated(&quick(), &ring)
        .err()
        .expect("drive 4 refuses 0x60B2");
    match &e {
        EthercatError::Sdo {
            drive,
            what,
            index,
            sub,
            ..
        } => assert_eq!((*drive, *what, *index, *sub), (4, "download", 0x1600, 4)),
        other => panic!("{other:?}"),
    }
    let msg = e.to_string();
    assert!(
        msg.starts_with("drive 4: SDO download of 0x1600:04 failed") && msg.contains("aborted"),
        "{msg}"
    );
    let r = ring.lock();
    let last = r.drives[3].sdo_log.last().expect("logged");
    assert_eq!(
        (last.index, last.sub, last.abort),
        (0x1600, 4, Some(abort::NOT_MAPPABLE))
    );
    // The drives before it were mapped completely; the refusal stopped the bring-up at PRE-OP.
    assert_eq!(r.drives[2].downloads().len(), 22);
    assert!(r.drives.iter().all(|d| d.al_state() == state::PRE_OP));
}

#[test]
fn an_sdo_abort_injected_during_the_mapping_names_the_drive_and_object() {
    let ring = common::ring();
    ring.lock().drive(5).faults.sdo_abort = Some((0x1A00, 3, 0x0800_0021));
    let e = EthercatSegment::open_emulated(&quick(), &ring)
        .err()
        .expect("aborted");
    assert!(
        matches!(
            e,
            EthercatError::Sdo {
                drive: 5,
                index: 0x1A00,
                sub: 3,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("0x1A00:03"), "{e}");
}

#[test]
fn a_drive_whose_outputs_do_not_trigger_the_watchdog_is_refused_by_name() {
    let ring = common::ring();
    ring.lock()
        .drive(4)
        .set_eeprom_sm_control(sim_ethercat::emulated::sii::SM_CONTROL_AS_DUMPED);
    let e = EthercatSegment::open_emulated(&quick(), &ring)
        .err()
        .expect("refused");
    assert!(
        matches!(
            e,
            EthercatError::WatchdogTrigger {
                drive: 4,
                control: 0x24
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(msg.contains("drive 4") && msg.contains("0x24"), "{msg}");
    // Nothing went to OP.
    assert!(ring.lock().drives.iter().all(|d| d.al_state() != state::OP));
}

#[test]
fn an_eeprom_that_stays_busy_is_not_reported_as_an_empty_segment() {
    let ring = common::ring();
    ring.lock().drive(3).faults.sii_busy = true;
    let e = EthercatSegment::open_emulated(&quick(), &ring)
        .err()
        .expect("the EEPROM times out");
    let msg = e.to_string();
    assert!(
        msg.contains("6 device(s) found") && msg.contains("SII EEPROM timeout"),
        "{msg}"
    );
    assert!(!msg.contains("no EtherCAT device answered"), "{msg}");
}

#[test]
fn a_refused_state_change_names_the_drive_and_the_al_status_code() {
    let ring = common::ring();
    ring.lock().drive(2).faults.refuse_state = Some((state::SAFE_OP, al_code::INVALID_DC_SYNC));
    let e = EthercatSegment::open_emulated(&quick(), &ring)
        .err()
        .expect("refused");
    assert!(
        matches!(
            e,
            EthercatError::AlRefused {
                drive: 2,
                requested: "SAFE-OP",
                code: 0x0030,
                others: 0,
                ..
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("drive 2 refused SAFE-OP: it is in PRE-OP")
            && msg.contains("AL status code 0x0030: Invalid DC SYNC Configuration"),
        "{msg}"
    );
    let r = ring.lock();
    assert_eq!(r.drives[1].al_state(), state::PRE_OP);
    assert!(r.drives[1].al_error());
    assert_eq!(r.drives[1].al_status_code(), 0x0030);
}

/// The bring-up's own times are checked before any frame: a NaN, negative or huge timeout or
/// settling time (which would panic as a `Duration`) and an alignment limit no clock can meet
/// (which would wait out the settling time and name no drive) are refused by field.
#[test]
fn a_segment_config_out_of_range_is_refused_by_field() {
    let ring = common::ring();
    type Edit = fn(&mut SegmentConfig);
    let cases: [(Edit, &str); 5] = [
        (
            |c| c.settle_s = f64::NAN,
            "SegmentConfig.settle_s: expected a time above 0 s and at most 600 s, found NaN s",
        ),
        (|c| c.settle_s = -1.0, "SegmentConfig.settle_s"),
        (
            |c| c.frame_timeout_s = 1e30,
            "SegmentConfig.frame_timeout_s",
        ),
        (|c| c.frame_timeout_s = 0.0, "SegmentConfig.frame_timeout_s"),
        (
            |c| c.dc_settled_ns = 0,
            "SegmentConfig.dc_settled_ns: expected at least 1 ns, found 0 ns",
        ),
    ];
    for (edit, expected) in cases {
        let mut cfg = quick();
        edit(&mut cfg);
        let e = EthercatSegment::open_emulated(&cfg, &ring)
            .err()
            .expect("refused");
        assert!(matches!(e, EthercatError::Setting { .. }), "{e:?}");
        assert!(e.to_string().starts_with(expected), "{e}");
        // The real segment refuses it the same way, before looking for the interface.
        let e = EthercatSegment::open(&cfg).err().expect("refused");
        assert!(e.to_string().starts_with(expected), "{e}");
    }
}

#[test]
fn a_drive_refusing_pre_op_is_named_with_its_code() {
    let ring = common::ring();
    ring.lock().drive(3).faults.refuse_state =
        Some((state::PRE_OP, al_code::INVALID_MAILBOX_CONFIG));
    let e = EthercatSegment::open_emulated(&quick(), &ring)
        .err()
        .expect("refused");
    assert!(
        matches!(
            e,
            EthercatError::AlRefused {
                drive: 3,
                requested: "PRE-OP",
                code: 0x0016,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("drive 3 refused PRE-OP: it is in INIT"),
        "{e}"
    );
}

#[test]
fn a_clock_that_drifts_beyond_the_tolerance_is_named() {
    let ring = common::ring();
    {
        let mut r = ring.lock();
        let c = r.drive(3).clock_mut();
        c.stuck = true;
        c.drift_ppm = 2000.0;
    }
    let e = EthercatSegment::open_emulated(&quick(), &ring)
        .err()
        .expect("drift");
    match &e {
        EthercatError::DcDrift {
            drive,
            difference_ns,
            limit_ns,
            ..
        } => {
            assert_eq!(*drive, 3);
            assert!(difference_ns.abs() > *limit_ns, "{difference_ns}");
        }
        other => panic!("{other:?}"),
    }
    assert!(
        e.to_string().starts_with("distributed clocks: drive 3 is "),
        "{e}"
    );
}

#[test]
fn a_clock_that_runs_away_in_op_drops_the_drive_to_safe_op_with_a_synchronisation_error() {
    let ring = common::ring();
    let mut seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    common::enable(&mut seg);
    {
        let mut r = ring.lock();
        let c = r.drive(4).clock_mut();
        c.stuck = true;
        c.drift_ppm = 5000.0;
    }
    // 5000 ppm is 2.5 us per 0.5 ms cycle: past the 10 us tolerance within a few cycles.
    let mut err = None;
    for _ in 0..200 {
        if let Err(e) = seg.exchange(&[RxPdo::default(); 6]) {
            err = Some(e.to_string());
            break;
        }
    }
    let msg = err.expect("drive 4 loses sync");
    assert!(
        msg.contains("expected 18")
            && msg.contains("drive 4 in SAFE-OP with AL status code 0x001a: Synchronization error"),
        "{msg}"
    );
    assert!(
        !msg.contains("drive 3") && !msg.contains("drive 5"),
        "{msg}"
    );
    let r = ring.lock();
    assert_eq!(r.drives[3].al_status_code(), al_code::SYNCHRONIZATION);
    assert!(r.drives[3].dc_difference_ns().abs() > 10_000);
    assert_eq!(r.drives[4].al_state(), state::OP);
}

#[test]
fn a_pause_shorter_than_the_watchdog_keeps_the_drives_in_op_and_in_sync() {
    let ring = common::ring();
    let mut seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    common::enable(&mut seg);
    // The locked clocks run at the reference's rate: 100 ms without frames moves none of them off
    // (unlocked, drive 6's 35 ppm relative to drive 1 would be 3.5 us).
    std::thread::sleep(Duration::from_millis(100));
    for _ in 0..3 {
        seg.exchange(&[RxPdo::default(); 6]).expect("still in OP");
    }
    let r = ring.lock();
    for d in &r.drives {
        assert_eq!(d.al_state(), state::OP, "drive {}", d.number);
        assert!(
            d.dc_difference_ns().abs() < 100,
            "drive {}: {}",
            d.number,
            d.dc_difference_ns()
        );
    }
}

#[test]
fn a_short_working_counter_is_an_error_and_the_next_exchange_recovers() {
    let ring = common::ring();
    let mut seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    let rx = [RxPdo::default(); 6];
    seg.exchange(&rx).expect("first");
    ring.lock().drive(6).faults.skip_process_data = 1;
    let e = seg.exchange(&rx).expect_err("drive 6 skipped");
    assert_eq!(
        e,
        TransportError::WorkingCounter {
            expected: 18,
            found: 15,
            missed: 1
        }
    );
    // Drive 6's inputs in the process image are what the frame carried out, not what it latched:
    // reading them is refused with the exchange's error, until a frame brings them back.
    assert_eq!(seg.read_only(), Err(e));
    seg.exchange(&rx).expect("back");
    seg.read_only().expect("fresh again");
}

#[test]
fn a_lost_frame_is_an_error_and_the_next_exchange_recovers() {
    let ring = common::ring();
    let mut seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    let rx = [RxPdo::default(); 6];
    seg.exchange(&rx).expect("first");
    ring.lock().lose_frames = 1;
    let e = seg.exchange(&rx).expect_err("lost");
    assert_eq!(e, TransportError::NoFrame { missed: 1 });
    assert_eq!(seg.read_only(), Err(e), "the image is the last frame's");
    seg.exchange(&rx).expect("back");
    seg.read_only().expect("fresh again");
}

#[test]
fn a_drive_leaving_the_segment_is_named() {
    let ring = common::ring();
    let mut seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    let rx = [RxPdo::default(); 6];
    seg.exchange(&rx).expect("first");
    ring.lock().cut_before = Some(4);
    let e = seg.exchange(&rx).expect_err("cut");
    let msg = e.to_string();
    assert!(msg.contains("working counter 9, expected 18"), "{msg}");
    for d in 4..=6 {
        assert!(
            msg.contains(&format!("drive {d} does not answer")),
            "{d}: {msg}"
        );
    }
    assert!(!msg.contains("drive 3"), "{msg}");
    assert!(matches!(e, TransportError::Segment { .. }));
}

#[test]
fn without_frames_the_watchdog_drops_the_drives_to_safe_op_and_faults_them() {
    let ring = common::ring();
    let mut seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    common::enable(&mut seg);
    // The MainDevice stops sending for longer than the 200 ms watchdog.
    std::thread::sleep(Duration::from_millis(500));
    let e = seg.exchange(&[RxPdo::default(); 6]).expect_err("watchdog");
    let msg = e.to_string();
    // Inputs still count in SAFE-OP (1 each); outputs no longer do.
    assert!(msg.contains("working counter 6, expected 18"), "{msg}");
    for d in 1..=6 {
        assert!(
            msg.contains(&format!(
                "drive {d} in SAFE-OP with AL status code 0x001b: Sync manager watchdog"
            )),
            "{d}: {msg}"
        );
    }
    // The inputs of that frame were latched before; the next frame's carry the fault.
    assert!(
        seg.exchange(&[RxPdo::default(); 6]).is_err(),
        "still in SAFE-OP"
    );
    let tx = seg.read_only().expect("the inputs of the last exchange");
    let r = ring.lock();
    for (i, d) in r.drives.iter().enumerate() {
        assert_eq!(d.al_state(), state::SAFE_OP);
        assert_eq!(d.al_status_code(), al_code::SM_WATCHDOG);
        assert_eq!(d.drive.state, DriveState::Fault);
        assert_eq!(d.drive.error_code, 0x8130);
        // The inputs of SAFE-OP carry the fault and its code.
        assert_eq!(
            DriveState::from_statusword(tx[i].statusword),
            DriveState::Fault
        );
        assert_eq!(tx[i].error_code, 0x8130);
        assert_eq!(d.register(0x0440, 1), &[0]);
    }
}

#[test]
fn malformed_frames_are_refused_with_a_reason_and_never_panic() {
    let mut ring = Ring::new(Box::new(common::Sliders::new(0.5e-3)), common::scaling());
    // A valid frame to start from: BRD of the AL status.
    let mut valid = vec![0xFF; 6];
    valid.extend_from_slice(&[0x10; 6]);
    valid.extend_from_slice(&[0x88, 0xA4, 0x0E, 0x10]);
    valid.extend_from_slice(&[7, 0, 0, 0, 0x30, 0x01, 2, 0, 0, 0, 0, 0, 0, 0]);
    let mut f = valid.clone();
    assert_eq!(ring.process_at(&mut f, 0), Ok(true));
    // Six drives answered the broadcast read: working counter 6, INIT.
    assert_eq!(&f[26..30], &[1, 0, 6, 0]);
    assert_eq!(f[6], 0x12, "the returning frame's source address is marked");
    // Every truncation, and bytes flipped everywhere: refused or processed, never a panic.
    for n in 0..valid.len() {
        let mut t = valid[..n].to_vec();
        assert!(ring.process_at(&mut t, 0).is_err(), "{n} bytes");
    }
    let mut seed = 0x2545_F491u32;
    for _ in 0..2000 {
        let mut g = valid.clone();
        for _ in 0..3 {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let at = (seed >> 8) as usize % g.len();
            g[at] = (seed >> 24) as u8;
        }
        // Refused or answered, either is right for a garbled frame: what is tested is no panic.
        ring.process_at(&mut g, 0).ok();
    }
    // Registers written with nonsense: a write mailbox configured past the end of the ESC's
    // memory, then written to its end; FMMUs pointing anywhere; then process data.
    let fpwr = |ado: u16, data: &[u8]| {
        let mut f = vec![0xFF; 6];
        f.extend_from_slice(&[0x10; 6]);
        f.extend_from_slice(&[0x88, 0xA4]);
        let len = (10 + data.len() + 2) as u16 | 0x1000;
        f.extend_from_slice(&len.to_le_bytes());
        // BWR: every drive takes it.
        f.extend_from_slice(&[8, 0, 0, 0]);
        f.extend_from_slice(&ado.to_le_bytes());
        f.extend_from_slice(&(data.len() as u16).to_le_bytes());
        f.extend_from_slice(&[0, 0]);
        f.extend_from_slice(data);
        f.extend_from_slice(&[0, 0]);
        f
    };
    for (ado, data) in [
        (
            0x0800u16,
            vec![0x00, 0x1F, 0x00, 0x04, 0x26, 0x00, 0x01, 0x00],
        ),
        (0x1FF0, vec![0xAB; 16]),
        (
            0x0600,
            vec![0, 0, 0, 0, 0xFF, 0xFF, 0, 7, 0xF0, 0x1F, 0, 3, 1, 0, 0, 0],
        ),
        (0x0120, vec![0x08, 0x00]),
    ] {
        let mut f = fpwr(ado, &data);
        assert_eq!(ring.process_at(&mut f, 0), Ok(true), "{ado:04X}");
    }
    let mut lrw = fpwr(0, &[0x55; 300]);
    lrw[16] = 12;
    assert_eq!(ring.process_at(&mut lrw, 0), Ok(true));
    assert!(!ring.refused.is_empty());
    assert!(
        ring.refused
            .iter()
            .any(|r| r.contains("datagram") || r.contains("ethertype")),
        "{:?}",
        ring.refused
    );
}
