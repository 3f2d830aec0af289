//! Reports of scores: pooled and per-piece figures, stratified by difficulty or period, and the
//! per-piece CSV file.

use crate::evaluate::PieceF1;
use crate::f1::{Level, Prf, Tally};
use crate::stats::{Summary, summarize};
use data_schema::DataError;
use data_schema::atomic::write_atomic;
use std::path::Path;

/// Scores pooled over pieces, for both hands, left and right, with the spread of per-piece F1.
#[derive(Clone, Debug, serde::Serialize)]
pub struct F1Summary {
    /// Pieces scored.
    pub pieces: usize,
    /// Both hands: precision, recall, F1 from the pooled tallies.
    pub both: HandScore,
    /// Left hand; `None` when some scored note's hand is unknown (a MIDI file without hand
    /// tracks and no fingering), since its presses could then not be told apart.
    pub left: Option<HandScore>,
    /// Right hand; `None` as for `left`.
    pub right: Option<HandScore>,
    /// Per-piece F1 (both hands): mean ± sd and 95 % confidence interval.
    pub per_piece_f1: Option<Summary>,
}

/// One hand's (or both hands') scores and the counts behind them.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct HandScore {
    /// Precision, recall, F1.
    #[serde(flatten)]
    pub prf: Prf,
    /// The counts.
    pub tally: Tally,
}

/// Pools `pieces` at `level`.
pub fn summarize_f1(pieces: &[&PieceF1], level: Level) -> F1Summary {
    let pooled = |i: usize| {
        let mut t = Tally::default();
        for p in pieces {
            t.add(&p.tallies[i]);
        }
        HandScore {
            prf: t.prf(level),
            tally: t,
        }
    };
    let f1s: Vec<f64> = pieces.iter().map(|p| p.tallies[0].prf(level).f1).collect();
    let hands_known = pieces.iter().all(|p| p.hands_known);
    F1Summary {
        pieces: pieces.len(),
        both: pooled(0),
        left: hands_known.then(|| pooled(1)),
        right: hands_known.then(|| pooled(2)),
        per_piece_f1: summarize(&f1s),
    }
}

/// Groups pieces by `key` (difficulty or period) and summarises each group, in key order.
pub fn stratify<K: Ord + Clone>(
    pieces: &[PieceF1],
    level: Level,
    key: impl Fn(&PieceF1) -> K,
) -> Vec<(K, F1Summary)> {
    let mut keys: Vec<K> = pieces.iter().map(&key).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|k| {
            let group: Vec<&PieceF1> = pieces.iter().filter(|p| key(p) == k).collect();
            (k, summarize_f1(&group, level))
        })
        .collect()
}

/// Writes one row per piece (scores of both hands, then each hand's F1) atomically.
pub fn write_per_piece_csv(path: &Path, pieces: &[PieceF1], level: Level) -> Result<(), DataError> {
    write_atomic(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record([
            "piece_id",
            "difficulty",
            "period",
            "precision",
            "recall",
            "f1",
            "tp",
            "fp",
            "fn",
            "left_f1",
            "right_f1",
        ])?;
        for p in pieces {
            let both = p.tallies[0].prf(level);
            out.write_record([
                p.piece.piece_id.to_string(),
                p.piece.difficulty.level().to_string(),
                p.piece.period.to_string(),
                format!("{:.6}", both.precision),
                format!("{:.6}", both.recall),
                format!("{:.6}", both.f1),
                p.tallies[0].tp_detected.to_string(),
                p.tallies[0].fp.to_string(),
                p.tallies[0].fn_.to_string(),
                format!("{:.6}", p.tallies[1].prf(level).f1),
                format!("{:.6}", p.tallies[2].prf(level).f1),
            ])?;
        }
        out.flush()
    })
}

/// Pose sums pooled over pieces, per group of [`crate::pose::Group::ALL`] and left / right /
/// both; `None` where a piece lacks the group's joints.
pub fn pool_pose(scored: &[crate::evaluate::PiecePose]) -> Vec<[Option<crate::pose::PoseSums>; 3]> {
    (0..crate::pose::Group::ALL.len())
        .map(|g| {
            let hand = |h: usize| {
                scored
                    .iter()
                    .try_fold(crate::pose::PoseSums::default(), |mut acc, p| {
                        acc.add(p.tally[g][h].as_ref()?);
                        Some(acc)
                    })
            };
            let (l, r) = (hand(0), hand(1));
            let both = l.zip(r).map(|(mut a, b)| {
                a.add(&b);
                a
            });
            [l, r, both]
        })
        .collect()
}
