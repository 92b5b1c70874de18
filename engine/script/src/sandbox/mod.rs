//! The sandbox every script runs in, controllers and experiment scripts alike: the Rhai functions a
//! control law may use, the size limits, and the guards around each call into the script.
//!
//! - Functions: Rhai's standard package without its clock (`timestamp`, `elapsed`), `sleep`,
//!   `exit` and reflection; no file, network or module access (`import` finds nothing, `eval` is
//!   disabled); `print` and `debug` write a bounded number of lines to stderr.
//! - Per call: [`MAX_OPERATIONS_PER_CALL`] operations, callbacks included, and a wall-clock deadline
//!   ([`MAX_WALL_CLOCK_PER_CALL`]) as the last guard; a panic is caught and becomes an error.
//! - Data: strings, arrays and maps of limited size (inside closures too), and what a script keeps
//!   between calls or returns at most [`MAX_HELD_BYTES`] (see [`held`]).

mod arrays;
mod budget;
mod guard;
pub(crate) mod held;

use rhai::packages::{
    ArithmeticPackage, BasicArrayPackage, BasicBlobPackage, BasicFnPackage, BasicIteratorPackage,
    BasicMapPackage, BasicMathPackage, BasicStringPackage, BitFieldPackage, LogicPackage,
    MoreStringPackage, Package,
};
use rhai::{Engine, EvalAltResult, Shared};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

pub use budget::{Limit, MAX_OPERATIONS_PER_CALL, MAX_WALL_CLOCK_PER_CALL};
pub use held::MAX_HELD_BYTES;

use crate::api::register_core;
use budget::Budget;

/// Nested calls of script functions: deep enough for any law's helpers, shallow enough that a
/// runaway recursion stops long before the native stack does.
const MAX_CALL_LEVELS: usize = 64;
/// Nesting of an expression at the top level and inside functions (Rhai's parse limits).
const MAX_EXPR_DEPTH: (usize, usize) = (64, 32);
/// Characters of one string: a message or a label, never a data file.
const MAX_STRING_SIZE: usize = 10_000;
/// Elements of one array, nested arrays counted: a 4 s history at the 2.5 kHz servo rate.
const MAX_ARRAY_SIZE: usize = 10_000;
/// Entries of one map.
const MAX_MAP_SIZE: usize = 1_000;
/// Lines of `print` and `debug` output one engine (a controller's whole run) may write: enough to
/// trace a few ticks while debugging, while a print in every tick (2,500 a second) would bury the
/// run's own messages.
pub const MAX_PRINT_LINES: usize = 200;
/// Characters of one printed line; the rest is cut (a printed 10,000-element array).
const MAX_PRINT_CHARS: usize = 500;

rhai::def_package! {
    /// Rhai's standard package, in its order, without what a control law has no use for and what
    /// would make a run depend on more than its inputs: LanguageCorePackage (`sleep`, `exit`,
    /// `parse_json`, reflection) and BasicTimePackage (`timestamp`, `elapsed`).
    ControlLawPackage(lib):
        ArithmeticPackage,
        BasicStringPackage,
        BasicIteratorPackage,
        BasicFnPackage,
        BitFieldPackage,
        LogicPackage,
        BasicMathPackage,
        BasicArrayPackage,
        BasicBlobPackage,
        BasicMapPackage,
        MoreStringPackage
    {
        // Each of them marks the module as a standard library already.
        let _ = lib;
    }
}

/// The package, built once per process (building it registers several hundred functions).
fn control_law_package() -> Shared<rhai::Module> {
    static PACKAGE: OnceLock<Shared<rhai::Module>> = OnceLock::new();
    PACKAGE
        .get_or_init(|| ControlLawPackage::new().as_shared_module())
        .clone()
}

/// Why a call into a script stopped.
#[derive(Debug)]
pub enum Stop {
    /// The script raised an error (or Rhai did on its behalf).
    Script(Box<EvalAltResult>),
    /// A limit of the budget, which may have been hit inside a callback whose error was swallowed.
    Limit(Limit),
    /// A native function panicked: its message.
    Panic(guard::Panicked),
}

/// A sandboxed engine and the budget of its calls.
pub struct Sandbox {
    pub engine: Engine,
    budget: Arc<Budget>,
}

