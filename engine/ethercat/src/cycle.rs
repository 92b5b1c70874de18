//! The numbers of the cyclic exchange, as pure functions: the servo cycle the distributed clocks
//! accept, the working counter a complete exchange returns, the sync-manager watchdog registers,
//! the drives' interpolation time (0x60C2), and the decoding of the DC system time difference.

use std::time::Duration;

use sim_drive::TransportError;

use crate::EthercatError;

pub use sim_drive::cycle::{CYCLE_STEP_NS, MIN_CYCLE_NS};

/// The servo period (s) as the SYNC0 cycle: the drives' rule (`sim_drive::cycle`, shared with the
/// adapter's check), refused with the period and the rule.
pub fn sync0_cycle(period_s: f64) -> Result<Duration, EthercatError> {
    sim_drive::cycle::cycle_ns(period_s)
        .map(Duration::from_nanos)
        .map_err(|e| EthercatError::Cycle {
            period_us: e.period_us,
        })
}

/// The working counter of one LRW over the group: each device adds 1 if it has inputs (read) and 2 if
/// it has outputs (written), given each device's (input bytes, output bytes).
pub fn expected_wkc(devices: &[(usize, usize)]) -> u16 {
    devices
        .iter()
        .map(|&(i, o)| u16::from(i > 0) + 2 * u16::from(o > 0))
        .sum()
}

/// Judges one exchange by its working counter: the expected count resets the count of missed
/// cycles; anything else (a drive that did not read or write its part) is an error that counts one
/// more.
pub fn check_wkc(found: u16, expected: u16, missed: &mut u32) -> Result<(), TransportError> {
    if found == expected {
        *missed = 0;
        return Ok(());
    }
    *missed += 1;
    Err(TransportError::WorkingCounter {
        expected,
        found,
        missed: *missed,
    })
}

/// Whether every drive read its inputs in an LRW whose working counter is `found`: each drive in OP
/// counts 1 for its inputs and 2 for its outputs, one in SAFE-OP only 1 (its outputs are not
/// taken). A frame with a short count can still bring back fresh inputs (all drives in SAFE-OP, so
/// `found` is one per drive); any other short count leaves some drive's inputs as they were sent.
pub fn inputs_read_by_all(found: u16, op: usize, safe_op: usize, drives: usize) -> bool {
    op + safe_op == drives && usize::from(found) == 3 * op + safe_op
}

/// Register 0x0400, the watchdog divider: (2498 + 2) x 40 ns = 100 us per watchdog tick.
pub const WATCHDOG_DIVIDER: u16 = 2498;
/// One watchdog tick with [`WATCHDOG_DIVIDER`] (s).
pub const WATCHDOG_TICK_S: f64 = 100e-6;
/// Register addresses of the watchdog divider and of the process-data (sync manager) watchdog time.
pub const REG_WATCHDOG_DIVIDER: u16 = 0x0400;
/// Register 0x0420, the process-data watchdog time, in watchdog ticks ([`watchdog_ticks`]).
pub const REG_WATCHDOG_TIME_PD: u16 = 0x0420;

/// The process-data watchdog time (register 0x0420) for `timeout_s`, in 100 us ticks, rounded up:
/// the drive faults (and stops its output stage) when no process data arrive for that long. At
/// least one servo period, at most 6.5535 s.
pub fn watchdog_ticks(timeout_s: f64, period_s: f64) -> Result<u16, EthercatError> {
    let ticks = (timeout_s / WATCHDOG_TICK_S - 1e-9).ceil();
    if !(timeout_s >= period_s && ticks >= 1.0 && ticks <= f64::from(u16::MAX)) {
        return Err(EthercatError::Watchdog {
            timeout_s,
            period_s,
        });
    }
    Ok(ticks as u16)
}

/// The interpolation time period 0x60C2 for a cycle: sub 1 a mantissa (u8), sub 2 a power of ten
/// (i8), exact. The drives take their cyclic-synchronous sample period from it.
pub fn interpolation_time(cycle: Duration) -> Result<(u8, i8), EthercatError> {
    let ns = cycle.as_nanos();
    for exp in -6i8..=-3 {
        let unit_ns = 10u128.pow((9 + i32::from(exp)) as u32);
        if ns.is_multiple_of(unit_ns) && ns / unit_ns <= u128::from(u8::MAX) {
            return Ok(((ns / unit_ns) as u8, exp));
        }
    }
    Err(EthercatError::InterpolationTime {
        period_us: ns as f64 / 1e3,
    })
}

