//! Building a dataset so that an interrupted run leaves nothing half-written: everything goes
//! into a hidden folder beside the destination, renamed into place only once complete.

use crate::DataError;
use crate::dataset::{Dataset, DatasetInfo};
use std::path::{Path, PathBuf};

/// Creates the dataset `out` (a new folder, or an empty one) with `info`, filled by `build`,
/// for `command` (named to a second command asked to write `out` meanwhile,
/// [`crate::durable::output::claim`]). On any error the destination is untouched and the staging folder
/// removed.
pub fn build_dataset<T>(
    out: &Path,
    command: &str,
    info: DatasetInfo,
    build: impl FnOnce(&Dataset) -> Result<T, DataError>,
) -> Result<T, DataError> {
    let _claim = crate::durable::output::claim(
        out,
        crate::durable::output::Output::Dataset,
        false,
        command,
    )?;
    let staging = folder_beside(out, ".tipiano-staging-")?;
    let dataset = Dataset::create(staging.path(), info)?;
    let result = build(&dataset)?;
    staging.finish(|staged| {
        if out.exists() {
            std::fs::remove_dir(out).map_err(|e| DataError::file(out, e))?;
        }
        std::fs::rename(staged, out).map_err(|e| DataError::file(out, e))
    })?;
    Ok(result)
}

/// A hidden staging folder ([`folder_beside`]): removed when dropped, or by a signal that ends
/// the process ([`crate::durable::signals`]), unless its content was moved into place by
/// [`StagingFolder::finish`].
#[derive(Debug)]
pub struct StagingFolder {
    // Declared first, so it is forgotten before the folder goes.
    in_progress: crate::durable::signals::InProgress,
    dir: tempfile::TempDir,
}

impl StagingFolder {
    /// The folder.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Runs `publish` — the renames that move the folder, or what it holds, into place — so
    /// that a signal cannot remove the folder half-way through them.
    pub fn finish<T>(&self, publish: impl FnOnce(&Path) -> T) -> T {
        self.in_progress.finish(|| publish(self.dir.path()))
    }
}

/// A hidden folder named `prefix…` in the folder that is to hold `out` (created if need be),
/// so that what is staged in it reaches `out` by renames; removed when dropped. It gets what
/// `mkdir` gives (the umask applies), not the owner-only mode of temporary folders: a folder
/// renamed from it, or into `out`, must stay readable by the rest of a lab. Such folders left
/// by a run killed with SIGKILL are removed here ([`crate::durable::leftovers`]).
pub fn folder_beside(out: &Path, prefix: &str) -> Result<StagingFolder, DataError> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    crate::durable::atomic::create_folder(&parent)?;
    // A killed run's staging folder of this kind goes first.
    crate::durable::leftovers::sweep(&parent, prefix, "");
    let mut builder = tempfile::Builder::new();
    let tagged = format!("{prefix}{}", crate::durable::leftovers::tag());
    builder.prefix(&tagged);
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o777));
    let (dir, in_progress) = crate::durable::signals::InProgress::make(|| {
        builder
            .tempdir_in(&parent)
            .map_err(|e| DataError::file(&parent, e))
    })?;
    Ok(StagingFolder { in_progress, dir })
}

/// A piece id from a file name: its stem with anything outside `A-Z a-z 0-9 _ - .` replaced by
/// `_`, made unique among `taken` with a numeric suffix.
pub fn piece_id_for(path: &Path, taken: &mut std::collections::HashSet<String>) -> crate::PieceId {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut base: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .take(56)
        .collect();
    base = base.trim_start_matches('.').to_string();
    if base.is_empty() {
        base = "piece".into();
    }
    let mut id = base.clone();
    let mut n = 2;
    while !taken.insert(id.clone()) {
        id = format!("{base}-{n}");
        n += 1;
    }
    crate::PieceId::new(&id).expect("sanitised ids are valid")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::FrameRate;

    #[cfg(unix)]
    #[test]
    fn a_built_dataset_folder_gets_the_mode_of_any_new_folder() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        let ordinary = dir.path().join("ordinary");
        std::fs::create_dir(&ordinary).unwrap();
        let out = dir.path().join("dataset");
        let info = DatasetInfo::new("t", FrameRate::FURELISE, crate::dataset::DataSource::Midi);
        build_dataset(&out, "test", info, |_| Ok(())).unwrap();
        assert_eq!(mode(&out), mode(&ordinary));
        assert_eq!(
            mode(&out.join("dataset.json")),
            mode(&ordinary) & 0o666,
            "dataset.json as any new file"
        );
    }
}
