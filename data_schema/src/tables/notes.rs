//! `notes.parquet`: every note of every piece.

use super::{ColumnSpec, check_unique_notes, col};
use crate::PieceId;
use crate::parquet_io::{frame, read_table, write_table};
use crate::{DataError, Hand, Key};
use polars::prelude::*;
use std::path::Path;

/// Table name stored in the file's metadata.
pub const TABLE: &str = "notes";

/// The columns of `notes.parquet`.
pub const COLUMNS: [ColumnSpec; 7] = [
    col("piece_id", "utf8", false, "piece the note belongs to"),
    col(
        "note_id",
        "uint32",
        false,
        "note number, unique within the piece, in onset order",
    ),
    col(
        "onset_s",
        "float64",
        false,
        "key-down time in seconds from the start of the piece",
    ),
    col(
        "offset_s",
        "float64",
        false,
        "key-up time in seconds; later than onset_s",
    ),
    col(
        "pitch",
        "uint8",
        false,
        "MIDI pitch 21..=108 (key index = pitch - 21)",
    ),
    col("velocity", "uint8", false, "MIDI note-on velocity 1..=127"),
    col(
        "hand",
        "utf8",
        true,
        "`L` or `R` where known (score staff or track name), else null",
    ),
];

/// One note.
#[derive(Clone, Debug, PartialEq)]
pub struct Note {
    /// The piece.
    pub piece_id: PieceId,
    /// Unique within the piece.
    pub note_id: u32,
    /// Key-down time, seconds.
    pub onset_s: f64,
    /// Key-up time, seconds; always after `onset_s`.
    pub offset_s: f64,
    /// The key.
    pub key: Key,
    /// MIDI velocity, 1..=127.
    pub velocity: u8,
    /// The hand, where the source says.
    pub hand: Option<Hand>,
}

/// Writes `notes` to `path` atomically.
pub fn write(path: &Path, notes: &[Note]) -> Result<(), DataError> {
    let c = |i: usize| COLUMNS[i].name.into();
    let df = frame(
        notes.len(),
        vec![
            Column::new(
                c(0),
                notes
                    .iter()
                    .map(|n| n.piece_id.as_str())
                    .collect::<Vec<_>>(),
            ),
            Column::new(c(1), notes.iter().map(|n| n.note_id).collect::<Vec<_>>()),
            Column::new(c(2), notes.iter().map(|n| n.onset_s).collect::<Vec<_>>()),
            Column::new(c(3), notes.iter().map(|n| n.offset_s).collect::<Vec<_>>()),
            Column::new(c(4), notes.iter().map(|n| n.key.midi()).collect::<Vec<_>>()),
            Column::new(c(5), notes.iter().map(|n| n.velocity).collect::<Vec<_>>()),
            Column::new(
                c(6),
                notes
                    .iter()
                    .map(|n| n.hand.map(Hand::letter))
                    .collect::<Vec<_>>(),
            ),
        ],
    );
    write_table(path, TABLE, df)
}

/// Reads and validates `path`: types, pitch range, velocity range, finite times with onset
/// before offset, known hands, unique `(piece_id, note_id)`.
pub fn read(path: &Path) -> Result<Vec<Note>, DataError> {
    let t = read_table(path, TABLE)?;
    let pieces = t.piece_ids("piece_id")?;
    let ids = t.required_ints("note_id")?;
    let onsets = t.required_floats("onset_s")?;
    let offsets = t.required_floats("offset_s")?;
    let pitches = t.required_ints("pitch")?;
    let velocities = t.required_ints("velocity")?;
    let hands = t.strings("hand")?;
    let mut notes = Vec::with_capacity(t.height());
    for row in 0..t.height() {
        let piece_id = pieces[row].clone();
        let note_id = u32::try_from(ids[row]).map_err(|_| {
            t.error(
                row,
                "note_id",
                format!("{} is not a note id (0..2^32)", ids[row]),
            )
        })?;
        let (onset_s, offset_s) = (onsets[row], offsets[row]);
        if !(onset_s.is_finite() && onset_s >= 0.0) {
            return Err(t.error(row, "onset_s", format!("{onset_s} is not a time ≥ 0")));
        }
        if !(offset_s.is_finite() && offset_s > onset_s) {
            return Err(t.error(
                row,
                "offset_s",
                format!("{offset_s} is not after the onset {onset_s}"),
            ));
        }
        let key = Key::from_midi(pitches[row]).map_err(|e| t.error(row, "pitch", e.to_string()))?;
        let velocity = u8::try_from(velocities[row])
            .ok()
            .filter(|v| (1..=127).contains(v))
            .ok_or_else(|| {
                t.error(
                    row,
                    "velocity",
                    format!("{} is outside 1..=127", velocities[row]),
                )
            })?;
        let hand = match &hands[row] {
            None => None,
            Some(text) => Some(
                Hand::from_letter(text)
                    .ok_or_else(|| t.error(row, "hand", format!("`{text}` is not L or R")))?,
            ),
        };
        notes.push(Note {
            piece_id,
            note_id,
            onset_s,
            offset_s,
            key,
            velocity,
            hand,
        });
    }
    check_unique_notes(
        notes.iter().map(|n| (n.piece_id.clone(), n.note_id)),
        |row, m| t.error(row, "note_id", m),
    )?;
    Ok(notes)
}
