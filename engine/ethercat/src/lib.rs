//! The EtherCAT transport of the drive adapter: six CiA 402 drives (Kollmorgen AKD-P00606-NBEC) as a
//! `sim_drive::ProcessImage` over ethercrab.
//!
//! Owns the bring-up of the segment (INIT to PRE-OP, the PDO mapping written by CoE SDO, the
//! sync-manager watchdog, distributed clocks with SYNC0 at the servo cycle, SAFE-OP and OP) and the
//! cyclic exchange, one per servo period, with the working counter checked ([`master`]). Everything
//! that can be pure is: the SDO writes of the mapping and the packing of the process data image
//! ([`pdo`]), the cycle rules, the expected working counter and the watchdog registers ([`cycle`]).
//! It knows the process image of `sim-drive`; not the controllers, the plant or the command line.
//!
//! Six emulated AKDs answer the same frames in-process ([`emulated`],
//! [`EthercatSegment::open_emulated`]), so the bring-up and the exchange run in tests without
//! hardware. Opening the raw socket needs CAP_NET_RAW (or root):
//!
//! ```no_run
//! let segment = sim_ethercat::EthercatSegment::open(&sim_ethercat::SegmentConfig::new("eth0", 0.5e-3))?;
//! # Ok::<(), sim_ethercat::EthercatError>(())
//! ```

pub mod cycle;
pub mod emulated;
pub mod master;
pub mod pdo;

pub use emulated::EmulatedRing;
pub use master::{DriveInfo, EthercatSegment, SegmentConfig};

/// What went wrong bringing the segment up; each names the step, the drive or the object.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum EthercatError {
    /// The servo period is not a SYNC0 cycle the drives accept ([`cycle::sync0_cycle`]).
    #[error("servo period {period_us} us: expected a multiple of 62.5 us of at least 250 us")]
    Cycle {
        /// The servo period asked for.
        period_us: f64,
    },
    /// The cycle has no exact encoding in the interpolation time 0x60C2, a u8 mantissa times
    /// 10^-6 to 10^-3 s ([`cycle::interpolation_time`]).
    #[error(
        "the drives' interpolation time 0x60C2 cannot encode {period_us} us exactly (a u8 times a power of ten); use 250 us, 500 us or another such cycle"
    )]
    InterpolationTime {
        /// The SYNC0 cycle that has no such encoding.
        period_us: f64,
    },
    /// A time or limit of the [`SegmentConfig`] out of its range: a frame timeout or a settling
    /// time that is not a positive time (up to 1 s and 600 s), or a clock alignment below 1 ns.
    #[error("SegmentConfig.{field}: expected {expected}, found {found}")]
    Setting {
        /// The field, e.g. `settle_s`.
        field: &'static str,
        /// Its range, in words.
        expected: &'static str,
        /// The value found.
        found: String,
    },
    /// The process-data watchdog is shorter than one servo period or longer than 65535 ticks of
    /// 100 us ([`cycle::watchdog_ticks`]).
    #[error(
        "drive watchdog {timeout_s} s: expected at least one servo period ({period_s} s) and at most 6.5535 s"
    )]
    Watchdog {
        /// The watchdog time asked for ([`SegmentConfig::watchdog_s`]).
        timeout_s: f64,
        /// The servo period ([`SegmentConfig::period_s`]).
        period_s: f64,
    },
    /// The interface is not one of those the calling thread's network namespace lists
    /// ([`check_interface`]).
    #[error("no network interface {interface} (found: {found}); pass one of them with --interface")]
    NoInterface {
        /// The interface name asked for.
        interface: String,
        /// The interfaces there, sorted and comma-separated, or a note that none are listed.
        found: String,
    },
    /// The raw socket on the interface would not open ([`socket_error`]).
    #[error("cannot open a raw socket on {interface}: {reason}; {hint}")]
    Socket {
        /// The interface the socket was opened on.
        interface: String,
        /// The operating system's error.
        reason: String,
        /// What to do about it: grant CAP_NET_RAW, pick an existing interface, or bring it up.
        hint: String,
    },
    /// A step of the bring-up or of the frame machinery failed with no drive to name: no device
    /// answered, an ethercrab timeout or error, the frame storage or the frame thread, lockstep
    /// asked of a real segment.
    #[error("EtherCAT {step}: {message}")]
    Bus {
        /// The step, e.g. `INIT to PRE-OP`, `SYNC0 configuration`, `lockstep`.
        step: &'static str,
        /// What went wrong: ethercrab's error, or what was found instead.
        message: String,
    },
    /// INIT to PRE-OP found another number of devices than the six drives.
    #[error("expected {expected} drives on the segment, found {found}: {names}")]
    DriveCount {
        /// The drives the adapter drives (6).
        expected: usize,
        /// The devices that answered.
        found: usize,
        /// The names in their EEPROMs, comma-separated, or `none answered`.
        names: String,
    },
    /// A drive's process data are not the size of the PDO mapping: the sync managers' sizes it
    /// reports at PRE-OP ([`pdo::check_layout`]), or its part of the process data image
    /// ([`pdo::pack_rx`], [`pdo::unpack_tx`]).
    #[error("drive {drive} {direction}: expected {expected} bytes of process data, found {found}")]
    Layout {
        /// The drive, 1 to 6 in ring order.
        drive: usize,
        /// `inputs` (the TxPDO, from the drive) or `outputs` (the RxPDO, to it).
        direction: &'static str,
        /// Bytes the mapping gives ([`pdo::TX_BYTES`] or [`pdo::RX_BYTES`]).
        expected: usize,
        /// Bytes the drive reported, or the length of the slice of the image.
        found: usize,
    },
    /// Drives refused a requested AL state, each with the error flag set in its AL status; the
    /// first of them is named.
    #[error(
        "drive {drive} refused {requested}: it is in {state} with AL status code {reason}{}",
        if *others > 0 { format!(" ({others} more drives refused too)") } else { String::new() }
    )]
    AlRefused {
        /// The first drive that refused, 1 to 6 in ring order.
        drive: usize,
        /// The AL state requested: `PRE-OP`, `SAFE-OP` or `OP`.
        requested: &'static str,
        /// The AL state the drive stayed in, e.g. `PRE-OP` (register 0x0130).
        state: String,
        /// Its AL status code (register 0x0134).
        code: u16,
        /// The AL status code as ethercrab prints it, its number in hex and its words
        /// (`0x0030: Invalid DC SYNC Configuration`), or the number alone when ethercrab does not
        /// know it.
        reason: String,
        /// How many other drives refused too.
        others: usize,
    },
    /// A drive's sync manager 2 (its outputs) does not trigger the process-data watchdog: bit 6
    /// of its control byte (register 0x0814) is clear, as the drive's EEPROM configured it.
    #[error(
        "drive {drive}: sync manager 2 (its outputs) does not trigger the process-data watchdog (control 0x{control:02X}, bit 6 clear, as its EEPROM sets it): the drive would keep its last torque if the host stopped sending; refused (docs/hardware.md)"
    )]
    WatchdogTrigger {
        /// The drive, 1 to 6 in ring order.
        drive: usize,
        /// Sync manager 2's control byte as read from register 0x0814.
        control: u8,
    },
    /// The distributed clocks did not align: after `settle_s` a drive was still further off the
    /// reference clock than the limit (register 0x092C).
    #[error(
        "distributed clocks: drive {drive} is {difference_ns} ns off the reference clock after {settle_s} s (expected under {limit_ns} ns)"
    )]
    DcDrift {
        /// The drive furthest off the reference clock, 1 to 6 in ring order.
        drive: usize,
        /// Its last system time difference from the reference (register 0x092C), signed.
        difference_ns: i64,
        /// The alignment asked for ([`SegmentConfig::dc_settled_ns`]).
        limit_ns: i64,
        /// The time the clocks had to align ([`SegmentConfig::settle_s`]).
        settle_s: f64,
    },
    /// A CoE SDO access at PRE-OP failed: the upload of 0x6502 or 0x6075, or a download of the PDO
    /// mapping or of the interpolation time 0x60C2.
    #[error("drive {drive}: SDO {what} of 0x{index:04X}:{sub:02X} failed: {message}")]
    Sdo {
        /// The drive, 1 to 6 in ring order.
        drive: usize,
        /// `upload` (a read) or `download` (a write).
        what: &'static str,
        /// The object's index.
        index: u16,
        /// The object's sub-index.
        sub: u8,
        /// ethercrab's error, with the drive's abort when it aborted the transfer.
        message: String,
    },
}

