//! One writer at a time for the tables that hold annotators' work, and readers that see them
//! whole without ever needing write access.
//!
//! `annot extract`, `queue`, `apply` and `boundaries` read `fingering.parquet`,
//! `boundaries.parquet` or `audit.jsonl`, change what they read and write it back. Two at once
//! would each write back what they read, and the later would drop the earlier's changes —
//! reviewed fingerings among them. Each holds a [`WriteLock`] for its whole read–change–write,
//! and a second refuses to start, naming the first. The lock is the operating system's
//! (`flock`, `LockFileEx`) on `DIR/.tipiano.lock`: it goes with its holder however the holder
//! ends, so a killed command leaves nothing locked.
//!
//! Readers of several of those files at once (`annot status`, `queue` on a read-only dataset,
//! `apply --check`, `dataset check`) must not see a writer half-way through changing them
//! together (an applied review is an audit-log batch and a new `fingering.parquet`). They hold
//! a [`ReadLock`]: a shared lock on `DIR/.tipiano.readers.lock`, which a writer holds
//! exclusively only while it commits ([`WriteLock::committing`]). So readers never block each
//! other, a reader never waits for a writer's work (a queue drawing pictures for a minute),
//! only for its commit (milliseconds), and a reader opens nothing for writing: a read-only
//! dataset (a lab's shared copy, a CD) is read as any other.

use crate::dataset::{Dataset, files};
use crate::{DataError, ErrorKind};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::Path;

/// The file readers hold shared and a committing writer exclusively.
pub const READERS: &str = ".tipiano.readers.lock";

/// Proof that this process alone may change the dataset's annotation tables; released when
/// dropped. Functions that change them take a `&WriteLock`.
#[derive(Debug)]
pub struct WriteLock {
    /// Held open: closing it releases the lock.
    file: File,
    /// The readers' lock file, made (and locked exclusively) only inside
    /// [`WriteLock::committing`]: a writer that never commits leaves none.
    readers: std::path::PathBuf,
}

impl Drop for WriteLock {
    /// Forgets the holder's name, so that a dataset left alone reads the same after every run.
    /// The file stays: removing it would let a command that opened it just before lock a file
    /// no longer in the dataset, beside one that creates it anew.
    fn drop(&mut self) {
        let _ = self.file.set_len(0);
    }
}

/// Whether `e` says the dataset cannot be written (mode, mount).
pub fn is_read_only(e: &std::io::Error) -> bool {
    e.kind() == std::io::ErrorKind::PermissionDenied
        || e.kind() == std::io::ErrorKind::ReadOnlyFilesystem
}

impl WriteLock {
    /// Takes the dataset's lock for `command` (named to whoever finds it taken), or says who
    /// holds it. A dataset this process cannot write is an error saying so
    /// ([`WriteLock::is_read_only_error`] tells it apart).
    pub fn acquire(dataset: &Dataset, command: &str) -> Result<WriteLock, DataError> {
        let path = dataset.root().join(files::LOCK);
        let open = |path: &Path| {
            OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(path)
                .map_err(|e| {
                    if is_read_only(&e) {
                        DataError::file(
                            path,
                            ErrorKind::ReadOnly(format!(
                                "the dataset cannot be written by this user ({e}): `{command}` \
                                 changes it; read-only commands (`annot status`, `apply --check`, \
                                 `dataset check`, `metrics`) work on it as it is"
                            )),
                        )
                    } else {
                        DataError::file(path, ErrorKind::Io(e))
                    }
                })
        };
        let mut file = open(&path)?;
        let io = |e: std::io::Error| DataError::file(&path, ErrorKind::Io(e));
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                // Some systems refuse to read a locked file: then the holder goes unnamed.
                let _ = file.read_to_string(&mut holder);
                let holder = match holder.trim() {
                    "" => "another tipiano command".to_string(),
                    named => named.to_string(),
                };
                return Err(DataError::invalid(
                    &path,
                    format!(
                        "{holder} is changing this dataset; run `{command}` again when it has finished"
                    ),
                ));
            }
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        write!(file, "`{command}` (process {})", std::process::id()).map_err(io)?;
        Ok(WriteLock {
            file,
            readers: dataset.root().join(READERS),
        })
    }

    /// Whether `error` is [`WriteLock::acquire`]'s on a dataset this user cannot write.
    pub fn is_read_only_error(error: &DataError) -> bool {
        matches!(error.kind, ErrorKind::ReadOnly(_))
    }

    /// Runs `commit` — the writes that change what readers read together — with every reader
    /// kept out: it waits for readers reading now to finish, and readers starting meanwhile wait
    /// for it.
    pub fn committing<T>(
        &self,
        commit: impl FnOnce() -> Result<T, DataError>,
    ) -> Result<T, DataError> {
        let io = |e: std::io::Error| DataError::file(&self.readers, ErrorKind::Io(e));
        let readers = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&self.readers)
            .map_err(io)?;
        readers.lock().map_err(io)?;
        let result = commit();
        drop(readers);
        result
    }
}

