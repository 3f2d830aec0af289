//! Whole-dataset validation: every table read and checked, then checked against each other.

use crate::PieceId;
use crate::dataset::{Dataset, files};
use crate::mesh::PianoMesh;
use crate::tables::Place;
use crate::tables::splits::Split;
use crate::tables::{boundaries, fingering, metadata, motion, notes, pedal, splits};
use crate::{DataError, Key, Location};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// What a valid dataset holds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DatasetReport {
    /// `dataset.json` name.
    pub name: String,
    /// `dataset.json` source.
    pub source: crate::dataset::DataSource,
    /// Pieces in `metadata.csv`.
    pub pieces: usize,
    /// Total duration of the pieces, hours.
    pub hours: f64,
    /// Notes in `notes.parquet`.
    pub notes: usize,
    /// Notes with a row in `fingering.parquet` (absent when the file is).
    pub fingered_notes: Option<usize>,
    /// Notes with a row in `truth_fingering.parquet` (absent when the file is).
    pub truth_fingered_notes: Option<usize>,
    /// Automatic proposals (`rule`, `model`) of a finger of the other hand than the note's
    /// (`notes.hand`): left for review to correct, not refused.
    pub proposals_of_the_other_hand: usize,
    /// Gestures in `boundaries.parquet` (absent when the file is).
    pub gestures: Option<usize>,
    /// Gestures in `truth_boundaries.parquet` (absent when the file is).
    pub truth_gestures: Option<usize>,
    /// Sustain-pedal events in `pedal.parquet` (absent when the file is).
    pub pedal_events: Option<usize>,
    /// Pieces per split, train / val / test (absent without `splits.csv`).
    pub splits: Option<[usize; 3]>,
    /// Pieces with captured motion, and their frames per hand.
    pub motion_pieces: usize,
    /// Frames per hand over all captured motion.
    pub motion_frames: usize,
    /// Pieces with ground-truth motion.
    pub truth_pieces: usize,
    /// Pieces with a MIDI file.
    pub midi_pieces: usize,
    /// Entries of `prior.parquet` (always 880 when present).
    pub prior_entries: Option<usize>,
    /// Pieces with a per-frame fingering matrix in `frames/`.
    pub frame_fingering_pieces: usize,
    /// The key meshes, when the dataset has them.
    pub piano: Option<MeshReport>,
    /// A prior build's committed pair still waits in `.tipiano-commit/` (a build stopped after
    /// its commit, on a dataset this user cannot write): read there, moved by the next writer.
    pub prior_commit_pending: bool,
    /// Every dataset table of [`crate::tables::ALL`], by file, and whether this dataset has it.
    pub tables: Vec<TablePresence>,
}

/// Whether a dataset has one table of the contract.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TablePresence {
    /// Its file or files ([`crate::tables::TableSpec::file`]).
    pub file: &'static str,
    /// Whether the dataset has it (a per-piece table: its folder).
    pub present: bool,
    /// The command that writes it.
    pub written_by: &'static str,
}

/// The dataset tables of [`crate::tables::ALL`] and whether `dataset` has each; an error for a
/// table every dataset has ([`Place::Dataset`]) that it lacks, naming its writer.
fn tables_of(dataset: &Dataset) -> Result<Vec<TablePresence>, DataError> {
    let mut out = Vec::new();
    for table in &crate::tables::ALL {
        let Some(entry) = table.entry else { continue };
        let path = dataset.root().join(entry);
        let present = path.exists();
        if table.place == Place::Dataset && !present {
            return Err(DataError::invalid(
                &path,
                format!(
                    "is missing: every dataset has it (written by {})",
                    table.written_by
                ),
            ));
        }
        out.push(TablePresence {
            file: table.file,
            present,
            written_by: table.written_by,
        });
    }
    Ok(out)
}

/// The largest audit log read (`audit.jsonl`): a gigabyte is three million decisions, ten
/// reviews of the default corpus's every note.
pub const AUDIT_CAP: crate::input::Cap = crate::input::Cap::mib(1024, "an audit log (audit.jsonl)");

/// The largest JSON description read (`dataset.json`, `prior.json`): 16 MiB; real ones are a
/// few KiB.
pub const JSON_CAP: crate::input::Cap = crate::input::Cap::mib(16, "a JSON description");

/// What a folder of key meshes holds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MeshReport {
    /// Meshes read (always 88 for a readable folder).
    pub keys: usize,
    /// Triangles over all keys.
    pub triangles: usize,
    /// Width from the low edge of A0 to the high edge of C8, metres.
    pub width_m: f32,
    /// Vertical shift applied to put the white tops at z = 0, metres.
    pub z_shift_m: f32,
}

