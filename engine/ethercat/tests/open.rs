//! Opening a segment without a rig: every refusal comes before any frame is sent, in one line that
//! says what to do.

use sim_ethercat::{EthercatError, EthercatSegment, SegmentConfig};

#[test]
fn a_nonexistent_interface_is_refused_in_one_line_naming_it() {
    let e = EthercatSegment::open(&SegmentConfig::new("sim-no-such-if0", 0.5e-3))
        .err()
        .expect("no such interface");
    assert!(matches!(e, EthercatError::NoInterface { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("sim-no-such-if0") && msg.contains("--interface") && !msg.contains('\n'),
        "{msg}"
    );
}

#[test]
fn a_cycle_the_drives_cannot_run_is_refused_before_the_interface_is_touched() {
    for period_s in [0.4e-3, 0.2e-3] {
        let e = EthercatSegment::open(&SegmentConfig::new("sim-no-such-if0", period_s))
            .err()
            .expect("bad cycle");
        assert!(
            matches!(e, EthercatError::Cycle { .. }),
            "{period_s}: {e:?}"
        );
    }
    let mut cfg = SegmentConfig::new("sim-no-such-if0", 0.5e-3);
    cfg.watchdog_s = 0.1e-3;
    let e = EthercatSegment::open(&cfg)
        .err()
        .expect("watchdog under a period");
    assert!(matches!(e, EthercatError::Watchdog { .. }), "{e:?}");
}

/// On the loopback interface the socket opens when the process may (root or CAP_NET_RAW); then no
/// drive answers. Without the capability the error says how to grant it. Either way, one line.
#[test]
fn without_drives_or_without_the_capability_the_error_says_so() {
    if !std::path::Path::new("/sys/class/net/lo").exists() {
        return;
    }
    let mut cfg = SegmentConfig::new("lo", 0.5e-3);
    cfg.settle_s = 0.2;
    let e = EthercatSegment::open(&cfg).err().expect("no drives on lo");
    let msg = e.to_string();
    eprintln!("{msg}");
    assert!(!msg.contains('\n'), "{msg}");
    match e {
        EthercatError::Socket { .. } => assert!(msg.contains("CAP_NET_RAW"), "{msg}"),
        EthercatError::Bus { .. } | EthercatError::DriveCount { .. } => {}
        other => panic!("unexpected: {other:?}"),
    }
}

/// Lockstep is the emulated segment's: a real one keeps the wall clock's time, and is refused
/// before its interface is touched.
#[test]
fn lockstep_on_a_real_segment_is_refused() {
    let mut cfg = SegmentConfig::new("sim-no-such-if0", 0.5e-3);
    cfg.lockstep = true;
    let e = EthercatSegment::open(&cfg)
        .err()
        .expect("lockstep on a rig");
    let msg = e.to_string();
    assert!(
        msg.contains("sim-no-such-if0 is a real segment") && msg.contains("lockstep"),
        "{msg}"
    );
}
