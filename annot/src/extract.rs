//! The rule-based extractor: which finger pressed each note, how sure, and why not surer.
//!
//! Per piece: the evidence of every tip for every note ([`crate::evidence`]), simultaneous
//! notes decided jointly ([`crate::assign`]), then a Viterbi pass per hand
//! ([`crate::sequence`]). Onset times come from `notes.parquet` (the MIDI's own tempo map,
//! already in seconds) and frames from the dataset's exact frame rate.

use crate::accuracy::{self, Accuracy};
use crate::assign::{self, CHORD_S, GroupNote};
use crate::evidence::{Evidence, Scorer};
use crate::sequence::{self, SequenceNote};
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::durable::lock::WriteLock;
use data_schema::keyboard::Keyboard;
use data_schema::parallel::map_pieces;
use data_schema::tables::fingering::{self, Choice, NoteFingering, ReviewState, Source};
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::notes::{self, Note};
use data_schema::units::mm_to_m;
use data_schema::{DataError, Finger, FingeringCode, Hand, Joint};
use metrics::contact::ContactGeometry;
use std::collections::HashMap;

/// Below this confidence a proposal says why it is unsure.
pub const SURE: f64 = 0.9;
/// A chosen tip further than this outside its key, or higher above it, was not near the key.
const NEAR_OUTSIDE: f32 = mm_to_m(8.0);
const NEAR_HEIGHT: f32 = mm_to_m(15.0);

/// Why the extractor was unsure of a note.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum Reason {
    /// No fingertip came close to the key around the onset (capture gap or large error).
    NoTipNearKey,
    /// The runner-up is a finger of the other hand.
    HandAmbiguous,
    /// Two tips of one hand explain the note about equally well.
    TwoTipsClose,
    /// The note's own best tip went to another note of its chord.
    ChordConflict,
    /// The finger sequence of the hand overruled the geometric evidence.
    Sequence,
}

impl Reason {
    /// The code written to `fingering.parquet` and review files.
    pub fn as_str(self) -> &'static str {
        match self {
            Reason::NoTipNearKey => "no-tip-near-key",
            Reason::HandAmbiguous => "hand-ambiguous",
            Reason::TwoTipsClose => "two-tips-close",
            Reason::ChordConflict => "chord-conflict",
            Reason::Sequence => "sequence",
        }
    }
}

/// Log-odds taken off a proposal's confidence per unit of its tip's own cost above a perfect
/// fit: a chosen tip that never went down into the key, or sat off its centre, makes any
/// choice suspect even when no other tip fits better (a whole hand captured a key off).
/// Measured on the simulated corpus: ranking by this, the least confident tenth of the
/// proposals holds 82 % of the errors instead of 66 %.
const FIT_WEIGHT: f64 = 2.0;
/// The cost of a perfect fit: inside, at the centre, pressed, moving down.
const PERFECT_FIT: f64 = -1.0;
/// Beyond this the tip is simply wrong; more misfit says nothing more.
const MAX_MISFIT: f64 = 20.0;

/// `p` with its log-odds lowered by the tip's misfit.
fn fit_adjusted(p: f64, cost: f32) -> f64 {
    let p = p.clamp(1e-12, 1.0 - 1e-12);
    let misfit = (f64::from(cost) - PERFECT_FIT).clamp(0.0, MAX_MISFIT);
    let log_odds = (p / (1.0 - p)).ln() - FIT_WEIGHT * misfit;
    1.0 / (1.0 + (-log_odds).exp())
}

/// What the extractor proposes for one note.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proposal {
    /// The note.
    pub note_id: u32,
    /// The proposed finger.
    pub code: FingeringCode,
    /// Probability that `code` is right, 0..=1.
    pub confidence: f64,
    /// The next most likely finger.
    pub runner_up: FingeringCode,
    /// Why unsure, when `confidence` < [`SURE`] or a later stage overruled the evidence.
    pub reason: Option<Reason>,
    /// The frame where the proposed tip fits the note best (for pictures).
    pub contact_frame: usize,
}

