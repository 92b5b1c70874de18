//! The last guard at the controller boundary: a panic inside a call into the script (a native
//! function's bug) becomes an error that stops the run, instead of unwinding through the closed
//! loop. Nothing in the API should panic; this only catches what a review missed.
//!
//! A caught panic is not printed: a panic hook, installed once for the process, stays quiet on a
//! thread that is inside a guarded call and keeps the message for the error, and passes every other
//! panic to the hook that was there before. The flag is per thread, so the experiment runner's
//! worker threads do not race on it (a hook swapped in and out around each call would).

use std::any::Any;
use std::cell::{Cell, RefCell};
use std::panic::{AssertUnwindSafe, PanicHookInfo};
use std::sync::Once;

thread_local! {
    /// How many guarded calls this thread is inside (a guarded call may run another).
    static GUARDED: Cell<u32> = const { Cell::new(0) };
    /// The message and place of the last panic caught on this thread.
    static CAUGHT: RefCell<Option<String>> = const { RefCell::new(None) };
}

static HOOK: Once = Once::new();

fn install_hook() {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            // `try_`: a hook must not panic itself (a panic while panicking aborts).
            if GUARDED.try_with(Cell::get).unwrap_or(0) > 0 {
                // A thread being torn down has no slot: the message is then the payload's.
                CAUGHT
                    .try_with(|c| {
                        if let Ok(mut slot) = c.try_borrow_mut() {
                            *slot = Some(describe(info));
                        }
                    })
                    .ok();
            } else {
                previous(info);
            }
        }));
    });
}

fn describe(info: &PanicHookInfo<'_>) -> String {
    let message = payload_text(info.payload());
    match info.location() {
        Some(at) => format!("{message} (at {}:{})", at.file(), at.line()),
        None => message,
    }
}

fn payload_text(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// A panic caught by [`catch_panic`]: its message, with where it happened when the hook saw it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct Panicked {
    pub message: String,
}

/// Runs `f`; a panic inside it is returned as its message instead of unwinding.
///
/// Rhai's values are plain data, so the state a panicking native function leaves is at worst
/// stale; the host stops the controller on the error all the same.
pub fn catch_panic<T>(f: impl FnOnce() -> T) -> Result<T, Panicked> {
    install_hook();
    GUARDED.with(|g| g.set(g.get() + 1));
    CAUGHT.with(|c| c.borrow_mut().take());
    let result = std::panic::catch_unwind(AssertUnwindSafe(f));
    GUARDED.with(|g| g.set(g.get().saturating_sub(1)));
    result.map_err(|payload| Panicked {
        message: CAUGHT
            .with(|c| c.borrow_mut().take())
            .unwrap_or_else(|| payload_text(payload.as_ref())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_its_message() {
        let caught = catch_panic(|| -> u32 { panic!("slider {} out of range", 7) });
        let message = caught.expect_err("panicked").message;
        assert!(
            message.starts_with("slider 7 out of range (at "),
            "{message}"
        );
        assert_eq!(catch_panic(|| 3), Ok(3));
        // Nested guards unwind to the inner one.
        let outer = catch_panic(|| catch_panic(|| -> u32 { panic!("inner") }).is_err());
        assert_eq!(outer, Ok(true));
    }
}
