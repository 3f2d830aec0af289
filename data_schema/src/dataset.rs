//! The dataset directory: where each table lives, and `dataset.json`.
//!
//! ```text
//! DIR/dataset.json            name, schema_version, fps, source, provenance
//! DIR/metadata.csv            one row per piece
//! DIR/splits.csv              piece_id, split (written by `tipiano split`)
//! DIR/piano/0.obj … 87.obj    one mesh per key, FürElise numbering, Y-up
//! DIR/notes.parquet           every note of every piece
//! DIR/fingering.parquet       the finger of every note, with its source and review state
//! DIR/pedal.parquet           sustain-pedal events (MIDI controller 64)
//! DIR/boundaries.parquet      gestures: hand placed on / lifted from the keys
//! DIR/motion/<piece>.parquet  captured joints
//! DIR/truth/<piece>.parquet   ground-truth joints (simulated corpora only)
//! DIR/midi/<piece>.mid        the performance as MIDI
//! ```

use crate::durable::atomic::write_bytes_atomic;
use crate::error::Missing;
use crate::mesh::PianoMesh;
use crate::tables::metadata::{self, PieceMeta};
use crate::tables::motion::{self, Motion};
use crate::tables::splits::{self, Split};
use crate::units::FrameRate;
use crate::{DataError, ErrorKind, Joint, Location, PieceId, SCHEMA_VERSION};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Where a dataset's data came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DataSource {
    /// Tipiano's simulated corpus (has ground truth).
    Simulated,
    /// Imported from the FürElise release.
    Furelise,
    /// Imported from PIG fingering files (notes and fingering, no motion).
    Pig,
    /// Imported from MIDI files (notes only).
    Midi,
}

/// The contents of `dataset.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetInfo {
    /// A human-readable name.
    pub name: String,
    /// The [`SCHEMA_VERSION`] the dataset was written with.
    pub schema_version: u32,
    /// Motion sample rate, exact.
    pub fps: FrameRate,
    /// Where the data came from.
    pub source: DataSource,
    /// How the dataset was made: tool, version, command, seed, original files. Free-form, but
    /// never a wall-clock time, so that the same inputs give the same bytes.
    #[serde(default)]
    pub provenance: BTreeMap<String, serde_json::Value>,
}

impl DatasetInfo {
    /// A description for a new dataset at the current schema version.
    pub fn new(name: &str, fps: FrameRate, source: DataSource) -> DatasetInfo {
        DatasetInfo {
            name: name.to_string(),
            schema_version: SCHEMA_VERSION,
            fps,
            source,
            provenance: BTreeMap::new(),
        }
    }
}

/// File and folder names inside a dataset directory.
pub mod files {
    /// Dataset description.
    pub const DATASET_JSON: &str = "dataset.json";
    /// Per-piece metadata.
    pub const METADATA_CSV: &str = "metadata.csv";
    /// Train / val / test assignment.
    pub const SPLITS_CSV: &str = "splits.csv";
    /// Key meshes.
    pub const PIANO_DIR: &str = "piano";
    /// Notes of all pieces.
    pub const NOTES: &str = "notes.parquet";
    /// Fingering of all notes.
    pub const FINGERING: &str = "fingering.parquet";
    /// Sustain-pedal events.
    pub const PEDAL: &str = "pedal.parquet";
    /// Gesture boundaries.
    pub const BOUNDARIES: &str = "boundaries.parquet";
    /// Ground-truth fingering (simulated corpora): kept apart from `fingering.parquet`, which
    /// annotation rewrites, so that extraction can always be scored against it.
    pub const TRUTH_FINGERING: &str = "truth_fingering.parquet";
    /// Ground-truth gesture boundaries (simulated corpora), apart from detected ones.
    pub const TRUTH_BOUNDARIES: &str = "truth_boundaries.parquet";
    /// Append-only log of every change a review made (JSON lines).
    pub const AUDIT_LOG: &str = "audit.jsonl";
    /// The position prior built from the training split.
    pub const PRIOR: &str = "prior.parquet";
    /// Captured motion, one file per piece.
    pub const MOTION_DIR: &str = "motion";
    /// Ground-truth motion, one file per piece.
    pub const TRUTH_DIR: &str = "truth";
    /// Motion synthesised from the notes (`tipiano synth --midi`), one file per piece: apart
    /// from `motion/`, which is what a capture recorded.
    pub const SYNTHESIZED_DIR: &str = "synthesized";
    /// Per-frame fingering matrices, one file per piece.
    pub const FRAMES_DIR: &str = "frames";
    /// MIDI, one file per piece.
    pub const MIDI_DIR: &str = "midi";
    /// Held by the command changing the annotation tables (see [`crate::durable::lock`]).
    pub const LOCK: &str = ".tipiano.lock";
    /// `prior.json`, the description written together with `prior.parquet`.
    pub const PRIOR_JSON: &str = "prior.json";