impl MeshReport {
    /// Summarises `piano` (read, so checked, by [`PianoMesh::read_dir`]).
    pub fn of(piano: &PianoMesh) -> MeshReport {
        let keyboard = piano.keyboard();
        let low = keyboard.key(Key::A0).outline.bounds().0.y;
        let high = keyboard.key(Key::C8).outline.bounds().1.y;
        MeshReport {
            keys: piano.keys().len(),
            triangles: piano.keys().iter().map(|m| m.triangles.len()).sum(),
            width_m: high - low,
            z_shift_m: piano.z_shift,
        }
    }
}

/// Reads every table of `dataset`, validates each, and checks them against each other: notes
/// and fingering of known pieces, fingering of known notes, splits covering every piece once,
/// one motion file per piece with the frame count `metadata.csv` gives, key meshes with tops
/// key contact can use ([`PianoMesh::read_dir`]).
pub fn check(dataset: &Dataset) -> Result<DatasetReport, DataError> {
    let tables = tables_of(dataset)?;
    let info = dataset.info();
    let meta_path = dataset.metadata_path();
    let pieces = metadata::read(&meta_path, info.fps)?;
    let frames_of: HashMap<&PieceId, u32> =
        pieces.iter().map(|p| (&p.piece_id, p.n_frames)).collect();

    let notes = notes::read(&dataset.notes_path())?;
    check_known_pieces(&dataset.notes_path(), &notes, |n| &n.piece_id, &frames_of)?;

    check_one_note_per_key(&dataset.notes_path(), &notes)?;
    let (fingered_notes, proposals_of_the_other_hand) =
        check_fingering(&dataset.fingering_path(), &notes)?;
    let (truth_fingered_notes, _) = check_fingering(&dataset.truth_fingering_path(), &notes)?;
    let gestures = optional_rows(
        &dataset.boundaries_path(),
        boundaries::read,
        |g| &g.piece_id,
        &frames_of,
    )?;
    let truth_gestures = optional_rows(
        &dataset.truth_boundaries_path(),
        boundaries::read,
        |g| &g.piece_id,
        &frames_of,
    )?;
    let pedal_events = optional_rows(
        &dataset.pedal_path(),
        pedal::read,
        |e| &e.piece_id,
        &frames_of,
    )?;

    let splits_path = dataset.splits_path();
    let splits = if splits_path.exists() {
        let assignment = splits::read(&splits_path)?;
        for (i, (piece, _)) in assignment.iter().enumerate() {
            if !frames_of.contains_key(piece) {
                return Err(DataError::invalid(
                    &splits_path,
                    format!("piece {piece} is not in metadata.csv"),
                )
                .at(Location::Line(i + 2))
                .in_field("piece_id"));
            }
        }
        let assigned: HashSet<&PieceId> = assignment.iter().map(|(p, _)| p).collect();
        if let Some(missing) = pieces.iter().find(|p| !assigned.contains(&p.piece_id)) {
            return Err(DataError::invalid(
                &splits_path,
                format!("piece {} has no split", missing.piece_id),
            ));
        }
        Some(Split::ALL.map(|s| assignment.iter().filter(|(_, x)| *x == s).count()))
    } else {
        None
    };

    // A prior build stopped after its commit is finished first (it is the new pair), or, on
    // a dataset this user cannot write, read where it waits.
    let parquet = crate::durable::paired::current(dataset.root(), files::PRIOR)?;
    let json = crate::durable::paired::current(dataset.root(), files::PRIOR_JSON)?;
    let prior_commit_pending = crate::durable::paired::pending(dataset.root());
    let prior_entries = if parquet.exists() {
        let entries = crate::tables::prior::read(&parquet)?.len();
        // The table and its description must come from one build.
        let text = crate::input::read_to_string(&json, JSON_CAP)?;
        let description: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
            DataError::invalid(&json, format!("not a prior description: {e}"))
                .at(crate::Location::Line(e.line()))
        })?;
        crate::tables::prior::check_pair(&parquet, &json, &description)?;
        Some(entries)
    } else {
        None
    };
    check_audit_log(&dataset.audit_path())?;
    let frame_fingering_pieces = check_frames_dir(dataset, &frames_of)?;
    let (motion_pieces, motion_frames) = check_motion_dir(dataset, files::MOTION_DIR, &frames_of)?;
    let (truth_pieces, _) = check_motion_dir(dataset, files::TRUTH_DIR, &frames_of)?;
    let midi_pieces = pieces
        .iter()
        .filter(|p| dataset.midi_path(&p.piece_id).is_file())
        .count();
    let piano_dir = dataset.piano_dir();
    let piano = if piano_dir.exists() {
        Some(MeshReport::of(&PianoMesh::read_dir(&piano_dir)?))
    } else {
        None
    };
    Ok(DatasetReport {
        name: info.name.clone(),
        source: info.source,
        pieces: pieces.len(),
        hours: pieces.iter().map(|p| p.duration_s).sum::<f64>() / 3600.0,
        notes: notes.len(),
        fingered_notes,
        truth_fingered_notes,
        proposals_of_the_other_hand,
        gestures,
        truth_gestures,
        pedal_events,
        splits,
        motion_pieces,
        motion_frames,
        truth_pieces,
        midi_pieces,
        prior_entries,
        frame_fingering_pieces,
        piano,
        prior_commit_pending,
        tables,
    })
}

