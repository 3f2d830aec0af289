//! `metadata.csv`: one row per piece.

use super::csv_io;
use super::{ColumnSpec, col};
use crate::DataError;
use crate::PieceId;
use crate::units::FrameRate;
use std::fmt;
use std::path::Path;

/// The columns of `metadata.csv`.
pub const COLUMNS: [ColumnSpec; 8] = [
    col(
        "piece_id",
        "text",
        false,
        "piece identifier, also the name of its motion and MIDI files",
    ),
    col("title", "text", false, "title of the piece"),
    col("composer", "text", false, "composer"),
    col(
        "period",
        "text",
        false,
        "Baroque | Classical | Romantic | Impressionist | Modern | Contemporary | Jazz",
    ),
    col(
        "difficulty",
        "integer",
        false,
        "Henle difficulty level 1..=9",
    ),
    col("pianist_id", "text", false, "who performed it"),
    col(
        "duration_s",
        "decimal",
        false,
        "length of the recording in seconds",
    ),
    col(
        "n_frames",
        "integer",
        false,
        "motion frames: those sampled before duration_s at the dataset's fps",
    ),
];

/// Musical period of a piece, the split's secondary stratum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Period {
    /// c. 1600–1750.
    Baroque,
    /// c. 1750–1820.
    Classical,
    /// c. 1820–1900.
    Romantic,
    /// c. 1890–1930.
    Impressionist,
    /// c. 1900–1975.
    Modern,
    /// Since c. 1975.
    Contemporary,
    /// Jazz.
    Jazz,
}

impl Period {
    /// All seven, in historical order.
    pub const ALL: [Period; 7] = [
        Period::Baroque,
        Period::Classical,
        Period::Romantic,
        Period::Impressionist,
        Period::Modern,
        Period::Contemporary,
        Period::Jazz,
    ];

    /// Parses a period name, in any case.
    pub fn parse(text: &str) -> Option<Period> {
        Period::ALL
            .into_iter()
            .find(|p| p.to_string().eq_ignore_ascii_case(text.trim()))
    }
}

impl fmt::Display for Period {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// Henle difficulty level, 1 (easiest) to 9: the split's primary stratum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Difficulty(u8);

impl Difficulty {
    /// The level, if it is 1..=9.
    pub fn new(level: u8) -> Option<Difficulty> {
        (1..=9).contains(&level).then_some(Difficulty(level))
    }

    /// 1..=9.
    pub fn level(self) -> u8 {
        self.0
    }
}

/// One piece.
#[derive(Clone, Debug, PartialEq)]
pub struct PieceMeta {
    /// Identifier.
    pub piece_id: PieceId,
    /// Title.
    pub title: String,
    /// Composer.
    pub composer: String,
    /// Period.
    pub period: Period,
    /// Henle level.
    pub difficulty: Difficulty,
    /// Performer.
    pub pianist_id: String,
    /// Recording length, seconds.
    pub duration_s: f64,
    /// Motion frames.
    pub n_frames: u32,
}

/// Writes `pieces` to `path` atomically.
pub fn write(path: &Path, pieces: &[PieceMeta]) -> Result<(), DataError> {
    let header = COLUMNS.map(|c| c.name);
    csv_io::write(
        path,
        &header,
        pieces.iter().map(|p| {
            vec![
                p.piece_id.to_string(),
                p.title.clone(),
                p.composer.clone(),
                p.period.to_string(),
                p.difficulty.level().to_string(),
                p.pianist_id.clone(),
                format!("{:.3}", p.duration_s),
                p.n_frames.to_string(),
            ]
        }),
    )
}

/// Reads and validates `path`: every column present, known periods, levels 1..=9, positive
/// durations, `n_frames` matching the duration at `fps` (within one frame, for rounding of
/// The `period` and `difficulty` cells of `record` (line `line` of `t`), checked: a known
/// period, a Henle level 1..=9. Shared by `metadata.csv` and the importers' per-piece files.
pub fn period_and_difficulty(
    t: &csv_io::CsvTable,
    line: usize,
    record: &csv::StringRecord,
) -> Result<(Period, Difficulty), DataError> {
    let period_text = t.field(record, "period");
    let period = Period::parse(period_text).ok_or_else(|| {
        let known: Vec<String> = Period::ALL.iter().map(|p| p.to_string()).collect();
        t.error(
            line,
            "period",
            format!("`{period_text}` is not one of {}", known.join(", ")),
        )
    })?;
    let level: u8 = t.parse(line, record, "difficulty", "a Henle level 1..=9")?;
    let difficulty = Difficulty::new(level).ok_or_else(|| {
        t.error(
            line,
            "difficulty",
            format!("{level} is not a Henle level 1..=9"),
        )
    })?;
    Ok((period, difficulty))
}

/// the written duration), unique piece ids.
pub fn read(path: &Path, fps: FrameRate) -> Result<Vec<PieceMeta>, DataError> {
    let t = csv_io::read(path, &COLUMNS.map(|c| c.name))?;
    let mut pieces: Vec<PieceMeta> = Vec::with_capacity(t.records.len());
    for (line, r) in &t.records {
        let line = *line;
        let piece_id =
            PieceId::new(t.field(r, "piece_id")).map_err(|m| t.error(line, "piece_id", m))?;
        if pieces.iter().any(|p| p.piece_id == piece_id) {
            return Err(t.error(line, "piece_id", format!("piece {piece_id} appears twice")));
        }
        let text = |name: &str| -> Result<String, DataError> {
            let value = t.field(r, name);
            if value.is_empty() {
                Err(t.error(line, name, "missing value"))
            } else {
                Ok(value.to_string())
            }
        };
        let (period, difficulty) = period_and_difficulty(&t, line, r)?;
        let duration_s: f64 = t.parse(line, r, "duration_s", "a number of seconds")?;
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(t.error(
                line,
                "duration_s",
                format!("{duration_s} is not a positive duration"),
            ));
        }
        let n_frames: u32 = t.parse(line, r, "n_frames", "a frame count")?;
        let expected = fps.frames_in(duration_s);
        if n_frames.abs_diff(expected) > 1 {
            return Err(t.error(
                line,
                "n_frames",
                format!(
                    "{n_frames} frames do not fit {duration_s} s at {fps} ({expected} expected)"
                ),
            ));
        }
        pieces.push(PieceMeta {
            title: text("title")?,
            composer: text("composer")?,
            pianist_id: text("pianist_id")?,
            piece_id,
            period,
            difficulty,
            duration_s,
            n_frames,
        });
    }
    Ok(pieces)
}
