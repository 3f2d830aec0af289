//! Importers: real files into the dataset layout, all or nothing.

use crate::{midi, pig};
use data_schema::DataError;
use data_schema::FingeringCode;
use data_schema::PieceId;
use data_schema::dataset::{DataSource, DatasetInfo};
use data_schema::durable::staging::{build_dataset, piece_id_for};
use data_schema::tables::csv_io;
use data_schema::tables::fingering::{self, NoteFingering};
use data_schema::tables::metadata::{self, Difficulty, Period, PieceMeta};
use data_schema::tables::notes::{self, Note};
use data_schema::tables::pedal;
use data_schema::units::FrameRate;
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

/// What files tell nobody: each imported piece's period and difficulty.
#[derive(Clone, Debug)]
pub enum ImportMeta {
    /// One period and difficulty for every piece (`--period`, `--difficulty`).
    Same {
        /// Musical period.
        period: Period,
        /// Henle level.
        difficulty: Difficulty,
    },
    /// Per piece, from a CSV file (`--pieces-meta`).
    PerPiece(PiecesMeta),
}

/// A `piece_id, period, difficulty` CSV file, read and checked: known periods, Henle levels
/// 1..=9, each piece once.
#[derive(Clone, Debug)]
pub struct PiecesMeta {
    path: PathBuf,
    of: BTreeMap<String, (Period, Difficulty)>,
}

/// The columns of a `--pieces-meta` file.
pub const PIECES_META_COLUMNS: [&str; 3] = ["piece_id", "period", "difficulty"];

impl PiecesMeta {
    /// Reads `path`; every problem names its line and field.
    pub fn read(path: &Path) -> Result<PiecesMeta, DataError> {
        let table = csv_io::read(path, &PIECES_META_COLUMNS)?;
        let mut of = BTreeMap::new();
        let mut first_line = BTreeMap::new();
        for (line, record) in &table.records {
            let line = *line;
            let id = table.field(record, "piece_id");
            PieceId::new(id).map_err(|m| table.error(line, "piece_id", m))?;
            let (period, difficulty) = metadata::period_and_difficulty(&table, line, record)?;
            if let Some(first) = first_line.insert(id.to_string(), line) {
                return Err(table.error(
                    line,
                    "piece_id",
                    format!("piece {id} is also on line {first}"),
                ));
            }
            of.insert(id.to_string(), (period, difficulty));
        }
        Ok(PiecesMeta {
            path: path.to_path_buf(),
            of,
        })
    }
}

impl ImportMeta {
    /// The period and difficulty of `piece`; a piece the CSV file does not cover is an error
    /// naming both.
    pub fn of(&self, piece: &PieceId) -> Result<(Period, Difficulty), DataError> {
        match self {
            ImportMeta::Same { period, difficulty } => Ok((*period, *difficulty)),
            ImportMeta::PerPiece(meta) => meta.of.get(piece.as_str()).copied().ok_or_else(|| {
                DataError::invalid(
                    &meta.path,
                    format!("has no row for piece {piece}: every imported piece needs one"),
                )
                .in_field("piece_id")
            }),
        }
    }
}

/// What an import wrote.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImportSummary {
    /// Pieces (one per file).
    pub pieces: usize,
    /// Notes over all pieces.
    pub notes: usize,
    /// Sustain-pedal events (MIDI only).
    pub pedal_events: usize,
    /// Notes the MIDI files held that the keyboard could not take as they were.
    pub skipped: midi::Skipped,
    /// Where the MIDI files' notes got their hands (`None` for PIG files, whose every note has
    /// its hand).
    pub hands: Option<midi::HandCounts>,
}

fn info(source: DataSource, files: &[PathBuf]) -> DatasetInfo {
    let mut info = DatasetInfo::new(
        &format!("{source:?} import").to_lowercase(),
        FrameRate::FURELISE,
        source,
    );
    info.provenance.insert(
        "importer".into(),
        format!("tipiano {}", env!("CARGO_PKG_VERSION")).into(),
    );
    info.provenance.insert(
        "files".into(),
        files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .into(),
    );
    info
}