/// The row count of a fingering table at `path` (`None` when absent), every row naming a note
/// of `notes`, and the rows whose finger is of another hand than the note's (`notes.hand`,
/// where known). Such a row is refused unless a program proposed it from the motion (`rule`,
/// `model`: proposals a review is there to correct), whose count is returned.
fn check_fingering(
    path: &Path,
    notes: &[notes::Note],
) -> Result<(Option<usize>, usize), DataError> {
    if !path.exists() {
        return Ok((None, 0));
    }
    let known: HashMap<(&PieceId, u32), &notes::Note> = notes
        .iter()
        .map(|n| ((&n.piece_id, n.note_id), n))
        .collect();
    let rows = fingering::read(path)?;
    let mut proposals_of_the_other_hand = 0;
    for (row, f) in rows.iter().enumerate() {
        let Some(note) = known.get(&(&f.piece_id, f.note_id)) else {
            return Err(DataError::invalid(
                path,
                format!(
                    "note {} of piece {} is not in notes.parquet",
                    f.note_id, f.piece_id
                ),
            )
            .at(Location::Row(row))
            .in_field("note_id"));
        };
        let (Some(hand), Some(fingered)) = (note.hand, f.code.hand()) else {
            continue;
        };
        if hand == fingered {
            continue;
        }
        if matches!(f.source, fingering::Source::Rule | fingering::Source::Model) {
            proposals_of_the_other_hand += 1;
            continue;
        }
        return Err(DataError::invalid(
            path,
            format!(
                "note {} of piece {} ({} at {:.3} s) is the {} hand's in notes.parquet, but its \
                 {} finger {} is the {} hand's: one of the two is wrong",
                f.note_id,
                f.piece_id,
                note.key.name(),
                note.onset_s,
                hand,
                f.source.as_str(),
                f.code.get(),
                fingered
            ),
        )
        .at(Location::Row(row))
        .in_field("code"));
    }
    Ok((Some(rows.len()), proposals_of_the_other_hand))
}

/// Refuses two notes of one key sounding at once in one piece: a piano key cannot, and each
/// would get a finger of its own (a doubled note: `import midi` merges them).
fn check_one_note_per_key(path: &Path, notes: &[notes::Note]) -> Result<(), DataError> {
    let mut order: Vec<usize> = (0..notes.len()).collect();
    order.sort_by(|&a, &b| {
        let (a, b) = (&notes[a], &notes[b]);
        (&a.piece_id, a.key, a.onset_s)
            .partial_cmp(&(&b.piece_id, b.key, b.onset_s))
            .expect("finite onsets")
    });
    for pair in order.windows(2) {
        let (a, b) = (&notes[pair[0]], &notes[pair[1]]);
        if a.piece_id == b.piece_id && a.key == b.key && b.onset_s < a.offset_s {
            return Err(DataError::invalid(
                path,
                format!(
                    "notes {} and {} of piece {} both sound {} at {:.3} s (one from {:.3} to \
                     {:.3} s): a key sounds one note at a time; merge a doubled note or end the \
                     first where the second strikes",
                    a.note_id,
                    b.note_id,
                    a.piece_id,
                    a.key.name(),
                    b.onset_s,
                    a.onset_s,
                    a.offset_s
                ),
            )
            .at(Location::Row(pair[1]))
            .in_field("onset_s"));
        }
    }
    Ok(())
}

/// Refuses a row of `rows` (read from `path`) whose piece is not in `metadata.csv`.
fn check_known_pieces<T>(
    path: &Path,
    rows: &[T],
    piece: impl Fn(&T) -> &PieceId,
    frames_of: &HashMap<&PieceId, u32>,
) -> Result<(), DataError> {
    match rows
        .iter()
        .enumerate()
        .find(|(_, r)| !frames_of.contains_key(piece(r)))
    {
        Some((row, r)) => Err(unknown_piece(path, row, piece(r))),
        None => Ok(()),
    }
}

/// The row count of an optional table (`None` when its file is absent), read with `read` and
/// checked to hold only known pieces.
fn optional_rows<T>(
    path: &Path,
    read: fn(&Path) -> Result<Vec<T>, DataError>,
    piece: impl Fn(&T) -> &PieceId,
    frames_of: &HashMap<&PieceId, u32>,
) -> Result<Option<usize>, DataError> {
    if !path.exists() {
        return Ok(None);
    }
    let rows = read(path)?;
    check_known_pieces(path, &rows, piece, frames_of)?;
    Ok(Some(rows.len()))
}

