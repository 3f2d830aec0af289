//! `boundaries.parquet`: gestures, the stretches during which a hand stays on the keys.
//!
//! A gesture starts when a hand is placed on the keys and ends when it is lifted off; between
//! two gestures the hand is in the air. One row per gesture; the gestures of a hand in a piece
//! are numbered from 0 in time order and never overlap.

use super::fingering::Source;
use super::{ColumnSpec, col};
use crate::PieceId;
use crate::parquet_io::{frame, read_table, write_table};
use crate::{DataError, Hand};
use polars::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// Table name stored in the file's metadata.
pub const TABLE: &str = "boundaries";

/// The columns of `boundaries.parquet`.
pub const COLUMNS: [ColumnSpec; 6] = [
    col("piece_id", "utf8", false, "piece"),
    col("hand", "utf8", false, "`L` or `R`"),
    col(
        "gesture",
        "uint32",
        false,
        "gesture number within the piece and hand, 0.. in time order",
    ),
    col(
        "placed_s",
        "float64",
        false,
        "hand placed on the keys, seconds",
    ),
    col(
        "lifted_s",
        "float64",
        false,
        "hand lifted from the keys, seconds; after placed_s, before the next gesture",
    ),
    col(
        "source",
        "utf8",
        false,
        "truth (simulated corpora) | rule (annot) | human",
    ),
];

/// One gesture of one hand.
#[derive(Clone, Debug, PartialEq)]
pub struct Gesture {
    /// The piece.
    pub piece_id: PieceId,
    /// The hand.
    pub hand: Hand,
    /// Number within the piece and hand, in time order.
    pub gesture: u32,
    /// Placed on the keys, seconds.
    pub placed_s: f64,
    /// Lifted from the keys, seconds.
    pub lifted_s: f64,
    /// Who decided the boundaries.
    pub source: Source,
}

/// Writes `gestures` to `path` atomically.
pub fn write(path: &Path, gestures: &[Gesture]) -> Result<(), DataError> {
    let c = |i: usize| COLUMNS[i].name.into();
    let df = frame(
        gestures.len(),
        vec![
            Column::new(
                c(0),
                gestures
                    .iter()
                    .map(|g| g.piece_id.as_str())
                    .collect::<Vec<_>>(),
            ),
            Column::new(
                c(1),
                gestures.iter().map(|g| g.hand.letter()).collect::<Vec<_>>(),
            ),
            Column::new(c(2), gestures.iter().map(|g| g.gesture).collect::<Vec<_>>()),
            Column::new(
                c(3),
                gestures.iter().map(|g| g.placed_s).collect::<Vec<_>>(),
            ),
            Column::new(
                c(4),
                gestures.iter().map(|g| g.lifted_s).collect::<Vec<_>>(),
            ),
            Column::new(
                c(5),
                gestures
                    .iter()
                    .map(|g| g.source.as_str())
                    .collect::<Vec<_>>(),
            ),
        ],
    );
    write_table(path, TABLE, df)
}

/// Reads and validates `path`: types, finite times with placed before lifted, and per piece and
/// hand gestures numbered 0.. in time order without overlap.
pub fn read(path: &Path) -> Result<Vec<Gesture>, DataError> {
    let t = read_table(path, TABLE)?;
    let pieces = t.piece_ids("piece_id")?;
    let hands = t.required("hand", t.strings("hand")?)?;
    let numbers = t.required_ints("gesture")?;
    let placed = t.required_floats("placed_s")?;
    let lifted = t.required_floats("lifted_s")?;
    let sources = t.required("source", t.strings("source")?)?;
    let mut gestures = Vec::with_capacity(t.height());
    // (piece, hand) -> (row, gesture number, lifted_s) of the latest gesture seen.
    let mut last: HashMap<(String, Hand), (usize, u32, f64)> = HashMap::new();
    for row in 0..t.height() {
        let piece_id = pieces[row].clone();
        let hand = Hand::from_letter(&hands[row])
            .ok_or_else(|| t.error(row, "hand", format!("`{}` is not L or R", hands[row])))?;
        let gesture = u32::try_from(numbers[row]).map_err(|_| {
            t.error(
                row,
                "gesture",
                format!("{} is not a gesture number", numbers[row]),
            )
        })?;
        let (placed_s, lifted_s) = (placed[row], lifted[row]);
        if !(placed_s.is_finite() && placed_s >= 0.0) {
            return Err(t.error(row, "placed_s", format!("{placed_s} is not a time ≥ 0")));
        }
        if !(lifted_s.is_finite() && lifted_s > placed_s) {
            return Err(t.error(
                row,
                "lifted_s",
                format!("{lifted_s} is not after placed_s {placed_s}"),
            ));
        }
        let source = Source::parse(&sources[row])
            .ok_or_else(|| t.error(row, "source", format!("`{}` is not a source", sources[row])))?;
        let expected = match last.get(&(piece_id.to_string(), hand)) {
            None => 0,
            Some(&(first_row, number, previous_lift)) => {
                if placed_s < previous_lift {
                    return Err(t.error(
                        row,
                        "placed_s",
                        format!(
                            "overlaps gesture {number} (row {first_row}), lifted at {previous_lift}"
                        ),
                    ));
                }
                number + 1
            }
        };
        if gesture != expected {
            return Err(t.error(
                row,
                "gesture",
                format!("expected gesture {expected} of hand {} here", hand.letter()),
            ));
        }
        last.insert((piece_id.to_string(), hand), (row, gesture, lifted_s));
        gestures.push(Gesture {
            piece_id,
            hand,
            gesture,
            placed_s,
            lifted_s,
            source,
        });
    }
    Ok(gestures)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gesture(hand: Hand, number: u32, placed_s: f64, lifted_s: f64) -> Gesture {
        Gesture {
            piece_id: PieceId::new("p1").unwrap(),
            hand,
            gesture: number,
            placed_s,
            lifted_s,
            source: Source::Truth,
        }
    }

    #[test]
    fn round_trip_and_overlap_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("boundaries.parquet");
        let good = [
            gesture(Hand::Left, 0, 0.5, 2.0),
            gesture(Hand::Right, 0, 0.4, 1.0),
            gesture(Hand::Left, 1, 2.5, 4.0),
        ];
        write(&path, &good).unwrap();
        assert_eq!(read(&path).unwrap(), good);
        write(
            &path,
            &[
                gesture(Hand::Left, 0, 0.5, 2.0),
                gesture(Hand::Left, 1, 1.5, 3.0),
            ],
        )
        .unwrap();
        let message = read(&path).unwrap_err().to_string();
        assert!(
            message.contains("row 1") && message.contains("placed_s"),
            "{message}"
        );
        write(&path, &[gesture(Hand::Left, 1, 0.5, 2.0)]).unwrap();
        assert!(
            read(&path)
                .unwrap_err()
                .to_string()
                .contains("expected gesture 0")
        );
    }
}