    /// A dataset's own files and folders, each with the command that writes it: never an
    /// output a user names, even with `--force` ([`crate::durable::output`]). A name ending in `*` is a
    /// prefix (`prior.*`: the prior's pair and anything a user might call after it; `.tipiano*`:
    /// locks, commits and staging folders).
    pub const OWNED: &[(&str, &str)] = &[
        (
            DATASET_JSON,
            "the command that made the dataset (`tipiano import`, `corpus generate`, `synth --midi`)",
        ),
        (
            METADATA_CSV,
            "the command that made the dataset (`tipiano import`, `corpus generate`, `synth --midi`)",
        ),
        (SPLITS_CSV, "`tipiano split`"),
        (
            PIANO_DIR,
            "`tipiano import` (or `tipiano piano mesh --dataset`)",
        ),
        (NOTES, "`tipiano import`"),
        (PEDAL, "`tipiano import`"),
        (MIDI_DIR, "`tipiano import`"),
        (MOTION_DIR, "`tipiano import` (the captured motion)"),
        (FINGERING, "`tipiano annot extract` and `annot apply`"),
        (BOUNDARIES, "`tipiano annot boundaries`"),
        (AUDIT_LOG, "`tipiano annot apply`"),
        (FRAMES_DIR, "`tipiano annot frames`"),
        (TRUTH_FINGERING, "`tipiano corpus generate`"),
        (TRUTH_BOUNDARIES, "`tipiano corpus generate`"),
        (TRUTH_DIR, "`tipiano corpus generate`"),
        (SYNTHESIZED_DIR, "`tipiano synth --midi`"),
        ("prior.*", "`tipiano prior build`"),
        (".tipiano*", "tipiano itself (locks, commits, staging)"),
    ];

    /// The command that writes the dataset entry `name` (a file or folder directly in the
    /// dataset's folder), if it is one of [`OWNED`].
    pub fn owner(name: &str) -> Option<&'static str> {
        OWNED.iter().find_map(|&(owned, owner)| {
            let hit = match owned.strip_suffix('*') {
                Some(prefix) => name.starts_with(prefix),
                None => name == owned,
            };
            hit.then_some(owner)
        })
    }
}

/// Which motion of a dataset is read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MotionSource {
    /// `motion/` (the captured motion).
    Captured,
    /// `truth/` (simulated ground truth).
    Truth,
    /// `synthesized/` (what `tipiano synth --midi` made of the notes).
    Synthesized,
    /// A folder of `<piece>.parquet` files in the motion layout (a prediction).
    Dir(PathBuf),
}

impl MotionSource {
    /// `captured`, `truth`, `synthesized`, or a folder path.
    pub fn parse(text: &str) -> MotionSource {
        match text {
            "captured" => MotionSource::Captured,
            "truth" => MotionSource::Truth,
            "synthesized" => MotionSource::Synthesized,
            path => MotionSource::Dir(PathBuf::from(path)),
        }
    }

    /// The text [`MotionSource::parse`] reads as this source, for a command to repeat.
    pub fn text(&self) -> String {
        match self {
            MotionSource::Captured => "captured".into(),
            MotionSource::Truth => "truth".into(),
            MotionSource::Synthesized => "synthesized".into(),
            MotionSource::Dir(dir) => dir.display().to_string(),
        }
    }

    /// The file holding `piece`'s motion.
    pub fn path(&self, dataset: &Dataset, piece: &PieceId) -> PathBuf {
        match self {
            MotionSource::Captured => dataset.motion_path(piece),
            MotionSource::Truth => dataset.truth_path(piece),
            MotionSource::Synthesized => dataset.synthesized_path(piece),
            MotionSource::Dir(dir) => dir.join(format!("{piece}.parquet")),
        }
    }

