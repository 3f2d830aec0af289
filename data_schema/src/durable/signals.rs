//! What a signal leaves behind: nothing. SIGINT (Ctrl-C), SIGTERM, SIGHUP and SIGQUIT end a
//! process without running destructors, so the temporary file of an atomic write or a staging
//! folder would stay (the next run sweeps such leftovers, [`crate::durable::leftovers`], but a user
//! looking at the folder in between should not find them). Every such path is registered here
//! while it is made ([`InProgress`]); once [`clean_up_on_signals`] is installed, a signal
//! removes them all and then ends the process as the signal would have (same exit status).
//!
//! Finishing a path — the renames that put it in place — runs under the same lock as the
//! clean-up ([`InProgress::finish`]), so a signal never removes a folder while it is being
//! renamed into the dataset: either the rename happened (and the old name is gone) or the
//! staged content is removed and the destination never changes. SIGKILL cannot be caught; its
//! leftovers are the sweep's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Paths being made, by registration number.
#[derive(Debug)]
struct Registry {
    making: Mutex<BTreeMap<u64, PathBuf>>,
    next: AtomicU64,
}

impl Registry {
    const fn new() -> Registry {
        Registry {
            making: Mutex::new(BTreeMap::new()),
            next: AtomicU64::new(0),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, BTreeMap<u64, PathBuf>> {
        // A panic while holding the lock leaves the map as it was: still right to use.
        self.making
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Removes every path in progress; the registry stays locked while `then` runs, so
    /// nothing is finished afterwards.
    fn remove_all_then(&self, then: impl FnOnce()) {
        let paths = self.lock();
        for path in paths.values() {
            // Best effort, and quiet: a path already renamed into place no longer exists here.
            // Other threads may still be adding to a staging folder as it is removed (a file
            // made before its maker waits here to register it), which makes one pass fail:
            // try again until it is gone.
            for _ in 0..10 {
                if path.is_dir() {
                    let _ = std::fs::remove_dir_all(path);
                } else {
                    let _ = std::fs::remove_file(path);
                }
                if std::fs::symlink_metadata(path).is_err() {
                    break;
                }
            }
        }
        then();
    }
}

/// This process's paths in progress.
static MAKING: Registry = Registry::new();

/// A temporary file or staging folder this process is making: removed if a signal ends the
/// process before it is dropped. Dropping it only forgets the path (its owner, a
/// `tempfile` value, removes it on an error path).
#[derive(Debug)]
pub struct InProgress {
    registry: &'static Registry,
    id: u64,
}

impl InProgress {
    /// Registers `path`.
    pub fn new(path: &Path) -> InProgress {
        InProgress::in_registry(&MAKING, path)
    }

    fn in_registry(registry: &'static Registry, path: &Path) -> InProgress {
        let id = registry.next.fetch_add(1, Ordering::Relaxed);
        registry.lock().insert(id, path.to_path_buf());
        InProgress { registry, id }
    }

    /// Runs `finish` (the renames that move the path's content into place) where a signal's
    /// clean-up cannot run at the same time.
    pub fn finish<T>(&self, finish: impl FnOnce() -> T) -> T {
        let _held = self.registry.lock();
        finish()
    }
}

impl Drop for InProgress {
    fn drop(&mut self) {
        self.registry.lock().remove(&self.id);
    }
}

/// Installs the clean-up for SIGINT, SIGTERM, SIGHUP and SIGQUIT: a thread that waits for one,
/// removes what is in progress, and ends the process as that signal does by default. Called
/// once, first thing, by the `tipiano` program; a library user may call it too.
#[cfg(unix)]
pub fn clean_up_on_signals() -> std::io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP, SIGQUIT])?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                MAKING.remove_all_then(|| {
                    // The default action ends the process with this signal's status; the
                    // exit below is only for a default that does not end it (none of these).
                    let _ = signal_hook::low_level::emulate_default_handler(signal);
                    std::process::exit(128 + signal);
                });
            }
        })?;
    Ok(())
}

/// Where there are no such signals there is nothing to install.
#[cfg(not(unix))]
pub fn clean_up_on_signals() -> std::io::Result<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Its own registry: the process's holds the other tests' atomic writes.
    static TEST: Registry = Registry::new();

    #[test]
    fn what_is_in_progress_is_removed_and_what_was_finished_or_dropped_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(".table.tmp");
        let folder = dir.path().join(".staging");
        let done = dir.path().join(".done.tmp");
        let dropped = dir.path().join(".dropped.tmp");
        std::fs::write(&file, b"half").unwrap();
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("notes.parquet"), b"half").unwrap();
        std::fs::write(&done, b"whole").unwrap();
        std::fs::write(&dropped, b"kept by its owner").unwrap();
        let _file = InProgress::in_registry(&TEST, &file);
        let _folder = InProgress::in_registry(&TEST, &folder);
        let finished = InProgress::in_registry(&TEST, &done);
        let kept = dir.path().join("table");
        finished.finish(|| std::fs::rename(&done, &kept)).unwrap();
        drop(InProgress::in_registry(&TEST, &dropped));
        let mut ran = false;
        TEST.remove_all_then(|| ran = true);
        assert!(ran);
        assert!(!file.exists() && !folder.exists());
        assert_eq!(std::fs::read(&kept).unwrap(), b"whole");
        assert!(dropped.exists());
    }
}