fn unknown_piece(path: &Path, row: usize, piece: &PieceId) -> DataError {
    DataError::invalid(path, format!("piece {piece} is not in metadata.csv"))
        .at(Location::Row(row))
        .in_field("piece_id")
}

/// Checks `frames/`, if present: each file names a known piece and has its frame count.
fn check_frames_dir(
    dataset: &Dataset,
    frames_of: &HashMap<&PieceId, u32>,
) -> Result<usize, DataError> {
    let dir = dataset.root().join(files::FRAMES_DIR);
    if !dir.exists() {
        return Ok(0);
    }
    let mut count = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .map_err(|e| DataError::file(&dir, e))?
        .collect::<Result<_, _>>()
        .map_err(|e| DataError::file(&dir, e))?;
    entries.sort_by_key(|e| e.path());
    for entry in entries {
        let path = entry.path();
        if path.extension().is_none_or(|e| e != "parquet") {
            continue;
        }
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default();
        let Some(&n) = PieceId::new(stem)
            .ok()
            .and_then(|p| frames_of.get(&p).copied())
            .as_ref()
        else {
            return Err(DataError::invalid(
                &path,
                "fingering frames of a piece that is not in metadata.csv",
            ));
        };
        let rows = crate::tables::frame_fingering::read(&path)?.rows.len();
        if rows != n as usize {
            return Err(DataError::invalid(
                &path,
                format!("{rows} frames, but metadata.csv says {n}"),
            )
            .in_field("frame"));
        }
        count += 1;
    }
    Ok(count)
}

/// Checks a `motion/` or `truth/` folder, if present: one readable file per piece of
/// `metadata.csv`, none for unknown pieces, frame counts as `metadata.csv` says.
fn check_motion_dir(
    dataset: &Dataset,
    dir_name: &str,
    frames_of: &HashMap<&PieceId, u32>,
) -> Result<(usize, usize), DataError> {
    let dir = dataset.root().join(dir_name);
    if !dir.exists() {
        return Ok((0, 0));
    }
    let entries = std::fs::read_dir(&dir).map_err(|e| DataError::file(&dir, e))?;
    for entry in entries {
        let path = entry.map_err(|e| DataError::file(&dir, e))?.path();
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default();
        let is_parquet = path.extension().is_some_and(|e| e == "parquet");
        if is_parquet && !PieceId::new(stem).is_ok_and(|p| frames_of.contains_key(&p)) {
            return Err(DataError::invalid(
                &path,
                "motion of a piece that is not in metadata.csv",
            ));
        }
    }
    let mut pieces: Vec<(&&PieceId, &u32)> = frames_of.iter().collect();
    pieces.sort();
    let mut frames = 0;
    for (piece, &n_frames) in pieces {
        let path = dir.join(format!("{piece}.parquet"));
        if !path.exists() {
            return Err(DataError::invalid(
                &path,
                format!("missing: every piece needs its {dir_name} file"),
            ));
        }
        let motion = motion::read(&path)?;
        if motion.n_frames() != n_frames as usize {
            return Err(DataError::invalid(
                &path,
                format!(
                    "{} frames, but metadata.csv says {n_frames}",
                    motion.n_frames()
                ),
            )
            .in_field("frame"));
        }
        frames += motion.n_frames();
    }
    Ok((frames_of.len(), frames))
}

/// The audit log (`audit.jsonl`, written by `annot apply`): every line a JSON object whose
/// `kind` is `decision`, `commit` or `abort`. Its entries' fields are the annot crate's to
/// check (`annot status` reads them); this catches a log that is not one at all, so that
/// `dataset check` does not pass what `annot status` refuses. A last line a crash cut short
/// (no newline after it) is left to `annot`'s recovery, which removes it.
fn check_audit_log(path: &Path) -> Result<(), DataError> {
    let text = match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        _ => crate::input::read(path, AUDIT_CAP)?,
    };
    let complete = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let text = std::str::from_utf8(&text[..complete])
        .map_err(|_| DataError::invalid(path, "not UTF-8 text"))?;
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at = |message: String| DataError::invalid(path, message).at(Location::Line(i + 1));
        let entry: serde_json::Value =
            serde_json::from_str(line).map_err(|e| at(format!("not an audit entry: {e}")))?;
        match entry.get("kind").and_then(|k| k.as_str()) {
            Some("decision" | "commit" | "abort") => {}
            _ => {
                return Err(at(
                    "not an audit entry: `kind` is not decision, commit or abort".into(),
                )
                .in_field("kind"));
            }
        }
    }
    Ok(())
}
