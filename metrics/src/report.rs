//! Reports of scores, one per `metrics` command: key contact pooled and per piece, stratified by
//! difficulty or period, with the per-piece CSV file; pose errors; threshold calibration; the
//! paired comparison of two motions. Each is a `Serialize` value that prints as a table or as
//! JSON.

use crate::contact::Thresholds;
use crate::f1::{Level, Match, Prf, Tally};
use crate::pose::{ByGroup, Group, PoseSums};
use crate::scorer::{self, F1Options, PieceF1, PiecePose, Scorer};
use crate::skeleton::{HAND_LIMITS, Limits, SkeletonSums};
use crate::stats::{PairedTest, Summary, paired_t_test, summarize};
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::durable::atomic::write_atomic;
use data_schema::quantile::quantile;
use data_schema::tables::metadata::PieceMeta;
use data_schema::units::m_to_mm;
use data_schema::{DataError, Hand, PerHand};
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

/// One hand's (or both hands') scores and the counts behind them. In JSON, a ratio with
/// nothing to count (a hand that played no note and was detected nowhere) is `null`, never a
/// 0 that reads as a total failure.
#[derive(Clone, Copy, Debug)]
pub struct HandScore {
    /// Precision, recall, F1 (0 where nothing was counted: see [`HandScore::defined`]).
    pub prf: Prf,
    /// The counts.
    pub tally: Tally,
}

impl HandScore {
    /// Precision, recall and F1 where they are defined: precision needs a detection, recall a
    /// note, F1 either.
    pub fn defined(&self) -> [Option<f64>; 3] {
        let t = &self.tally;
        let detected = t.tp_detected + t.fp > 0;
        let truth = t.tp_truth + t.fn_ > 0;
        [
            detected.then_some(self.prf.precision),
            truth.then_some(self.prf.recall),
            (detected || truth).then_some(self.prf.f1),
        ]
    }
}

impl serde::Serialize for HandScore {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let [precision, recall, f1] = self.defined();
        let mut map = serializer.serialize_map(Some(4))?;
        map.serialize_entry("precision", &precision)?;
        map.serialize_entry("recall", &recall)?;
        map.serialize_entry("f1", &f1)?;
        map.serialize_entry("tally", &self.tally)?;
        map.end()
    }
}

/// Pools `pieces` at `level`.
pub fn summarize_f1(pieces: &[&PieceF1], level: Level) -> F1Summary {
    let pooled = |hand: &dyn Fn(&PerHand<Tally>) -> &Tally| {
        let mut t = Tally::default();
        for p in pieces {
            t.add(hand(&p.tallies));
        }
        HandScore {
            prf: t.prf(level),
            tally: t,
        }
    };
    let f1s: Vec<f64> = pieces
        .iter()
        .map(|p| p.tallies.both.prf(level).f1)
        .collect();
    let hands_known = pieces.iter().all(|p| p.hands_known);
    F1Summary {
        pieces: pieces.len(),
        both: pooled(&|t| &t.both),
        left: hands_known.then(|| pooled(&|t| &t.left)),
        right: hands_known.then(|| pooled(&|t| &t.right)),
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
    // A hand that played nothing and was detected nowhere has no F1: an empty cell.
    let hand_f1 = |tally: &Tally| {
        let score = HandScore {
            prf: tally.prf(level),
            tally: *tally,
        };
        score.defined()[2].map_or(String::new(), |f| format!("{f:.6}"))
    };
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
            let t = &p.tallies;
            let both = t.both.prf(level);
            out.write_record([
                p.piece.piece_id.to_string(),
                p.piece.difficulty.level().to_string(),
                p.piece.period.to_string(),
                format!("{:.6}", both.precision),
                format!("{:.6}", both.recall),
                format!("{:.6}", both.f1),
                t.both.tp_detected.to_string(),
                t.both.fp.to_string(),
                t.both.fn_.to_string(),
                hand_f1(&t.left),
                hand_f1(&t.right),
            ])?;
        }
        out.flush()
    })
}

/// Pose sums pooled over pieces, per group and hand; `None` where a piece lacks the group's
/// joints. Both hands are the pooled left plus the pooled right.
pub fn pool_pose(scored: &[PiecePose]) -> ByGroup<PerHand<Option<PoseSums>>> {
    ByGroup::from_fn(|group| {
        let hand = |hand: Hand| {
            scored.iter().try_fold(PoseSums::default(), |mut acc, p| {
                acc.add(p.tally.get(group).hand(hand).as_ref()?);
                Some(acc)
            })
        };
        PoseSums::per_hand(hand(Hand::Left), hand(Hand::Right))
    })
}

