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
    #[error("servo period {period_us} us: expected a multiple of 62.5 us of at least 250 us")]
    Cycle { period_us: f64 },
    #[error(
        "the drives' interpolation time 0x60C2 cannot encode {period_us} us exactly (a u8 times a power of ten); use 250 us, 500 us or another such cycle"
    )]
    InterpolationTime { period_us: f64 },
    #[error(
        "drive watchdog {timeout_s} s: expected at least one servo period ({period_s} s) and at most 6.5535 s"
    )]
    Watchdog { timeout_s: f64, period_s: f64 },
    #[error("no network interface {interface} (found: {found}); pass one of them with --interface")]
    NoInterface { interface: String, found: String },
    #[error("cannot open a raw socket on {interface}: {reason}; {hint}")]
    Socket {
        interface: String,
        reason: String,
        hint: String,
    },
    #[error("EtherCAT {step}: {message}")]
    Bus { step: &'static str, message: String },
    #[error("expected {expected} drives on the segment, found {found}: {names}")]
    DriveCount {
        expected: usize,
        found: usize,
        names: String,
    },
    #[error("drive {drive} {direction}: expected {expected} bytes of process data, found {found}")]
    Layout {
        drive: usize,
        direction: &'static str,
        expected: usize,
        found: usize,
    },
    #[error(
        "drive {drive} refused {requested}: it is in {state} with AL status code {reason}{}",
        if *others > 0 { format!(" ({others} more drives refused too)") } else { String::new() }
    )]
    AlRefused {
        drive: usize,
        requested: &'static str,
        state: String,
        code: u16,
        reason: String,
        others: usize,
    },
    #[error(
        "drive {drive}: sync manager 2 (its outputs) does not trigger the process-data watchdog (control 0x{control:02X}, bit 6 clear, as its EEPROM sets it): the drive would keep its last torque if the host stopped sending; refused (docs/hardware.md)"
    )]
    WatchdogTrigger { drive: usize, control: u8 },
    #[error(
        "distributed clocks: drive {drive} is {difference_ns} ns off the reference clock after {settle_s} s (expected under {limit_ns} ns)"
    )]
    DcDrift {
        drive: usize,
        difference_ns: i64,
        limit_ns: i64,
        settle_s: f64,
    },
    #[error("drive {drive}: SDO {what} of 0x{index:04X}:{sub:02X} failed: {message}")]
    Sdo {
        drive: usize,
        what: &'static str,
        index: u16,
        sub: u8,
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
