//! How right the extractor is, where the dataset knows the answer: overall, per hand, per
//! difficulty, and how well its confidence predicts being right (a reliability table, to choose
//! the review threshold from).

use crate::extract::Proposal;
use data_schema::Hand;
use data_schema::PieceId;
use data_schema::tables::fingering::Fingerings;
use data_schema::tables::metadata::PieceMeta;
use std::collections::{BTreeMap, HashMap};

/// Confidence bins of the reliability table: `[low, high)`, the last closed.
pub const BINS: [(f64, f64); 7] = [
    (0.0, 0.5),
    (0.5, 0.7),
    (0.7, 0.8),
    (0.8, 0.9),
    (0.9, 0.95),
    (0.95, 0.99),
    (0.99, 1.0),
];

/// Right out of scored.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Count {
    /// Notes with a known answer.
    pub notes: usize,
    /// Of those, proposed right.
    pub right: usize,
}

impl Count {
    fn add(&mut self, right: bool) {
        self.notes += 1;
        self.right += usize::from(right);
    }

    /// `right / notes`, or `None` with nothing scored.
    pub fn fraction(&self) -> Option<f64> {
        (self.notes > 0).then(|| self.right as f64 / self.notes as f64)
    }
}

/// One row of the reliability table.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Bin {
    /// Lower confidence bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
    /// Notes in the bin and how many are right.
    pub count: Count,
    /// Mean confidence in the bin.
    pub mean_confidence: Option<f64>,
}

/// Every figure the extractor is judged by.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Accuracy {
    /// All notes with a known answer.
    pub overall: Count,
    /// By the true hand.
    pub left: Count,
    /// See `left`.
    pub right: Count,
    /// Right hand chosen, whatever the finger.
    pub hand: Count,
    /// By Henle level.
    pub by_difficulty: BTreeMap<u8, Count>,
    /// Confidence vs observed accuracy.
    pub reliability: Vec<Bin>,
    /// The errors that the 10 % least confident proposals hold, as a fraction of all errors:
    /// how much of the work a review queue of that size catches.
    pub errors_in_top_decile: Option<f64>,
}

/// Scores `proposals` against `truth` (notes it lacks are left out).
pub fn score(
    proposals: &[(PieceId, Vec<Proposal>)],
    truth: &Fingerings,
    pieces: &[PieceMeta],
) -> Accuracy {
    let level: HashMap<&PieceId, u8> = pieces
        .iter()
        .map(|p| (&p.piece_id, p.difficulty.level()))
        .collect();
    let mut overall = Count::default();
    let mut hands = [Count::default(); 2];
    let mut hand = Count::default();
    let mut by_difficulty: BTreeMap<u8, Count> = BTreeMap::new();
    let mut bins = vec![(Count::default(), 0.0f64); BINS.len()];
    let mut ranked: Vec<(f64, bool)> = Vec::new();
    for (piece, list) in proposals {
        for p in list {
            let Some(answer) = truth.get(piece, p.note_id) else {
                continue;
            };
            let Some(true_hand) = answer.hand() else {
                continue;
            };
            let right = p.code == answer;
            overall.add(right);
            hands[true_hand.index()].add(right);
            hand.add(p.code.hand() == Some(true_hand));
            if let Some(&l) = level.get(piece) {
                by_difficulty.entry(l).or_default().add(right);
            }
            let b = BINS
                .iter()
                .position(|&(_, high)| p.confidence < high)
                .unwrap_or(BINS.len() - 1);
            bins[b].0.add(right);
            bins[b].1 += p.confidence;
            ranked.push((p.confidence, right));
        }
    }
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let errors = ranked.iter().filter(|r| !r.1).count();
    let top = ranked.len().div_ceil(10);
    let errors_in_top_decile =
        (errors > 0).then(|| ranked[..top].iter().filter(|r| !r.1).count() as f64 / errors as f64);
    Accuracy {
        overall,
        left: hands[Hand::Left.index()],
        right: hands[Hand::Right.index()],
        hand,
        by_difficulty,
        reliability: BINS
            .iter()
            .zip(bins)
            .map(|(&(low, high), (count, sum))| Bin {
                low,
                high,
                count,
                mean_confidence: (count.notes > 0).then(|| sum / count.notes as f64),
            })
            .collect(),
        errors_in_top_decile,
    }
}
