//! `sim`: the command line of the 6-PSS vibration-calibration simulator.
//!
//! Parses arguments, loads the description, calls the library crates and prints or writes results.
//! Errors exit non-zero with a one-line message.

/// `println!` that stops quietly when standard output is closed (`sim check | head`), instead of
/// panicking on the broken pipe.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::say_line(&format!($($arg)*))
    };
}

/// Whether `--json` was given: standard output then holds one JSON document, and the human text
/// goes to standard error.
static JSON: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn json_mode() -> bool {
    JSON.load(std::sync::atomic::Ordering::Relaxed)
}

/// Writes one line of human text: to standard output, or to standard error under `--json`; a
/// closed pipe stops the printing, not the work.
pub(crate) fn say_line(line: &str) {
    if json_mode() {
        eprintln!("{line}");
        return;
    }
    write_stdout(line);
}

/// Under `--json`, writes `value` as the command's one JSON document on standard output.
pub(crate) fn emit_json(value: &serde_json::Value) {
    if json_mode() {
        match serde_json::to_string_pretty(value) {
            Ok(text) => write_stdout(&text),
            Err(e) => eprintln!("error: the JSON output: {e}"),
        }
    }
}

/// Set once standard output is closed (`sim exp ... | head`): the work goes on and its files are
/// written; only the printing stops.
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn write_stdout(line: &str) {
    use std::io::Write;
    use std::sync::atomic::Ordering;
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = writeln!(out, "{line}") {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            STDOUT_CLOSED.store(true, Ordering::Relaxed);
            return;
        }
        eprintln!("error: writing to standard output: {e}");
        std::process::exit(1);
    }
}

mod bench;
mod check;
mod exp;
mod figures;
mod hardware;
mod identify;
mod invdyn;
mod options;
mod run;
mod units;
mod validate;
mod view;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "sim", version, about = "Simulator of a 6-PSS vibration calibration platform", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Write one JSON document to standard output (run, exp, check, validate, bench; the human
    /// text goes to standard error). docs/outputs.md gives each command's fields.
    #[arg(long, global = true)]
    json: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a platform description and print a summary: home, reachable range, statics.
    Check(check::Args),
    /// Inverse dynamics along a sinusoidal motion about home, written as CSV.
    Invdyn(invdyn::Args),
    /// Run the plants' accuracy checks against the model and print each figure beside its bound.
    Validate(validate::Args),
    /// Run a controller along a motion on the simulated rig; CSV time series and JSON summary.
    // Boxed: its flags make it several times larger than the other commands' (clippy's
    // large_enum_variant).
    Run(Box<run::Args>),
    /// Run an experiment script: sweeps of controllers, motions and parameters, with metrics.
    Exp(exp::Args),
    /// Merge the outputs of sharded `sim exp --shard K/N` runs into one results.json.
    Merge(exp::MergeArgs),
    /// Measure the speed of the model and of both plants on this machine.
    Bench(bench::Args),
    /// The interactive viewer: run and steer the platform live, browse an experiment's results.
    View(view::Args),
    /// Identify the machine as built from what was measured on it; writes a rig file and a report.
    Identify(identify::Args),
}

/// Entry point of the `sim` binary (the root package's `src/main.rs` calls it).
pub fn main() {
    let cli = Cli::parse();
    if cli.json {
        let without = match &cli.command {
            Command::Invdyn(_) => Some("invdyn (its output is CSV: --out FILE)"),
            Command::Merge(_) => Some("merge (it writes results.json)"),
            Command::View(_) => Some("view"),
            Command::Identify(_) => Some("identify (it writes rig.toml and report.md)"),
            _ => None,
        };
        if let Some(c) = without {
            eprintln!(
                "error: --json: sim {c} has no JSON output; run, exp, check, validate and bench have"
            );
            std::process::exit(2);
        }
        JSON.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    let result = match cli.command {
        Command::Check(args) => check::run(args),
        Command::Invdyn(args) => invdyn::run(&args),
        Command::Validate(args) => validate::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Exp(args) => exp::run(&args),
        Command::Merge(args) => exp::merge_run(&args),
        Command::View(args) => view::run(args),
        Command::Identify(args) => identify::run(&args),
    };
    if let Err(e) = result {
        eprintln!("error: {}", error_line(&e));
        std::process::exit(1);
    }
}

/// One line for an error: its chain of contexts, outermost first, each cause said once (an
/// error whose message already holds its source's text, as many do, is not followed by it again).
pub fn error_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string().replace('\n', " ");
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_cause_is_said_once() {
        #[derive(Debug)]
        struct Folder(std::io::Error);
        impl std::fmt::Display for Folder {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "x.rrd: cannot create the folder: {}", self.0)
            }
        }
        impl std::error::Error for Folder {
            fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
                Some(&self.0)
            }
        }
        let io = std::io::Error::new(std::io::ErrorKind::AlreadyExists, "File exists");
        let e = anyhow::Error::new(Folder(io)).context("writing the recording");
        assert_eq!(
            error_line(&e),
            "writing the recording: x.rrd: cannot create the folder: File exists"
        );
        let plain = anyhow::anyhow!("a").context("b");
        assert_eq!(error_line(&plain), "b: a");
    }
}