/// The proposals for one piece's `notes` (any order) from its motion.
pub fn extract_piece(scorer: &Scorer, notes: &[Note]) -> Vec<Proposal> {
    let mut order: Vec<usize> = (0..notes.len()).collect();
    order.sort_by(|&a, &b| {
        notes[a]
            .onset_s
            .total_cmp(&notes[b].onset_s)
            .then(notes[a].note_id.cmp(&notes[b].note_id))
    });
    let evidence: Vec<Evidence> = notes
        .iter()
        .map(|n| scorer.evidence(n.key, n.onset_s))
        .collect();
    let own_p: Vec<[f64; 10]> = evidence.iter().map(Evidence::probabilities).collect();
    let (marginal, mut chosen) = chords(notes, &order, &own_p);
    let after_chords = chosen.clone();

    // Each hand's sequence, in onset order.
    for hand in Hand::BOTH {
        let members: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&i| chosen[i].hand() == Some(hand))
            .collect();
        let seq: Vec<SequenceNote> = members
            .iter()
            .map(|&i| {
                let mut p = [0.0; 5];
                p.copy_from_slice(&marginal[i][hand.index() * 5..hand.index() * 5 + 5]);
                let total: f64 = p.iter().sum();
                if total > 0.0 {
                    p.iter_mut().for_each(|v| *v /= total);
                }
                SequenceNote {
                    key: notes[i].key,
                    onset_s: notes[i].onset_s,
                    p,
                    chosen: chosen[i].tip().expect("every note gets a finger") - hand.index() * 5,
                }
            })
            .collect();
        for (&i, f) in members.iter().zip(sequence::viterbi(hand, &seq)) {
            chosen[i] = FingeringCode::of(hand, Finger::ALL[f]);
        }
    }

    (0..notes.len())
        .map(|i| {
            let code = chosen[i];
            let ci = code.tip().expect("every note gets a finger");
            let runner = (0..10)
                .filter(|&j| j != ci)
                .max_by(|&a, &b| marginal[i][a].total_cmp(&marginal[i][b]).then(b.cmp(&a)))
                .expect("nine others");
            let runner_up = FingeringCode::of_tip(runner);
            let tip = evidence[i].tips[ci];
            let confidence = fit_adjusted(marginal[i][ci], tip.cost);
            let own_best = (0..10)
                .max_by(|&a, &b| own_p[i][a].total_cmp(&own_p[i][b]))
                .expect("ten tips");
            let reason = if tip.outside > NEAR_OUTSIDE || tip.height > NEAR_HEIGHT {
                Some(Reason::NoTipNearKey)
            } else if code != after_chords[i] {
                Some(Reason::Sequence)
            } else if own_best != ci {
                Some(Reason::ChordConflict)
            } else if confidence < SURE {
                Some(if runner_up.hand() != code.hand() {
                    Reason::HandAmbiguous
                } else {
                    Reason::TwoTipsClose
                })
            } else {
                None
            };
            Proposal {
                note_id: notes[i].note_id,
                code,
                confidence,
                runner_up,
                reason,
                contact_frame: tip.frame,
            }
        })
        .collect()
}

/// Chords (runs of onsets within [`CHORD_S`] of the run's first, `order` sorting `notes` by
/// onset) decided jointly from the tip distributions `p`: each note's marginal and choice.
fn chords(
    notes: &[Note],
    order: &[usize],
    p: &[[f64; 10]],
) -> (Vec<[f64; 10]>, Vec<FingeringCode>) {
    let mut marginal = vec![[0.0; 10]; notes.len()];
    let mut chosen = vec![FingeringCode::NONE; notes.len()];
    let mut start = 0;
    while start < order.len() {
        let first = notes[order[start]].onset_s;
        let mut end = start + 1;
        while end < order.len() && notes[order[end]].onset_s - first <= CHORD_S {
            end += 1;
        }
        let group: Vec<GroupNote> = order[start..end]
            .iter()
            .map(|&i| GroupNote {
                key: notes[i].key,
                p: p[i],
            })
            .collect();
        for (&i, d) in order[start..end].iter().zip(assign::decide(&group)) {
            marginal[i] = d.marginal;
            chosen[i] = d.chosen;
        }
        start = end;
    }
    (marginal, chosen)
}

/// What to extract from.
#[derive(Clone, Debug)]
pub struct ExtractOptions {
    /// Captured motion (the real task) or, to check the rules, the truth.
    pub motion: MotionSource,
}

/// From the captured motion: the real task.
impl Default for ExtractOptions {
    fn default() -> ExtractOptions {
        ExtractOptions {
            motion: MotionSource::Captured,
        }
    }
}

/// The proposals of every piece, in `pieces` order.
pub fn extract(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    options: &ExtractOptions,
    tick: impl Fn() + Sync,
) -> Result<Vec<(PieceId, Vec<Proposal>)>, DataError> {
    let keyboard = Keyboard::standard();
    let geometry = ContactGeometry::new(&dataset.piano()?);
    let fps = dataset.info().fps;
    let mut by_piece: HashMap<PieceId, Vec<Note>> = HashMap::new();
    for n in notes::read(&dataset.notes_path())? {
        by_piece.entry(n.piece_id.clone()).or_default().push(n);
    }
    map_pieces(pieces, |piece| {
        let motion = dataset.read_motion(&options.motion, piece, &Joint::fingertips())?;
        let scorer = Scorer::new(&keyboard, &geometry, &motion, fps).ok_or_else(|| {
            DataError::invalid(
                options.motion.path(dataset, &piece.piece_id),
                "the motion has no fingertip joints to extract from",
            )
        })?;
        let notes = by_piece
            .get(&piece.piece_id)
            .map(Vec::as_slice)
            .unwrap_or_default();
        let proposals = extract_piece(&scorer, notes);
        tick();
        Ok((piece.piece_id.clone(), proposals))
    })
}

