//! One writer at a time for the tables that hold annotators' work.
//!
//! `annot extract`, `queue`, `apply`, `status` and `boundaries` read `fingering.parquet`,
//! `boundaries.parquet` or `audit.jsonl`, change what they read and write it back (or settle
//! the audit log against the table). Two at once would each write back what they read, and the
//! later would drop the earlier's changes — reviewed fingerings among them. Each holds a
//! [`WriteLock`] for its whole read–change–write, and a second refuses to start, naming the
//! first. The lock is the operating system's (`flock`, `LockFileEx`) on `DIR/.tipiano.lock`:
//! it goes with its holder however the holder ends, so a killed command leaves nothing locked.

use crate::dataset::{Dataset, files};
use crate::{DataError, ErrorKind};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};

/// Proof that this process alone may change the dataset's annotation tables; released when
/// dropped. Functions that change them take a `&WriteLock`.
#[derive(Debug)]
pub struct WriteLock {
    /// Held open: closing it releases the lock.
    file: File,
}

impl Drop for WriteLock {
    /// Forgets the holder's name, so that a dataset left alone reads the same after every run.
    /// The file stays: removing it would let a command that opened it just before lock a file
    /// no longer in the dataset, beside one that creates it anew.
    fn drop(&mut self) {
        let _ = self.file.set_len(0);
    }
}

impl WriteLock {
    /// Takes the dataset's lock for `command` (named to whoever finds it taken), or says who
    /// holds it.
    pub fn acquire(dataset: &Dataset, command: &str) -> Result<WriteLock, DataError> {
        let path = dataset.root().join(files::LOCK);
        let io = |e: std::io::Error| DataError::file(&path, ErrorKind::Io(e));
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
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
        Ok(WriteLock { file })
    }
}
