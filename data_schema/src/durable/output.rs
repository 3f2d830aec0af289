//! Where a command may write: one rule for every path a user names as an output (`--out`,
//! `--svg`, `--per-piece`, …), decided here and nowhere else ([`claim`]).
//!
//! - A dataset's own files and folders (its tables, `motion/`, `truth/`, `piano/`,
//!   `audit.jsonl`, `prior.*`, …: [`files::OWNED`]) are written only by the command that owns
//!   each, through the dataset: never as an output a user names, even with `--force`. The
//!   error names the file and its owner.
//! - An output that exists is replaced only with `--force`; a new dataset is never written over
//!   anything ([`Output::Dataset`]).
//! - `synth`'s motion folder is a new folder, or one `synth` made before: it leaves
//!   [`SYNTH_MARKER`] in every folder it fills, so that a folder of someone's motion files
//!   (a capture, another program's output) is never mistaken for one.
//! - Only regular files and folders are outputs: a FIFO or a device is refused.
//! - While a command writes an output it holds a claim on it (an OS lock on a hidden file
//!   beside it, removed when done), so that a second command asked for the same output is
//!   refused before it starts its work, naming the first — not after it, with the system's
//!   "Directory not empty".
//!
//! Paths are judged once links and `..` are resolved: `d/new/../motion` is `d/motion`.

use crate::dataset::files;
use crate::{DataError, ErrorKind, Setting};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Component, Path, PathBuf};

/// The file `synth` leaves in every motion folder it writes, by which it knows one again.
pub const SYNTH_MARKER: &str = ".tipiano-synth";

/// What a command is about to write at a path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// A file, written whole and atomically.
    File,
    /// A file that must not exist yet, whatever `--force` says: a review file, which may hold
    /// a reviewer's work.
    NewFile,
    /// A folder a command fills with files of its own: new or empty; one that holds files
    /// only with `--force` (its files of the same names are replaced).
    Folder,
    /// A folder of `synth`'s motion files: new or empty, or one holding [`SYNTH_MARKER`]
    /// (replaced only with `--force`); any other folder is refused.
    SynthFolder,
    /// A new dataset: a folder that does not exist yet, or is empty.
    Dataset,
}

impl Output {
    fn noun(self) -> &'static str {
        match self {
            Output::File | Output::NewFile => "file",
            Output::Folder | Output::SynthFolder | Output::Dataset => "folder",
        }
    }
}

/// A claim on an output: no other command may write it while this is held. Released (and its
/// lock file removed) when dropped.
#[derive(Debug)]
pub struct Claim {
    path: PathBuf,
    lock_path: PathBuf,
    /// Held open: closing it releases the lock.
    _lock: File,
}

impl Claim {
    /// The output, as the user named it.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Claim {
    /// Removes the lock file while still holding it: whoever opened it meanwhile finds, once
    /// they hold it, that the path names another file, and starts again ([`lock`]).
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.lock_path);
    }
}

/// Decides whether `command` may write `output` at `path` (with `force` given or not) and, if
/// so, claims it. Every rule of the module's doc is checked here, before any work is done.
pub fn claim(path: &Path, output: Output, force: bool, command: &str) -> Result<Claim, DataError> {
    let resolved = resolve(path)?;
    if let Some((dataset, entry, owner)) = dataset_entry(&resolved) {
        return Err(DataError::invalid(
            path,
            format!(
                "is `{entry}` of the dataset {}, which only {owner} writes: a dataset's own \
                 files and folders are never an output, not even to be replaced; give a path outside them",
                dataset.display()
            ),
        ));
    }
    let is_dataset = resolved.join(files::DATASET_JSON).is_file();
    match (std::fs::metadata(&resolved), output) {
        (Err(_), _) => {}
        (Ok(m), Output::File | Output::NewFile) if m.is_dir() => {
            return Err(DataError::invalid(
                path,
                "is a folder: give a file to write",
            ));
        }
        (Ok(m), Output::File | Output::NewFile) if !m.is_file() => {
            return Err(DataError::invalid(
                path,
                "is not a regular file (a FIFO or a device?): give a file to write",
            ));
        }
        (Ok(m), Output::Dataset) if !m.is_dir() => {
            return Err(DataError::invalid(
                path,
                "is a file: give a new folder for the dataset",
            ));
        }
        (Ok(m), Output::Folder | Output::SynthFolder) if !m.is_dir() => {
            return Err(DataError::invalid(
                path,
                "is a file, so it cannot be the folder to write into: give a folder",
            ));
        }
        (Ok(_), Output::Folder | Output::SynthFolder) if is_dataset => {
            return Err(DataError::invalid(
                path,
                "is a dataset: give a folder outside it, or one inside that is not one of its own",
            ));
        }
        (Ok(_), _) => {}
    }
    let parent = resolved.parent().ok_or_else(|| {
        DataError::invalid(path, "is the root of the file system: give a folder in it")
    })?;
    crate::durable::atomic::create_folder(parent)?;
    let claim = lock(path, &resolved, output, command)?;
    // Judged once the claim is held: a command that held it a moment ago may have finished.
    let exists = std::fs::symlink_metadata(&resolved).is_ok();
    match output {
        Output::File if exists && !force => Err(DataError::invalid(
            path,
            "already exists: replacing it must be asked for, or give another name",
        )
        .decided_by(Setting::Force)),
        Output::File => Ok(claim),
        Output::NewFile if exists => Err(DataError::invalid(
            path,
            "already exists and may hold someone's work (a reviewer's?): apply or move it, or \
             give another name",
        )),
        Output::NewFile => Ok(claim),
        Output::Folder if !force && !is_empty(path, &resolved)? => Err(DataError::invalid(
            path,
            "exists and holds files: writing into it must be asked for, or give a new folder",
        )
        .decided_by(Setting::Force)),
        Output::Folder => Ok(claim),
        Output::SynthFolder if is_empty(path, &resolved)? => Ok(claim),
        Output::SynthFolder if !resolved.join(SYNTH_MARKER).is_file() => Err(DataError::invalid(
            path,
            format!(
                "holds files, and not as a folder `tipiano synth` wrote (it has no {SYNTH_MARKER}): \
                     synth replaces only its own output; give a new folder"
            ),
        )),
        Output::SynthFolder if !force => Err(DataError::invalid(
            path,
            "holds motion `tipiano synth` wrote before: replacing it must be asked for, or give \
             a new folder",
        )
        .decided_by(Setting::Force)),
        Output::SynthFolder => Ok(claim),
        Output::Dataset if !is_empty(path, &resolved)? => Err(DataError::invalid(
            path,
            "the folder exists and is not empty; choose a new one",
        )),
        Output::Dataset => Ok(claim),
    }
}

