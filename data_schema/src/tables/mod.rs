//! The tables of a dataset, one module each: record types, the column contract, and a
//! validating reader and atomic writer per table. `data_schema/README.md` describes the same
//! contract for people; [`ColumnSpec`] lists describe it for programs (`tipiano dataset schema`).

pub mod boundaries;
pub mod csv_io;
pub mod embeddings;
pub mod fingering;
pub mod frame_fingering;
pub mod metadata;
pub mod motion;
pub mod notes;
pub mod pedal;
pub mod prior;
pub mod splits;

/// One column of a table's contract.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ColumnSpec {
    /// Column name.
    pub name: &'static str,
    /// Type as written (Arrow type for Parquet; the text form for CSV).
    pub data_type: &'static str,
    /// Whether the value may be missing.
    pub nullable: bool,
    /// What the column holds.
    pub meaning: &'static str,
}

const fn col(
    name: &'static str,
    data_type: &'static str,
    nullable: bool,
    meaning: &'static str,
) -> ColumnSpec {
    ColumnSpec {
        name,
        data_type,
        nullable,
        meaning,
    }
}

/// Refuses duplicate `(piece_id, note_id)` pairs; `error` builds the message for a row (the
/// later of the two). Rows are grouped per piece (one map lookup per run of a piece's rows, as
/// tables store them), then each piece's ids sorted: a corpus' 300 000 notes take milliseconds.
fn check_unique_notes<E>(
    ids: impl Iterator<Item = (crate::dataset::PieceId, u32)>,
    error: impl Fn(usize, String) -> E,
) -> Result<(), E> {
    let mut by_piece: std::collections::HashMap<crate::dataset::PieceId, Vec<(u32, usize)>> =
        std::collections::HashMap::new();
    let mut current: Option<(crate::dataset::PieceId, Vec<(u32, usize)>)> = None;
    for (row, (piece, note)) in ids.enumerate() {
        match &mut current {
            Some((p, list)) if *p == piece => list.push((note, row)),
            _ => {
                if let Some((p, list)) = current.take() {
                    by_piece.entry(p).or_default().extend(list);
                }
                let list = by_piece.remove(&piece).unwrap_or_default();
                current = Some((piece, list));
                current.as_mut().expect("just set").1.push((note, row));
            }
        }
    }
    if let Some((p, list)) = current {
        by_piece.entry(p).or_default().extend(list);
    }
    // The duplicate found at the lowest row, so the error is the same however rows are grouped.
    let mut worst: Option<(usize, usize, u32, crate::dataset::PieceId)> = None;
    for (piece, mut list) in by_piece {
        list.sort_unstable();
        for pair in list.windows(2) {
            if pair[0].0 == pair[1].0 && worst.as_ref().is_none_or(|w| pair[1].1 < w.0) {
                worst = Some((pair[1].1, pair[0].1, pair[0].0, piece.clone()));
            }
        }
    }
    match worst {
        None => Ok(()),
        Some((row, first, note, piece)) => Err(error(
            row,
            format!("note {note} of piece {piece} appears twice (first at row {first})"),
        )),
    }
}
