//! The servo cycle the drives accept, in one place: the adapter checks it before the drives are
//! configured, the EtherCAT transport programs it as the SYNC0 cycle, and the command line refuses
//! a run whose period breaks it before anything starts.

/// The cycle must be a whole number of these (the AKD's fieldbus sample period is 62.5 us steps).
pub const CYCLE_STEP_NS: u64 = 62_500;
/// The shortest cycle the AKD runs cyclic synchronous torque at.
pub const MIN_CYCLE_NS: u64 = 250_000;

/// A servo period the drives do not accept.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "servo period {period_us} us: expected a multiple of 62.5 us of at least 250 us (e.g. 0.375 ms, 0.5 ms)"
)]
pub struct CycleError {
    /// The servo period refused (us).
    pub period_us: f64,
}

/// The servo period (s) as a drive cycle in whole nanoseconds: a multiple of 62.5 us, at least
/// 250 us, given to within 1 ns (a period in seconds carries rounding of about 1e-16 relative).
pub fn cycle_ns(period_s: f64) -> Result<u64, CycleError> {
    let refuse = || CycleError {
        period_us: period_s * 1e6,
    };
    if !period_s.is_finite() || period_s <= 0.0 {
        return Err(refuse());
    }
    let ns = (period_s * 1e9).round();
    if (period_s * 1e9 - ns).abs() > 1.0 || ns > u32::MAX as f64 {
        return Err(refuse());
    }
    let ns = ns as u64;
    if ns < MIN_CYCLE_NS || !ns.is_multiple_of(CYCLE_STEP_NS) {
        return Err(refuse());
    }
    Ok(ns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cycle_is_a_multiple_of_62_5_us_of_at_least_250_us() {
        for (ok, ns) in [
            (250e-6, 250_000),
            (375e-6, 375_000),
            (0.5e-3, 500_000),
            (1e-3, 1_000_000),
        ] {
            assert_eq!(cycle_ns(ok), Ok(ns));
        }
        for bad in [0.4e-3, 187.5e-6, 0.0, -1e-3, f64::NAN, 5.0, 250.01e-6] {
            let e = cycle_ns(bad).expect_err("refused").to_string();
            assert!(e.contains("62.5 us") && e.contains("250 us"), "{bad}: {e}");
        }
    }
}
