//! External per-frame MIDI embeddings: a user's own file, not part of a dataset. The paper
//! conditions Stage 2.2 on 512-d Aria embeddings of the MIDI; Tipiano builds its context from
//! the notes themselves, and a user who has such embeddings hands them over in this table,
//! one row per piece and motion frame, to train and run networks on them.
//!
//! Frames are the dataset's motion frames (59.94 fps for FürElise): an embedding computed at
//! another rate is resampled by its maker, since only they know how it may be interpolated.

use super::{ColumnSpec, col};
use crate::DataError;
use crate::PieceId;
use crate::parquet_io::read_table;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Table name stored in the file's metadata (a file without Tipiano metadata is accepted).
pub const TABLE: &str = "embeddings";

/// The most values per frame: Aria's are 512, and a wider file is more likely a mistake (a
/// transposed table) than an embedding.
pub const MAX_WIDTH: usize = 4096;

/// The columns: `piece_id`, `frame`, then `e0`, `e1`, … `e{D-1}` with no gap.
pub const COLUMNS: [ColumnSpec; 3] = [
    col("piece_id", "utf8", false, "piece"),
    col(
        "frame",
        "integer",
        false,
        "motion frame, from 0; every frame of the piece exactly once, in any order",
    ),
    col(
        "e0 … e{D-1}",
        "float32 or float64",
        false,
        "the embedding's values at that frame, finite; D ≤ 4096",
    ),
];

/// One file's embeddings, per piece: `frames × width` values, row by row in frame order.
#[derive(Clone, Debug)]
pub struct Embeddings {
    path: PathBuf,
    width: usize,
    pieces: HashMap<PieceId, Arc<[f32]>>,
}

impl Embeddings {
    /// The file they were read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Values per frame (D).
    pub fn width(&self) -> usize {
        self.width
    }

    /// `piece`'s rows, which must number `n_frames`: an error naming the file and the piece
    /// when the file lacks the piece or covers a different length.
    pub fn piece(&self, piece: &PieceId, n_frames: usize) -> Result<Arc<[f32]>, DataError> {
        let rows = self.pieces.get(piece).ok_or_else(|| {
            DataError::invalid(&self.path, format!("has no embeddings for piece {piece}"))
        })?;
        let frames = rows.len() / self.width;
        if frames != n_frames {
            return Err(DataError::invalid(
                &self.path,
                format!(
                    "gives {frames} frames for piece {piece}, whose motion has {n_frames}: \
                     embeddings must be resampled to the motion's frames"
                ),
            ));
        }
        Ok(rows.clone())
    }
}

/// Reads and checks the embeddings file at `path`.
pub fn read(path: &Path) -> Result<Embeddings, DataError> {
    let mut table = read_table(path, TABLE)?;
    let names: Vec<String> = table
        .df
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    let width = embedding_width(path, &names)?;
    let pieces = table.piece_ids("piece_id")?;
    let frames = table.required_ints("frame")?;
    // Where each row goes: its piece's buffer, at its frame. A piece's frames must be exactly
    // 0..k once each, so no buffer is sized by a frame number before that is known.
    let mut rows_of: HashMap<PieceId, Vec<usize>> = HashMap::new();
    for (row, piece) in pieces.iter().enumerate() {
        rows_of.entry(piece.clone()).or_default().push(row);
    }
    let mut slot = vec![0usize; pieces.len()];
    for rows in rows_of.values() {
        let mut seen: Vec<Option<usize>> = vec![None; rows.len()];
        for &row in rows {
            let frame = frames[row];
            let Some(at) = usize::try_from(frame).ok().filter(|&f| f < rows.len()) else {
                return Err(table.error(
                    row,
                    "frame",
                    format!(
                        "frame {frame} of piece {} is outside 0..{}: the piece has {} rows, \
                         one per frame from 0",
                        pieces[row],
                        rows.len(),
                        rows.len()
                    ),
                ));
            };
            if let Some(first) = seen[at] {
                return Err(table.error(
                    row,
                    "frame",
                    format!(
                        "frame {frame} of piece {} is given twice (first at row {first})",
                        pieces[row]
                    ),
                ));
            }
            seen[at] = Some(row);
            slot[row] = at;
        }
    }
    let mut buffers: HashMap<PieceId, Vec<f32>> = rows_of
        .iter()
        .map(|(piece, rows)| (piece.clone(), vec![0.0; rows.len() * width]))
        .collect();
    for e in 0..width {
        let name = format!("e{e}");
        let values = table.finite_f32s(&name)?;
        // Each column is let go as soon as it is copied: a 512-wide file of a whole corpus is
        // gigabytes, and two copies of it should not be held at once.
        let _ = table.df.drop_in_place(name.as_str());
        for (row, v) in values.into_iter().enumerate() {
            let buffer = buffers
                .get_mut(&pieces[row])
                .expect("every piece has a buffer");
            buffer[slot[row] * width + e] = v;
        }
    }
    Ok(Embeddings {
        path: path.to_path_buf(),
        width,
        pieces: buffers
            .into_iter()
            .map(|(piece, values)| (piece, values.into()))
            .collect(),
    })
}

