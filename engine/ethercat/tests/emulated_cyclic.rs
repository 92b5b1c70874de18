//! The cyclic exchange over the emulated wire: outputs arrive at each drive in the mapped order,
//! inputs come back, the working counter is the one `cycle.rs` expects, and the CiA 402 enable
//! sequence reaches "operation enabled" through the frames; the drive adapter runs on top unchanged.

mod common;

use sim_drive::cia402::{DriveState, Goal, next_controlword};
use sim_drive::{AdapterConfig, DriveBackend, ProcessImage, RxPdo, TxPdo};
use sim_ethercat::emulated::frame;
use sim_ethercat::pdo::{RX_BYTES, TX_BYTES, pack_rx};
use sim_ethercat::{EthercatSegment, cycle};

fn rx_for(i: usize, controlword: u16) -> RxPdo {
    RxPdo {
        controlword,
        mode: 10,
        target_torque_pm: 100 + i as i16,
        torque_offset_pm: -(i as i16) - 1,
    }
}

#[test]
fn outputs_arrive_in_mapping_order_and_the_enable_sequence_reaches_operation_enabled() {
    let ring = common::ring();
    let mut seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    ring.lock().start_capture();
    let mut tx: [TxPdo; 6] = seg.read_only().expect("the bring-up's inputs");
    let initial = tx;
    // Switch on disabled, remote.
    assert!(tx.iter().all(|t| t.statusword == 0x0240), "{tx:?}");
    let mut cycles = 0;
    while tx
        .iter()
        .any(|t| DriveState::from_statusword(t.statusword) != DriveState::OperationEnabled)
    {
        let rx: [RxPdo; 6] = std::array::from_fn(|i| {
            rx_for(
                i,
                next_controlword(
                    DriveState::from_statusword(tx[i].statusword),
                    Goal::Enabled,
                    false,
                ),
            )
        });
        tx = seg.exchange(&rx).expect("exchange");
        cycles += 1;
        assert!(cycles < 10, "not enabled after {cycles} cycles: {tx:?}");
    }
    // Shutdown, switch on, enable operation: three commands; the inputs a frame reads were latched
    // before its outputs act, so each transition shows one frame later and takes two cycles.
    assert_eq!(cycles, 6);
    let rx: [RxPdo; 6] = std::array::from_fn(|i| rx_for(i, 0x000F));
    let before = tx;
    seg.exchange(&rx).expect("torque");
    let tx = seg.exchange(&rx).expect("torque again");
    let r = ring.lock();
    for (i, d) in r.drives.iter().enumerate() {
        // The outputs in SM2's buffer are the transport's packing, byte for byte.
        let mut packed = [0u8; RX_BYTES];
        pack_rx(i + 1, &rx[i], &mut packed).expect("pack");
        assert_eq!(d.register(0x1100, RX_BYTES), &packed, "drive {}", i + 1);
        assert_eq!(d.od.i32(0x6071, 0), i32::from(rx[i].target_torque_pm));
        assert_eq!(d.od.i32(0x60B2, 0), i32::from(rx[i].torque_offset_pm));
        assert_eq!(d.od.i32(0x6060, 0), 10);
        // What comes back: enabled, CST displayed, the torque applied, positions of the sliders.
        assert_eq!(
            DriveState::from_statusword(tx[i].statusword),
            DriveState::OperationEnabled
        );
        assert_eq!(tx[i].mode_display, 10);
        assert_eq!(tx[i].torque_actual_pm, 100 + i as i16 - i as i16 - 1);
        assert_eq!(tx[i].error_code, 0);
        // The sliders start at 10 mm x drive number: 100000 counts of 0.1 um each.
        assert_eq!(initial[i].position_counts, 100_000 * (i as i32 + 1));
        // 99 per mille = 14.85 N on 2 kg: the slider moves forward.
        assert!(
            tx[i].position_counts > before[i].position_counts,
            "drive {}",
            i + 1
        );
        assert!(tx[i].velocity_units > 0);
    }
    // The LRW of each returned frame counts 3 per drive: what `cycle::expected_wkc` expects.
    let expected = cycle::expected_wkc(&[(TX_BYTES, RX_BYTES); 6]);
    assert_eq!(expected, 18);
    let mut lrws = 0;
    for p in r.captured().iter().filter(|p| p.data[6] & 0x02 != 0) {
        let d = frame::datagrams(&p.data).expect("valid");
        for dg in d.iter().filter(|d| d.command == frame::Command::Lrw) {
            assert_eq!(frame::wkc(&p.data, dg), expected);
            assert_eq!(dg.len, 6 * (RX_BYTES + TX_BYTES));
            lrws += 1;
        }
    }
    assert_eq!(lrws, cycles + 2, "one LRW per exchange");
}

#[test]
fn the_drive_adapter_runs_unchanged_on_the_emulated_wire() {
    use sim_control::{Backend, Command};
    let ring = common::ring();
    let cfg = common::config();
    let seg = EthercatSegment::open_emulated(&cfg, &ring).expect("bring-up");
    let modes = seg.supported_modes();
    let mut b = DriveBackend::new(
        seg,
        AdapterConfig {
            scaling: common::scaling(),
            period_s: cfg.period_s,
            supported_modes: modes,
        },
        "ethercat emulated",
    );
    b.configure().expect("configure");
    b.activate()
        .expect("activate: operation enabled through the wire");
    let s0 = b.read().expect("read");
    assert!((s0.q_m[2] - 0.03).abs() < 1e-6, "{}", s0.q_m[2]);
    let mut c = Command {
        feedback_n: nalgebra::Vector6::zeros(),
        feedforward_n: nalgebra::Vector6::zeros(),
    };
    c.feedback_n[0] = 15.0;
    c.feedforward_n[0] = 15.0;
    for _ in 0..3 {
        b.write(&c).expect("write");
    }
    // 15 N is 100 per mille at 0.15 N per mille, feedback to 0x6071, feedforward to 0x60B2.
    {
        let r = ring.lock();
        assert_eq!(r.drives[0].od.i32(0x6071, 0), 100);
        assert_eq!(r.drives[0].od.i32(0x60B2, 0), 100);
        assert_eq!(r.drives[1].od.i32(0x6071, 0), 0);
    }
    let s = b.read().expect("read");
    assert!(s.q_dot_m_per_s[0] > 0.0 && s.q_dot_m_per_s[1] == 0.0);
    assert!((s.current_a[0] - 0.4).abs() < 1e-9, "{}", s.current_a[0]);
    // A drive fault on the wire (0x603F) is reported by the adapter with the drive and the code.
    ring.lock().drive(3).drive.fault(0x7305);
    b.write(&c).expect("the fault shows in the frame after");
    let e = b.write(&c).expect_err("drive 3 in fault").to_string();
    assert!(e.contains("drive 3 is in fault, error code 0x7305"), "{e}");
    b.process()
        .exchange_now(&[RxPdo::default(); 6])
        .expect("segment still up");
}
