//! Files that belong together, replaced together: `prior.parquet` and the `prior.json` that
//! describes it. Two renames are two moments, and a process killed between them would leave a
//! new table beside an old description; this makes one rename the moment of change.
//!
//! The new files are written into a staging folder beside them; renaming that folder to
//! [`COMMIT`] is the commit. Then each file is renamed into place and the folder removed. A
//! process killed before the commit leaves the old files (the staging folder is a leftover,
//! swept by the next run); killed after it, the next writer or reader of the files finishes the
//! renames ([`settle`]) before anything else, so what anyone reads is all old or all new.

use crate::DataError;
use std::path::Path;

/// The committed files on their way into place.
pub const COMMIT: &str = ".tipiano-commit";

/// Replaces files of `dir` together: `write` writes each new file, by its final name, into the
/// folder it is given; then all of them replace their namesakes in `dir` at once as far as any
/// reader that settles can tell. On an error from `write`, nothing in `dir` changes.
pub fn replace(
    dir: &Path,
    write: impl FnOnce(&Path) -> Result<(), DataError>,
) -> Result<(), DataError> {
    settle(dir)?;
    let staging = crate::durable::staging::folder_beside(&dir.join(COMMIT), ".tipiano-together-")?;
    write(staging.path())?;
    let commit = dir.join(COMMIT);
    staging.finish(|staged| {
        crate::durable::atomic::sync_dir(staged).map_err(|e| DataError::file(staged, e))?;
        std::fs::rename(staged, &commit).map_err(|e| DataError::file(&commit, e))?;
        crate::durable::atomic::sync_dir(dir).map_err(|e| DataError::file(dir, e))
    })?;
    settle(dir)
}

/// Finishes a replacement that was committed in `dir` but not moved into place (its process was
/// killed): every committed file is renamed over its namesake, then the commit folder removed.
/// Nothing to do where there is none. Done by every reader and writer of such files first.
pub fn settle(dir: &Path) -> Result<(), DataError> {
    let commit = dir.join(COMMIT);
    let entries = match std::fs::read_dir(&commit) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(DataError::file(&commit, e)),
    };
    let unfinished = |e: std::io::Error| {
        let message = format!(
            "holds files an interrupted write committed, and they cannot be moved into place ({e}); \
             make the folder writable and run the command again"
        );
        if crate::durable::lock::is_read_only(&e) {
            DataError::file(&commit, crate::ErrorKind::ReadOnly(message))
        } else {
            DataError::invalid(&commit, message)
        }
    };
    let mut names: Vec<_> = entries
        .map(|entry| entry.map(|e| e.file_name()))
        .collect::<Result<_, _>>()
        .map_err(unfinished)?;
    names.sort();
    for name in names {
        match std::fs::rename(commit.join(&name), dir.join(&name)) {
            Ok(()) => {}
            // Another process settling at the same time moved it.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(unfinished(e)),
        }
    }
    crate::durable::atomic::sync_dir(dir).map_err(|e| DataError::file(dir, e))?;
    match std::fs::remove_dir(&commit) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(unfinished(e)),
    }
}

/// Where a reader finds the current `name` of `dir`: there, once a committed replacement is
/// settled ([`settle`]); where this process cannot settle it (a read-only dataset), the
/// committed file in the commit folder, read where it lies — nothing is moved. Files that
/// belong together are read all old or all new either way.
pub fn current(dir: &Path, name: &str) -> Result<std::path::PathBuf, DataError> {
    match settle(dir) {
        Ok(()) => Ok(dir.join(name)),
        Err(e) if matches!(e.kind, crate::ErrorKind::ReadOnly(_)) => {
            let committed = dir.join(COMMIT).join(name);
            Ok(if committed.exists() {
                committed
            } else {
                dir.join(name)
            })
        }
        Err(e) => Err(e),
    }
}

/// Whether `dir` holds a committed replacement not yet moved into place (one that a read-only
/// `dir` keeps: readers then read it where it is, [`current`]).
pub fn pending(dir: &Path) -> bool {
    dir.join(COMMIT).is_dir()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, files: &[(&str, &str)]) -> Result<(), DataError> {
        for (name, text) in files {
            crate::durable::atomic::write_bytes_atomic(&dir.join(name), text.as_bytes())?;
        }
        Ok(())
    }

    fn read(dir: &Path, name: &str) -> String {
        std::fs::read_to_string(dir.join(name)).unwrap()
    }

    #[test]
    fn all_files_are_replaced_and_nothing_else_is_left() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        replace(d, |s| {
            write(s, &[("a.parquet", "old a"), ("a.json", "old b")])
        })
        .unwrap();
        replace(d, |s| {
            write(s, &[("a.parquet", "new a"), ("a.json", "new b")])
        })
        .unwrap();
        assert_eq!(
            (read(d, "a.parquet"), read(d, "a.json")),
            ("new a".into(), "new b".into())
        );
        let mut names: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, ["a.json", "a.parquet"]);
    }

    #[test]
    fn a_failed_write_changes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        replace(d, |s| {
            write(s, &[("a.parquet", "old a"), ("a.json", "old b")])
        })
        .unwrap();
        let err = replace(d, |s| {
            write(s, &[("a.parquet", "new a")])?;
            Err(DataError::invalid(s.join("a.json"), "disk full"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("disk full"));
        assert_eq!(
            (read(d, "a.parquet"), read(d, "a.json")),
            ("old a".into(), "old b".into())
        );
        assert_eq!(std::fs::read_dir(d).unwrap().count(), 2);
    }

    #[test]
    fn a_commit_left_half_moved_is_finished_by_the_next_settle() {
        // As a process killed after the first of the renames leaves it.
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        write(d, &[("a.parquet", "new a"), ("a.json", "old b")]).unwrap();
        std::fs::create_dir(d.join(COMMIT)).unwrap();
        write(&d.join(COMMIT), &[("a.json", "new b")]).unwrap();
        settle(d).unwrap();
        assert_eq!(
            (read(d, "a.parquet"), read(d, "a.json")),
            ("new a".into(), "new b".into())
        );
        assert!(!d.join(COMMIT).exists());
        settle(d).unwrap();
    }
}