/// Whether the folder `resolved` is missing or empty.
fn is_empty(path: &Path, resolved: &Path) -> Result<bool, DataError> {
    match std::fs::read_dir(resolved) {
        Ok(mut entries) => Ok(entries.next().is_none()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(true),
        Err(e) => Err(DataError::file(path, e)),
    }
}

/// `path` made absolute, the part of it that exists with its links resolved, and `.` and `..`
/// in the rest resolved as the folders they will be (they do not exist yet, so none is a link).
fn resolve(path: &Path) -> Result<PathBuf, DataError> {
    let absolute = std::path::absolute(path).map_err(|e| DataError::file(path, e))?;
    let components: Vec<Component> = absolute.components().collect();
    // The longest prefix that exists.
    let mut split = components.len();
    let base = loop {
        let prefix: PathBuf = components[..split].iter().collect();
        match prefix.canonicalize() {
            Ok(real) => break real,
            Err(_) if split > 1 => split -= 1,
            Err(e) => return Err(DataError::file(path, e)),
        }
    };
    let mut out = base;
    for c in &components[split..] {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other.as_os_str()),
        }
    }
    Ok(out)
}

/// The dataset `resolved` lies in, the entry of it that holds `resolved`, and that entry's
/// owner — where the entry is one of the dataset's own ([`files::owner`]). The nearest dataset
/// decides.
fn dataset_entry(resolved: &Path) -> Option<(PathBuf, String, &'static str)> {
    let mut child = resolved;
    for ancestor in resolved.ancestors().skip(1) {
        if ancestor.join(files::DATASET_JSON).is_file() {
            let entry = child.file_name()?.to_string_lossy().into_owned();
            return files::owner(&entry).map(|owner| (ancestor.to_path_buf(), entry, owner));
        }
        child = ancestor;
    }
    None
}

/// Takes the claim on `resolved`: the OS lock of `.NAME.tipiano-claim` beside it, with the
/// holder's name inside; refused, naming the holder, when another process has it.
fn lock(path: &Path, resolved: &Path, output: Output, command: &str) -> Result<Claim, DataError> {
    let name = resolved
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let lock_path = resolved.with_file_name(format!(".{name}.tipiano-claim"));
    let io = |e: std::io::Error| DataError::file(&lock_path, ErrorKind::Io(e));
    loop {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = match holder.trim() {
                    "" => "another tipiano command".to_string(),
                    named => named.to_string(),
                };
                return Err(DataError::invalid(
                    path,
                    format!(
                        "{holder} is writing this {} now: wait for it to finish, or give another",
                        output.noun()
                    ),
                ));
            }
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
        // A holder that finished removed the file after we opened it: ours is then no longer
        // the one at the path, and another process may hold a new one. Start again.
        if !same_file(&file, &lock_path) {
            continue;
        }
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        write!(file, "`{command}` (process {})", std::process::id()).map_err(io)?;
        return Ok(Claim {
            path: path.to_path_buf(),
            lock_path,
            _lock: file,
        });
    }
}