/// The error of a raw socket that would not open, with what to do about it.
pub fn socket_error(interface: &str, e: &std::io::Error) -> EthercatError {
    let hint = match e.kind() {
        std::io::ErrorKind::PermissionDenied => {
            "run as root or grant CAP_NET_RAW (setcap cap_net_raw+ep target/release/sim)"
        }
        _ if e.raw_os_error() == Some(19) => {
            "no such device; list the interfaces with `ip link` and pass one with --interface"
        }
        _ => {
            "check that the interface is up (`ip link set IFACE up`) and not used by another master"
        }
    };
    EthercatError::Socket {
        interface: interface.to_string(),
        reason: e.to_string(),
        hint: hint.to_string(),
    }
}

/// Checks that `interface` is one of the network interfaces the calling thread sees, so that a typo
/// gets the list of the real ones instead of an error from the socket. They are read from
/// `/proc/thread-self/net/dev`, the calling thread's network namespace (the one its raw socket
/// opens in), where `/sys/class/net` shows the namespace sysfs was mounted in.
pub fn check_interface(interface: &str) -> Result<(), EthercatError> {
    let mut found: Vec<String> = std::fs::read_to_string("/proc/thread-self/net/dev")
        .map(|dev| {
            dev.lines()
                .skip(2)
                .filter_map(|l| l.split_once(':').map(|(name, _)| name.trim().to_string()))
                .collect()
        })
        .unwrap_or_default();
    found.sort();
    if found.iter().any(|f| f == interface) {
        return Ok(());
    }
    Err(EthercatError::NoInterface {
        interface: interface.to_string(),
        found: if found.is_empty() {
            "none listed in /proc/thread-self/net/dev".into()
        } else {
            found.join(", ")
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_socket_says_how_to_grant_the_capability() {
        let e = socket_error("eth7", &std::io::Error::from_raw_os_error(1)).to_string();
        assert_eq!(
            e,
            "cannot open a raw socket on eth7: Operation not permitted (os error 1); run as root or grant CAP_NET_RAW (setcap cap_net_raw+ep target/release/sim)"
        );
        let e = socket_error("eth7", &std::io::Error::from_raw_os_error(19)).to_string();
        assert!(e.contains("ip link") && !e.contains('\n'), "{e}");
    }

    #[test]
    fn a_missing_interface_lists_the_real_ones() {
        let e = check_interface("sim-no-such-if0")
            .expect_err("no such interface")
            .to_string();
        assert!(
            e.starts_with("no network interface sim-no-such-if0 (found: "),
            "{e}"
        );
        assert!(!e.contains('\n'));
        if std::path::Path::new("/sys/class/net/lo").exists() {
            assert!(e.contains("lo"), "{e}");
            assert!(check_interface("lo").is_ok());
        }
    }
}
