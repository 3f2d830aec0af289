//! `motion/<piece>.parquet` and `truth/<piece>.parquet`: joint positions of both hands.
//!
//! Layout ("long by hand, wide by joint"): one row per hand and frame, columns `frame`
//! (uint32), `hand` (`L`/`R`), then three float32 columns per joint named `<joint>_x`,
//! `<joint>_y`, `<joint>_z` (`wrist_x`, …, `pinky_tip_z`) in MANO order. Rows are written
//! left hand first, frames ascending. Plain primitive columns are what polars, pyarrow and
//! pandas scan fastest (no list unpacking), and selecting the fingertips reads 15 of 65
//! columns.
//!
//! Pages are stored uncompressed: measured on the simulated corpus, zstd shrinks noisy float32
//! positions by only 13 % (946 MB against 1.09 GB for the 153 pieces), while decoding it took
//! 40 % of a motion read, and `metrics f1` took 0.56 s on uncompressed files against 0.77 s on
//! zstd ones (median of 7, same counts). Annotation, the prior and every metric read these
//! files on each run; they are written once. Files compressed by other writers read the same.
//!
//! A joint the motion does not contain (Stage-1 synthesis has fingertips only) is *absent*:
//! its three columns are left out. Present joints are finite in every row.

use super::{ColumnSpec, col};
use crate::parquet_io::{Table, frame, read_table, read_table_columns, write_table_with};
use crate::{DataError, Hand, Joint};
use glam::Vec3;
use polars::prelude::*;
use std::path::Path;

/// Table name stored in the file's metadata.
pub const TABLE: &str = "motion";

/// The fixed columns before the joint columns.
pub const COLUMNS: [ColumnSpec; 3] = [
    col(
        "frame",
        "uint32",
        false,
        "frame index 0..n, every frame present once per hand",
    ),
    col("hand", "utf8", false, "`L` or `R`"),
    col(
        "<joint>_x, _y, _z",
        "float32",
        false,
        "joint position in metres, piano frame; absent joints have no columns",
    ),
];

const AXES: [&str; 3] = ["x", "y", "z"];

/// Name of the column holding `axis` (0 = x, 1 = y, 2 = z) of `joint`.
pub fn column_name(joint: Joint, axis: usize) -> String {
    format!("{}_{}", joint.name(), AXES[axis])
}

/// Joint positions of both hands over `n_frames` frames, for the joints present.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    n_frames: usize,
    joints: Vec<Joint>,
    /// Per hand, frame-major: `[frame * joints.len() + slot]`.
    positions: [Vec<Vec3>; 2],
}

impl Motion {
    /// Motion of `joints` (ascending MANO order, no repeats, at least one) with `left` and
    /// `right` laid out frame-major. `None` when the lengths or joints do not fit.
    pub fn new(joints: Vec<Joint>, left: Vec<Vec3>, right: Vec<Vec3>) -> Option<Motion> {
        let ascending = joints.windows(2).all(|w| w[0] < w[1]);
        if joints.is_empty()
            || !ascending
            || left.len() != right.len()
            || !left.len().is_multiple_of(joints.len())
        {
            return None;
        }
        Some(Motion {
            n_frames: left.len() / joints.len(),
            joints,
            positions: [left, right],
        })
    }

    /// Number of frames.
    pub fn n_frames(&self) -> usize {
        self.n_frames
    }

    /// The joints present, in MANO order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Where `joint` sits within a frame's positions, if present.
    pub fn slot(&self, joint: Joint) -> Option<usize> {
        self.joints.binary_search(&joint).ok()
    }

    /// The positions of the present joints of `hand` at `frame`.
    pub fn frame(&self, hand: Hand, frame: usize) -> &[Vec3] {
        let n = self.joints.len();
        &self.positions[hand.index()][frame * n..(frame + 1) * n]
    }

    /// The position of `joint` of `hand` at `frame`, if the joint is present.
    pub fn position(&self, hand: Hand, frame: usize, joint: Joint) -> Option<Vec3> {
        Some(self.frame(hand, frame)[self.slot(joint)?])
    }

    /// All positions of `hand`, frame-major.
    pub fn positions(&self, hand: Hand) -> &[Vec3] {
        &self.positions[hand.index()]
    }
}