/// Whether `file` is the file at `path` now.
fn same_file(file: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (file, path);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{DataSource, Dataset, DatasetInfo};
    use crate::units::FrameRate;

    fn dataset(root: &Path) {
        Dataset::create(
            root,
            DatasetInfo::new("t", FrameRate::FURELISE, DataSource::Midi),
        )
        .unwrap();
    }

    fn refused(path: &Path, output: Output, force: bool) -> String {
        refusal(path, output, force).to_string()
    }

    fn refusal(path: &Path, output: Output, force: bool) -> DataError {
        claim(path, output, force, "test").expect_err("refused")
    }

    /// Refused until replacing is asked for: the library says so, the command line names its
    /// flag.
    fn until_forced(path: &Path, output: Output) -> bool {
        let e = refusal(path, output, false);
        e.setting() == Some(Setting::Force) && !e.to_string().contains("--force")
    }

    #[test]
    fn a_dataset_s_own_files_are_refused_even_with_force_naming_their_owner() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("d");
        dataset(&d);
        std::fs::create_dir(d.join("motion")).unwrap();
        for (path, owner) in [
            (d.join("motion"), "import"),
            (d.join("motion/001.parquet"), "import"),
            (d.join("truth"), "corpus generate"),
            (d.join("fingering.parquet"), "annot extract"),
            (d.join("notes.parquet"), "import"),
            (d.join("prior.svg"), "prior build"),
            (d.join("new/../audit.jsonl"), "annot apply"),
            (d.join("./piano/0.obj"), "import"),
            (d.join(".tipiano.lock"), "tipiano itself"),
        ] {
            for output in [Output::File, Output::SynthFolder, Output::Dataset] {
                let err = refused(&path, output, true);
                assert!(
                    err.contains(owner) && err.contains("not even to be replaced"),
                    "{}: {err}",
                    path.display()
                );
            }
        }
        assert!(refused(&d, Output::SynthFolder, true).contains("is a dataset"));
        // Not the dataset's own: a folder of one's own inside it, a review file beside it.
        assert!(claim(&d.join("stage4"), Output::SynthFolder, false, "t").is_ok());
        assert!(claim(&d.join("r1.csv"), Output::File, false, "t").is_ok());
    }

    #[cfg(unix)]
    #[test]
    fn a_link_into_a_dataset_is_judged_where_it_leads() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("d");
        dataset(&d);
        std::fs::create_dir(d.join("motion")).unwrap();
        let link = dir.path().join("elsewhere");
        std::os::unix::fs::symlink(d.join("motion"), &link).unwrap();
        assert!(refused(&link, Output::SynthFolder, true).contains("`motion`"));
        assert!(refused(&link.join("x.parquet"), Output::File, true).contains("`motion`"));
    }

    #[test]
    fn an_existing_output_is_replaced_only_with_force() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("out.svg");
        std::fs::write(&file, "mine").unwrap();
        assert!(until_forced(&file, Output::File));
        assert!(claim(&file, Output::File, true, "t").is_ok());
        assert!(refused(dir.path(), Output::File, true).contains("is a folder"));
        assert!(refused(&file, Output::Dataset, false).contains("is a file"));
        let full = dir.path().join("full");
        std::fs::create_dir(&full).unwrap();
        std::fs::write(full.join("a"), "x").unwrap();
        assert!(refused(&full, Output::Dataset, true).contains("not empty"));
        assert!(until_forced(&full, Output::Folder));
        assert!(claim(&full, Output::Folder, true, "t").is_ok());
    }

    #[test]
    fn synth_replaces_only_a_folder_it_made_and_only_with_force() {
        let dir = tempfile::tempdir().unwrap();
        let theirs = dir.path().join("theirs");
        std::fs::create_dir(&theirs).unwrap();
        std::fs::write(theirs.join("001.parquet"), "someone's motion").unwrap();
        assert!(refused(&theirs, Output::SynthFolder, true).contains(SYNTH_MARKER));
        let ours = dir.path().join("ours");
        std::fs::create_dir(&ours).unwrap();
        std::fs::write(ours.join(SYNTH_MARKER), "").unwrap();
        std::fs::write(ours.join("001.parquet"), "stage 4").unwrap();
        assert!(until_forced(&ours, Output::SynthFolder));
        assert!(claim(&ours, Output::SynthFolder, true, "t").is_ok());
        assert!(claim(&dir.path().join("new"), Output::SynthFolder, false, "t").is_ok());
    }

    #[test]
    fn a_claimed_output_is_refused_to_a_second_claim_naming_the_first_then_free() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let first = claim(&out, Output::Dataset, false, "tipiano synth --midi").unwrap();
        let err = refused(&out, Output::Dataset, false);
        assert!(
            err.contains("`tipiano synth --midi` (process") && err.contains("is writing"),
            "{err}"
        );
        drop(first);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(names.is_empty(), "the lock file goes with the claim");
        assert!(claim(&out, Output::Dataset, false, "t").is_ok());
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_no_output() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe.svg");
        assert!(
            std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        assert!(refused(&fifo, Output::File, true).contains("not a regular file"));
    }
}
