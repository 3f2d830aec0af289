//! Opening a file a user named, trusting nothing about it: only a regular file is read (a FIFO
//! would block forever, `/dev/zero` never ends, a folder is not data), and never more of it
//! than the cap its reader states ([`Cap`]). A file over its cap is far more likely the wrong
//! file — or a hostile one — than real data, and reading it would end in an out-of-memory kill
//! rather than an error naming it.
//!
//! Every reader of bytes from outside goes through [`open`], [`read`] or [`read_to_string`]
//! with its own cap, documented where it is declared.

use crate::{DataError, ErrorKind};
use std::fs::File;
use std::io::Read;
use std::path::Path;

/// The most bytes a reader takes of one file, and what it calls such a file in the error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cap {
    /// The largest size accepted, bytes.
    pub bytes: u64,
    /// What the reader reads (`a MIDI file`), for the error.
    pub what: &'static str,
}

impl Cap {
    /// A cap of `mib` mebibytes on `what`.
    pub const fn mib(mib: u64, what: &'static str) -> Cap {
        Cap {
            bytes: mib << 20,
            what,
        }
    }

    /// The error for a file of `size` bytes over the cap.
    fn exceeded(&self, path: &Path, size: u64) -> DataError {
        DataError::invalid(
            path,
            format!(
                "is {}, more than the {} Tipiano reads as {}: not a file of that kind, or not whole",
                human(size),
                human(self.bytes),
                self.what
            ),
        )
    }
}

/// `n` bytes as people read them.
fn human(n: u64) -> String {
    const UNITS: [(&str, u64); 3] = [("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    for (unit, size) in UNITS {
        if n >= size {
            return format!("{:.1} {unit}", n as f64 / size as f64);
        }
    }
    format!("{n} bytes")
}

/// What a path that is not a regular file is, for the error.
fn kind_of(metadata: &std::fs::Metadata) -> &'static str {
    let t = metadata.file_type();
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

/// Refuses `path` unless it is a regular file (following links) of at most `cap` bytes.
/// Checked before opening: opening a FIFO for reading waits for a writer.
pub fn check(path: &Path, cap: Cap) -> Result<u64, DataError> {
    let metadata = std::fs::metadata(path).map_err(|e| DataError::file(path, e))?;
    if !metadata.is_file() {
        return Err(DataError::invalid(
            path,
            format!("is {}, not a file: give {}", kind_of(&metadata), cap.what),
        ));
    }
    if metadata.len() > cap.bytes {
        return Err(cap.exceeded(path, metadata.len()));
    }
    Ok(metadata.len())
}

/// Opens `path` for reading once [`check`] passes; the file may still grow, so readers that
/// read it whole use [`read`].
pub fn open(path: &Path, cap: Cap) -> Result<File, DataError> {
    check(path, cap)?;
    let file = File::open(path).map_err(|e| DataError::file(path, e))?;
    // The path could have been swapped between the check and the open.
    let metadata = file.metadata().map_err(|e| DataError::file(path, e))?;
    if !metadata.is_file() {
        return Err(DataError::invalid(
            path,
            format!("is {}, not a file: give {}", kind_of(&metadata), cap.what),
        ));
    }
    Ok(file)
}

/// The whole of `path`, a regular file of at most `cap` bytes (checked again while reading:
/// a file growing under the reader stops at the cap).
pub fn read(path: &Path, cap: Cap) -> Result<Vec<u8>, DataError> {
    let file = open(path, cap)?;
    let mut bytes = Vec::new();
    file.take(cap.bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| DataError::file(path, e))?;
    if bytes.len() as u64 > cap.bytes {
        return Err(cap.exceeded(path, bytes.len() as u64));
    }
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_to_string(path: &Path, cap: Cap) -> Result<String, DataError> {
    String::from_utf8(read(path, cap)?).map_err(|e| {
        DataError::file(
            path,
            ErrorKind::Format(format!(
                "not UTF-8 text (byte {}): give {}",
                e.utf8_error().valid_up_to(),
                cap.what
            )),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: Cap = Cap {
        bytes: 16,
        what: "a test file",
    };

    #[test]
    fn a_regular_file_within_its_cap_is_read_and_a_larger_one_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        std::fs::write(&path, b"sixteen bytes ok").unwrap();
        assert_eq!(read(&path, SMALL).unwrap(), b"sixteen bytes ok");
        std::fs::write(&path, b"seventeen bytes!!").unwrap();
        let err = read(&path, SMALL).unwrap_err().to_string();
        assert!(
            err.contains("a.txt") && err.contains("17 bytes") && err.contains("16 bytes"),
            "{err}"
        );
        let err = read(dir.path(), SMALL).unwrap_err().to_string();
        assert!(err.contains("a folder"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_and_a_device_are_refused_without_waiting_or_reading_forever() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe.mid");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let err = read(&fifo, SMALL).unwrap_err().to_string();
        assert!(err.contains("a FIFO") && err.contains("pipe.mid"), "{err}");
        let err = read(Path::new("/dev/zero"), SMALL).unwrap_err().to_string();
        assert!(err.contains("a device"), "{err}");
    }

    #[test]
    fn sizes_read_as_people_read_them() {
        assert_eq!(human(17), "17 bytes");
        assert_eq!(human(3 << 20), "3.0 MiB");
        assert_eq!(human(1_610_612_736), "1.5 GiB");
    }
}
