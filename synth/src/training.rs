//! `tipiano synth windows`: the training material of the learned stages, as one Parquet file
//! the Python trainer (`train/`) reads. Written by the same code that feeds the networks at
//! synthesis time ([`crate::inputs`], [`crate::window`]), so the trainer never re-implements
//! Stage 1, the features or the windowing.
//!
//! One row per frame of each window (480 rows a window, windows at a stride of 240, both
//! hands) of the training and validation pieces only: the test split never reaches training.
//! Columns ([`columns`]): `piece_id`, `split`, `hand` (0 left, 1 right), `window`, `t`,
//! `valid` (false on the padding past a short piece's end), then per frame the Stage-1 tips
//! `s1_{f}_{x|y|z}` (metres, f = 1 thumb … 5), the press mask `mask_{f}`, the fingering group
//! `fing_{0..20}`, the context `ctx_{0..12}` (more with external embeddings: `ctx_12` on are
//! theirs), the wrist's region offset `offset_{x|y|z}`, and the target: `tip_{f}_{x|y|z}`,
//! `wrist_{x|y|z}` and, for Stage 4, the other 15 joints `j{i}_{x|y|z}` (MANO index i: each
//! finger's MCP, PIP and DIP, [`crate::stage4::pose_joints`]); last the pianist's bone lengths `bone_{0..19}`
//! (metres, [`metrics::skeleton::bones`] order: the same on every row of a piece and hand),
//! measured from the captured motion as metrics measure them. The file's metadata says the
//! target, the fingering and the embeddings.

use crate::features::FINGERING_WIDTH;

use crate::inputs::{HandInputs, Music, piece_inputs};
use crate::stage4::{pianist_bones, pose_joints};
use crate::window::{LEN, cut, starts};
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::keyboard::Keyboard;
use data_schema::tables::embeddings;
use data_schema::tables::fingering::Choice;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::Motion;
use data_schema::tables::splits::Split;
use data_schema::{DataError, Hand, Joint, write_batches};
use glam::Vec3;
use metrics::skeleton::BONES;
use polars::prelude::{Column, DataFrame};
use prior::Prior;
use std::path::PathBuf;

/// Table name in the file's metadata ([`data_schema::tables::windows`]).
pub const TABLE: &str = data_schema::tables::windows::TABLE;

/// What the networks are trained to reproduce.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    /// The captured motion: what a user with real data has. The default.
    Captured,
    /// The simulated truth: for experiments only, never for shipped models (a real dataset
    /// has none).
    Truth,
}

impl Target {
    /// `captured` or `truth`.
    pub fn name(self) -> &'static str {
        match self {
            Target::Captured => "captured",
            Target::Truth => "truth",
        }
    }

    fn source(self) -> MotionSource {
        match self {
            Target::Captured => MotionSource::Captured,
            Target::Truth => MotionSource::Truth,
        }
    }
}

/// What to write.
#[derive(Clone, Debug)]
pub struct WindowsOptions {
    /// The fingering that drives Stage 1 (`best`: reviewed, else the rule's — what a user has).
    pub fingering: Choice,
    /// The motion the networks learn.
    pub target: Target,
    /// External per-frame embeddings added to the context ([`embeddings`]).
    pub embeddings: Option<PathBuf>,
    /// The Parquet file.
    pub out: PathBuf,
}

/// What was written.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WindowsReport {
    /// The file.
    pub out: PathBuf,
    /// The target motion.
    pub target: Target,
    /// Training pieces.
    pub train_pieces: usize,
    /// Validation pieces.
    pub val_pieces: usize,
    /// Windows of the training split (both hands).
    pub train_windows: usize,
    /// Windows of the validation split.
    pub val_windows: usize,
    /// Rows (frames of windows).
    pub rows: usize,
    /// Values per frame of the context (12, plus the embeddings' width).
    pub context_width: usize,
}