    /// A short name for tables.
    pub fn label(&self) -> String {
        match self {
            MotionSource::Captured => "captured motion".into(),
            MotionSource::Truth => "ground truth".into(),
            MotionSource::Synthesized => "synthesized motion".into(),
            MotionSource::Dir(dir) => dir.display().to_string(),
        }
    }
}

/// Where a dataset's key geometry comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PianoSource {
    /// Its own key meshes, `piano/`.
    Dataset,
    /// It has no `piano/` folder: the standard keyboard stands in, which is right only for a
    /// piano of standard dimensions.
    Standard,
}

/// An open dataset directory.
#[derive(Clone, Debug)]
pub struct Dataset {
    root: PathBuf,
    info: DatasetInfo,
}

impl Dataset {
    /// Starts a new dataset in `root` by writing its `dataset.json`. Refuses a folder that
    /// already holds a dataset: machine output must never replace a dataset (and the reviewed
    /// work in it) by accident.
    pub fn create(root: &Path, info: DatasetInfo) -> Result<Dataset, DataError> {
        let json = root.join(files::DATASET_JSON);
        if json.exists() {
            return Err(DataError::invalid(
                &json,
                "a dataset already exists here; choose another folder",
            ));
        }
        let dataset = Dataset {
            root: root.to_path_buf(),
            info,
        };
        dataset.write_info()?;
        Ok(dataset)
    }

    /// Opens the dataset in `root`, reading and checking its `dataset.json`.
    pub fn open(root: &Path) -> Result<Dataset, DataError> {
        let json = root.join(files::DATASET_JSON);
        if let Err(e) = std::fs::metadata(&json) {
            let kind = if e.kind() == std::io::ErrorKind::NotFound {
                ErrorKind::Invalid("no dataset here (dataset.json is missing)".into())
            } else {
                ErrorKind::Io(e)
            };
            return Err(DataError::file(&json, kind));
        }
        let text = crate::input::read_to_string(&json, crate::validate::JSON_CAP)?;
        let info: DatasetInfo = serde_json::from_str(&text).map_err(|e| {
            DataError::file(&json, ErrorKind::Format(e.to_string())).at(Location::Line(e.line()))
        })?;
        if info.schema_version != SCHEMA_VERSION {
            return Err(DataError::invalid(
                &json,
                format!(
                    "schema version {} is not the {SCHEMA_VERSION} this Tipiano reads",
                    info.schema_version
                ),
            )
            .in_field("schema_version"));
        }
        if info.fps.num == 0 || info.fps.den == 0 {
            return Err(DataError::invalid(&json, "frame rate must be positive").in_field("fps"));
        }
        Ok(Dataset {
            root: root.to_path_buf(),
            info,
        })
    }

    /// Rewrites `dataset.json` atomically.
    pub fn write_info(&self) -> Result<(), DataError> {
        let mut text = serde_json::to_string_pretty(&self.info).expect("dataset info serialises");
        text.push('\n');
        write_bytes_atomic(&self.root.join(files::DATASET_JSON), text.as_bytes())
    }

    /// The dataset's description.
    pub fn info(&self) -> &DatasetInfo {
        &self.info
    }

    /// The dataset's folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `metadata.csv`.
    pub fn metadata_path(&self) -> PathBuf {
        self.root.join(files::METADATA_CSV)
    }

    /// `splits.csv`.
    pub fn splits_path(&self) -> PathBuf {
        self.root.join(files::SPLITS_CSV)
    }

    /// The `piano/` mesh folder.
    pub fn piano_dir(&self) -> PathBuf {
        self.root.join(files::PIANO_DIR)
    }

    /// `notes.parquet`.
    pub fn notes_path(&self) -> PathBuf {
        self.root.join(files::NOTES)
    }

    /// `fingering.parquet`.
    pub fn fingering_path(&self) -> PathBuf {
        self.root.join(files::FINGERING)
    }

    /// `pedal.parquet`.
    pub fn pedal_path(&self) -> PathBuf {
        self.root.join(files::PEDAL)
    }

    /// `boundaries.parquet`.
    pub fn boundaries_path(&self) -> PathBuf {
        self.root.join(files::BOUNDARIES)
    }

    /// `truth_fingering.parquet`.
    pub fn truth_fingering_path(&self) -> PathBuf {
        self.root.join(files::TRUTH_FINGERING)
    }

