//! `splits.csv`: which pieces train, validate and test. Written by `tipiano split`.

use super::csv_io;
use super::{ColumnSpec, col};
use crate::DataError;
use crate::PieceId;
use std::fmt;
use std::path::Path;

/// The columns of `splits.csv`.
pub const COLUMNS: [ColumnSpec; 2] = [
    col("piece_id", "text", false, "piece (see metadata.csv)"),
    col("split", "text", false, "train | val | test"),
];

/// A split of the corpus.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Split {
    /// Training pieces: the only ones priors and models may learn from.
    Train,
    /// Validation pieces.
    Val,
    /// Test pieces.
    Test,
}

impl Split {
    /// All three.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];

    /// Parses `train`, `val` or `test`.
    pub fn parse(text: &str) -> Option<Split> {
        Split::ALL.into_iter().find(|s| s.to_string() == text)
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        })
    }
}

/// Writes the assignment atomically.
pub fn write(path: &Path, splits: &[(PieceId, Split)]) -> Result<(), DataError> {
    csv_io::write(
        path,
        &COLUMNS.map(|c| c.name),
        splits
            .iter()
            .map(|(p, s)| vec![p.to_string(), s.to_string()]),
    )
}

/// Reads and validates `path`: known splits, each piece once.
pub fn read(path: &Path) -> Result<Vec<(PieceId, Split)>, DataError> {
    let t = csv_io::read(path, &COLUMNS.map(|c| c.name))?;
    let mut splits: Vec<(PieceId, Split)> = Vec::with_capacity(t.records.len());
    for (line, r) in &t.records {
        let piece =
            PieceId::new(t.field(r, "piece_id")).map_err(|m| t.error(*line, "piece_id", m))?;
        if splits.iter().any(|(p, _)| *p == piece) {
            return Err(t.error(*line, "piece_id", format!("piece {piece} appears twice")));
        }
        let text = t.field(r, "split");
        let split = Split::parse(text).ok_or_else(|| {
            t.error(
                *line,
                "split",
                format!("`{text}` is not train, val or test"),
            )
        })?;
        splits.push((piece, split));
    }
    Ok(splits)
}
