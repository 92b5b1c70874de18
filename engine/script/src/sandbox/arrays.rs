//! Rhai's array functions that sort or take a comparator, registered again over Rhai's own.
//!
//! Rhai's `sort` panicked on floats with NaN (not a total order, from about 40 elements on), and
//! on a comparator that is not an order it caught the panic after the default hook had printed it.
//! Its comparator calls swallowed their errors, a stopped comparator included, so that a looping
//! comparator left the array unsorted. These versions sort with a stable merge sort of their own,
//! which never panics whatever the comparator says, and pass a comparator's error on. Their results
//! are Rhai's for every input Rhai handled (a stable sort of a total order has one result).

use rhai::{Array, Dynamic, Engine, FLOAT, FnPtr, INT, ImmutableString, NativeCallContext};
use std::any::TypeId;
use std::cmp::Ordering;

type Fallible<T> = Result<T, Box<rhai::EvalAltResult>>;

/// Registers the sorting functions and `dedup` with a comparator in `engine`'s own namespace,
/// which is searched before its packages.
pub(super) fn register(engine: &mut Engine) {
    engine.register_fn("sort", |a: &mut Array| sort_builtin(a, false));
    engine.register_fn("sort_desc", |a: &mut Array| sort_builtin(a, true));
    engine.register_fn("order", |a: &mut Array| {
        let mut copy = a.clone();
        sort_builtin(&mut copy, false).map(|()| copy)
    });
    engine.register_fn("order_desc", |a: &mut Array| {
        let mut copy = a.clone();
        sort_builtin(&mut copy, true).map(|()| copy)
    });
    for name in ["sort", "sort_by"] {
        engine.register_fn(
            name,
            |ctx: NativeCallContext, a: &mut Array, f: FnPtr| -> Fallible<()> {
                sort_with(a, |x, y| compare_with(&ctx, &f, x, y))
            },
        );
    }
    for name in ["order", "order_by"] {
        engine.register_fn(
            name,
            |ctx: NativeCallContext, a: &mut Array, f: FnPtr| -> Fallible<Array> {
                let mut copy = a.clone();
                sort_with(&mut copy, |x, y| compare_with(&ctx, &f, x, y)).map(|()| copy)
            },
        );
    }
    engine.register_fn(
        "dedup",
        |ctx: NativeCallContext, a: &mut Array, f: FnPtr| -> Fallible<()> { dedup(&ctx, a, &f) },
    );
}

/// The comparator's verdict on (x, y), read as Rhai reads it: an int by its sign, `true` as
/// "x first"; any other value orders by type, as in Rhai. Its error is passed on.
fn compare_with(
    ctx: &NativeCallContext,
    f: &FnPtr,
    x: &Dynamic,
    y: &Dynamic,
) -> Fallible<Ordering> {
    let v = f.call_raw(ctx, None, [x.clone(), y.clone()])?;
    let verdict = v
        .as_int()
        .or_else(|_| v.as_bool().map(|b| if b { -1 } else { 1 }));
    Ok(match verdict {
        Ok(k) => k.cmp(&0),
        Err(_) => x.type_id().cmp(&y.type_id()),
    })
}

/// Sorts values of one built-in type by their natural order (floats by `partial_cmp`, NaN as equal
/// to everything, as Rhai does); `descending` reverses it. Mixed types are an error.
fn sort_builtin(a: &mut Array, descending: bool) -> Fallible<()> {
    let Some(first) = a.first().map(Dynamic::type_id) else {
        return Ok(());
    };
    if a.iter().any(|x| x.type_id() != first) {
        return Err("sort: elements of different types cannot be sorted".into());
    }
    let natural: fn(&Dynamic, &Dynamic) -> Ordering = if first == TypeId::of::<INT>() {
        |x, y| x.as_int().unwrap_or(0).cmp(&y.as_int().unwrap_or(0))
    } else if first == TypeId::of::<FLOAT>() {
        |x, y| {
            let (x, y) = (x.as_float().unwrap_or(0.0), y.as_float().unwrap_or(0.0));
            x.partial_cmp(&y).unwrap_or(Ordering::Equal)
        }
    } else if first == TypeId::of::<char>() {
        |x, y| {
            x.as_char()
                .unwrap_or('\0')
                .cmp(&y.as_char().unwrap_or('\0'))
        }
    } else if first == TypeId::of::<bool>() {
        |x, y| {
            x.as_bool()
                .unwrap_or(false)
                .cmp(&y.as_bool().unwrap_or(false))
        }
    } else if first == TypeId::of::<ImmutableString>() {
        |x, y| {
            let (x, y) = (x.as_immutable_string_ref(), y.as_immutable_string_ref());
            x.as_deref().ok().cmp(&y.as_deref().ok())
        }
    } else if first == TypeId::of::<()>() {
        return Ok(());
    } else {
        let name = a.first().map_or("()", Dynamic::type_name);
        return Err(format!("sort: elements of {name} cannot be sorted").into());
    };
    if descending {
        sort_with(a, |x, y| Ok(natural(y, x)))
    } else {
        sort_with(a, |x, y| Ok(natural(x, y)))
    }
}

