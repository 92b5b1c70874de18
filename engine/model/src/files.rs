//! Reading the project's input files with a bound on their size: a platform, rig or instrument
//! file, a script, a record or a results file is read whole into memory, so a path to a device
//! (`/dev/zero`) or a file of the wrong kind must be refused, not read until memory runs out.

use std::io::Read;
use std::path::{Path, PathBuf};

/// The prefix that asks for the copy of a shipped file built into the binary: `builtin:pid`,
/// `builtin:zhai2024`.
pub const BUILTIN_PREFIX: &str = "builtin:";

/// Where a shipped file named by its name is read from, the one rule for every kind of them (a
/// controller `pid` is `scripts/pid.rhai`, a rig `zhai2024` is `assets/rigs/zhai2024.toml`, the
/// default platform is `assets/platform.toml`, the default instruments `assets/instruments.toml`):
/// the file at `relative` under the working directory when one is there, so that a student who
/// edits the file the README points to runs what they edited; else the copy built into the
/// binary, so that the names work from any folder. `builtin:NAME` takes the built-in copy even
/// when a local file exists. A file read is named by its path in every message and record, a
/// built-in copy by its path and "(built in)", so each run says which one it used.
pub fn local_copy(relative: &str) -> Option<PathBuf> {
    let path = Path::new(relative);
    path.is_file().then(|| path.to_path_buf())
}

/// The largest asset (platform, rig, instruments, tables, gate record) read: 16 MiB. The shipped
/// ones are a few kilobytes.
pub const MAX_ASSET_BYTES: u64 = 16 << 20;

/// The largest script (controller, experiment) read: 4 MiB.
pub const MAX_SCRIPT_BYTES: u64 = 4 << 20;

/// The largest record (a run's time series, an experiment's results) read: 4 GiB, beyond a
/// record of the longest run a run's tick limit lets through.
pub const MAX_RECORD_BYTES: u64 = 4 << 30;

/// Reads `path` as UTF-8 text of at most `max_bytes`. Beyond it, the error says so (kind
/// `InvalidData`) instead of reading on; a device that never ends is cut at the bound too.
pub fn read_bounded(path: &Path, max_bytes: u64) -> std::io::Result<String> {
    let file = std::fs::File::open(path)?;
    let mut text = String::new();
    file.take(max_bytes + 1).read_to_string(&mut text)?;
    if text.len() as u64 > max_bytes {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "larger than {} MiB, which no file of this kind is: is it the right file?",
                max_bytes >> 20
            ),
        ));
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_past_the_bound_and_a_device_without_end_are_refused() {
        let dir = std::env::temp_dir().join(format!("sim-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch");
        let f = dir.join("big.toml");
        std::fs::write(&f, vec![b'#'; 2049]).expect("write");
        assert_eq!(read_bounded(&f, 4096).expect("under").len(), 2049);
        let e = read_bounded(&f, 2048).expect_err("over");
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
        assert!(e.to_string().contains("larger than"), "{e}");
        // /dev/zero never ends (and is valid UTF-8: NUL bytes): cut at the bound.
        let e = read_bounded(Path::new("/dev/zero"), 1 << 20).expect_err("endless");
        assert!(e.to_string().contains("larger than 1 MiB"), "{e}");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
