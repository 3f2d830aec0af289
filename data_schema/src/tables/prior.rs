//! `prior.parquet`: where each fingertip is when it presses each key, from the training split.
//! One row per (hand, finger, key): 2 × 5 × 88 = 880 rows, every one filled (see `basis`).

use super::{ColumnSpec, col};
use crate::parquet_io::{frame, read_table, write_table};
use crate::{DataError, Finger, Hand, Key};
use glam::Vec3;
use polars::prelude::*;
use std::path::Path;

/// Table name stored in the file's metadata.
pub const TABLE: &str = "prior";

/// Rows a complete prior has.
pub const ENTRIES: usize = 2 * 5 * Key::COUNT;

/// Statistics per axis, in this order in the column names (`mean_x`, …, `p75_z`).
pub const STATS: [&str; 5] = ["mean", "std", "p25", "p50", "p75"];

/// The columns.
pub const COLUMNS: [ColumnSpec; 6] = [
    col("hand", "utf8", false, "`L` or `R`"),
    col("finger", "uint8", false, "1 thumb … 5 pinky"),
    col("key", "uint8", false, "key index 0..=87"),
    col(
        "n",
        "uint32",
        false,
        "frames the statistics come from (0 when not measured)",
    ),
    col(
        "basis",
        "utf8",
        false,
        "measured (n ≥ min count) | interpolated (from same-colour keys of the finger) | geometric (key centre: nothing to interpolate from)",
    ),
    col(
        "<stat>_<axis>",
        "float32",
        false,
        "stat mean, std, p25, p50, p75 of the tip position along x, y, z, metres",
    ),
];

/// Where an entry's numbers come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Basis {
    /// Frames of this (hand, finger, key).
    Measured,
    /// Neighbouring keys of the same colour, shifted along the keyboard.
    Interpolated,
    /// The key's own geometry (no data for this finger at all).
    Geometric,
}

impl Basis {
    /// Every basis.
    pub const ALL: [Basis; 3] = [Basis::Measured, Basis::Interpolated, Basis::Geometric];

    /// The stored text.
    pub fn as_str(self) -> &'static str {
        match self {
            Basis::Measured => "measured",
            Basis::Interpolated => "interpolated",
            Basis::Geometric => "geometric",
        }
    }

    fn parse(text: &str) -> Option<Basis> {
        Basis::ALL.into_iter().find(|b| b.as_str() == text)
    }
}

/// The statistics of one fingertip on one key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PriorEntry {
    /// Hand.
    pub hand: Hand,
    /// Finger.
    pub finger: Finger,
    /// Key.
    pub key: Key,
    /// Frames measured.
    pub n: u32,
    /// Where the numbers come from.
    pub basis: Basis,
    /// `[mean, std, p25, p50, p75]`, each per axis.
    pub stats: [Vec3; 5],
}

impl PriorEntry {
    /// The median position.
    pub fn median(&self) -> Vec3 {
        self.stats[3]
    }

    /// The standard deviation per axis.
    pub fn std(&self) -> Vec3 {
        self.stats[1]
    }
}

/// Row index of (hand, finger, key) in a complete prior.
pub fn index(hand: Hand, finger: Finger, key: Key) -> usize {
    (hand.index() * 5 + usize::from(finger.number()) - 1) * Key::COUNT + key.index()
}

/// The key of `prior.json` that holds [`fingerprint`] of the `prior.parquet` written with it.
pub const PAIR_KEY: &str = "table";

/// A fingerprint of the file at `path` (FNV-1a, 64 bits, over its bytes): `prior.json` keeps
/// the one of the `prior.parquet` it was written with, so that a pair torn by a crash or a
/// full disk between the two writes — a new table beside the old description — is refused
/// by every reader instead of trusted ([`check_pair`]).
pub fn fingerprint(path: &Path) -> Result<String, DataError> {
    Ok(fingerprint_of(&crate::input::read(
        path,
        crate::parquet_io::CAP,
    )?))
}

/// [`fingerprint`] of a table's bytes.
pub fn fingerprint_of(bytes: &[u8]) -> String {
    let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("fnv1a64:{hash:016x}")
}

/// Checks that `json` (the description beside `parquet`) was written with this `parquet`:
/// its [`PAIR_KEY`] must be the table's [`fingerprint`]. A description without the key (from
/// a Tipiano before it was kept) cannot be checked and is taken as it is.
pub fn check_pair(
    parquet: &Path,
    json: &Path,
    description: &serde_json::Value,
) -> Result<(), DataError> {
    check_pair_with(parquet, json, description, || fingerprint(parquet))
}