    /// `truth_boundaries.parquet`.
    pub fn truth_boundaries_path(&self) -> PathBuf {
        self.root.join(files::TRUTH_BOUNDARIES)
    }

    /// `audit.jsonl`.
    pub fn audit_path(&self) -> PathBuf {
        self.root.join(files::AUDIT_LOG)
    }

    /// `prior.parquet`.
    pub fn prior_path(&self) -> PathBuf {
        self.root.join(files::PRIOR)
    }

    /// `motion/<piece>.parquet`.
    pub fn motion_path(&self, piece: &PieceId) -> PathBuf {
        self.root
            .join(files::MOTION_DIR)
            .join(format!("{piece}.parquet"))
    }

    /// `truth/<piece>.parquet`.
    pub fn truth_path(&self, piece: &PieceId) -> PathBuf {
        self.root
            .join(files::TRUTH_DIR)
            .join(format!("{piece}.parquet"))
    }

    /// `synthesized/<piece>.parquet`.
    pub fn synthesized_path(&self, piece: &PieceId) -> PathBuf {
        self.root
            .join(files::SYNTHESIZED_DIR)
            .join(format!("{piece}.parquet"))
    }

    /// `frames/<piece>.parquet`.
    pub fn frames_path(&self, piece: &PieceId) -> PathBuf {
        self.root
            .join(files::FRAMES_DIR)
            .join(format!("{piece}.parquet"))
    }

    /// `midi/<piece>.mid`.
    pub fn midi_path(&self, piece: &PieceId) -> PathBuf {
        self.root.join(files::MIDI_DIR).join(format!("{piece}.mid"))
    }

    /// Whether the dataset has ground-truth motion (`truth/`, simulated corpora).
    pub fn has_truth(&self) -> bool {
        self.root.join(files::TRUTH_DIR).is_dir()
    }

    /// What motion figures are measured against by default: the truth where the dataset has
    /// it, else the captured motion (as the paper did for real capture).
    pub fn reference_motion(&self) -> MotionSource {
        if self.has_truth() {
            MotionSource::Truth
        } else {
            MotionSource::Captured
        }
    }

    /// The pieces of `split` (all pieces when `None`), in `metadata.csv` order. Asking for a
    /// split of a dataset without `splits.csv` is a [`Missing::Splits`] error.
    pub fn pieces(&self, split: Option<Split>) -> Result<Vec<PieceMeta>, DataError> {
        let pieces = metadata::read(&self.metadata_path(), self.info.fps)?;
        let Some(split) = split else {
            return Ok(pieces);
        };
        let path = self.splits_path();
        if !path.exists() {
            return Err(DataError::missing(
                &path,
                Missing::Splits,
                format!("no splits.csv, so no `{split}` split"),
            ));
        }
        let of: HashMap<PieceId, Split> = splits::read(&path)?.into_iter().collect();
        Ok(pieces
            .into_iter()
            .filter(|p| of.get(&p.piece_id) == Some(&split))
            .collect())
    }

    /// Reads `joints` of `piece`'s motion from `source`, refusing a file whose frame count is
    /// not the one `metadata.csv` gives: every reader of motion agrees on what a piece's
    /// motion file is.
    pub fn read_motion(
        &self,
        source: &MotionSource,
        piece: &PieceMeta,
        joints: &[Joint],
    ) -> Result<Motion, DataError> {
        let path = self.motion_file(source, piece)?;
        self.frames_checked(&path, piece, motion::read_joints(&path, joints)?)
    }

    /// `piece`'s captured motion, whose bones are the pianist's, read at most once: borrowed
    /// from `held` (motions the caller has read, with their sources) where one of them is it,
    /// else read (all 21 joints) where the dataset has it, else `None`.
    pub fn captured_beside<'a>(
        &self,
        piece: &PieceMeta,
        held: &[(&MotionSource, &'a Motion)],
    ) -> Result<Option<Cow<'a, Motion>>, DataError> {
        if let Some((_, motion)) = held
            .iter()
            .find(|(source, _)| matches!(source, MotionSource::Captured))
        {
            return Ok(Some(Cow::Borrowed(*motion)));
        }
        if !MotionSource::Captured.path(self, &piece.piece_id).exists() {
            return Ok(None);
        }
        let all: Vec<Joint> = Joint::all().collect();
        let read = self.read_motion(&MotionSource::Captured, piece, &all)?;
        Ok(Some(Cow::Owned(read)))
    }

