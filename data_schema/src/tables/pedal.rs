//! `pedal.parquet`: sustain-pedal (MIDI controller 64) events, kept apart from the notes because
//! a held pedal changes how long a note sounds, not when its key is down.

use super::{ColumnSpec, col};
use crate::DataError;
use crate::PieceId;
use crate::parquet_io::{frame, read_table, write_table};
use polars::prelude::*;
use std::path::Path;

/// Table name stored in the file's metadata.
pub const TABLE: &str = "pedal";

/// The columns of `pedal.parquet`.
pub const COLUMNS: [ColumnSpec; 3] = [
    col("piece_id", "utf8", false, "piece"),
    col(
        "time_s",
        "float64",
        false,
        "seconds from the start of the piece; ascending per piece",
    ),
    col(
        "value",
        "uint8",
        false,
        "controller value 0..=127 (≥ 64: pedal down)",
    ),
];

/// One sustain-pedal event.
#[derive(Clone, Debug, PartialEq)]
pub struct PedalEvent {
    /// The piece.
    pub piece_id: PieceId,
    /// When, seconds.
    pub time_s: f64,
    /// Controller value 0..=127.
    pub value: u8,
}

/// Writes `events` to `path` atomically.
pub fn write(path: &Path, events: &[PedalEvent]) -> Result<(), DataError> {
    let c = |i: usize| COLUMNS[i].name.into();
    let df = frame(
        events.len(),
        vec![
            Column::new(
                c(0),
                events
                    .iter()
                    .map(|e| e.piece_id.as_str())
                    .collect::<Vec<_>>(),
            ),
            Column::new(c(1), events.iter().map(|e| e.time_s).collect::<Vec<_>>()),
            Column::new(c(2), events.iter().map(|e| e.value).collect::<Vec<_>>()),
        ],
    );
    write_table(path, TABLE, df)
}

/// Reads and validates `path`: finite times ≥ 0, ascending within a piece, values 0..=127.
pub fn read(path: &Path) -> Result<Vec<PedalEvent>, DataError> {
    let t = read_table(path, TABLE)?;
    let pieces = t.piece_ids("piece_id")?;
    let times = t.required_floats("time_s")?;
    let values = t.required_ints("value")?;
    let mut events: Vec<PedalEvent> = Vec::with_capacity(t.height());
    for row in 0..t.height() {
        let piece_id = pieces[row].clone();
        let time_s = times[row];
        if !(time_s.is_finite() && time_s >= 0.0) {
            return Err(t.error(row, "time_s", format!("{time_s} is not a time ≥ 0")));
        }
        if let Some(previous) = events.last()
            && previous.piece_id == piece_id
            && previous.time_s > time_s
        {
            return Err(t.error(
                row,
                "time_s",
                format!(
                    "{time_s} comes before the previous event's {}",
                    previous.time_s
                ),
            ));
        }
        let value = u8::try_from(values[row])
            .ok()
            .filter(|v| *v <= 127)
            .ok_or_else(|| t.error(row, "value", format!("{} is outside 0..=127", values[row])))?;
        events.push(PedalEvent {
            piece_id,
            time_s,
            value,
        });
    }
    Ok(events)
}
