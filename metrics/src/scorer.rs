//! Scoring motion of a dataset's pieces: a [`Scorer`] reads what every score needs once — the
//! notes by piece with the chosen fingering, the key geometry, the frame rate — and then
//! scores any motion held in memory, so that a caller scoring many motions of the same pieces
//! (`synth`'s nine sub-stages, `metrics compare`'s two) reads the tables and builds the key
//! BVH once, and one that synthesises motion scores it without writing it first.
//! The `*_of` methods read a source's motion from the disk piece by piece, in parallel, one
//! piece at a time in memory per thread.

use crate::contact::{ContactGeometry, Thresholds};
use crate::f1::{Level, Match, Scope, Tally, frame_tallies, note_tally};
use crate::frames::{ScoredNote, detected, sounding};
use crate::pose::{self, PoseTally};
use crate::skeleton::{self, HAND_LIMITS, SkeletonSums};
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::parallel::map_pieces;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::Motion;
use data_schema::tables::{fingering, notes};
use data_schema::units::FrameRate;
use data_schema::{DataError, Hand, Joint, PerHand};
use std::collections::HashMap;

/// The notes of every piece, with the dataset's best fingering where it has one (see
/// [`fingering::Choice::Best`]).
fn load_notes(dataset: &Dataset) -> Result<HashMap<PieceId, Vec<ScoredNote>>, DataError> {
    // The two tables are independent and each takes a few tenths of a second: read them side
    // by side.
    let (codes, all) = std::thread::scope(|scope| {
        let codes = scope.spawn(|| fingering::chosen(dataset, fingering::Choice::Best));
        let all = notes::read(&dataset.notes_path());
        (
            codes.join().expect("reading the fingering does not panic"),
            all,
        )
    });
    let (codes, all) = (codes?, all?);
    let mut by_piece: HashMap<PieceId, Vec<ScoredNote>> = HashMap::new();
    // Notes are stored piece by piece: one lookup per run.
    for run in all.chunk_by(|a, b| a.piece_id == b.piece_id) {
        let piece = &run[0].piece_id;
        let fingers = codes.piece(piece);
        let list = by_piece.entry(piece.clone()).or_default();
        list.extend(run.iter().map(|n| {
            ScoredNote {
                key: n.key,
                onset_s: n.onset_s,
                offset_s: n.offset_s,
                hand: n.hand,
                code: fingers
                    .and_then(|f| f.get(&n.note_id))
                    .copied()
                    .filter(|c| c.get() > 0),
            }
        }));
    }
    Ok(by_piece)
}

/// Options of a key-contact evaluation.
#[derive(Clone, Copy, Debug)]
pub struct F1Options {
    /// Press thresholds.
    pub thresholds: Thresholds,
    /// Frame, frame-mean or note level.
    pub level: Level,
    /// Key or key-and-finger matching.
    pub matching: Match,
}

/// Key-contact scores of one piece.
#[derive(Clone, Debug)]
pub struct PieceF1 {
    /// The piece.
    pub piece: PieceMeta,
    /// Per hand and for both.
    pub tallies: PerHand<Tally>,
    /// Whether every note of the piece has a known hand (else the per-hand tallies mean nothing).
    pub hands_known: bool,
}

/// What scoring motion of a dataset needs, read once ([module doc](self)).
pub struct Scorer<'d> {
    dataset: &'d Dataset,
    notes: HashMap<PieceId, Vec<ScoredNote>>,
    geometry: ContactGeometry,
    fps: FrameRate,
}

impl<'d> Scorer<'d> {
    /// Reads the notes and the chosen fingering of every piece of `dataset` and builds its key
    /// geometry.
    pub fn open(dataset: &'d Dataset) -> Result<Scorer<'d>, DataError> {
        Ok(Scorer {
            dataset,
            notes: load_notes(dataset)?,
            geometry: ContactGeometry::new(&dataset.piano()?),
            fps: dataset.info().fps,
        })
    }

    /// The dataset it scores.
    pub fn dataset(&self) -> &'d Dataset {
        self.dataset
    }

    /// The key geometry contacts are judged against.
    pub fn geometry(&self) -> &ContactGeometry {
        &self.geometry
    }

    /// The notes of `piece`, with their fingers where the dataset has them.
    pub(crate) fn notes(&self, piece: &PieceMeta) -> &[ScoredNote] {
        self.notes
            .get(&piece.piece_id)
            .map(Vec::as_slice)
            .unwrap_or_default()
    }

    /// Key contact of `motion`, a motion of `piece`.
    pub fn f1(&self, piece: &PieceMeta, motion: &Motion, options: F1Options) -> PieceF1 {
        let piece_notes = self.notes(piece);
        let detail = options.matching.detail();
        let pressed = detected(motion, &self.geometry, &options.thresholds, detail);
        let tallies = match options.level {
            Level::Note => PerHand::from_fn(|hand| {
                note_tally(
                    &pressed,
                    piece_notes,
                    self.fps,
                    Scope::of(hand),
                    options.matching,
                )
            }),
            Level::Frame | Level::FrameMean => {
                let down = sounding(piece_notes, self.fps, motion.n_frames(), detail);
                frame_tallies(&pressed, &down, options.matching)
            }
        };
        PieceF1 {
            piece: piece.clone(),
            tallies,
            hands_known: piece_notes.iter().all(|n| n.owner().is_some()),
        }
    }

