//! Atomic file writes: the one helper every writer in Tipiano goes through.
//!
//! A file is written to a temporary file in the same folder, flushed and fsynced, then renamed
//! over its destination, and the folder is fsynced so the rename itself survives a power cut.
//! Whoever kills the process at any instant finds either the old file or the new one, never a
//! half-written one; a failed write leaves no temporary file behind, and one left by a killed
//! process is removed by the next write of the same file ([`crate::durable::leftovers`]), and one that a
//! signal interrupts is removed before the process ends ([`crate::durable::signals`]).
//!
//! The new file keeps the old one's permissions (a lab whose `fingering.parquet` is group
//! readable keeps it so after every review); a file that did not exist gets what the umask
//! gives any new file, not the owner-only mode temporary files are made with.

use crate::DataError;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Writes `path` atomically with whatever `fill` writes into the buffered writer it is given.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<&mut File>) -> io::Result<()>,
) -> Result<(), DataError> {
    let io_error = |e: io::Error| DataError::file(path, e);
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    create_folder(dir)?;
    let prefix = format!(
        ".{}.",
        path.file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default()
    );
    // A killed writer's temporary file of this name is swept before this one is made.
    crate::durable::leftovers::sweep(dir, &prefix, ".tmp");
    let old_permissions = fs::metadata(path).ok().map(|m| m.permissions());
    let mut builder = tempfile::Builder::new();
    let tagged = format!("{prefix}{}", crate::durable::leftovers::tag());
    builder.prefix(&tagged).suffix(".tmp");
    // What `File::create` asks for (the umask then applies), not the owner-only default of
    // temporary files.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let (mut temp, in_progress) =
        crate::durable::signals::InProgress::make(|| builder.tempfile_in(dir).map_err(io_error))?;
    if let Some(permissions) = old_permissions {
        // Set, not created with: the umask would clear bits the old file had.
        temp.as_file()
            .set_permissions(permissions)
            .map_err(io_error)?;
    }
    {
        let mut writer = BufWriter::new(temp.as_file_mut());
        fill(&mut writer).map_err(io_error)?;
        writer.flush().map_err(io_error)?;
    }
    temp.as_file().sync_all().map_err(io_error)?;
    in_progress
        .finish(|| temp.persist(path))
        .map_err(|e| io_error(e.error))?;
    sync_dir(dir).map_err(io_error)
}

/// Creates the folder `dir` and its parents where missing. A file in the way is named as such:
/// the system's own words ("File exists", "Not a directory") do not say which path is wrong.
/// Not while a signal's clean-up runs: a staging folder it has just removed would be made anew
/// as a parent of `dir`, and left behind ([`crate::durable::signals`]).
pub fn create_folder(dir: &Path) -> Result<(), DataError> {
    crate::durable::signals::while_no_clean_up(|| fs::create_dir_all(dir)).map_err(|e| {
        let blocker = dir.ancestors().find(|a| a.is_file());
        match blocker {
            Some(file) => DataError::invalid(
                file,
                format!("is a file, so {} cannot be a folder", dir.display()),
            ),
            None => DataError::file(dir, e),
        }
    })
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), DataError> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Makes a rename inside `dir` durable. Directories cannot be opened for fsync on every
/// platform; where they cannot, the rename is as durable as the platform allows.
pub(crate) fn sync_dir(dir: &Path) -> io::Result<()> {
    match File::open(dir) {
        Ok(handle) => match handle.sync_all() {
            Ok(()) => Ok(()),
            // Some file systems refuse fsync on a directory handle; the data is already synced.
            Err(e)
                if e.kind() == io::ErrorKind::InvalidInput
                    || e.kind() == io::ErrorKind::PermissionDenied =>
            {
                Ok(())
            }
            Err(e) => Err(e),
        },
        Err(_) => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_old_content_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/table.csv");
        write_bytes_atomic(&path, b"old").unwrap();
        write_bytes_atomic(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        let names: Vec<_> = fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["table.csv"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_rewrite_keeps_the_file_mode_and_a_new_file_gets_the_umask_s() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        // What the umask gives a file made the ordinary way.
        let ordinary = dir.path().join("ordinary");
        File::create(&ordinary).unwrap();
        let path = dir.path().join("fingering.parquet");
        write_bytes_atomic(&path, b"first").unwrap();
        assert_eq!(mode(&path), mode(&ordinary));
        for kept in [0o640, 0o664, 0o600] {
            fs::set_permissions(&path, fs::Permissions::from_mode(kept)).unwrap();
            write_bytes_atomic(&path, b"reviewed").unwrap();
            assert_eq!(mode(&path), kept, "{kept:o}");
        }
    }

    #[test]
    fn a_failing_writer_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("table.csv");
        write_bytes_atomic(&path, b"reviewed work").unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("disk full"), "{err}");
        assert_eq!(fs::read(&path).unwrap(), b"reviewed work");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
