//! Where `synth`'s motion waits until the run has succeeded: a hidden folder beside the output
//! ([`data_schema::durable::staging::folder_beside`]) holding the last sub-stage's files and, with
//! `--keep-stages`, a folder per earlier sub-stage under `stages/`, all moved into the output
//! by renames at the end ([`Staging::publish`]); on any error the output is untouched.
//! Nothing else is written: every sub-stage is scored from memory ([`crate::score`]).

use crate::SubStage;
use data_schema::DataError;
use data_schema::durable::staging::StagingFolder;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::{self, Motion};
use std::path::{Path, PathBuf};

/// The folder of the output that holds the earlier sub-stages' motion, one folder each
/// ([`SubStage::folder`]), with `--keep-stages`.
pub const STAGES_DIR: &str = "stages";

/// What a pass of the cascade writes, and where it waits meanwhile.
pub(crate) struct Staging {
    /// `None` for a pass whose motion is scored only (the annotated pass beside a fingering
    /// method's, [`crate::run`]).
    dir: Option<StagingFolder>,
    /// The sub-stage whose motion is the output.
    last: SubStage,
    /// Whether the earlier sub-stages are written too.
    keep_stages: bool,
}

impl Staging {
    /// A pass that writes `last`, and with `keep_stages` every earlier sub-stage, into a
    /// hidden folder beside `out`.
    pub(crate) fn beside(out: &Path, last: SubStage, keep_stages: bool) -> Result<Self, DataError> {
        Ok(Staging {
            dir: Some(data_schema::durable::staging::folder_beside(
                out,
                ".tipiano-synth-",
            )?),
            last,
            keep_stages,
        })
    }

    /// A pass that writes nothing.
    pub(crate) fn nothing(last: SubStage) -> Self {
        Staging {
            dir: None,
            last,
            keep_stages: false,
        }
    }

    /// The folder `sub`'s files wait in, where they are written at all.
    fn folder(&self, sub: SubStage) -> Option<PathBuf> {
        let dir = self.dir.as_ref()?.path();
        if sub == self.last {
            Some(dir.join("output"))
        } else if self.keep_stages {
            Some(dir.join(STAGES_DIR).join(sub.folder()))
        } else {
            None
        }
    }

    /// Writes `motion`, `piece`'s motion of `sub`, where the pass keeps it.
    pub(crate) fn keep(
        &self,
        sub: SubStage,
        piece: &PieceMeta,
        motion: &Motion,
    ) -> Result<(), DataError> {
        match self.folder(sub) {
            Some(folder) => {
                motion::write(&folder.join(format!("{}.parquet", piece.piece_id)), motion)
            }
            None => Ok(()),
        }
    }

    /// Moves the output's files into `out`, each by one rename, and the kept sub-stages'
    /// folder to `out/stages`; a `stages/` an earlier run left in `out` goes with the staging
    /// folder, since it no longer describes the motion beside it.
    pub(crate) fn publish(&self, out: &Path) -> Result<(), DataError> {
        let Some(dir) = &self.dir else {
            return Ok(());
        };
        data_schema::durable::atomic::create_folder(out)?;
        let staged = dir.path().join("output");
        dir.finish(|dir| {
            let entries = std::fs::read_dir(&staged).map_err(|e| DataError::file(&staged, e))?;
            for entry in entries {
                let entry = entry.map_err(|e| DataError::file(&staged, e))?;
                let to = out.join(entry.file_name());
                std::fs::rename(entry.path(), &to).map_err(|e| DataError::file(&to, e))?;
            }
            let stages = out.join(STAGES_DIR);
            if stages.exists() {
                let old = dir.join("replaced-stages");
                std::fs::rename(&stages, &old).map_err(|e| DataError::file(&stages, e))?;
            }
            let kept = dir.join(STAGES_DIR);
            // Stage 1 alone has no earlier sub-stage to keep.
            if kept.exists() {
                std::fs::rename(&kept, &stages).map_err(|e| DataError::file(&stages, e))?;
            }
            Ok(())
        })
    }
}
