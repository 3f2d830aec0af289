//! Everything the cascade computes from the notes before any network runs, per piece and hand:
//! Stage 1's fingertips, the press mask, the fingering and context groups ([`crate::features`])
//! and the wrist's region offset. Training windows and inference both start here.

use crate::features::{self, CONTEXT_WIDTH, FINGERING_WIDTH};
use crate::stage1::{Press, hand_tips, press_spans};
use crate::window::LowPass;
use data_schema::dataset::{Dataset, PieceId};
use data_schema::keyboard::Keyboard;
use data_schema::tables::fingering::{self, Choice};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::{notes, pedal};
use data_schema::units::FrameRate;
use data_schema::{DataError, Hand, Key};
use glam::Vec3;
use prior::{Prior, region_of};
use std::collections::HashMap;

/// The notes of every piece with the chosen fingering, and the sustain pedal.
pub struct Music {
    presses: HashMap<PieceId, Vec<Press>>,
    pedal: HashMap<PieceId, Vec<(f64, u8)>>,
}

impl Music {
    /// Reads the dataset's notes, the `choice` fingering and `pedal.parquet` (none when absent).
    pub fn read(dataset: &Dataset, choice: Choice) -> Result<Music, DataError> {
        let codes = fingering::chosen(dataset, choice)?;
        let mut presses: HashMap<PieceId, Vec<Press>> = HashMap::new();
        for n in notes::read(&dataset.notes_path())? {
            if let Some(code) = codes.get(&n.piece_id, n.note_id) {
                presses.entry(n.piece_id.clone()).or_default().push(Press {
                    key: n.key,
                    onset_s: n.onset_s,
                    offset_s: n.offset_s,
                    code,
                    velocity: n.velocity,
                });
            }
        }
        let mut pedal_by: HashMap<PieceId, Vec<(f64, u8)>> = HashMap::new();
        if dataset.pedal_path().exists() {
            for e in pedal::read(&dataset.pedal_path())? {
                pedal_by
                    .entry(e.piece_id)
                    .or_default()
                    .push((e.time_s, e.value));
            }
        }
        Ok(Music {
            presses,
            pedal: pedal_by,
        })
    }

    /// The piece's fingered notes (none for a piece without any).
    pub fn presses(&self, piece: &PieceId) -> &[Press] {
        self.presses
            .get(piece)
            .map(Vec::as_slice)
            .unwrap_or_default()
    }

    fn pedal(&self, piece: &PieceId) -> &[(f64, u8)] {
        self.pedal.get(piece).map(Vec::as_slice).unwrap_or_default()
    }
}

/// What the networks of one hand are given, frame by frame.
pub struct HandInputs {
    /// Stage 1's fingertips, thumb first.
    pub tips: Vec<[Vec3; 5]>,
    /// Which fingers press: their Y and Z stay Stage 1's.
    pub mask: Vec<[bool; 5]>,
    /// [`features::fingering`].
    pub fingering: Vec<[f32; FINGERING_WIDTH]>,
    /// [`features::context`].
    pub context: Vec<[f32; CONTEXT_WIDTH]>,
    /// The prior's wrist offset δ for the region the hand plays in, smoothed.
    pub wrist_offset: Vec<Vec3>,
}

/// How fast the wrist's region offset may change when the hand moves between regions, Hz.
const OFFSET_CUTOFF_HZ: f64 = 1.0;

/// The inputs of both hands of `piece`, left first.
pub fn piece_inputs(
    music: &Music,
    prior: &Prior,
    keyboard: &Keyboard,
    piece: &PieceMeta,
    fps: FrameRate,
) -> [HandInputs; 2] {
    let presses = music.presses(&piece.piece_id);
    let n = piece.n_frames as usize;
    Hand::BOTH.map(|hand| {
        let spans = press_spans(hand, presses, fps, n);
        let tips = hand_tips(prior, keyboard, hand, presses, fps, n);
        let mask = features::press_mask(&spans, n);
        let fingering = features::fingering(&spans, fps, n);
        let context = features::context(hand, presses, music.pedal(&piece.piece_id), fps, n);
        let wrist_offset = wrist_offset(prior, hand, &spans, fps, n);
        HandInputs {
            tips,
            mask,
            fingering,
            context,
            wrist_offset,
        }
    })
}

/// Per frame, the prior's wrist offset for the region of the mean pressed key, as the prior
/// measured it; between presses the key moves linearly from one press to the next (held
/// before the first and after the last; the hand's rest key when it plays nothing), and the
/// offset is low-passed so that crossing a region boundary is not a step.
fn wrist_offset(
    prior: &Prior,
    hand: Hand,
    spans: &[Vec<crate::stage1::PressSpan>; 5],
    fps: FrameRate,
    n: usize,
) -> Vec<Vec3> {
    let mut sum = vec![0.0f32; n];
    let mut count = vec![0u32; n];
    for list in spans {
        for s in list {
            for t in s.on..s.off {
                sum[t] += s.key.index() as f32;
                count[t] += 1;
            }
        }
    }
    let rest = match hand {
        Hand::Left => Key::new(27).expect("C3"),
        Hand::Right => Key::new(51).expect("C5"),
    };
    let known: Vec<Option<f32>> = (0..n)
        .map(|t| (count[t] > 0).then(|| sum[t] / count[t] as f32))
        .collect();
    let keys = fill_linear(&known, rest.index() as f32);
    let regions = &prior.hand(hand).wrist;
    let offsets: Vec<Vec3> = keys
        .iter()
        .map(|&k| prior::vec3(regions[region_of(k)].offset))
        .collect();
    let lp = LowPass::new(OFFSET_CUTOFF_HZ, fps.fps());
    let axes: [Vec<f32>; 3] =
        std::array::from_fn(|a| lp.filter(&offsets.iter().map(|v| v[a]).collect::<Vec<_>>()));
    (0..n)
        .map(|t| Vec3::new(axes[0][t], axes[1][t], axes[2][t]))
        .collect()
}

/// `known` with gaps filled linearly between known neighbours, held at the ends, `rest` when
/// nothing is known.
fn fill_linear(known: &[Option<f32>], rest: f32) -> Vec<f32> {
    let mut out = vec![rest; known.len()];
    let mut last: Option<(usize, f32)> = None;
    for (t, k) in known.iter().enumerate() {
        let Some(v) = *k else { continue };
        match last {
            Some((lt, lv)) => {
                for (i, slot) in out.iter_mut().enumerate().take(t).skip(lt + 1) {
                    *slot = lv + (v - lv) * (i - lt) as f32 / (t - lt) as f32;
                }
            }
            None => out[..t].fill(v),
        }
        out[t] = v;
        last = Some((t, v));
    }
    if let Some((lt, lv)) = last {
        out[lt + 1..].fill(lv);
    }
    out
}