/// The columns of the file after the six identifying ones, in order, for a context
/// `context_width` values wide.
pub fn columns(context_width: usize) -> Vec<String> {
    let axes = ["x", "y", "z"];
    let tips = |prefix: &str| -> Vec<String> {
        (1..=5)
            .flat_map(|f| axes.iter().map(move |a| format!("{prefix}_{f}_{a}")))
            .collect()
    };
    let mut out = tips("s1");
    out.extend((1..=5).map(|f| format!("mask_{f}")));
    out.extend((0..FINGERING_WIDTH).map(|i| format!("fing_{i}")));
    out.extend((0..context_width).map(|i| format!("ctx_{i}")));
    out.extend(axes.iter().map(|a| format!("offset_{a}")));
    out.extend(tips("tip"));
    out.extend(axes.iter().map(|a| format!("wrist_{a}")));
    out.extend(
        pose_joints()
            .iter()
            .flat_map(|j| axes.iter().map(move |a| format!("j{}_{a}", j.index()))),
    );
    out.extend((0..BONES).map(|b| format!("bone_{b}")));
    out
}

/// What the Python trainer shares with this code, in `train/contract.json`: the windows' column
/// groups, the window length, the guarantees' clamps, the hand's joints and bones, and the
/// joint limits its Stage 4 loss penalises. `train/contract.py` reads the file; a test holds
/// it equal to [`contract`], so a constant changed here fails the tests until the file is
/// written again (`TIPIANO_WRITE_CONTRACT=1 cargo test --workspace contract`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Contract {
    /// The table name the windows file's metadata carries.
    pub table: &'static str,
    /// Frames per window.
    pub window: usize,
    /// Frames between window starts.
    pub stride: usize,
    /// A refined fingertip stays within this of Stage 1's, per axis, metres.
    pub tip_limit_m: f32,
    /// The wrist stays within this of its base, per axis, metres.
    pub wrist_limit_m: f32,
    /// Joints per hand (MANO order).
    pub joints: usize,
    /// The fingertips' joint indices, thumb first.
    pub tips: [usize; 5],
    /// The 20 bones, parent joint first ([`metrics::skeleton::bones`]).
    pub bones: Vec<[usize; 2]>,
    /// The 15 joints Stage 4 places ([`crate::stage4::pose_joints`]).
    pub pose_joints: Vec<usize>,
    /// The joint limits Stage 4's loss keeps within ([`metrics::skeleton::HAND_LIMITS`]).
    pub limits: metrics::skeleton::Limits,
    /// Each group of columns the trainer reads, by name, in order.
    pub columns: std::collections::BTreeMap<&'static str, Vec<String>>,
    /// The groups whose width the file decides (the context grows with embeddings): their
    /// columns are `{prefix}0`, `{prefix}1`, … as far as the file has them.
    pub prefixed: std::collections::BTreeMap<&'static str, &'static str>,
    /// Those groups' widths without embeddings ([`FINGERING_WIDTH`],
    /// [`crate::features::CONTEXT_WIDTH`]).
    pub widths: std::collections::BTreeMap<&'static str, usize>,
}

/// The contract this version writes windows by ([`Contract`]).
pub fn contract() -> Contract {
    let names = columns(0);
    let group = |prefix: &str| -> Vec<String> {
        names
            .iter()
            .filter(|n| n.starts_with(prefix))
            .cloned()
            .collect()
    };
    let columns = [
        ("stage1", group("s1_")),
        ("mask", group("mask_")),
        ("offset", group("offset_")),
        ("tips", group("tip_")),
        ("wrist", group("wrist_")),
        ("joints", {
            let joints: Vec<String> = names
                .iter()
                .filter(|n| n.starts_with('j') && n[1..2].chars().all(|c| c.is_ascii_digit()))
                .cloned()
                .collect();
            joints
        }),
        ("bones", group("bone_")),
        ("hand", vec!["hand".to_string()]),
    ]
    .into_iter()
    .collect();
    Contract {
        table: TABLE,
        window: LEN,
        stride: crate::window::STRIDE,
        tip_limit_m: crate::guarantees::TIP_LIMIT,
        wrist_limit_m: crate::guarantees::WRIST_LIMIT,
        joints: Joint::COUNT,
        tips: Joint::fingertips().map(|j| j.index()),
        bones: metrics::skeleton::bones()
            .iter()
            .map(|(a, b)| [a.index(), b.index()])
            .collect(),
        pose_joints: pose_joints().iter().map(|j| j.index()).collect(),
        limits: metrics::skeleton::HAND_LIMITS,
        columns,
        prefixed: [("fingering", "fing_"), ("context", "ctx_")]
            .into_iter()
            .collect(),
        widths: [
            ("fingering", FINGERING_WIDTH),
            ("context", crate::features::CONTEXT_WIDTH),
        ]
        .into_iter()
        .collect(),
    }
}