/// Writes `motion` to `path` atomically.
pub fn write(path: &Path, motion: &Motion) -> Result<(), DataError> {
    let n = motion.n_frames;
    let frames: Vec<u32> = (0..2).flat_map(|_| 0..n as u32).collect();
    let hands: Vec<&str> = Hand::BOTH
        .iter()
        .flat_map(|h| std::iter::repeat_n(h.letter(), n))
        .collect();
    let mut columns = vec![
        Column::new("frame".into(), frames),
        Column::new("hand".into(), hands),
    ];
    for (slot, &joint) in motion.joints.iter().enumerate() {
        for axis in 0..3 {
            let values: Vec<f32> = Hand::BOTH
                .iter()
                .flat_map(|&h| (0..n).map(move |f| motion.frame(h, f)[slot][axis]))
                .collect();
            columns.push(Column::new(column_name(joint, axis).into(), values));
        }
    }
    write_table_with(
        path,
        TABLE,
        frame(2 * n, columns),
        ParquetCompression::Uncompressed,
    )
}

/// Reads and validates `path`: `frame` and `hand` columns, joints complete (all three axes
/// or none), finite values, and for each hand every frame `0..n` exactly once, the same `n`
/// for both hands. Rows may come in any order; columns pandas adds (`__index_level_0__`) are
/// ignored, any other unknown column is refused.
pub fn read(path: &Path) -> Result<Motion, DataError> {
    read_checked(read_table(path, TABLE)?, None)
}

/// [`read`] keeping only the `wanted` joints (those of them the file has). Every check of
/// [`read`] still runs on the whole file — one validation for every reader, so that scoring
/// fingertips does not accept a file that `dataset check` refuses for its wrist — but the
/// other joints are not gathered, nor decoded where the file's statistics vouch for them.
pub fn read_joints(path: &Path, wanted: &[Joint]) -> Result<Motion, DataError> {
    let names: Vec<String> = wanted
        .iter()
        .flat_map(|&j| (0..3).map(move |a| column_name(j, a)))
        .collect();
    let keep = |name: &str| name == "frame" || name == "hand" || names.iter().any(|n| n == name);
    read_checked(read_table_columns(path, TABLE, &keep)?, Some(wanted))
}

/// Where each row goes among `2 n` (hand, frame) places, left hand first: `None` when the rows
/// are in that order already (as this module writes them), else the place of each row.
/// Refuses a frame outside `0..n` or a (hand, frame) given twice.
fn row_targets(
    t: &Table,
    row_hand: &[Hand],
    frames: &[i64],
    n: usize,
) -> Result<Option<Vec<usize>>, DataError> {
    let in_order = row_hand[..n].iter().all(|&h| h == Hand::Left)
        && frames
            .iter()
            .enumerate()
            .all(|(row, &frame)| usize::try_from(frame) == Ok(row % n));
    if in_order {
        return Ok(None);
    }
    let mut target = vec![usize::MAX; t.height()];
    let mut filled = vec![false; t.height()];
    for (row, (&hand, &frame)) in row_hand.iter().zip(frames).enumerate() {
        let f = usize::try_from(frame)
            .ok()
            .filter(|&f| f < n)
            .ok_or_else(|| {
                t.error(
                    row,
                    "frame",
                    format!("frame {frame} is outside 0..{n}: frames must run 0..n without gaps"),
                )
            })?;
        let index = hand.index() * n + f;
        if std::mem::replace(&mut filled[index], true) {
            return Err(t.error(
                row,
                "frame",
                format!("frame {frame} of the {hand} hand appears twice"),
            ));
        }
        target[row] = index;
    }
    Ok(Some(target))
}