/// Register 0x092C, the DC system time difference, as signed nanoseconds: bit 31 is the sign, the
/// rest the magnitude (it is not two's complement).
pub fn dc_difference_ns(raw: u32) -> i64 {
    let magnitude = i64::from(raw & 0x7FFF_FFFF);
    if raw & 0x8000_0000 != 0 {
        -magnitude
    } else {
        magnitude
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cycle_is_a_multiple_of_62_5_us_of_at_least_250_us() {
        for (s, ns) in [
            (250e-6, 250_000),
            (312.5e-6, 312_500),
            (0.5e-3, 500_000),
            (1e-3, 1_000_000),
        ] {
            assert_eq!(sync0_cycle(s).expect("valid"), Duration::from_nanos(ns));
        }
        for bad in [0.4e-3, 187.5e-6, 0.0, -0.5e-3, f64::NAN, 300e-6, 10.0] {
            let e = sync0_cycle(bad).expect_err("refused").to_string();
            assert!(e.contains("62.5 us") && e.contains("250 us"), "{bad}: {e}");
        }
        // The paper's 0.4 ms is named in the refusal.
        assert!(
            sync0_cycle(0.4e-3)
                .expect_err("0.4 ms")
                .to_string()
                .contains("400")
        );
    }

    #[test]
    fn the_working_counter_counts_reads_once_and_writes_twice() {
        assert_eq!(expected_wkc(&[(15, 7); 6]), 18);
        assert_eq!(expected_wkc(&[(15, 0), (0, 7), (0, 0)]), 3);
        assert_eq!(expected_wkc(&[]), 0);
    }

    #[test]
    fn a_wrong_working_counter_is_an_error_and_counts_the_missed_cycles() {
        let mut missed = 0;
        assert!(check_wkc(18, 18, &mut missed).is_ok());
        let e = check_wkc(15, 18, &mut missed).expect_err("drive 6 missing");
        assert_eq!(
            e,
            TransportError::WorkingCounter {
                expected: 18,
                found: 15,
                missed: 1
            }
        );
        assert!(check_wkc(0, 18, &mut missed).is_err());
        assert_eq!(missed, 2);
        assert!(e.to_string().contains("working counter 15, expected 18"));
        check_wkc(18, 18, &mut missed).expect("back");
        assert_eq!(missed, 0);
    }

    #[test]
    fn inputs_are_fresh_only_when_every_drive_counted_its_read() {
        // All six in OP: only the full count.
        assert!(inputs_read_by_all(18, 6, 0, 6));
        assert!(
            !inputs_read_by_all(15, 6, 0, 6),
            "drive 6 skipped the datagram"
        );
        // All six dropped to SAFE-OP (watchdog): inputs still counted, outputs not.
        assert!(inputs_read_by_all(6, 0, 6, 6));
        // Five in OP, one in SAFE-OP: 5 x 3 + 1.
        assert!(inputs_read_by_all(16, 5, 1, 6));
        assert!(!inputs_read_by_all(15, 5, 1, 6));
        // A drive in PRE-OP or off the segment reads nothing.
        assert!(!inputs_read_by_all(15, 5, 0, 6));
        assert!(!inputs_read_by_all(0, 0, 0, 6));
    }

    #[test]
    fn the_watchdog_rounds_up_to_100_us_ticks_and_covers_a_period() {
        assert_eq!(watchdog_ticks(5e-3, 0.5e-3).expect("5 ms"), 50);
        assert_eq!(watchdog_ticks(0.25e-3, 0.25e-3).expect("250 us"), 3);
        assert!(
            watchdog_ticks(0.2e-3, 0.5e-3).is_err(),
            "shorter than a period"
        );
        assert!(watchdog_ticks(7.0, 0.5e-3).is_err(), "past 65535 ticks");
    }

    #[test]
    fn the_interpolation_time_is_exact_or_refused() {
        assert_eq!(
            interpolation_time(Duration::from_micros(250)).expect("250 us"),
            (250, -6)
        );
        assert_eq!(
            interpolation_time(Duration::from_micros(500)).expect("500 us"),
            (50, -5)
        );
        assert_eq!(
            interpolation_time(Duration::from_millis(2)).expect("2 ms"),
            (200, -5)
        );
        let e = interpolation_time(Duration::from_nanos(312_500))
            .expect_err("312.5 us has no u8 mantissa")
            .to_string();
        assert!(e.contains("0x60C2") && e.contains("312.5"), "{e}");
    }

    #[test]
    fn the_dc_difference_is_sign_and_magnitude() {
        assert_eq!(dc_difference_ns(250), 250);
        assert_eq!(dc_difference_ns(0x8000_00FA), -250);
        assert_eq!(dc_difference_ns(0x8000_0000), 0);
    }
}