/// What `annot extract` did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ExtractReport {
    /// The share of proposals that are right, where the dataset has the truth.
    pub accuracy: Option<f64>,
    /// What the merge into `fingering.parquet` did.
    pub merge: MergeSummary,
    /// Where the key geometry the contacts were judged against came from.
    pub piano: data_schema::dataset::PianoSource,
    /// Every accuracy figure, where the dataset has the truth.
    pub scores: Option<Accuracy>,
    /// Wall-clock seconds of extraction and merge.
    pub seconds: f64,
    /// `fingering.parquet`.
    pub wrote: std::path::PathBuf,
}

/// Proposes every note's finger on `pieces` ([`extract`]), merges the proposals into
/// `fingering.parquet` ([`merge`]) and scores them against the truth where the dataset has it.
pub fn run(
    dataset: &Dataset,
    lock: &WriteLock,
    pieces: &[PieceMeta],
    options: &ExtractOptions,
    tick: impl Fn() + Sync,
) -> Result<ExtractReport, DataError> {
    let started = std::time::Instant::now();
    let proposals = extract(dataset, pieces, options, tick)?;
    let merge = merge(dataset, lock, &proposals)?;
    let seconds = started.elapsed().as_secs_f64();
    let truth = fingering::chosen(dataset, Choice::Truth)?;
    let scores = (!truth.is_empty()).then(|| accuracy::score(&proposals, &truth, pieces));
    Ok(ExtractReport {
        accuracy: scores.as_ref().and_then(|a| a.overall.fraction()),
        merge,
        piano: dataset.piano_source(),
        scores,
        seconds,
        wrote: dataset.fingering_path(),
    })
}

/// What a merge of new proposals into `fingering.parquet` did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MergeSummary {
    /// Rows written from the extractor.
    pub proposed: usize,
    /// Notes a human had reviewed, left exactly as they were.
    pub kept_human: usize,
}

/// Writes `proposals` into the dataset's `fingering.parquet` (atomically) as `source = rule`,
/// leaving every row a human wrote untouched. A note that was queued for review stays queued
/// while the proposal it was queued with stands.
pub fn merge(
    dataset: &Dataset,
    _lock: &WriteLock,
    proposals: &[(PieceId, Vec<Proposal>)],
) -> Result<MergeSummary, DataError> {
    let path = dataset.fingering_path();
    let old: Vec<NoteFingering> = if path.exists() {
        fingering::read(&path)?
    } else {
        Vec::new()
    };
    let mut previous: HashMap<(PieceId, u32), NoteFingering> = old
        .into_iter()
        .map(|r| ((r.piece_id.clone(), r.note_id), r))
        .collect();
    let mut rows = Vec::new();
    let mut summary = MergeSummary::default();
    for (piece, list) in proposals {
        for p in list {
            let before = previous.remove(&(piece.clone(), p.note_id));
            if let Some(human) = before.as_ref().filter(|r| r.source == Source::Human) {
                rows.push(human.clone());
                summary.kept_human += 1;
                continue;
            }
            let still_queued = before.as_ref().is_some_and(|r| {
                r.source == Source::Rule && r.review == ReviewState::Queued && r.code == p.code
            });
            rows.push(NoteFingering {
                piece_id: piece.clone(),
                note_id: p.note_id,
                code: p.code,
                confidence: p.confidence as f32,
                source: Source::Rule,
                review: if still_queued {
                    ReviewState::Queued
                } else {
                    ReviewState::Unreviewed
                },
                runner_up: Some(p.runner_up),
                reason: p.reason.map(|r| r.as_str().to_string()),
                reviewer: None,
                pass: None,
                reviewed_at: None,
            });
            summary.proposed += 1;
        }
    }
    // Rows of pieces not extracted this time stay as they were.
    let mut rest: Vec<NoteFingering> = previous.into_values().collect();
    rest.sort_by(|a, b| (&a.piece_id, a.note_id).cmp(&(&b.piece_id, b.note_id)));
    summary.kept_human += rest.iter().filter(|r| r.source == Source::Human).count();
    rows.extend(rest);
    fingering::write(&path, &rows)?;
    Ok(summary)
}