/// How a key-contact report groups pieces beside the pooled figures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum By {
    /// Henle difficulty level.
    Difficulty,
    /// Musical period.
    Period,
}

/// One group of a stratified report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Stratum {
    /// `difficulty 4`, `Romantic`.
    pub group: String,
    /// Its scores.
    pub summary: F1Summary,
}

/// The press thresholds of a report, millimetres from the white-key top plane.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ThresholdsMm {
    /// For black keys.
    pub black: f32,
    /// For white keys.
    pub white: f32,
}

impl From<Thresholds> for ThresholdsMm {
    fn from(t: Thresholds) -> ThresholdsMm {
        ThresholdsMm {
            black: m_to_mm(t.black),
            white: m_to_mm(t.white),
        }
    }
}

/// What `metrics f1` reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct F1Report {
    /// Per group, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub by: Option<Vec<Stratum>>,
    /// The level scored at.
    pub level: Level,
    /// Key or key-and-finger matching.
    #[serde(rename = "match")]
    pub matching: Match,
    /// The motion scored.
    pub motion: String,
    /// Where the key geometry the contacts were judged against came from.
    pub piano: data_schema::dataset::PianoSource,
    /// Pooled over the pieces.
    pub summary: F1Summary,
    /// The press thresholds.
    pub thresholds_mm: ThresholdsMm,
    /// Each piece's scores (for [`write_per_piece_csv`]; not part of the JSON).
    #[serde(skip)]
    pub pieces: Vec<PieceF1>,
}

/// Key contact of `source` on `pieces`, pooled, and stratified `by` when asked.
pub fn f1_report(
    scorer: &Scorer,
    pieces: &[PieceMeta],
    source: &MotionSource,
    options: F1Options,
    by: Option<By>,
) -> Result<F1Report, DataError> {
    let scored = scorer.f1_of(pieces, source, options)?;
    let all: Vec<&PieceF1> = scored.iter().collect();
    let summary = summarize_f1(&all, options.level);
    let by = by.map(|by| match by {
        By::Difficulty => stratify(&scored, options.level, |p| p.piece.difficulty.level())
            .into_iter()
            .map(|(k, summary)| Stratum {
                group: format!("difficulty {k}"),
                summary,
            })
            .collect(),
        By::Period => stratify(&scored, options.level, |p| p.piece.period)
            .into_iter()
            .map(|(k, summary)| Stratum {
                group: k.to_string(),
                summary,
            })
            .collect(),
    });
    Ok(F1Report {
        by,
        level: options.level,
        matching: options.matching,
        motion: source.label(),
        piano: scorer.dataset().piano_source(),
        summary,
        thresholds_mm: options.thresholds.into(),
        pieces: scored,
    })
}

/// Error (mm) and acceleration ratio of one joint group, per hand; `None` where the prediction
/// lacks the group's joints.
pub type GroupFigures = PerHand<Option<f64>>;

/// What `metrics pose` reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PoseReport {
    /// Acceleration ratio of all 21 joints.
    pub accel_ratio_mpjpe: GroupFigures,
    /// Acceleration ratio of the fingertips.
    pub accel_ratio_tip: GroupFigures,
    /// Acceleration ratio of the wrist.
    pub accel_ratio_wrist: GroupFigures,
    /// The motion scored.
    pub motion: String,
    /// MPJPE over 21 joints, mm.
    pub mpjpe_mm: GroupFigures,
    /// Pieces scored.
    pub pieces: usize,
    /// What it was compared with.
    pub reference: String,
    /// Skeleton validity, where the motion and the reference have all 21 joints.
    pub skeleton: Option<SkeletonReport>,
    /// Each piece's sums, in the order of the pieces asked for (for per-piece statistics;
    /// not part of the JSON).
    #[serde(skip)]
    pub per_piece: Vec<PiecePose>,
    /// Fingertip error, mm.
    pub tip_mm: GroupFigures,
    /// Wrist error, mm.
    pub wrist_mm: GroupFigures,
}

