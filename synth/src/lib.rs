//! Hand-motion synthesis from MIDI notes and fingering. The paper's cascade has four stages;
//! this crate has the first: statistical fingertip trajectories through the position prior
//! ([`stage1`]). Its output is a motion file with the fingertip joints only (the others
//! absent), which `metrics f1` and `metrics pose` read like any motion.
#![deny(missing_docs)]

pub mod stage1;

use data_schema::dataset::{Dataset, PieceId};
use data_schema::keyboard::Keyboard;
use data_schema::parallel::map_pieces;
use data_schema::tables::fingering::{self, Choice};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::{self, Motion};
use data_schema::tables::notes;
use data_schema::{DataError, Hand};
use prior::Prior;
use stage1::{Press, hand_tips, tip_joints};
use std::collections::HashMap;
use std::path::Path;

/// Writes Stage-1 fingertips of every piece of `pieces` to `out/<piece>.parquet` from the
/// dataset's notes, the `choice` fingering and `prior`; returns the frames written per hand.
pub fn stage1_dataset(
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
