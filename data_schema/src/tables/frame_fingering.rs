//! `frames/<piece>.parquet`: the per-frame fingering matrix F ∈ {0..10}^(T×88), the
//! synthesizer's input. Column `frame` (uint32, 0..T), then one uint8 column per key named
//! like the key (`A0` … `C8`): the fingering code holding that key down in that frame, 0 when
//! it is up.

use super::{ColumnSpec, col};
use crate::parquet_io::{frame, read_table, write_table};
use crate::{DataError, FingeringCode, Key};
use polars::prelude::*;
use std::path::Path;

/// Table name stored in the file's metadata.
pub const TABLE: &str = "frame_fingering";

/// The columns.
pub const COLUMNS: [ColumnSpec; 2] = [
    col(
        "frame",
        "uint32",
        false,
        "frame index 0..T, ascending, every frame once",
    ),
    col(
        "A0 … C8",
        "uint8",
        false,
        "fingering code 0..=10 holding the key down in the frame (0: up)",
    ),
];

/// Per frame, the code on each key.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameFingering {
    /// `[frame][key]`.
    pub rows: Vec<[FingeringCode; Key::COUNT]>,
}

/// Writes `f` to `path` atomically.
pub fn write(path: &Path, f: &FrameFingering) -> Result<(), DataError> {
    let n = f.rows.len();
    let mut columns = vec![Column::new(
        "frame".into(),
        (0..n as u32).collect::<Vec<_>>(),
    )];
    for key in Key::all() {
        columns.push(Column::new(
            key.name().into(),
            f.rows
                .iter()
                .map(|r| r[key.index()].get())
                .collect::<Vec<u8>>(),
        ));
    }
    write_table(path, TABLE, frame(n, columns))
}

/// Reads and validates `path`: frames 0..T in order, every key column, codes 0..=10.
pub fn read(path: &Path) -> Result<FrameFingering, DataError> {
    let t = read_table(path, TABLE)?;
    let frames = t.required_ints("frame")?;
    if let Some(row) = frames.iter().enumerate().position(|(i, &f)| f != i as i64) {
        return Err(t.error(row, "frame", "frames must run 0, 1, 2, … in order"));
    }
    let mut rows = vec![[FingeringCode::NONE; Key::COUNT]; t.height()];
    for key in Key::all() {
        let name = key.name();
        let values = t.required_ints(&name)?;
        for (row, v) in values.into_iter().enumerate() {
            rows[row][key.index()] = FingeringCode::new(v).ok_or_else(|| {
                t.error(row, &name, format!("{v} is not a fingering code 0..=10"))
            })?;
        }
    }
    Ok(FrameFingering { rows })
}
