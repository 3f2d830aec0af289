//! The per-frame fingering matrix of each piece, from notes and a chosen fingering.

use data_schema::PieceId;
use data_schema::dataset::Dataset;
use data_schema::tables::fingering::{self, Choice, Fingerings};
use data_schema::tables::frame_fingering::{self, FrameFingering};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::notes::{self, Note};
use data_schema::units::FrameRate;
use data_schema::{DataError, FingeringCode, Key};
use std::collections::HashMap;

/// F for one piece of `n_frames`: the code of each note on its key over the frames it sounds
/// (sampled at or after the onset, before the offset). A re-struck key takes the later note's
/// finger from its onset on; notes without a fingering leave their key at 0.
pub fn matrix(
    notes: &[&Note],
    codes: &Fingerings,
    fps: FrameRate,
    n_frames: usize,
) -> FrameFingering {
    let mut rows = vec![[FingeringCode::NONE; Key::COUNT]; n_frames];
    let mut sorted: Vec<&&Note> = notes.iter().collect();
    sorted.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s));
    for n in sorted {
        let Some(code) = codes.get(&n.piece_id, n.note_id) else {
            continue;
        };
        let at = |t: f64| (fps.frame_at_or_after(t) as usize).min(n_frames);
        for row in &mut rows[at(n.onset_s)..at(n.offset_s)] {
            row[n.key.index()] = code;
        }
    }
    FrameFingering { rows }
}

/// Writes `frames/<piece>.parquet` for every piece of `pieces` from `choice`; returns how many
/// notes had a fingering.
pub fn write_all(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    choice: Choice,
    tick: impl Fn() + Sync,
) -> Result<usize, DataError> {
    let codes = fingering::required(dataset, choice)?;
    let all = notes::read(&dataset.notes_path())?;
    let mut by_piece: HashMap<&PieceId, Vec<&Note>> = HashMap::new();
    for n in &all {
        by_piece.entry(&n.piece_id).or_default().push(n);
    }
    let fps = dataset.info().fps;
    data_schema::parallel::map_pieces(pieces, |piece| {
        let list = by_piece.get(&piece.piece_id).cloned().unwrap_or_default();
        let f = matrix(&list, &codes, fps, piece.n_frames as usize);
        frame_fingering::write(&dataset.frames_path(&piece.piece_id), &f)?;
        tick();
        Ok::<_, DataError>(())
    })?;
    Ok(all
        .iter()
        .filter(|n| codes.get(&n.piece_id, n.note_id).is_some())
        .count())
}
