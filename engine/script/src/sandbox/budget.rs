//! The budget of one call into a script: operations counted across every callback, and a
//! wall-clock deadline as the last guard.
//!
//! Rhai counts operations per evaluation context, and a callback run from a native function (a
//! `sort` comparator, `map`, `filter`, `reduce`, ...) gets a copy of the count that is thrown away
//! when it returns: each callback could spend the whole limit again. The engine's progress hook is
//! called once per operation wherever it runs, so counting those calls here counts them all. Once a
//! limit is passed, every later operation is refused too, so that a native function that swallows
//! its callback's error (Rhai's did) cannot carry on, and the host checks the budget after the call.

use rhai::Dynamic;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Operations one call of a script function (`params`, `init`, `step`, `experiment`, the top level)
/// may take, callbacks included, before it is stopped: a shipped controller needs under 2,000 per
/// tick (100-500 measured); a million is 30-70 ms of interpretation in a release build and about
/// 0.2 s in a debug build (measured on the project's two-core machine), unmistakably a runaway.
pub const MAX_OPERATIONS_PER_CALL: u64 = 1_000_000;

/// Wall-clock time one call may take, the last guard behind the operation limit (a native function
/// that blocks, a slow built-in on large data). A million operations take 30-70 ms in a release
/// build and about 0.2 s in a debug build; a shipped controller's tick takes 9-15 us. Two seconds
/// is ten times the slowest of them, so it only ever stops what nothing else did.
pub const MAX_WALL_CLOCK_PER_CALL: Duration = Duration::from_secs(2);

/// Operations between two readings of the clock: reading it costs some tens of ns, an operation
/// about 30 ns, so the check adds under 0.1 % and overruns the deadline by about 30 us.
const CLOCK_CHECK_EVERY_OPS: u64 = 1024;

/// Which limit stopped a call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// [`MAX_OPERATIONS_PER_CALL`], callbacks included.
    Operations,
    /// The wall-clock deadline.
    WallClock,
}

const NOT_TRIPPED: u8 = 0;
const TRIPPED_OPERATIONS: u8 = 1;
const TRIPPED_WALL_CLOCK: u8 = 2;

/// The running count of one call, shared between the host and the engine's progress hook.
///
/// A call runs on one thread at a time, so relaxed loads and stores are enough (no read-modify-write:
/// the count is a plain increment on the hot path).
#[derive(Debug)]
pub struct Budget {
    epoch: Instant,
    started_ns: AtomicU64,
    operations: AtomicU64,
    tripped: AtomicU8,
    deadline: Duration,
}

impl Budget {
    /// A budget with `deadline` of wall-clock per call.
    pub fn new(deadline: Duration) -> Budget {
        Budget {
            epoch: Instant::now(),
            started_ns: AtomicU64::new(0),
            operations: AtomicU64::new(0),
            tripped: AtomicU8::new(NOT_TRIPPED),
            deadline,
        }
    }

    fn now_ns(&self) -> u64 {
        u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }

    /// Starts a call: no operations spent, the clock from now.
    pub fn start(&self) {
        self.operations.store(0, Ordering::Relaxed);
        self.tripped.store(NOT_TRIPPED, Ordering::Relaxed);
        self.started_ns.store(self.now_ns(), Ordering::Relaxed);
    }

    /// One operation (the engine's progress hook): `Some` stops the script.
    pub fn tick(&self) -> Option<Dynamic> {
        let n = self.operations.load(Ordering::Relaxed) + 1;
        self.operations.store(n, Ordering::Relaxed);
        if self.tripped.load(Ordering::Relaxed) != NOT_TRIPPED {
            return Some(Dynamic::UNIT);
        }
        let tripped = if n > MAX_OPERATIONS_PER_CALL {
            TRIPPED_OPERATIONS
        } else if n.is_multiple_of(CLOCK_CHECK_EVERY_OPS) && self.over_time() {
            TRIPPED_WALL_CLOCK
        } else {
            return None;
        };
        self.tripped.store(tripped, Ordering::Relaxed);
        Some(Dynamic::UNIT)
    }

    fn over_time(&self) -> bool {
        let started = self.started_ns.load(Ordering::Relaxed);
        self.now_ns().saturating_sub(started)
            > u64::try_from(self.deadline.as_nanos()).unwrap_or(u64::MAX)
    }

    /// The limit that stopped the call, if one did.
    pub fn tripped(&self) -> Option<Limit> {
        match self.tripped.load(Ordering::Relaxed) {
            TRIPPED_OPERATIONS => Some(Limit::Operations),
            TRIPPED_WALL_CLOCK => Some(Limit::WallClock),
            _ => None,
        }
    }

    /// The operations counted since the call started.
    #[cfg(test)]
    pub fn operations(&self) -> u64 {
        self.operations.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_operation_limit_stays_tripped() {
        let b = Budget::new(MAX_WALL_CLOCK_PER_CALL);
        b.start();
        assert!((0..MAX_OPERATIONS_PER_CALL).all(|_| b.tick().is_none()));
        assert!(b.tick().is_some() && b.tick().is_some());
        assert_eq!(b.tripped(), Some(Limit::Operations));
        b.start();
        assert_eq!((b.tripped(), b.tick().is_none()), (None, true));
    }

    #[test]
    fn the_deadline_trips_the_wall_clock_guard() {
        let b = Budget::new(Duration::from_millis(5));
        b.start();
        std::thread::sleep(Duration::from_millis(10));
        assert!((0..CLOCK_CHECK_EVERY_OPS).any(|_| b.tick().is_some()));
        assert_eq!(b.tripped(), Some(Limit::WallClock));
    }
}
