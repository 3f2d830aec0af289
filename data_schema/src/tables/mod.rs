//! The tables of a dataset, one module each: record types, the column contract, and a
//! validating reader and atomic writer per table. `data_schema/README.md` describes the same
//! contract for people; [`ALL`] lists every table Tipiano reads or writes for programs
//! (`tipiano dataset schema` prints it, `tipiano dataset check` says which a dataset lacks).
//! Writers name their columns from their table's `COLUMNS` (a test holds each file written
//! equal to them); readers name them by the same strings.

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
pub mod windows;

use crate::dataset::files;

/// Where a table lives, and so who may hold it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    /// A file of every dataset (`dataset.json`'s companions: refused where absent).
    Dataset,
    /// A file a dataset has once a later step wrote it.
    DatasetLater,
    /// One file per piece in a folder of the dataset.
    DatasetPerPiece,
    /// A user's own file handed to a command, never in a dataset.
    UserFile,
    /// A file Tipiano writes for another program (the Python trainer).
    ForTrainer,
}

/// One table of the contract.
#[derive(Clone, Copy, Debug)]
pub struct TableSpec {
    /// Its file or files: `notes.parquet`, `motion/<piece>.parquet`.
    pub file: &'static str,
    /// The dataset entry it is (a file, or the folder of a per-piece table), where it is in one.
    pub entry: Option<&'static str>,
    /// Where it lives.
    pub place: Place,
    /// The command that writes it.
    pub written_by: &'static str,
    /// Its columns, in the order the writer writes them; a name with `<…>`, `{…}` or `…` stands
    /// for a family of columns.
    pub columns: &'static [ColumnSpec],
}