fn piece_meta(
    id: &PieceId,
    path: &Path,
    meta: &ImportMeta,
    end_s: f64,
) -> Result<PieceMeta, DataError> {
    let duration_s = data_schema::units::round_to_ms(end_s + 1.0);
    let (period, difficulty) = meta.of(id)?;
    Ok(PieceMeta {
        piece_id: id.clone(),
        title: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| id.to_string()),
        composer: "unknown".into(),
        period,
        difficulty,
        pianist_id: "unknown".into(),
        duration_s,
        n_frames: FrameRate::FURELISE.frames_in(duration_s),
    })
}

/// Writes the tables every MIDI-based import has (metadata, notes, pedal) and sums them up.
pub(crate) fn write_performances(
    dataset: &data_schema::dataset::Dataset,
    metas: &[PieceMeta],
    all_notes: &[Note],
    events: &[pedal::PedalEvent],
    skipped: midi::Skipped,
    hands: midi::HandCounts,
) -> Result<ImportSummary, DataError> {
    metadata::write(&dataset.metadata_path(), metas)?;
    notes::write(&dataset.notes_path(), all_notes)?;
    pedal::write(&dataset.pedal_path(), events)?;
    Ok(ImportSummary {
        pieces: metas.len(),
        notes: all_notes.len(),
        pedal_events: events.len(),
        skipped,
        hands: Some(hands),
    })
}

/// `tipiano import midi`: notes (hands from track names), the sustain pedal, and a copy of each
/// file as `midi/<piece>.mid`.
pub fn import_midi(
    files: &[PathBuf],
    out: &Path,
    meta: &ImportMeta,
) -> Result<ImportSummary, DataError> {
    // Read everything first: a bad file must stop the import before anything is written.
    let performances = read_midi(files)?;
    build_dataset(
        out,
        "tipiano import midi",
        info(DataSource::Midi, files),
        |dataset| write_midi(dataset, files, &performances, meta),
    )
}

/// Every file of `files` read as a performance, or the first one's error.
pub fn read_midi(files: &[PathBuf]) -> Result<Vec<midi::MidiPerformance>, DataError> {
    files.iter().map(|f| midi::read(f)).collect()
}

/// Writes `performances` (read from `files`) into the new `dataset` as [`import_midi`] does:
/// for a command that builds a dataset of its own around them (`synth --midi`).
pub fn write_midi(
    dataset: &data_schema::dataset::Dataset,
    files: &[PathBuf],
    performances: &[midi::MidiPerformance],
    meta: &ImportMeta,
) -> Result<ImportSummary, DataError> {
    let mut taken = HashSet::new();
    let (mut metas, mut all_notes, mut events) = (Vec::new(), Vec::new(), Vec::new());
    let mut skipped = midi::Skipped::default();
    let mut hands = midi::HandCounts::default();
    for (path, perf) in files.iter().zip(performances) {
        let id = piece_id_for(path, &mut taken);
        let end = perf.notes.iter().map(|n| n.offset_s).fold(0.0, f64::max);
        metas.push(piece_meta(&id, path, meta, end)?);
        all_notes.extend(perf.note_rows(&id));
        events.extend(perf.pedal_rows(&id));
        skipped.add(perf.skipped);
        hands.add(perf.hand_counts());
        let bytes = data_schema::input::read(path, midi::CAP)?;
        data_schema::durable::atomic::write_bytes_atomic(&dataset.midi_path(&id), &bytes)?;
    }
    write_performances(dataset, &metas, &all_notes, &events, skipped, hands)
}