impl Sandbox {
    /// An engine with the control-law package, the core API, the limits and the guards; `name`
    /// prefixes its printed lines.
    pub fn new(name: &str) -> Sandbox {
        let mut engine = Engine::new_raw();
        engine.register_global_module(control_law_package());
        engine
            .set_max_strings_interned(rhai::default_limits::MAX_STRINGS_INTERNED)
            .set_strict_variables(true)
            .set_fail_on_invalid_map_property(true)
            .set_max_operations(MAX_OPERATIONS_PER_CALL)
            .set_max_call_levels(MAX_CALL_LEVELS)
            .set_max_expr_depths(MAX_EXPR_DEPTH.0, MAX_EXPR_DEPTH.1)
            .set_max_string_size(MAX_STRING_SIZE)
            .set_max_array_size(MAX_ARRAY_SIZE)
            .set_max_map_size(MAX_MAP_SIZE)
            .set_module_resolver(rhai::module_resolvers::DummyModuleResolver::new())
            .disable_symbol("eval");
        let budget = Arc::new(Budget::new(MAX_WALL_CLOCK_PER_CALL));
        let b = budget.clone();
        engine.on_progress(move |_| b.tick());
        let printer = Arc::new(Printer::new(name));
        let p = printer.clone();
        engine.on_print(move |text| p.write("", text));
        engine.on_debug(move |text, _, pos| {
            let at = match (pos.line(), pos.position()) {
                (Some(l), Some(c)) => format!(":{l}:{c}"),
                (Some(l), None) => format!(":{l}"),
                _ => String::new(),
            };
            printer.write(&at, text);
        });
        arrays::register(&mut engine);
        register_core(&mut engine);
        Sandbox { engine, budget }
    }

    /// Runs one call into the script under the budget and the panic guard.
    ///
    /// A limit reached inside a callback stops the call even if the callback's caller swallowed
    /// the error.
    pub fn call<T>(
        &self,
        f: impl FnOnce(&Engine) -> Result<T, Box<EvalAltResult>>,
    ) -> Result<T, Stop> {
        self.budget.start();
        let result = guard::catch_panic(|| f(&self.engine));
        match (result, self.budget.tripped()) {
            (Err(message), _) => Err(Stop::Panic(message)),
            (Ok(_), Some(limit)) => Err(Stop::Limit(limit)),
            (Ok(Err(e)), None) => Err(Stop::Script(e)),
            (Ok(Ok(v)), None) => Ok(v),
        }
    }

    /// The operations the last call took, callbacks included.
    #[cfg(test)]
    pub fn operations(&self) -> u64 {
        self.budget.operations()
    }

    /// Runs `f` under the panic guard only (no script code runs in it).
    pub fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, guard::Panicked> {
        guard::catch_panic(f)
    }
}

/// `print` and `debug` output: each line prefixed with the script's name, at most
/// [`MAX_PRINT_LINES`] lines of at most [`MAX_PRINT_CHARS`] characters, then one line saying the
/// rest is dropped.
struct Printer {
    name: String,
    lines: AtomicUsize,
}

impl Printer {
    fn new(name: &str) -> Printer {
        Printer {
            name: name.to_string(),
            lines: AtomicUsize::new(0),
        }
    }

    /// The line to write for `text` (`at` follows the name: a position), or None once the limit
    /// has been reached.
    fn line(&self, at: &str, text: &str) -> Option<String> {
        let n = self.lines.fetch_add(1, Ordering::Relaxed);
        let name = &self.name;
        if n < MAX_PRINT_LINES {
            let cut: String = text.chars().take(MAX_PRINT_CHARS).collect();
            let more = if cut.len() < text.len() { " ..." } else { "" };
            Some(format!("{name}{at}: {cut}{more}"))
        } else if n == MAX_PRINT_LINES {
            Some(format!(
                "{name}: further print and debug output is dropped ({MAX_PRINT_LINES} lines per run)"
            ))
        } else {
            None
        }
    }

    fn write(&self, at: &str, text: &str) {
        if let Some(line) = self.line(at, text) {
            eprintln!("{line}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printing_is_bounded_in_lines_and_length() {
        let p = Printer::new("law.rhai");
        assert_eq!(p.line("", "x = 1").as_deref(), Some("law.rhai: x = 1"));
        let long = p
            .line(":4:5", &"y".repeat(3 * MAX_PRINT_CHARS))
            .expect("a line");
        assert!(long.starts_with("law.rhai:4:5: y") && long.ends_with(" ..."));
        assert!(long.len() < MAX_PRINT_CHARS + 20);
        let written = (0..10 * MAX_PRINT_LINES)
            .filter(|_| p.line("", "tick").is_some())
            .count();
        assert_eq!(
            written,
            MAX_PRINT_LINES - 2 + 1,
            "the limit, then one notice"
        );
    }

    #[test]
    fn the_wall_clock_guard_stops_a_call_and_says_so() {
        let mut s = Sandbox::new("law.rhai");
        s.budget = Arc::new(Budget::new(std::time::Duration::from_millis(5)));
        let b = s.budget.clone();
        s.engine.on_progress(move |_| b.tick());
        let stop = s
            .call(|e| e.run("let n = 0; loop { n += 1; }"))
            .expect_err("stops");
        assert!(matches!(stop, Stop::Limit(Limit::WallClock)), "{stop:?}");
    }

    #[test]
    fn the_clock_and_sleep_are_not_there() {
        let s = Sandbox::new("law.rhai");
        for call in ["sleep(1.0)", "sleep(1)", "timestamp()", "exit()"] {
            let stop = s.call(|e| e.run(call)).expect_err(call);
            assert!(
                matches!(&stop, Stop::Script(e) if matches!(**e, EvalAltResult::ErrorFunctionNotFound(..))),
                "{call}: {stop:?}"
            );
        }
    }
}