/// Every table Tipiano reads or writes, in workflow order.
pub const ALL: [TableSpec; 15] = [
    TableSpec {
        file: files::METADATA_CSV,
        entry: Some(files::METADATA_CSV),
        place: Place::Dataset,
        written_by: "`tipiano import`, `corpus generate` or `synth --midi`",
        columns: &metadata::COLUMNS,
    },
    TableSpec {
        file: files::NOTES,
        entry: Some(files::NOTES),
        place: Place::Dataset,
        written_by: "`tipiano import`, `corpus generate` or `synth --midi`",
        columns: &notes::COLUMNS,
    },
    TableSpec {
        file: files::PEDAL,
        entry: Some(files::PEDAL),
        place: Place::DatasetLater,
        written_by: "`tipiano import` (where the MIDI has pedal events)",
        columns: &pedal::COLUMNS,
    },
    TableSpec {
        file: "motion/<piece>.parquet",
        entry: Some(files::MOTION_DIR),
        place: Place::DatasetPerPiece,
        written_by: "`tipiano import` or `corpus generate` (the captured motion)",
        columns: &motion::COLUMNS,
    },
    TableSpec {
        file: "truth/<piece>.parquet",
        entry: Some(files::TRUTH_DIR),
        place: Place::DatasetPerPiece,
        written_by: "`tipiano corpus generate` (simulated corpora only)",
        columns: &motion::COLUMNS,
    },
    TableSpec {
        file: "synthesized/<piece>.parquet",
        entry: Some(files::SYNTHESIZED_DIR),
        place: Place::DatasetPerPiece,
        written_by: "`tipiano synth --midi`",
        columns: &motion::COLUMNS,
    },
    TableSpec {
        file: files::TRUTH_FINGERING,
        entry: Some(files::TRUTH_FINGERING),
        place: Place::DatasetLater,
        written_by: "`tipiano corpus generate` (simulated corpora only)",
        columns: &fingering::COLUMNS,
    },
    TableSpec {
        file: files::TRUTH_BOUNDARIES,
        entry: Some(files::TRUTH_BOUNDARIES),
        place: Place::DatasetLater,
        written_by: "`tipiano corpus generate` (simulated corpora only)",
        columns: &boundaries::COLUMNS,
    },
    TableSpec {
        file: files::SPLITS_CSV,
        entry: Some(files::SPLITS_CSV),
        place: Place::DatasetLater,
        written_by: "`tipiano split`",
        columns: &splits::COLUMNS,
    },
    TableSpec {
        file: files::FINGERING,
        entry: Some(files::FINGERING),
        place: Place::DatasetLater,
        written_by: "`tipiano annot extract`, then `annot apply`",
        columns: &fingering::COLUMNS,
    },
    TableSpec {
        file: files::BOUNDARIES,
        entry: Some(files::BOUNDARIES),
        place: Place::DatasetLater,
        written_by: "`tipiano annot boundaries`",
        columns: &boundaries::COLUMNS,
    },
    TableSpec {
        file: "frames/<piece>.parquet",
        entry: Some(files::FRAMES_DIR),
        place: Place::DatasetPerPiece,
        written_by: "`tipiano annot frames`",
        columns: &frame_fingering::COLUMNS,
    },
    TableSpec {
        file: files::PRIOR,
        entry: Some(files::PRIOR),
        place: Place::DatasetLater,
        written_by: "`tipiano prior build`",
        columns: &prior::COLUMNS,
    },
    TableSpec {
        file: "embeddings (synth --embeddings, synth windows --embeddings)",
        entry: None,
        place: Place::UserFile,
        written_by: "the user",
        columns: &embeddings::COLUMNS,
    },
    TableSpec {
        file: "windows.parquet (synth windows --out)",
        entry: None,
        place: Place::ForTrainer,
        written_by: "`tipiano synth windows`",
        columns: &windows::COLUMNS,
    },
];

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
    ids: impl Iterator<Item = (crate::PieceId, u32)>,
    error: impl Fn(usize, String) -> E,
) -> Result<(), E> {
    let mut by_piece: std::collections::HashMap<crate::PieceId, Vec<(u32, usize)>> =
        std::collections::HashMap::new();
    let mut current: Option<(crate::PieceId, Vec<(u32, usize)>)> = None;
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
    let mut worst: Option<(usize, usize, u32, crate::PieceId)> = None;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn meaning(columns: &[ColumnSpec], name: &str) -> &'static str {
        columns.iter().find(|c| c.name == name).unwrap().meaning
    }

    /// The values a column's meaning lists, as `dataset schema` prints them, are the code's
    /// own, in its order (`fingering.parquet`'s own test holds its sources and states).
    #[test]
    fn the_enumerations_the_schema_prints_are_the_code_s() {
        let listed = |values: Vec<String>| values.join(" | ");
        assert_eq!(
            meaning(&metadata::COLUMNS, "period"),
            listed(metadata::Period::ALL.map(|p| p.to_string()).to_vec())
        );
        assert_eq!(
            meaning(&splits::COLUMNS, "split"),
            listed(splits::Split::ALL.map(|s| s.to_string()).to_vec())
        );
        // Each basis with what it means, in brackets.
        let bases: Vec<&str> = meaning(&prior::COLUMNS, "basis")
            .split(" | ")
            .map(|b| b.split(' ').next().unwrap())
            .collect();
        assert_eq!(bases, prior::Basis::ALL.map(prior::Basis::as_str));
        let [left, right] = crate::Hand::BOTH.map(crate::Hand::letter);
        assert_eq!(
            meaning(&motion::COLUMNS, "hand"),
            format!("`{left}` or `{right}`")
        );
    }

    /// Every table of the workflow is listed once, each dataset table by the entry the
    /// dataset's own files name ([`files::OWNED`]).
    #[test]
    fn every_table_is_listed_once_by_an_entry_the_dataset_owns() {
        let mut seen = std::collections::HashSet::new();
        for table in &ALL {
            assert!(seen.insert(table.file), "{} twice", table.file);
            if let Some(entry) = table.entry {
                assert!(files::owner(entry).is_some(), "{entry} is no dataset entry");
            }
        }
        assert!(ALL.iter().any(|t| t.file == files::PRIOR));
        assert!(ALL.iter().any(|t| t.place == Place::ForTrainer));
    }
}