fn read_checked(t: Table, wanted: Option<&[Joint]>) -> Result<Motion, DataError> {
    let path = t.path.clone();
    let path = path.as_path();
    let frames = t.required_ints("frame")?;
    let row_hand = t.parse_strings("hand", |text| {
        Hand::from_letter(text).ok_or_else(|| format!("`{text}` is not L or R"))
    })?;
    let mut known = vec!["frame".to_string(), "hand".to_string()];
    let mut joints = Vec::new();
    for joint in Joint::all() {
        let names: Vec<String> = (0..3).map(|a| column_name(joint, a)).collect();
        let present: Vec<bool> = names.iter().map(|n| t.has(n)).collect();
        if present.iter().all(|&p| p) {
            if wanted.is_none_or(|w| w.contains(&joint)) {
                joints.push(joint);
            } else {
                for name in &names {
                    t.check_finite_f32s(name)?;
                }
            }
        } else if let Some(axis) = present
            .iter()
            .position(|&p| !p)
            .filter(|_| present.contains(&true))
        {
            return Err(DataError::invalid(
                path,
                format!("joint {joint} has only some of its x/y/z columns"),
            )
            .in_field(names[axis].clone()));
        }
        known.extend(names);
    }
    for name in t.names() {
        if !name.starts_with("__") && !known.iter().any(|k| k == name) {
            return Err(DataError::invalid(
                path,
                "unexpected column (joint columns are named like wrist_x, thumb_tip_z)",
            )
            .in_field(name));
        }
    }
    if joints.is_empty() {
        return Err(DataError::invalid(
            path,
            "no joint columns (expected e.g. wrist_x, wrist_y, wrist_z)",
        ));
    }
    // Where each row goes: (hand, frame), each exactly once, frames 0..n without gaps.
    let mut counts = [0usize; 2];
    for hand in &row_hand {
        counts[hand.index()] += 1;
    }
    if counts[0] != counts[1] {
        return Err(DataError::invalid(
            path,
            format!(
                "{} left-hand rows but {} right-hand rows",
                counts[0], counts[1]
            ),
        )
        .in_field("hand"));
    }
    let n = counts[0];
    let target = row_targets(&t, &row_hand, &frames, n)?;
    let mut positions = vec![Vec3::ZERO; 2 * n * joints.len()];
    let stride = joints.len();
    for (slot, &joint) in joints.iter().enumerate() {
        let [x, y, z] = [0, 1, 2].map(|axis| t.finite_f32s(&column_name(joint, axis)));
        let (x, y, z) = (x?, y?, z?);
        let rows = x
            .iter()
            .zip(&y)
            .zip(&z)
            .map(|((&x, &y), &z)| Vec3::new(x, y, z));
        match &target {
            None => {
                for (frame, p) in positions.chunks_exact_mut(stride).zip(rows) {
                    frame[slot] = p;
                }
            }
            Some(target) => {
                for (&to, p) in target.iter().zip(rows) {
                    positions[to * stride + slot] = p;
                }
            }
        }
    }
    let right = positions.split_off(n * stride);
    Ok(Motion::new(joints, positions, right).expect("shape built above"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_frames(wrist_x: f32) -> Motion {
        let joints = vec![Joint::WRIST, Joint::fingertips()[1]];
        let frame = |x: f32| [Vec3::new(x, 0.5, 0.1), Vec3::new(0.2, 0.6, 0.0)];
        let left: Vec<Vec3> = [frame(wrist_x), frame(0.1)].concat();
        let right: Vec<Vec3> = [frame(0.1), frame(0.1)].concat();
        Motion::new(joints, left, right).unwrap()
    }

    #[test]
    fn skipped_joints_are_vouched_for_by_statistics_only_when_these_show_every_value_finite() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.parquet");
        let tip = Joint::fingertips()[1];
        let keep_tip =
            |name: &str| name == "frame" || name == "hand" || name.starts_with(&tip.name());
        write(&path, &two_frames(0.1)).unwrap();
        let t = read_table_columns(&path, TABLE, &keep_tip).unwrap();
        assert_eq!(t.vouched, ["wrist_x", "wrist_y", "wrist_z"]);
        assert!(read_joints(&path, &[tip]).is_ok());
        // A NaN shows in Polars' statistics: the column is decoded, and the NaN found.
        write(&path, &two_frames(f32::NAN)).unwrap();
        let t = read_table_columns(&path, TABLE, &keep_tip).unwrap();
        assert_eq!(t.vouched, ["wrist_y", "wrist_z"]);
        let err = read_joints(&path, &[tip]).unwrap_err().to_string();
        assert!(
            err.contains("field `wrist_x`") && err.contains("NaN"),
            "{err}"
        );
    }
}