    /// Key contact of `source`'s motion of each of `pieces`, in their order.
    pub fn f1_of(
        &self,
        pieces: &[PieceMeta],
        source: &MotionSource,
        options: F1Options,
    ) -> Result<Vec<PieceF1>, DataError> {
        map_pieces(pieces, |piece| {
            let motion = self
                .dataset
                .read_motion(source, piece, &Joint::fingertips())?;
            Ok(self.f1(piece, &motion, options))
        })
    }

    /// Heights of the annotated finger's tip at note onsets of `source` over `pieces`, per
    /// key colour (notes without an annotated finger are skipped: nobody knows which tip to
    /// look at).
    pub fn onset_heights(
        &self,
        pieces: &[PieceMeta],
        source: &MotionSource,
    ) -> Result<OnsetHeights, DataError> {
        let per_piece = map_pieces(pieces, |piece| {
            let motion = self
                .dataset
                .read_motion(source, piece, &Joint::fingertips())?;
            let mut h = OnsetHeights::default();
            for note in self.notes(piece) {
                let Some((hand, finger)) = note.code.and_then(|c| c.assignment()) else {
                    continue;
                };
                let frame = self.fps.frame_at_or_after(note.onset_s) as usize;
                if frame >= motion.n_frames() {
                    continue;
                }
                let Some(tip) = motion.position(hand, frame, Joint::tip(finger)) else {
                    continue;
                };
                if note.key.is_black() {
                    h.black.push(tip.z)
                } else {
                    h.white.push(tip.z)
                }
            }
            Ok(h)
        })?;
        let mut all = OnsetHeights::default();
        for h in per_piece {
            all.white.extend(h.white);
            all.black.extend(h.black);
        }
        all.white.sort_by(f32::total_cmp);
        all.black.sort_by(f32::total_cmp);
        Ok(all)
    }
}

/// Pose errors of one piece.
#[derive(Clone, Debug)]
pub struct PiecePose {
    /// The piece.
    pub piece: PieceMeta,
    /// Per group and hand.
    pub tally: PoseTally,
    /// Skeleton validity of the motion and of the reference, per hand, where both have all 21
    /// joints and the captured motion gives the pianist's bones.
    pub skeleton: Option<PieceSkeleton>,
}

/// Skeleton figures of one piece, left hand first, against the pianist's bones as the
/// captured motion measures them ([`skeleton::hand_bones`]), or the reference where the piece
/// has no capture.
#[derive(Clone, Copy, Debug)]
pub struct PieceSkeleton {
    /// Of the motion scored.
    pub motion: [SkeletonSums; 2],
    /// Of the reference it is compared with.
    pub reference: [SkeletonSums; 2],
    /// Whether the bones are the pianist's (the piece has a capture) rather than the
    /// reference's own.
    pub pianists_bones: bool,
}

/// Compares `pred`, a motion of `piece`, with `reference`. The skeleton figures, where both
/// have all 21 joints, measure the bones against the pianist's as `captured` (the piece's
/// captured motion, which may be either of the two) gives them, or against the reference's own
/// where the piece has no capture (synthesised from MIDI alone).
pub fn piece_pose(
    piece: &PieceMeta,
    pred: &Motion,
    reference: &Motion,
    captured: Option<&Motion>,
) -> PiecePose {
    let whole = |m: &Motion| m.joints().len() == Joint::COUNT;
    let skeleton = if whole(pred) && whole(reference) {
        let (bones_from, pianists) = match captured {
            Some(c) => (c, true),
            None => (reference, false),
        };
        piece_skeleton(pred, reference, bones_from, pianists)
    } else {
        None
    };
    PiecePose {
        piece: piece.clone(),
        tally: pose::tally(pred, reference),
        skeleton,
    }
}

/// [`piece_pose`] of `pred`'s motion against `reference`'s (usually
/// [`Dataset::reference_motion`]) on each of `pieces`, in their order.
pub fn pose_of(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    pred: &MotionSource,
    reference: &MotionSource,
) -> Result<Vec<PiecePose>, DataError> {
    let all: Vec<Joint> = Joint::all().collect();
    map_pieces(pieces, |piece| {
        let p = dataset.read_motion(pred, piece, &all)?;
        let r = dataset.read_motion(reference, piece, &all)?;
        // The pianist's bones come from the captured motion, read a third time only where
        // neither side is it and the skeleton is measured at all.
        let whole = p.joints().len() == Joint::COUNT && r.joints().len() == Joint::COUNT;
        let captured = match whole {
            true => dataset.captured_beside(piece, &[(pred, &p), (reference, &r)])?,
            false => None,
        };
        let captured = captured.as_deref();
        Ok(piece_pose(piece, &p, &r, captured))
    })
}

fn piece_skeleton(
    motion: &Motion,
    reference: &Motion,
    captured: &Motion,
    pianists_bones: bool,
) -> Option<PieceSkeleton> {
    let mut out = PieceSkeleton {
        motion: [SkeletonSums::default(); 2],
        reference: [SkeletonSums::default(); 2],
        pianists_bones,
    };
    for hand in Hand::BOTH {
        let bones = skeleton::hand_bones(captured, hand)?;
        out.motion[hand.index()] = skeleton::tally(motion, hand, &bones, &HAND_LIMITS)?;
        out.reference[hand.index()] = skeleton::tally(reference, hand, &bones, &HAND_LIMITS)?;
    }
    Some(out)
}

/// Heights of the annotated finger's tip at note onsets, per key colour: what the press
/// thresholds are calibrated from.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct OnsetHeights {
    /// At white-key onsets, metres, sorted.
    pub white: Vec<f32>,
    /// At black-key onsets, metres, sorted.
    pub black: Vec<f32>,
}
