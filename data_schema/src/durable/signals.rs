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
//! staged content is removed and the destination never changes. Making one — a temporary
//! file or folder and its registration, or a folder that may be inside one — runs under it
//! too ([`InProgress::make`], [`while_no_clean_up`]), and the clean-up holds it until the
//! process has ended: the other threads go on while it runs, and a temporary file made then
//! would not be registered yet, nor a staging folder that `create_dir_all` made anew, on its
//! way to a file inside it, after the clean-up had removed it. SIGKILL cannot be caught; its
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
    /// nothing is finished or made afterwards.
    fn remove_all_then(&self, then: impl FnOnce()) {
        let paths = self.lock();
        for path in paths.values() {
            // Best effort, and quiet: a path already renamed into place no longer exists here.
            // Other threads may still be adding to a staging folder as it is removed (a table
            // written through a file opened before), which makes one pass fail: try again
            // until it is gone.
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
    /// Makes a temporary file or folder with `make` and registers its path, where a signal's
    /// clean-up cannot run meanwhile: one that began first ends the process before `make`
    /// runs, one that comes later finds the path registered.
    pub fn make<T: AsRef<Path>, E>(
        make: impl FnOnce() -> Result<T, E>,
    ) -> Result<(T, InProgress), E> {
        InProgress::make_in(&MAKING, make)
    }

    fn make_in<T: AsRef<Path>, E>(
        registry: &'static Registry,
        make: impl FnOnce() -> Result<T, E>,
    ) -> Result<(T, InProgress), E> {
        let mut paths = registry.lock();
        let made = make()?;
        let id = registry.next.fetch_add(1, Ordering::Relaxed);
        paths.insert(id, made.as_ref().to_path_buf());
        Ok((made, InProgress { registry, id }))
    }

    /// Runs `finish` (the renames that move the path's content into place) where a signal's
    /// clean-up cannot run at the same time.
    pub fn finish<T>(&self, finish: impl FnOnce() -> T) -> T {
        let _held = self.registry.lock();
        finish()
    }
}

/// Runs `make`, which makes folders on disk, where a signal's clean-up cannot run meanwhile
/// (see the module's documentation). `make` must not make an [`InProgress`]: the lock is held.
pub fn while_no_clean_up<T>(make: impl FnOnce() -> T) -> T {
    let _held = MAKING.lock();
    make()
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

    /// Registers `path`, made by `make`, in `TEST`.
    fn made(path: &Path, make: impl FnOnce() -> std::io::Result<()>) -> InProgress {
        let (_, in_progress) = InProgress::make_in(&TEST, || make().map(|()| path)).unwrap();
        in_progress
    }

    #[test]
    fn what_is_in_progress_is_removed_and_what_was_finished_or_dropped_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(".table.tmp");
        let folder = dir.path().join(".staging");
        let done = dir.path().join(".done.tmp");
        let dropped = dir.path().join(".dropped.tmp");
        let _file = made(&file, || std::fs::write(&file, b"half"));
        let _folder = made(&folder, || std::fs::create_dir(&folder));
        std::fs::write(folder.join("notes.parquet"), b"half").unwrap();
        let finished = made(&done, || std::fs::write(&done, b"whole"));
        let kept = dir.path().join("table");
        finished.finish(|| std::fs::rename(&done, &kept)).unwrap();
        drop(made(&dropped, || {
            std::fs::write(&dropped, b"kept by its owner")
        }));
        let mut ran = false;
        TEST.remove_all_then(|| ran = true);
        assert!(ran);
        assert!(!file.exists() && !folder.exists());
        assert_eq!(std::fs::read(&kept).unwrap(), b"whole");
        assert!(dropped.exists());
    }

    #[test]
    fn nothing_is_made_while_the_clean_up_runs() {
        static ENDING: Registry = Registry::new();
        let dir = tempfile::tempdir().unwrap();
        let staging = dir.path().join(".tipiano-together-1");
        let (_, _staging) =
            InProgress::make_in(&ENDING, || std::fs::create_dir(&staging).map(|()| &staging))
                .unwrap();
        let (cleaning, cleaning_seen) = std::sync::mpsc::channel();
        let maker = {
            let staging = staging.clone();
            std::thread::spawn(move || {
                cleaning_seen.recv().unwrap();
                // A table's temporary file in the staging folder, as an atomic write makes it:
                // its folder made where missing first.
                let temp = staging.join(".prior.json.1.tmp");
                let (_, made) = InProgress::make_in(&ENDING, || {
                    std::fs::create_dir_all(&staging)?;
                    std::fs::write(&temp, b"{").map(|()| &temp)
                })
                .unwrap();
                made
            })
        };
        let mut there_while_ending = None;
        ENDING.remove_all_then(|| {
            cleaning.send(()).unwrap();
            // As long as ending the process may take: the maker's thread runs meanwhile.
            std::thread::sleep(std::time::Duration::from_millis(200));
            there_while_ending = Some(staging.exists());
        });
        assert_eq!(
            there_while_ending,
            Some(false),
            "the staging folder was made anew while the clean-up ran"
        );
        // Made once the clean-up let go (in a process it never does), and registered.
        let _made = maker.join().unwrap();
        assert!(staging.join(".prior.json.1.tmp").exists());
        ENDING.remove_all_then(|| {});
        assert!(!staging.join(".prior.json.1.tmp").exists());
    }
}
