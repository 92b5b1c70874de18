//! One writer per output folder: a run that writes a folder (`sim exp`, `sim merge`, `sim run
//! --out`) holds an exclusive lock on `DIR/.sim-lock` for as long as it writes there. A second run
//! into the same folder is refused at once, naming the one that holds it, instead of the two
//! overwriting each other's results. The lock is the operating system's (`flock`), so a run that
//! dies, even by `kill -9`, lets go of it; the file itself stays and says who held it last.

use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file's name inside an output folder.
pub const LOCK_FILE: &str = ".sim-lock";

/// A held lock on an output folder; released when dropped.
#[derive(Debug)]
pub struct OutputLock {
    _file: std::fs::File,
    path: PathBuf,
    /// The folder did not exist before: if nothing but the lock is in it at the end (a run
    /// refused before it wrote), it goes again, so a refusal leaves nothing behind.
    created: Option<PathBuf>,
}

/// The folder is another run's, or its lock cannot be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error(
        "{dir} is being written by another run ({holder}): wait for it to finish, or write elsewhere (--out)"
    )]
    /// Another run holds the lock on the folder.
    Held {
        /// The output folder.
        dir: String,
        /// Who holds it, as its lock file says (pid, start time, command), lines joined by
        /// commas; a placeholder if the file is still empty.
        holder: String,
    },
    /// The folder or its lock file cannot be created, opened, locked or written.
    #[error("{path}: cannot lock the output folder")]
    Io {
        /// The lock file, `DIR/.sim-lock`.
        path: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
}

impl OutputLock {
    /// Takes the lock on `dir` (created if missing) for the run described by `what` (its command
    /// line, say), or says who holds it.
    pub fn acquire(dir: &Path, what: &str) -> Result<OutputLock, LockError> {
        let path = dir.join(LOCK_FILE);
        let io = |source: std::io::Error| LockError::Io {
            path: path.display().to_string(),
            source,
        };
        let created = (!dir.exists()).then(|| dir.to_path_buf());
        std::fs::create_dir_all(dir).map_err(io)?;
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                // Who holds it is a courtesy: unreadable, the message says it has not said.
                (&file).take(4096).read_to_string(&mut holder).ok();
                let holder = holder.trim().replace('\n', ", ");
                return Err(LockError::Held {
                    dir: dir.display().to_string(),
                    holder: if holder.is_empty() {
                        "it has not said who it is yet".into()
                    } else {
                        holder
                    },
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        let since = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        writeln!(
            file,
            "pid {}\nsince {since} s after 1970 (Unix time)\nrun {what}",
            std::process::id()
        )
        .map_err(io)?;
        Ok(OutputLock {
            _file: file,
            path,
            created,
        })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for OutputLock {
    /// Removes a folder this lock created if the lock is all it holds (still locked meanwhile,
    /// so no other run can take the file being removed).
    fn drop(&mut self) {
        if let Some(dir) = &self.created {
            let only_lock = std::fs::read_dir(dir)
                .map(|entries| {
                    entries
                        .filter_map(Result::ok)
                        .all(|e| e.file_name() == LOCK_FILE)
                })
                .unwrap_or(false);
            if only_lock {
                // Best effort: a lock file left behind holds nothing (the lock is the system's,
                // released with the handle), and the next writer takes it.
                std::fs::remove_file(&self.path).ok();
                std::fs::remove_dir(dir).ok();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_with_the_holder_and_the_folder_frees_on_drop() {
        let dir = std::env::temp_dir().join(format!("sim-lock-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        let held = OutputLock::acquire(&dir, "sim exp first.rhai").expect("first");
        let e = OutputLock::acquire(&dir, "sim exp second.rhai").expect_err("second");
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("pid {}", std::process::id()))
                && msg.contains("run sim exp first.rhai")
                && msg.contains("being written by another run"),
            "{msg}"
        );
        drop(held);
        let again = OutputLock::acquire(&dir, "sim exp second.rhai").expect("free again");
        assert!(again.path().ends_with(LOCK_FILE));
        drop(again);
        // The folder was made for the lock and holds nothing else: it is gone again.
        assert!(!dir.exists());
        let kept = OutputLock::acquire(&dir, "sim exp third.rhai").expect("third");
        std::fs::write(dir.join("results.json"), "{}").expect("a result");
        drop(kept);
        assert!(dir.join("results.json").exists() && dir.join(LOCK_FILE).exists());
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