/// Proof that no writer commits while it is held, shared with other readers; released when
/// dropped. Needs no write access.
#[derive(Debug)]
pub struct ReadLock {
    /// `None` where the dataset has no readers' lock and this user cannot make one (a
    /// read-only dataset no writer of this version has touched: nothing commits there).
    _file: Option<File>,
}

impl ReadLock {
    /// Waits while a writer commits, then holds readers' access until dropped.
    pub fn acquire(dataset: &Dataset) -> Result<ReadLock, DataError> {
        let path = dataset.root().join(READERS);
        let file = match File::open(&path) {
            Ok(f) => f,
            // Made by the first writer; until one exists, nobody commits.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(ReadLock { _file: None });
            }
            Err(e) => return Err(DataError::file(&path, ErrorKind::Io(e))),
        };
        file.lock_shared()
            .map_err(|e| DataError::file(&path, ErrorKind::Io(e)))?;
        Ok(ReadLock { _file: Some(file) })
    }
}

/// What a command that changes the annotation tables where it can holds: the write lock, or,
/// on a dataset this user cannot write, a reader's (`annot queue` then writes its review file
/// and says it could not mark the notes queued).
#[derive(Debug)]
pub enum Access {
    /// This process may change the tables.
    Write(WriteLock),
    /// The dataset is read-only to this user.
    Read(ReadLock),
}

impl Access {
    /// The write lock where the dataset can be written, else a reader's lock.
    pub fn acquire(dataset: &Dataset, command: &str) -> Result<Access, DataError> {
        match WriteLock::acquire(dataset, command) {
            Ok(lock) => Ok(Access::Write(lock)),
            Err(e) if WriteLock::is_read_only_error(&e) => {
                Ok(Access::Read(ReadLock::acquire(dataset)?))
            }
            Err(e) => Err(e),
        }
    }

    /// The write lock, if this process holds it.
    pub fn write(&self) -> Option<&WriteLock> {
        match self {
            Access::Write(lock) => Some(lock),
            Access::Read(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{DataSource, DatasetInfo};
    use crate::units::FrameRate;

    #[test]
    fn readers_share_and_wait_only_for_a_commit() {
        let dir = tempfile::tempdir().unwrap();
        let dataset = Dataset::create(
            dir.path(),
            DatasetInfo::new("t", FrameRate::FURELISE, DataSource::Midi),
        )
        .unwrap();
        // No writer yet: a reader holds nothing and writes nothing.
        drop(ReadLock::acquire(&dataset).unwrap());
        assert!(!dir.path().join(READERS).exists());
        let writer = WriteLock::acquire(&dataset, "tipiano annot queue").unwrap();
        // While the writer works, readers read, side by side.
        let (a, b) = (
            ReadLock::acquire(&dataset).unwrap(),
            ReadLock::acquire(&dataset).unwrap(),
        );
        drop((a, b));
        // While it commits, a reader waits until the commit is done.
        let (started, done) = (
            std::sync::Arc::new(std::sync::Barrier::new(2)),
            std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
        );
        let reader = {
            let (started, done, dataset) = (started.clone(), done.clone(), dataset.clone());
            std::thread::spawn(move || {
                started.wait();
                let _lock = ReadLock::acquire(&dataset).unwrap();
                done.load(std::sync::atomic::Ordering::SeqCst)
            })
        };
        writer
            .committing(|| {
                started.wait();
                std::thread::sleep(std::time::Duration::from_millis(200));
                done.store(true, std::sync::atomic::Ordering::SeqCst);
                Ok(())
            })
            .unwrap();
        assert!(
            reader.join().unwrap(),
            "the reader got in only after the commit"
        );
    }
}