/// `tipiano import pig`: notes and their expert fingering (`source = truth`). A substitution
/// keeps the pressing finger as the note's code and the finger that takes over in `reason`
/// (`substitution:<code>`), so nothing of the file is lost.
pub fn import_pig(
    files: &[PathBuf],
    out: &Path,
    meta: &ImportMeta,
) -> Result<ImportSummary, DataError> {
    let parsed: Vec<Vec<pig::PigNote>> = files
        .iter()
        .map(|f| pig::read(f))
        .collect::<Result<_, _>>()?;
    build_dataset(
        out,
        "tipiano import pig",
        info(DataSource::Pig, files),
        |dataset| {
            let mut taken = HashSet::new();
            let (mut metas, mut all_notes, mut all_fingering) =
                (Vec::new(), Vec::new(), Vec::new());
            for (path, file) in files.iter().zip(&parsed) {
                let id = piece_id_for(path, &mut taken);
                let mut order: Vec<&pig::PigNote> = file.iter().collect();
                order.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
                let end = order.iter().map(|n| n.offset_s).fold(0.0, f64::max);
                metas.push(piece_meta(&id, path, meta, end)?);
                for (i, n) in order.iter().enumerate() {
                    all_notes.push(Note {
                        piece_id: id.clone(),
                        note_id: i as u32,
                        onset_s: n.onset_s,
                        offset_s: n.offset_s,
                        key: n.key,
                        velocity: n.onset_velocity.max(1),
                        hand: Some(n.hand),
                    });
                    let mut fingering = NoteFingering::truth(
                        id.clone(),
                        i as u32,
                        FingeringCode::of(n.hand, n.finger),
                    );
                    fingering.reason = n
                        .substitute
                        .map(|s| format!("substitution:{}", FingeringCode::of(n.hand, s).get()));
                    all_fingering.push(fingering);
                }
            }
            metadata::write(&dataset.metadata_path(), &metas)?;
            notes::write(&dataset.notes_path(), &all_notes)?;
            fingering::write(&dataset.fingering_path(), &all_fingering)?;
            Ok(ImportSummary {
                pieces: metas.len(),
                notes: all_notes.len(),
                pedal_events: 0,
                skipped: midi::Skipped::default(),
                hands: None,
            })
        },
    )
}

/// `tipiano export pig`: one piece's notes and fingering as a PIG file, written atomically.
/// Every note needs a finger: a note without one (code 0, or no fingering row) is an error
/// naming it, since PIG has no way to say "unknown".
pub fn export_pig(
    dataset: &data_schema::dataset::Dataset,
    piece: &PieceId,
    out: &Path,
) -> Result<usize, DataError> {
    let all = notes::read(&dataset.notes_path())?;
    let mut mine: Vec<&Note> = all.iter().filter(|n| &n.piece_id == piece).collect();
    if mine.is_empty() {
        return Err(DataError::invalid(
            dataset.notes_path(),
            format!("piece {piece} has no notes"),
        ));
    }
    mine.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
    let path = dataset.fingering_path();
    let rows = fingering::read(&path)?;
    let by_note: std::collections::HashMap<u32, &NoteFingering> = rows
        .iter()
        .filter(|f| &f.piece_id == piece)
        .map(|f| (f.note_id, f))
        .collect();
    let mut text = String::from(pig::HEADER);
    text.push('\n');
    for n in &mine {
        let f = by_note.get(&n.note_id).copied();
        let (hand, finger) = f.and_then(|f| f.code.assignment()).ok_or_else(|| {
            DataError::invalid(
                &path,
                format!(
                    "note {} of piece {piece} has no finger; PIG needs one for every note",
                    n.note_id
                ),
            )
            .in_field("code")
        })?;
        let substitute = f
            .and_then(|f| f.reason.as_deref())
            .and_then(|r| r.strip_prefix("substitution:"))
            .and_then(|c| c.parse::<i64>().ok())
            .and_then(FingeringCode::new)
            .and_then(|c| c.finger());
        // Sharps for black keys (the notes table keeps keys, not spellings); the offset
        // velocity, which Tipiano does not keep, as 80, the value Beringer's files use.
        text.push_str(&pig::line(&pig::PigNote {
            id: n.note_id.to_string(),
            onset_s: n.onset_s,
            offset_s: n.offset_s,
            key: n.key,
            spelled: n.key.name(),
            onset_velocity: n.velocity,
            offset_velocity: 80,
            hand,
            finger,
            substitute,
        }));
        text.push('\n');
    }
    data_schema::durable::atomic::write_bytes_atomic(out, text.as_bytes())?;
    Ok(mine.len())
}