/// Writes the windows of the training and validation pieces to `options.out`.
pub fn write_windows(
    dataset: &Dataset,
    options: &WindowsOptions,
    tick: impl Fn(),
) -> Result<WindowsReport, DataError> {
    let train = dataset.pieces(Some(Split::Train))?;
    let val = dataset.pieces(Some(Split::Val))?;
    if train.is_empty() {
        return Err(DataError::invalid(
            dataset.splits_path(),
            "no training pieces: nothing to train on",
        ));
    }
    let prior = Prior::read(&dataset.prior_path())?;
    let mut music = Music::read(dataset, options.fingering)?;
    // Said in the metadata only where given, so that a file without them stays byte for byte
    // what the shipped models' cards fingerprint.
    let embedded = match &options.embeddings {
        Some(path) => {
            let e = embeddings::read(path)?;
            let all: Vec<PieceMeta> = train.iter().chain(&val).cloned().collect();
            music = music.with_embeddings(&e, &all)?;
            Some(format!("{} ({} values a frame)", path.display(), e.width()))
        }
        None => None,
    };
    let context_width = music.context_width();
    let keyboard = Keyboard::standard();
    let fps = dataset.info().fps;
    let source = options.target.source();
    let counts = std::cell::Cell::new([0usize; 2]);
    let pieces = train
        .iter()
        .map(|p| (Split::Train, p))
        .chain(val.iter().map(|p| (Split::Val, p)));
    let all: Vec<Joint> = Joint::all().collect();
    let batches = pieces.map(|(split, piece)| {
        let target = dataset.read_motion(&source, piece, &all)?;
        if target.joints().len() < Joint::COUNT {
            return Err(DataError::invalid(
                source.path(dataset, &piece.piece_id),
                "the target motion needs all 21 joints of each hand (Stage 4 learns the whole hand)",
            ));
        }
        let captured = match options.target {
            Target::Captured => None,
            Target::Truth => Some(dataset.read_motion(&MotionSource::Captured, piece, &all)?),
        };
        let bones = pianist_bones(captured.as_ref().unwrap_or(&target)).ok_or_else(|| {
            DataError::invalid(
                MotionSource::Captured.path(dataset, &piece.piece_id),
                "the captured motion needs all 21 joints of each hand: the pianist's bones are \
                 measured from it",
            )
        })?;
        let inputs = piece_inputs(&music, &prior, &keyboard, piece, fps);
        let frame = piece_frame(piece, split, &inputs, &target, &bones, context_width);
        let windows = starts(piece.n_frames as usize).len() * 2;
        let mut c = counts.get();
        c[usize::from(split == Split::Val)] += windows;
        counts.set(c);
        tick();
        Ok(frame)
    });
    let mut extra = vec![
        ("tipiano.target", options.target.name().to_string()),
        ("tipiano.fingering", options.fingering.as_str().to_string()),
    ];
    extra.extend(embedded.map(|e| ("tipiano.embeddings", e)));
    let rows = write_batches(&options.out, TABLE, &extra, batches)?;
    let [train_windows, val_windows] = counts.get();
    Ok(WindowsReport {
        out: options.out.clone(),
        target: options.target,
        train_pieces: train.len(),
        val_pieces: val.len(),
        train_windows,
        val_windows,
        rows,
        context_width,
    })
}