/// Whether the motion is a hand ([`crate::skeleton`]), beside the same figures of the
/// reference: a share the reference itself has is no fault of the motion's.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SkeletonReport {
    /// Pieces whose bones are the pianist's (the captured motion's medians); the others, with
    /// no capture (a dataset `synth --midi` made), are measured against the reference's own.
    pub pianists_bones: usize,
    /// Pieces measured.
    pub pieces: usize,
    /// Mean |bone length − the pianist's| over bones and frames, mm (see `pianists_bones`).
    pub bone_error_mm: PerHand<f64>,
    /// The same of the reference.
    pub reference_bone_error_mm: PerHand<f64>,
    /// Share of frames breaking any joint limit.
    pub breaking_share: PerHand<f64>,
    /// The same of the reference.
    pub reference_breaking_share: PerHand<f64>,
    /// Shares of frames (both hands) with a joint bending backwards, flexed beyond its range,
    /// a knuckle abducted beyond its range: the motion's, then the reference's.
    pub by_limit: [LimitShares; 2],
    /// The limits.
    pub limits: Limits,
}

/// Shares of frames breaking each kind of limit.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct LimitShares {
    /// A middle or distal joint bending backwards.
    pub backwards: f64,
    /// A middle or distal joint flexed beyond its range.
    pub overflexed: f64,
    /// A knuckle abducted beyond its range.
    pub abducted: f64,
}

impl LimitShares {
    fn of(sums: &SkeletonSums) -> LimitShares {
        let share = |n: u64| n as f64 / sums.frames.max(1) as f64;
        LimitShares {
            backwards: share(sums.backwards),
            overflexed: share(sums.overflexed),
            abducted: share(sums.abducted),
        }
    }
}

/// Pools the skeleton figures of `scored`; `None` unless every piece has them.
fn pool_skeleton(scored: &[PiecePose]) -> Option<SkeletonReport> {
    let mut sums = [[SkeletonSums::default(); 2]; 2];
    for piece in scored {
        let s = piece.skeleton.as_ref()?;
        for (which, hands) in [s.motion, s.reference].iter().enumerate() {
            for hand in 0..2 {
                sums[which][hand].add(&hands[hand]);
            }
        }
    }
    if scored.is_empty() {
        return None;
    }
    let both = |hands: &[SkeletonSums; 2]| {
        let mut both = hands[0];
        both.add(&hands[1]);
        both
    };
    let per_hand = |hands: &[SkeletonSums; 2], figure: fn(&SkeletonSums) -> f64| PerHand {
        left: figure(&hands[0]),
        right: figure(&hands[1]),
        both: figure(&both(hands)),
    };
    Some(SkeletonReport {
        pianists_bones: scored
            .iter()
            .filter(|p| p.skeleton.is_some_and(|s| s.pianists_bones))
            .count(),
        pieces: scored.len(),
        bone_error_mm: per_hand(&sums[0], SkeletonSums::bone_error_mm),
        reference_bone_error_mm: per_hand(&sums[1], SkeletonSums::bone_error_mm),
        breaking_share: per_hand(&sums[0], SkeletonSums::breaking_share),
        reference_breaking_share: per_hand(&sums[1], SkeletonSums::breaking_share),
        by_limit: [
            LimitShares::of(&both(&sums[0])),
            LimitShares::of(&both(&sums[1])),
        ],
        limits: HAND_LIMITS,
    })
}

impl PoseReport {
    /// Error in mm of `group`, per hand.
    pub fn error_mm(&self, group: Group) -> &GroupFigures {
        match group {
            Group::Fingertips => &self.tip_mm,
            Group::Wrist => &self.wrist_mm,
            Group::Full => &self.mpjpe_mm,
        }
    }

    /// Acceleration ratio of `group`, per hand.
    pub fn accel_ratio(&self, group: Group) -> &GroupFigures {
        match group {
            Group::Fingertips => &self.accel_ratio_tip,
            Group::Wrist => &self.accel_ratio_wrist,
            Group::Full => &self.accel_ratio_mpjpe,
        }
    }
}

/// Pose errors of `pred` on `pieces` against `reference` (see [`scorer::pose_of`]).
pub fn pose_report(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    pred: &MotionSource,
    reference: &MotionSource,
) -> Result<PoseReport, DataError> {
    let scored = scorer::pose_of(dataset, pieces, pred, reference)?;
    Ok(PoseReport::pooled(pred.label(), reference.label(), scored))
}

