//! How much memory a script value holds, closures' captured values included, so that what a script
//! keeps between calls (its state, its top-level variables) and what a call returns can be bounded.
//!
//! Rhai's own size limits count the elements of arrays, maps and strings but not what a function
//! pointer carries: a closure (or `Fn("f").curry(a)`) holding a 9,000-number array counted as one
//! element, so 8,000 of them in an array passed every limit at 1.15 GB. This estimate follows
//! curried values and shared (captured) variables.

use rhai::{Array, Blob, Dynamic, FnPtr, ImmutableString, Map};
use sim_control::{Command, Observation, Reference};
use std::mem::size_of;

use crate::types::{Choice, FuzzyTable, Mat6, Model, Vec6};

/// Bytes of script data a script may keep between calls (its state `this`, its top-level
/// variables) or return from one call. Rhai's limits allow arrays of 10,000 values (160 kB each);
/// a control law's history buffers are a few of those, the shipped laws hold under 2 kB. 16 MiB is
/// a hundred full arrays: far beyond any law, small enough that a leak stops within a tick or two.
pub const MAX_HELD_BYTES: usize = 16 * 1024 * 1024;

/// Nesting deeper than this is refused: the call depth limit (64) bounds what a script can build
/// legitimately, and a value that contains itself (a closure stored in the array it captured)
/// would otherwise never end.
const MAX_NESTING: usize = 64;

/// One value slot: Rhai's `Dynamic` is 16 bytes on a 64-bit machine.
const SLOT_BYTES: usize = 16;

/// A map entry's overhead beyond its key's text and its value: the key's own 24-byte string
/// header plus about one B-tree node pointer.
const MAP_ENTRY_BYTES: usize = 32;

/// Why a value could not be measured within the limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TooMuch {
    /// More than the limit (counting stops there).
    Bytes,
    /// Nested deeper than [`MAX_NESTING`] levels.
    Nesting,
}

/// The bytes `values` hold together, or why they are too much for `limit`.
pub fn held_bytes<'a>(
    values: impl IntoIterator<Item = &'a Dynamic>,
    limit: usize,
) -> Result<usize, TooMuch> {
    let mut total = 0;
    for v in values {
        add(v, 0, limit, &mut total)?;
    }
    Ok(total)
}

fn add(v: &Dynamic, depth: usize, limit: usize, total: &mut usize) -> Result<(), TooMuch> {
    if depth > MAX_NESTING {
        return Err(TooMuch::Nesting);
    }
    *total += SLOT_BYTES + own_bytes(v);
    if *total > limit {
        return Err(TooMuch::Bytes);
    }
    // Containers: `read_lock` sees through a shared (captured) variable too.
    if let Some(a) = v.read_lock::<Array>() {
        for x in a.iter() {
            add(x, depth + 1, limit, total)?;
        }
    } else if let Some(m) = v.read_lock::<Map>() {
        for (k, x) in m.iter() {
            *total += MAP_ENTRY_BYTES + k.len();
            add(x, depth + 1, limit, total)?;
        }
    } else if let Some(f) = v.read_lock::<FnPtr>() {
        *total += f.fn_name().len();
        for x in f.curry() {
            add(x, depth + 1, limit, total)?;
        }
    }
    Ok(())
}

/// The bytes a value that is not a container holds beyond its slot.
///
/// Each test is a `read_lock`, which sees through a shared value and never panics (`Dynamic::is`
/// may, on a shared value locked elsewhere).
fn own_bytes(v: &Dynamic) -> usize {
    let fixed = |found: bool, bytes: usize| found.then_some(bytes);
    if let Some(s) = v.read_lock::<ImmutableString>() {
        s.len()
    } else if let Some(b) = v.read_lock::<Blob>() {
        b.len()
    } else if let Some(c) = v.read_lock::<Choice>() {
        c.default.len() + c.allowed.iter().map(String::len).sum::<usize>()
    } else {
        fixed(v.read_lock::<Vec6>().is_some(), size_of::<Vec6>())
            .or_else(|| fixed(v.read_lock::<Mat6>().is_some(), size_of::<Mat6>()))
            .or_else(|| {
                fixed(
                    v.read_lock::<FuzzyTable>().is_some(),
                    size_of::<FuzzyTable>(),
                )
            })
            .or_else(|| {
                fixed(
                    v.read_lock::<Observation>().is_some(),
                    size_of::<Observation>(),
                )
            })
            .or_else(|| fixed(v.read_lock::<Reference>().is_some(), size_of::<Reference>()))
            .or_else(|| fixed(v.read_lock::<Command>().is_some(), size_of::<Command>()))
            // The platform behind a Model's Arc is the run's, not the script's.
            .or_else(|| fixed(v.read_lock::<Model>().is_some(), size_of::<Model>()))
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_maps_strings_and_curried_values_are_counted() {
        let numbers: Array = (0..1000).map(|i| Dynamic::from_float(i as f64)).collect();
        let held = held_bytes([&Dynamic::from_array(numbers.clone())], MAX_HELD_BYTES);
        assert_eq!(held, Ok(SLOT_BYTES * 1001));
        let mut f = FnPtr::new("len").expect("a name");
        f.add_curry(Dynamic::from_array(numbers));
        let held = held_bytes([&Dynamic::from(f)], MAX_HELD_BYTES).expect("small");
        assert!(held > SLOT_BYTES * 1001, "{held}");
        let text = Dynamic::from("x".repeat(5000));
        assert_eq!(held_bytes([&text], MAX_HELD_BYTES), Ok(SLOT_BYTES + 5000));
        assert_eq!(held_bytes([&text], 100), Err(TooMuch::Bytes));
    }

    #[test]
    fn a_value_nested_past_the_limit_is_refused() {
        let mut v = Dynamic::from_array(Array::new());
        for _ in 0..=MAX_NESTING {
            v = Dynamic::from_array(vec![v]);
        }
        assert_eq!(held_bytes([&v], MAX_HELD_BYTES), Err(TooMuch::Nesting));
    }
}
