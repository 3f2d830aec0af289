//! The tables of a dataset, one module each: record types, the column contract, and a
//! validating reader and atomic writer per table. `data_schema/README.md` describes the same
//! contract for people; [`ColumnSpec`] lists describe it for programs (`tipiano dataset schema`).

pub mod boundaries;
mod csv_io;
pub mod fingering;
pub mod metadata;
pub mod motion;
pub mod notes;
pub mod pedal;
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

/// Refuses duplicate `(piece_id, note_id)` pairs; `error` builds the message for a row.
fn check_unique_notes<E>(
    ids: impl Iterator<Item = (String, u32)>,
    error: impl Fn(usize, String) -> E,
) -> Result<(), E> {
    let mut seen = std::collections::HashMap::new();
    for (row, id) in ids.enumerate() {
        if let Some(first) = seen.insert(id.clone(), row) {
            return Err(error(
                row,
                format!(
                    "note {} of piece {} appears twice (first at row {first})",
                    id.1, id.0
                ),
            ));
        }
    }
    Ok(())
}