/// [`check_pair`] with the table's fingerprint from `actual`.
pub fn check_pair_with(
    parquet: &Path,
    json: &Path,
    description: &serde_json::Value,
    actual: impl FnOnce() -> Result<String, DataError>,
) -> Result<(), DataError> {
    let Some(kept) = description.get(PAIR_KEY) else {
        return Ok(());
    };
    let kept = kept.as_str().unwrap_or("not a string");
    let actual = actual()?;
    if kept == actual {
        return Ok(());
    }
    Err(DataError::invalid(
        json,
        format!(
            "was written with another {} (fingerprint {kept}, the table's is {actual}): the two \
             files come from different builds, as when a build stops between writing them; \
             build the prior again",
            parquet.display()
        ),
    )
    .in_field(PAIR_KEY))
}

/// Writes `entries` (complete, in [`index`] order) to `path` atomically.
pub fn write(path: &Path, entries: &[PriorEntry]) -> Result<(), DataError> {
    let c = |i: usize| COLUMNS[i].name.into();
    let mut columns = vec![
        Column::new(
            c(0),
            entries.iter().map(|e| e.hand.letter()).collect::<Vec<_>>(),
        ),
        Column::new(
            c(1),
            entries
                .iter()
                .map(|e| e.finger.number())
                .collect::<Vec<_>>(),
        ),
        Column::new(
            c(2),
            entries
                .iter()
                .map(|e| e.key.index() as u8)
                .collect::<Vec<_>>(),
        ),
        Column::new(c(3), entries.iter().map(|e| e.n).collect::<Vec<_>>()),
        Column::new(
            c(4),
            entries.iter().map(|e| e.basis.as_str()).collect::<Vec<_>>(),
        ),
    ];
    for (s, stat) in STATS.iter().enumerate() {
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            columns.push(Column::new(
                format!("{stat}_{axis}").into(),
                entries.iter().map(|e| e.stats[s][a]).collect::<Vec<f32>>(),
            ));
        }
    }
    write_table(path, TABLE, frame(entries.len(), columns))
}

/// Reads and validates `path`: all 880 entries exactly once, finite statistics, `std` ≥ 0.
/// Returns them in [`index`] order.
pub fn read(path: &Path) -> Result<Vec<PriorEntry>, DataError> {
    entries(read_table(path, TABLE)?)
}

/// [`read`] of a table held in memory (the prior built into the program); `path` names it.
pub fn read_bytes(path: &Path, bytes: &[u8]) -> Result<Vec<PriorEntry>, DataError> {
    entries(crate::parquet_io::read_table_bytes(path, bytes, TABLE)?)
}

/// The checked entries of the table `t`, in [`index`] order.
fn entries(t: crate::parquet_io::Table) -> Result<Vec<PriorEntry>, DataError> {
    let hands = t.parse_strings("hand", |s| {
        Hand::from_letter(s).ok_or_else(|| format!("`{s}` is not L or R"))
    })?;
    let fingers = t.required_ints("finger")?;
    let keys = t.required_ints("key")?;
    let ns = t.required_ints("n")?;
    let bases = t.parse_strings("basis", |s| {
        Basis::parse(s).ok_or_else(|| format!("`{s}` is not measured, interpolated or geometric"))
    })?;
    let mut values = Vec::new();
    for stat in STATS {
        for axis in ["x", "y", "z"] {
            values.push(t.finite_f32s(&format!("{stat}_{axis}"))?);
        }
    }
    let mut slots: Vec<Option<PriorEntry>> = vec![None; ENTRIES];
    for row in 0..t.height() {
        let finger = Finger::from_number(fingers[row]).ok_or_else(|| {
            t.error(
                row,
                "finger",
                format!("{} is not a finger 1..=5", fingers[row]),
            )
        })?;
        let key = Key::new(keys[row]).map_err(|e| t.error(row, "key", e.to_string()))?;
        let n = u32::try_from(ns[row])
            .map_err(|_| t.error(row, "n", format!("{} is not a count", ns[row])))?;
        let mut stats = [Vec3::ZERO; 5];
        for (s, stat) in stats.iter_mut().enumerate() {
            *stat = Vec3::new(
                values[s * 3][row],
                values[s * 3 + 1][row],
                values[s * 3 + 2][row],
            );
        }
        if stats[1].min_element() < 0.0 {
            return Err(t.error(row, "std_x", "a standard deviation is negative"));
        }
        let i = index(hands[row], finger, key);
        if slots[i].is_some() {
            return Err(t.error(
                row,
                "key",
                format!("{} {} {key} appears twice", hands[row], finger.name()),
            ));
        }
        slots[i] = Some(PriorEntry {
            hand: hands[row],
            finger,
            key,
            n,
            basis: bases[row],
            stats,
        });
    }
    slots
        .into_iter()
        .enumerate()
        .map(|(i, e)| {
            e.ok_or_else(|| {
                DataError::invalid(
                    &t.path,
                    format!("entry {i} of {ENTRIES} (hand, finger, key) is missing"),
                )
            })
        })
        .collect()
}