impl PoseReport {
    /// The report of `scored`, the pieces of motion `motion` against `reference`, pooled in
    /// their order.
    pub fn pooled(motion: String, reference: String, scored: Vec<PiecePose>) -> PoseReport {
        let pooled = pool_pose(&scored);
        let error = |g: Group| pooled.get(g).map(|s| s.map(|s| s.error_mm()));
        let accel = |g: Group| pooled.get(g).map(|s| s.map(|s| s.accel_ratio()));
        PoseReport {
            accel_ratio_mpjpe: accel(Group::Full),
            accel_ratio_tip: accel(Group::Fingertips),
            accel_ratio_wrist: accel(Group::Wrist),
            motion,
            mpjpe_mm: error(Group::Full),
            pieces: scored.len(),
            reference,
            skeleton: pool_skeleton(&scored),
            tip_mm: error(Group::Fingertips),
            wrist_mm: error(Group::Wrist),
            per_piece: scored,
        }
    }
}

/// Quantiles of the tip heights at onsets on one key colour, mm ([`data_schema::quantile`]).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct HeightQuantiles {
    /// The median: the calibrated threshold.
    pub median_mm: Option<f64>,
    /// Onsets measured.
    pub n: usize,
    /// 5th percentile.
    pub p05_mm: Option<f64>,
    /// 25th percentile.
    pub p25_mm: Option<f64>,
    /// 75th percentile.
    pub p75_mm: Option<f64>,
    /// 95th percentile.
    pub p95_mm: Option<f64>,
}

impl HeightQuantiles {
    fn of(sorted_m: &[f32]) -> HeightQuantiles {
        let mm: Vec<f64> = sorted_m.iter().map(|&v| f64::from(m_to_mm(v))).collect();
        let q = |q: f64| quantile(&mm, q);
        HeightQuantiles {
            median_mm: q(0.5),
            n: mm.len(),
            p05_mm: q(0.05),
            p25_mm: q(0.25),
            p75_mm: q(0.75),
            p95_mm: q(0.95),
        }
    }
}

/// What `metrics calibrate` reports: press thresholds from the annotated finger's tip height
/// at note onsets.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Calibration {
    /// Black-key onsets.
    pub black: HeightQuantiles,
    /// The motion measured.
    pub motion: String,
    /// How a threshold follows from the heights.
    pub rule: &'static str,
    /// White-key onsets.
    pub white: HeightQuantiles,
}

impl Calibration {
    /// The thresholds the rule gives, where both colours have onsets.
    pub fn thresholds_mm(&self) -> Option<ThresholdsMm> {
        Some(ThresholdsMm {
            black: self.black.median_mm? as f32,
            white: self.white.median_mm? as f32,
        })
    }
}

/// Calibrates press thresholds from `source` on `pieces`: the threshold of each key colour is
/// the median tip height of the annotated finger at that colour's note onsets.
pub fn calibrate(
    scorer: &Scorer,
    pieces: &[PieceMeta],
    source: &MotionSource,
) -> Result<Calibration, DataError> {
    let heights = scorer.onset_heights(pieces, source)?;
    Ok(Calibration {
        black: HeightQuantiles::of(&heights.black),
        motion: source.label(),
        rule: "threshold = median tip height at onset",
        white: HeightQuantiles::of(&heights.white),
    })
}

/// What `metrics compare` reports: per-piece F1 of two motions and the paired t-test.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    /// The first motion.
    pub a: String,
    /// Its per-piece F1.
    pub a_f1: Option<Summary>,
    /// The second motion.
    pub b: String,
    /// Its per-piece F1.
    pub b_f1: Option<Summary>,
    /// `a` against `b`; `None` where undefined (fewer than two pieces, identical differences).
    pub paired_t_test: Option<PairedTest>,
}

/// Compares the per-piece F1 (both hands) of `a` and `b` on `pieces`.
pub fn compare(
    scorer: &Scorer,
    pieces: &[PieceMeta],
    a: &MotionSource,
    b: &MotionSource,
    options: F1Options,
) -> Result<Comparison, DataError> {
    let f1_of = |s: &MotionSource| -> Result<Vec<f64>, DataError> {
        Ok(scorer
            .f1_of(pieces, s, options)?
            .iter()
            .map(|p| p.tallies.both.prf(options.level).f1)
            .collect())
    };
    let (fa, fb) = (f1_of(a)?, f1_of(b)?);
    Ok(Comparison {
        a: a.label(),
        a_f1: summarize(&fa),
        b: b.label(),
        b_f1: summarize(&fb),
        paired_t_test: paired_t_test(&fa, &fb),
    })
}
