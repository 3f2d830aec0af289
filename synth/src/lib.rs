//! Hand-motion synthesis from MIDI notes and fingering. The paper's cascade has four stages
//! ([`Stage`]); this crate has the first: statistical fingertip trajectories through the
//! position prior ([`stage1`]). Its output is a motion file with the fingertip joints only (the
//! others absent), which `metrics f1` and `metrics pose` read like any motion.
//!
//! `tipiano synth` is one call, [`run`]: the asked stage's motion for a split's pieces, scored
//! beside the captured motion ([`score`]). A later stage is a new module and a new [`Stage`]
//! value, never a new branch in the command line.
#![deny(missing_docs)]

pub mod score;
pub mod stage1;

use data_schema::dataset::{Dataset, MotionSource, PieceId};
use data_schema::keyboard::Keyboard;
use data_schema::parallel::map_pieces;
use data_schema::tables::fingering::{self, Choice};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::{self, Motion};
use data_schema::tables::notes;
use data_schema::{DataError, Hand};
use prior::Prior;
use score::{MethodRow, score};
use stage1::{Press, hand_tips, tip_joints};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A stage of the synthesis cascade.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Stage {
    /// Statistical fingertips from notes, fingering and the position prior ([`stage1`]).
    One,
}

impl Stage {
    /// Every stage this version runs, in cascade order.
    pub const ALL: [Stage; 1] = [Stage::One];

    /// The stage numbered `n` as the paper numbers them, if this version has it.
    pub fn from_number(n: u8) -> Option<Stage> {
        Stage::ALL.into_iter().find(|s| s.number() == n)
    }

    /// The paper's number of the stage.
    pub fn number(self) -> u8 {
        match self {
            Stage::One => 1,
        }
    }

    /// Its row label in tables: `Stage 1`.
    pub fn label(self) -> String {
        format!("Stage {}", self.number())
    }
}

/// What to synthesise.
#[derive(Clone, Debug)]
pub struct SynthOptions {
    /// The stage whose output is written.
    pub stage: Stage,
    /// Which fingering drives the fingers.
    pub fingering: Choice,
    /// Folder for the `<piece>.parquet` motion files.
    pub out: PathBuf,
}

/// What `synth` did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SynthReport {
    /// Where the motion went.
    pub out: PathBuf,
    /// Pieces synthesised.
    pub pieces: usize,
    /// The captured motion and each stage, scored on those pieces.
    pub rows: Vec<MethodRow>,
}

/// Synthesises `options.stage` for `pieces` from the dataset's notes, fingering and prior,
/// writes it to `options.out` and scores it beside the captured motion.
pub fn run(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &SynthOptions,
    tick: impl Fn() + Sync,
) -> Result<SynthReport, DataError> {
    if pieces.is_empty() {
        return Err(DataError::invalid(
            dataset.splits_path(),
            "no pieces to synthesise: the split is empty",
        ));
    }
    let prior = Prior::read(&dataset.prior_path())?;
    match options.stage {
        Stage::One => {
            stage1_dataset(
                dataset,
                pieces,
                &prior,
                options.fingering,
                &options.out,
                tick,
            )?;
        }
    }
    let rows = score(
        dataset,
        pieces,
        &[
            ("captured motion".into(), MotionSource::Captured),
            (
                options.stage.label(),
                MotionSource::Dir(options.out.clone()),
            ),
        ],
    )?;
    Ok(SynthReport {
        out: options.out.clone(),
        pieces: pieces.len(),
        rows,
    })
}

/// Writes Stage-1 fingertips of every piece of `pieces` to `out/<piece>.parquet` from the
/// dataset's notes, the `choice` fingering and `prior`; returns the frames written per hand.
fn stage1_dataset(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    prior: &Prior,
    choice: Choice,
    out: &Path,
    tick: impl Fn() + Sync,
) -> Result<usize, DataError> {
    let codes = fingering::chosen(dataset, choice)?;
    let mut by_piece: HashMap<PieceId, Vec<Press>> = HashMap::new();
    for n in notes::read(&dataset.notes_path())? {
        if let Some(code) = codes.get(&n.piece_id, n.note_id) {
            by_piece.entry(n.piece_id.clone()).or_default().push(Press {
                key: n.key,
                onset_s: n.onset_s,
                offset_s: n.offset_s,
                code,
            });
        }
    }
    let keyboard = Keyboard::standard();
    let fps = dataset.info().fps;
    let frames = map_pieces(pieces, |piece| {
        let presses = by_piece
            .get(&piece.piece_id)
            .map(Vec::as_slice)
            .unwrap_or_default();
        let n = piece.n_frames as usize;
        let [left, right] = Hand::BOTH.map(|hand| {
            hand_tips(prior, &keyboard, hand, presses, fps, n)
                .into_iter()
                .flatten()
                .collect::<Vec<_>>()
        });
        let motion = Motion::new(tip_joints().to_vec(), left, right).expect("five tips per frame");
        motion::write(&out.join(format!("{}.parquet", piece.piece_id)), &motion)?;
        tick();
        Ok::<_, DataError>(n)
    })?;
    Ok(frames.into_iter().sum())
}