/// D from the column names: `e0 … e{D-1}` with no gap, nothing else beside the two keys.
fn embedding_width(path: &Path, names: &[String]) -> Result<usize, DataError> {
    let mut indices = Vec::new();
    for name in names {
        if name == "piece_id" || name == "frame" {
            continue;
        }
        let index = name
            .strip_prefix('e')
            .filter(|digits| digits == &"0" || !digits.starts_with('0'))
            .and_then(|digits| digits.parse::<usize>().ok());
        match index {
            Some(i) => indices.push(i),
            None => {
                return Err(DataError::invalid(
                    path,
                    format!(
                        "unexpected column `{name}`: an embeddings file has piece_id, frame and \
                         e0 … e{{D-1}}"
                    ),
                ));
            }
        }
    }
    indices.sort_unstable();
    if indices.is_empty() {
        return Err(DataError::invalid(
            path,
            "has no embedding columns (e0 … e{D-1})",
        ));
    }
    if let Some(missing) = (0..).zip(&indices).find(|(i, e)| i != *e).map(|(i, _)| i) {
        return Err(DataError::invalid(
            path,
            format!(
                "has no column e{missing}, but e{} exists",
                indices.last().expect("not empty")
            ),
        ));
    }
    if indices.len() > MAX_WIDTH {
        return Err(DataError::invalid(
            path,
            format!(
                "has {} embedding columns; at most {MAX_WIDTH} are read",
                indices.len()
            ),
        ));
    }
    Ok(indices.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use polars::prelude::*;

    fn write(path: &Path, mut df: DataFrame) {
        let file = std::fs::File::create(path).unwrap();
        ParquetWriter::new(file).finish(&mut df).unwrap();
    }

    /// Two pieces, three and two frames, rows out of order, D = 2 (e1 as float64).
    fn good() -> DataFrame {
        df!(
            "piece_id" => ["002", "001", "001", "002", "001"],
            "frame" => [1i64, 2, 0, 0, 1],
            "e0" => [21.0f32, 12.0, 10.0, 20.0, 11.0],
            "e1" => [-21.0f64, -12.0, -10.0, -20.0, -11.0],
        )
        .unwrap()
    }

    #[test]
    fn rows_land_in_their_piece_and_frame() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("e.parquet");
        write(&path, good());
        let e = read(&path).unwrap();
        assert_eq!(e.width(), 2);
        let one = e.piece(&PieceId::new("001").unwrap(), 3).unwrap();
        assert_eq!(&one[..], &[10.0, -10.0, 11.0, -11.0, 12.0, -12.0]);
        let two = e.piece(&PieceId::new("002").unwrap(), 2).unwrap();
        assert_eq!(&two[..], &[20.0, -20.0, 21.0, -21.0]);
        let short = e.piece(&PieceId::new("002").unwrap(), 3).unwrap_err();
        assert!(
            short.to_string().contains("gives 2 frames for piece 002"),
            "{short}"
        );
        let absent = e.piece(&PieceId::new("003").unwrap(), 3).unwrap_err();
        assert!(
            absent.to_string().contains("no embeddings for piece 003"),
            "{absent}"
        );
    }

    #[test]
    fn bad_files_name_the_row_and_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("e.parquet");
        let cases: Vec<(DataFrame, &str)> = vec![
            (
                good()
                    .with_column(Column::new("frame".into(), [1i64, 2, 0, 0, 2]))
                    .unwrap()
                    .clone(),
                "frame 2 of piece 001 is given twice",
            ),
            (
                good()
                    .with_column(Column::new("frame".into(), [1i64, 2, 0, 0, 7]))
                    .unwrap()
                    .clone(),
                "frame 7 of piece 001 is outside 0..3",
            ),
            (
                good()
                    .with_column(Column::new("frame".into(), [1i64, 2, 0, -1, 1]))
                    .unwrap()
                    .clone(),
                "frame -1 of piece 002",
            ),
            (
                good()
                    .with_column(Column::new("e0".into(), [1.0f32, f32::NAN, 0.0, 0.0, 1.0]))
                    .unwrap()
                    .clone(),
                "NaN is not a finite number",
            ),
            (good().drop("e0").unwrap(), "no column e0, but e1 exists"),
            (
                good().drop("e0").unwrap().drop("e1").unwrap(),
                "no embedding columns",
            ),
            (
                good()
                    .with_column(Column::new("e01".into(), [0.0f32; 5]))
                    .unwrap()
                    .clone(),
                "unexpected column `e01`",
            ),
            (
                good()
                    .with_column(Column::new("time".into(), [0.0f32; 5]))
                    .unwrap()
                    .clone(),
                "unexpected column `time`",
            ),
        ];
        for (df, expected) in cases {
            write(&path, df);
            let message = read(&path).unwrap_err().to_string();
            assert!(
                message.contains(expected) && message.contains("e.parquet"),
                "{expected}: {message}"
            );
        }
        let rowed = {
            write(
                &path,
                good()
                    .with_column(Column::new(
                        "e1".into(),
                        [0.0f64, 0.0, f64::INFINITY, 0.0, 0.0],
                    ))
                    .unwrap()
                    .clone(),
            );
            read(&path).unwrap_err().to_string()
        };
        assert!(rowed.contains("row 2") && rowed.contains("e1"), "{rowed}");
    }
}