/// The rows of one piece: its windows, left hand first.
fn piece_frame(
    piece: &PieceMeta,
    split: Split,
    inputs: &[HandInputs; 2],
    target: &Motion,
    bones: &[[f32; BONES]; 2],
    context_width: usize,
) -> DataFrame {
    let n = piece.n_frames as usize;
    let names = columns(context_width);
    let mut values: Vec<Vec<f32>> = vec![Vec::new(); names.len()];
    let (mut hands, mut windows, mut ts, mut valid) = (vec![], vec![], vec![], vec![]);
    for hand in Hand::BOTH {
        let input = &inputs[hand.index()];
        let joints = |frame: usize| -> [Vec3; Joint::COUNT] {
            target
                .frame(hand, frame)
                .try_into()
                .expect("the 21 target joints were checked, in MANO order")
        };
        let target_rows: Vec<[Vec3; Joint::COUNT]> = (0..n).map(joints).collect();
        for (w, start) in starts(n).into_iter().enumerate() {
            let tips = cut(&input.tips, start);
            let mask = cut(&input.mask, start);
            let fing = cut(&input.fingering, start);
            let ctx = input.context.window(start);
            let offset = cut(&input.wrist_offset, start);
            let goal = cut(&target_rows, start);
            for t in 0..LEN {
                hands.push(hand.index() as u8);
                windows.push(w as u32);
                ts.push(t as u32);
                valid.push(start + t < n);
                let mut row = Vec::with_capacity(names.len());
                row.extend(tips[t].iter().flat_map(|p| p.to_array()));
                row.extend(mask[t].iter().map(|&m| f32::from(u8::from(m))));
                row.extend(fing[t]);
                row.extend(&ctx[t * context_width..][..context_width]);
                row.extend(offset[t].to_array());
                row.extend(
                    Joint::fingertips()
                        .iter()
                        .flat_map(|j| goal[t][j.index()].to_array()),
                );
                row.extend(goal[t][Joint::WRIST.index()].to_array());
                row.extend(
                    pose_joints()
                        .iter()
                        .flat_map(|j| goal[t][j.index()].to_array()),
                );
                row.extend(bones[hand.index()]);
                for (column, v) in values.iter_mut().zip(row) {
                    column.push(v);
                }
            }
        }
    }
    let height = hands.len();
    let c = |i: usize| data_schema::tables::windows::COLUMNS[i].name.into();
    let mut cols = vec![
        Column::new(c(0), vec![piece.piece_id.as_str(); height]),
        Column::new(c(1), vec![split.to_string(); height]),
        Column::new(c(2), hands),
        Column::new(c(3), windows),
        Column::new(c(4), ts),
        Column::new(c(5), valid),
    ];
    cols.extend(
        names
            .iter()
            .zip(values)
            .map(|(name, v)| Column::new(name.as_str().into(), v)),
    );
    DataFrame::new(height, cols).expect("columns of equal length")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `train/contract.json` is what this code writes windows by: the trainer reads its
    /// constants from there instead of copies of its own.
    #[test]
    fn the_trainer_s_contract_is_the_code_s() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../train/contract.json");
        let ours = serde_json::to_string_pretty(&contract()).unwrap() + "\n";
        if std::env::var_os("TIPIANO_WRITE_CONTRACT").is_some() {
            std::fs::write(&path, &ours).unwrap();
        }
        let theirs = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            theirs == ours,
            "{} differs from the code's contract: write it again with \
             `TIPIANO_WRITE_CONTRACT=1 cargo test --workspace contract`",
            path.display()
        );
    }

    /// The columns a windows file has are the families `dataset schema` prints, in order.
    #[test]
    fn the_columns_are_the_schema_s_families_in_order() {
        let specs = &data_schema::tables::windows::COLUMNS;
        let matches = |pattern: &str, name: &str| -> bool {
            // `{…}` is a number or an axis; everything else is literal.
            let mut rest = name;
            let mut pattern = pattern;
            while let Some(open) = pattern.find('{') {
                let Some(after) = rest.strip_prefix(&pattern[..open]) else {
                    return false;
                };
                let close = open + pattern[open..].find('}').unwrap();
                let taken = after
                    .find(|c: char| !c.is_ascii_alphanumeric())
                    .unwrap_or(after.len());
                if taken == 0 {
                    return false;
                }
                rest = &after[taken..];
                pattern = &pattern[close + 1..];
            }
            rest == pattern
        };
        let mut names: Vec<String> = specs[..6].iter().map(|c| c.name.to_string()).collect();
        names.extend(columns(14));
        let mut spec = 0;
        for name in &names {
            while !matches(specs[spec].name, name) {
                spec += 1;
                assert!(
                    spec < specs.len(),
                    "{name} is in no family of the schema, or out of order"
                );
            }
        }
        assert_eq!(spec, specs.len() - 1, "every family has columns");
    }
}