/// Sorts `a` stably by `cmp`, leaving it untouched if `cmp` fails.
///
/// Never panics, whatever `cmp` answers (an inconsistent comparator gives some order of the same
/// elements).
fn sort_with(
    a: &mut Array,
    mut cmp: impl FnMut(&Dynamic, &Dynamic) -> Fallible<Ordering>,
) -> Fallible<()> {
    let order = merge_order(a.len(), |i, j| match (a.get(i), a.get(j)) {
        (Some(x), Some(y)) => cmp(x, y),
        _ => Ok(Ordering::Equal),
    })?;
    let mut old: Vec<Option<Dynamic>> = a.drain(..).map(Some).collect();
    a.extend(
        order
            .iter()
            .filter_map(|&k| old.get_mut(k).and_then(Option::take)),
    );
    Ok(())
}

/// The stable sorted order of indices 0..n under `cmp`: a bottom-up merge sort.
fn merge_order(
    n: usize,
    mut cmp: impl FnMut(usize, usize) -> Fallible<Ordering>,
) -> Fallible<Vec<usize>> {
    let mut order: Vec<usize> = (0..n).collect();
    let mut merged = vec![0; n];
    let mut width = 1;
    while width < n {
        let mut lo = 0;
        while lo < n {
            let mid = lo.saturating_add(width).min(n);
            let hi = lo.saturating_add(width.saturating_mul(2)).min(n);
            let (left, right) = (
                order.get(lo..mid).unwrap_or(&[]),
                order.get(mid..hi).unwrap_or(&[]),
            );
            let (mut i, mut j) = (0, 0);
            for slot in merged.get_mut(lo..hi).unwrap_or(&mut []) {
                *slot = match (left.get(i), right.get(j)) {
                    // Equal keeps the left (earlier) one first: stable.
                    (Some(&l), Some(&r)) if cmp(l, r)? == Ordering::Greater => {
                        j += 1;
                        r
                    }
                    (Some(&l), _) => {
                        i += 1;
                        l
                    }
                    (None, Some(&r)) => {
                        j += 1;
                        r
                    }
                    (None, None) => break,
                };
            }
            lo = hi;
        }
        std::mem::swap(&mut order, &mut merged);
        width = width.saturating_mul(2);
    }
    Ok(order)
}

/// Removes each element that `f(previous kept, element)` says duplicates the one before it, as
/// Rhai's `dedup` does; a value other than `true` keeps the element; an error is passed on and
/// leaves the array as it was.
fn dedup(ctx: &NativeCallContext, a: &mut Array, f: &FnPtr) -> Fallible<()> {
    let mut keep = Vec::with_capacity(a.len());
    let mut last: Option<usize> = None;
    for (k, x) in a.iter().enumerate() {
        let duplicate = match last.and_then(|l| a.get(l)) {
            Some(previous) => f
                .call_raw(ctx, None, [previous.clone(), x.clone()])?
                .as_bool()
                .unwrap_or(false),
            None => false,
        };
        if !duplicate {
            last = Some(k);
        }
        keep.push(!duplicate);
    }
    let mut keep = keep.into_iter();
    a.retain(|_| keep.next().unwrap_or(true));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_merge_order_is_stable_and_total_whatever_the_comparator() {
        let keys = [3, 1, 2, 1, 3, 0];
        let order = merge_order(keys.len(), |i, j| Ok(keys[i].cmp(&keys[j]))).expect("sorts");
        assert_eq!(order, [5, 1, 3, 2, 0, 4]);
        // A comparator that answers at random still gives each index once.
        let mut state = 12345_u64;
        let mut order = merge_order(1000, |_, _| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            Ok(if state >> 63 == 0 {
                Ordering::Less
            } else {
                Ordering::Greater
            })
        })
        .expect("sorts");
        order.sort_unstable();
        assert_eq!(order, (0..1000).collect::<Vec<_>>());
        // An error stops the sort and is returned.
        assert!(merge_order(10, |_, _| Err("boom".into())).is_err());
    }
}
