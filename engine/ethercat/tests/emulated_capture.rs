//! What crossed the emulated wire, written as pcapng and read back: the frame count and a frame's
//! bytes. Set SIM_ETHERCAT_CAPTURE=FILE to keep the capture (bring-up and ten cycles) for
//! Wireshark.

mod common;

use sim_drive::{ProcessImage, RxPdo};
use sim_ethercat::EthercatSegment;
use sim_ethercat::emulated::{frame, pcap};
use sim_ethercat::pdo::{RX_BYTES, TX_BYTES, pack_rx};

#[test]
fn a_capture_reads_back_frame_for_frame() {
    let ring = common::ring();
    // Capture from power-on: the bring-up's frames too.
    ring.lock().start_capture();
    let mut seg = EthercatSegment::open_emulated(&common::config(), &ring).expect("bring-up");
    let rx: [RxPdo; 6] = std::array::from_fn(|i| RxPdo {
        controlword: 0x0006,
        mode: 10,
        target_torque_pm: 10 * i as i16,
        torque_offset_pm: 0x0102,
    });
    for _ in 0..10 {
        seg.exchange(&rx).expect("exchange");
    }
    let keep = std::env::var_os("SIM_ETHERCAT_CAPTURE");
    let path = keep.clone().map_or_else(
        || std::env::temp_dir().join(format!("sim-ethercat-{}.pcapng", std::process::id())),
        std::path::PathBuf::from,
    );
    let captured = ring.lock().captured().to_vec();
    ring.lock().write_capture(&path).expect("write");
    let bytes = std::fs::read(&path).expect("read");
    if keep.is_none() {
        std::fs::remove_file(&path).ok();
    }
    let back = pcap::read(&bytes).expect("pcapng");
    assert_eq!(back.len(), captured.len());
    assert_eq!(back, captured);
    // Every frame sent came back (nothing lost): as many returned (source 12:10:...) as sent.
    let sent = back.iter().filter(|p| p.data[6] == 0x10).count();
    let returned = back.iter().filter(|p| p.data[6] == 0x12).count();
    assert_eq!(sent, returned);
    assert!(sent > 1000, "bring-up and cycles: {sent} frames");
    // The last frame sent: EtherCAT, an FRMW of the reference's system time first, then the LRW with
    // the outputs after the 6 x 15 bytes of inputs, drive 1's first, in mapping order.
    let last_sent = back.iter().rev().find(|p| p.data[6] == 0x10).expect("sent");
    assert_eq!(&last_sent.data[12..14], &[0x88, 0xA4]);
    let d = frame::datagrams(&last_sent.data).expect("valid");
    assert_eq!(d[0].command, frame::Command::Frmw);
    assert_eq!(frame::ado(&last_sent.data, &d[0]), 0x0910);
    let lrw = d
        .iter()
        .find(|d| d.command == frame::Command::Lrw)
        .expect("LRW");
    let mut drive1 = [0u8; RX_BYTES];
    pack_rx(1, &rx[0], &mut drive1).expect("pack");
    let at = lrw.data + 6 * TX_BYTES;
    assert_eq!(&last_sent.data[at..at + RX_BYTES], &drive1);
    assert_eq!(
        frame::wkc(&last_sent.data, lrw),
        0,
        "sent with working counter 0"
    );
    // Its answer: working counter 18.
    let answer = back
        .iter()
        .rev()
        .find(|p| p.data[6] == 0x12)
        .expect("returned");
    let d = frame::datagrams(&answer.data).expect("valid");
    let lrw = d
        .iter()
        .find(|d| d.command == frame::Command::Lrw)
        .expect("LRW");
    assert_eq!(frame::wkc(&answer.data, lrw), 18);
    // Timestamps are nanoseconds since the epoch; the frames sent follow each other in time.
    let sends: Vec<u64> = back
        .iter()
        .filter(|p| p.data[6] == 0x10)
        .map(|p| p.time_ns)
        .collect();
    assert!(sends.windows(2).all(|w| w[1] >= w[0]));
    assert!(back[0].time_ns > 1_600_000_000 * 1_000_000_000);
}