    /// [`Dataset::read_motion`] of every joint the file has.
    pub fn read_whole_motion(
        &self,
        source: &MotionSource,
        piece: &PieceMeta,
    ) -> Result<Motion, DataError> {
        let path = self.motion_file(source, piece)?;
        self.frames_checked(&path, piece, motion::read(&path)?)
    }

    /// The file of `piece`'s motion from `source`, which must exist; where it does not, the
    /// error says which motion the dataset has instead (a `synth --midi` dataset has no
    /// captured motion, only `synthesized/`).
    fn motion_file(&self, source: &MotionSource, piece: &PieceMeta) -> Result<PathBuf, DataError> {
        let path = source.path(self, &piece.piece_id);
        // A folder of the user's own: the system's own words say what is wrong.
        if path.exists() || matches!(source, MotionSource::Dir(_)) {
            return Ok(path);
        }
        let other = [
            (MotionSource::Captured, "captured"),
            (MotionSource::Truth, "truth"),
            (MotionSource::Synthesized, "synthesized"),
        ]
        .into_iter()
        .find(|(s, _)| s != source && s.path(self, &piece.piece_id).exists());
        let instead = match other {
            Some((_, name)) => format!("; it has {name} motion of the piece: read that"),
            None => String::new(),
        };
        let error = DataError::invalid(
            &path,
            format!(
                "the dataset has no {} of piece {} (the file is missing){instead}",
                source.label(),
                piece.piece_id
            ),
        );
        Err(match other {
            Some(_) => error.decided_by(crate::Setting::Motion),
            None => error,
        })
    }

    /// `motion`, read from `path`, refused unless it has the frames `metadata.csv` gives.
    fn frames_checked(
        &self,
        path: &Path,
        piece: &PieceMeta,
        motion: Motion,
    ) -> Result<Motion, DataError> {
        if motion.n_frames() != piece.n_frames as usize {
            return Err(DataError::invalid(
                path,
                format!(
                    "{} frames, but metadata.csv says {} for piece {}",
                    motion.n_frames(),
                    piece.n_frames,
                    piece.piece_id
                ),
            )
            .in_field("frame"));
        }
        Ok(motion)
    }

    /// The dataset's key meshes (`piano/`), or the standard ones when it has none — a
    /// fallback that reports using it say out loud ([`Dataset::piano_source`]).
    pub fn piano(&self) -> Result<PianoMesh, DataError> {
        match self.piano_source() {
            PianoSource::Dataset => PianoMesh::read_dir(&self.piano_dir()),
            PianoSource::Standard => Ok(PianoMesh::standard()),
        }
    }

    /// Where [`Dataset::piano`] takes the key geometry from.
    pub fn piano_source(&self) -> PianoSource {
        if self.piano_dir().exists() {
            PianoSource::Dataset
        } else {
            PianoSource::Standard
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dataset_json_round_trips_and_is_never_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        let mut info = DatasetInfo::new("tiny", FrameRate::FURELISE, DataSource::Simulated);
        info.provenance.insert("seed".into(), 7.into());
        Dataset::create(dir.path(), info.clone()).unwrap();
        let text = std::fs::read_to_string(dir.path().join("dataset.json")).unwrap();
        assert!(text.contains("\"source\": \"simulated\""), "{text}");
        assert!(text.contains("\"num\": 60000"), "{text}");
        assert_eq!(Dataset::open(dir.path()).unwrap().info(), &info);
        let err = Dataset::create(dir.path(), info).unwrap_err();
        assert!(err.to_string().contains("already exists"), "{err}");
    }

    #[test]
    fn bad_dataset_json_names_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dataset.json");
        std::fs::write(
            &path,
            "{\n  \"name\": \"x\",\n  \"schema_version\": 1,\n  \"fps\": 59.94\n}",
        )
        .unwrap();
        let err = Dataset::open(dir.path()).unwrap_err();
        assert_eq!(err.location, Some(Location::Line(4)), "{err}");
        let err = Dataset::open(&dir.path().join("nowhere")).unwrap_err();
        assert!(err.to_string().contains("dataset.json is missing"), "{err}");
    }
}
