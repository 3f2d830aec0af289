//! The windows file `tipiano synth windows` writes for the Python trainer (`train/`): the
//! networks' training material, one row per frame of each 480-frame window of the training
//! and validation pieces. Its columns are here, with the dataset's tables, so that
//! `dataset schema` prints them. `synth::training` writes them (a test there holds a file it
//! wrote equal to [`COLUMNS`], family by family), and `train/contract.json`, made by the same
//! code and held equal to it by a test, tells the trainer their names and the constants it
//! shares with Rust.

use super::{ColumnSpec, col};

/// Table name in the file's metadata.
pub const TABLE: &str = "windows";

/// The columns, in the order they are written: six identifying ones, then families of
/// `float32` values per frame.
pub const COLUMNS: [ColumnSpec; 15] = [
    col("piece_id", "utf8", false, "piece"),
    col(
        "split",
        "utf8",
        false,
        "train | val (the test split never reaches training)",
    ),
    col("hand", "uint8", false, "0 left, 1 right"),
    col(
        "window",
        "uint32",
        false,
        "window of the piece and hand, from 0 (stride 240 frames)",
    ),
    col("t", "uint32", false, "frame within the window, 0..480"),
    col(
        "valid",
        "bool",
        false,
        "false on the padding past a short piece's end",
    ),
    col(
        "s1_{f}_{x|y|z}",
        "float32",
        false,
        "Stage 1's fingertip f = 1 thumb … 5, metres",
    ),
    col(
        "mask_{f}",
        "float32",
        false,
        "1 while finger f presses, else 0",
    ),
    col(
        "fing_{i}",
        "float32",
        false,
        "the fingering group's features, i = 0 …",
    ),
    col(
        "ctx_{i}",
        "float32",
        false,
        "the MIDI context, 12 notes-built values, then the embeddings' (with --embeddings)",
    ),
    col(
        "offset_{x|y|z}",
        "float32",
        false,
        "the prior's wrist offset for the region played, metres",
    ),
    col(
        "tip_{f}_{x|y|z}",
        "float32",
        false,
        "the target fingertips, metres",
    ),
    col(
        "wrist_{x|y|z}",
        "float32",
        false,
        "the target wrist, metres",
    ),
    col(
        "j{i}_{x|y|z}",
        "float32",
        false,
        "the target's other 15 joints, MANO index i (each finger's MCP, PIP, DIP)",
    ),
    col(
        "bone_{b}",
        "float32",
        false,
        "the pianist's 20 bone lengths, metres, measured from the captured motion",
    ),
];
