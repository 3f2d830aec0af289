//! Scoring each sub-stage's motion beside the captured motion: the rows of the paper's table.
//! Each piece's motion is scored in memory as the cascade makes it ([`PieceRow::score`]); the
//! pieces' scores of a row are gathered in piece order ([`RowScores`]) and pooled at the end
//! ([`rows`]), as `metrics f1` and `metrics pose` pool theirs.

use crate::SubStage;
use data_schema::PerHand;
use data_schema::tables::metadata::PieceMeta;
use data_schema::tables::motion::Motion;
use fingering::method::Method;
use metrics::contact::Thresholds;
use metrics::pose::Group;
use metrics::report::{GroupFigures, PoseReport, summarize_f1};
use metrics::scorer::{F1Options, PieceF1, PiecePose, Scorer, piece_pose};
use metrics::stats::{PairedTest, Summary, paired_t_test, summarize};
use metrics::{Level, Match, Prf};

/// The thresholds and level every row is scored with: the paper's table.
pub const TABLE_OPTIONS: F1Options = F1Options {
    thresholds: Thresholds::DISKLAVIER,
    level: Level::Frame,
    matching: Match::Key,
};

/// One method's row of the paper-style table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MethodRow {
    /// `captured motion`, `Stage 1`.
    pub method: String,
    /// Key-contact precision / recall / F1 of both hands ([`TABLE_OPTIONS`]).
    pub f1: Prf,
    /// The left hand's; `None` where some note's hand is unknown (as in `metrics f1`).
    pub f1_left: Option<Prf>,
    /// The right hand's; `None` as for the left.
    pub f1_right: Option<Prf>,
    /// The figures piece by piece against the reference: mean ± sd and 95 % CI over pieces.
    pub per_piece: PerPiece<Option<Summary>>,
    /// Paired t-tests over pieces against the baseline row (Stage 1): this row minus it.
    /// `None` for the baseline itself.
    pub vs_baseline: Option<Paired>,
    /// Errors and acceleration ratios against the dataset's reference motion (the truth, or
    /// the capture where there is no truth); `None` without either (a MIDI file alone).
    pub vs_reference: Option<PoseFigures>,
    /// The same against the captured motion, where the reference is the truth: what a user
    /// with real data would measure. `None` for the captured motion itself.
    pub vs_captured: Option<PoseFigures>,
}

/// Per-piece figures of one row (both hands, against the reference): key-contact F1 and the
/// fingertip, wrist and 21-joint errors (mm); `None` where the motion lacks the joints.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct PerPiece<T> {
    /// Key-contact F1.
    pub f1: T,
    /// Fingertip error, mm.
    pub tip_mm: T,
    /// Wrist error, mm.
    pub wrist_mm: T,
    /// MPJPE, mm.
    pub mpjpe_mm: T,
}

impl<T> PerPiece<T> {
    /// The four, each with its name as the table prints it.
    pub fn named(self) -> [(&'static str, T); 4] {
        [
            ("F1", self.f1),
            ("fingertip mm", self.tip_mm),
            ("wrist mm", self.wrist_mm),
            ("MPJPE mm", self.mpjpe_mm),
        ]
    }

    fn map<U>(self, mut f: impl FnMut(T) -> U) -> PerPiece<U> {
        PerPiece {
            f1: f(self.f1),
            tip_mm: f(self.tip_mm),
            wrist_mm: f(self.wrist_mm),
            mpjpe_mm: f(self.mpjpe_mm),
        }
    }

    fn zip<U, V>(self, other: PerPiece<U>, mut f: impl FnMut(T, U) -> V) -> PerPiece<V> {
        PerPiece {
            f1: f(self.f1, other.f1),
            tip_mm: f(self.tip_mm, other.tip_mm),
            wrist_mm: f(self.wrist_mm, other.wrist_mm),
            mpjpe_mm: f(self.mpjpe_mm, other.mpjpe_mm),
        }
    }
}

/// A row against the baseline row, over the same pieces.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Paired {
    /// The baseline's method.
    pub against: String,
    /// The tests; `None` where either lacks the figure or it is undefined (fewer than two
    /// pieces, identical differences).
    pub tests: PerPiece<Option<PairedTest>>,
}

/// Position errors and acceleration ratios against one reference, for each hand and both;
/// `None` where the motion lacks the joints.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct PoseFigures {
    /// Mean fingertip error, mm.
    pub tip_mm: GroupFigures,
    /// Mean wrist error, mm.
    pub wrist_mm: GroupFigures,
    /// MPJPE over all 21 joints, mm.
    pub mpjpe_mm: GroupFigures,
    /// Fingertip acceleration ratio.
    pub tip_accel: GroupFigures,
    /// Wrist acceleration ratio.
    pub wrist_accel: GroupFigures,
    /// Acceleration ratio of all 21 joints.
    pub full_accel: GroupFigures,
    /// Skeleton validity, where the motion has all 21 joints ([`metrics::skeleton`]).
    pub skeleton: Option<SkeletonFigures>,
}

/// A 21-joint motion's skeleton validity beside its reference's.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct SkeletonFigures {
    /// Mean bone-length error against the pianist's (the captured motion's), mm.
    pub bone_error_mm: PerHand<f64>,
    /// Share of frames breaking a joint limit the performer obeys.
    pub breaking_share: PerHand<f64>,
    /// The reference's share.
    pub reference_breaking_share: PerHand<f64>,
}

impl PoseFigures {
    fn of(pose: &PoseReport) -> PoseFigures {
        PoseFigures {
            tip_mm: *pose.error_mm(Group::Fingertips),
            wrist_mm: *pose.error_mm(Group::Wrist),
            mpjpe_mm: *pose.error_mm(Group::Full),
            tip_accel: *pose.accel_ratio(Group::Fingertips),
            wrist_accel: *pose.accel_ratio(Group::Wrist),
            full_accel: *pose.accel_ratio(Group::Full),
            skeleton: pose.skeleton.as_ref().map(|s| SkeletonFigures {
                bone_error_mm: s.bone_error_mm,
                breaking_share: s.breaking_share,
                reference_breaking_share: s.reference_breaking_share,
            }),
        }
    }
}

/// Whose motion a row scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowOf {
    /// The dataset's captured motion, as a user with real data has it.
    Captured,
    /// A sub-stage's, driven by the fingering of a method on the notes where one is named
    /// (the paper's Tipiano_auto beside Tipiano), else by the dataset's.
    Stage(SubStage, Option<Method>),
}

impl RowOf {
    /// Its label in tables: `captured motion`, `Stage 2.1`, `Stage 2.1 (auto)`.
    pub fn label(self) -> String {
        match self {
            RowOf::Captured => "captured motion".to_string(),
            RowOf::Stage(sub, None) => sub.label(),
            RowOf::Stage(sub, Some(method)) => format!("{} ({method})", sub.label()),
        }
    }
}

/// The motions of one piece every row is measured against: the dataset's reference (the
/// truth, else the capture) and its captured motion, each read once.
pub struct PieceReferences {
    /// The reference motion; `None` where the run has no reference (a MIDI file alone).
    pub reference: Option<Motion>,
    /// The captured motion where it is not the reference and the dataset has it.
    pub captured: Option<Motion>,
    /// Whether the reference is the captured motion.
    pub reference_is_captured: bool,
}

impl PieceReferences {
    /// The piece's captured motion, where the dataset has one.
    pub fn captured(&self) -> Option<&Motion> {
        match self.reference_is_captured {
            true => self.reference.as_ref(),
            false => self.captured.as_ref(),
        }
    }
}

/// One piece's scores of one row.
pub struct PieceRow {
    f1: PieceF1,
    vs_reference: Option<PiecePose>,
    vs_captured: Option<PiecePose>,
}

impl PieceRow {
    /// Scores `motion`, `piece`'s motion of `row`: key contact with [`TABLE_OPTIONS`], and the
    /// pose against the reference and, where the reference is the truth, against the captured
    /// motion (`against_captured`: every piece has one).
    pub fn score(
        scorer: &Scorer,
        piece: &PieceMeta,
        row: RowOf,
        motion: &Motion,
        references: &PieceReferences,
        against_captured: bool,
    ) -> PieceRow {
        let captured = references.captured();
        let vs_captured = match captured {
            Some(c) if against_captured && !references.reference_is_captured => {
                (row != RowOf::Captured).then(|| piece_pose(piece, motion, c, Some(c)))
            }
            _ => None,
        };
        PieceRow {
            f1: scorer.f1(piece, motion, TABLE_OPTIONS),
            vs_reference: references
                .reference
                .as_ref()
                .map(|r| piece_pose(piece, motion, r, captured)),
            vs_captured,
        }
    }
}

/// One row's pieces' scores, in piece order.
#[derive(Default)]
pub struct RowScores {
    f1: Vec<PieceF1>,
    vs_reference: Vec<PiecePose>,
    vs_captured: Vec<PiecePose>,
}

impl RowScores {
    /// Adds the next piece's.
    pub fn push(&mut self, piece: PieceRow) {
        self.f1.push(piece.f1);
        self.vs_reference.extend(piece.vs_reference);
        self.vs_captured.extend(piece.vs_captured);
    }
}

/// Each piece's figures of one row, in piece order: every piece's value, or `None` when a
/// piece lacks it (or there is no reference to measure errors against).
fn per_piece_values(contact: &[PieceF1], pose: Option<&PoseReport>) -> PerPiece<Option<Vec<f64>>> {
    let error = |group: Group| -> Option<Vec<f64>> {
        pose?
            .per_piece
            .iter()
            .map(|p| p.tally.get(group).both.map(|s| s.error_mm()))
            .collect()
    };
    PerPiece {
        f1: Some(
            contact
                .iter()
                .map(|p| p.tallies.both.prf(TABLE_OPTIONS.level).f1)
                .collect(),
        ),
        tip_mm: error(Group::Fingertips),
        wrist_mm: error(Group::Wrist),
        mpjpe_mm: error(Group::Full),
    }
}

/// The table's rows from each row's scores, in order, pooled over the pieces; each row tested
/// against the row `baseline` over the pieces. `reference` names the motion the poses were
/// measured against, `None` where there was none (key contact alone).
pub fn rows(
    scored: Vec<(RowOf, RowScores)>,
    baseline: usize,
    reference: Option<&str>,
) -> Vec<MethodRow> {
    let mut values = Vec::with_capacity(scored.len());
    let labels: Vec<String> = scored.iter().map(|(row, _)| row.label()).collect();
    let mut rows: Vec<MethodRow> = scored
        .into_iter()
        .zip(&labels)
        .map(|((_, scores), label)| {
            let contact: Vec<&PieceF1> = scores.f1.iter().collect();
            let contact = summarize_f1(&contact, TABLE_OPTIONS.level);
            let pooled = |against: &str, pieces: Vec<PiecePose>| {
                PoseReport::pooled(label.clone(), against.to_string(), pieces)
            };
            let pose = reference.map(|r| pooled(r, scores.vs_reference));
            let piece_values = per_piece_values(&scores.f1, pose.as_ref());
            let per_piece = piece_values.clone().map(|v| v.and_then(|v| summarize(&v)));
            values.push(piece_values);
            let vs_captured = (!scores.vs_captured.is_empty())
                .then(|| PoseFigures::of(&pooled("captured motion", scores.vs_captured)));
            MethodRow {
                method: label.clone(),
                f1: contact.both.prf,
                f1_left: contact.left.map(|s| s.prf),
                f1_right: contact.right.map(|s| s.prf),
                per_piece,
                vs_baseline: None,
                vs_reference: pose.as_ref().map(PoseFigures::of),
                vs_captured,
            }
        })
        .collect();
    let Some(base) = values.get(baseline).cloned() else {
        return rows;
    };
    for (i, (row, row_values)) in rows.iter_mut().zip(values).enumerate() {
        if i == baseline {
            continue;
        }
        let tests = row_values.zip(base.clone(), |a, b| paired_t_test(&a?, &b?));
        row.vs_baseline = Some(Paired {
            against: labels[baseline].clone(),
            tests,
        });
    }
    rows
}

/// Fingertip error split by whether the finger presses (the frames the masking holds): the
/// pressing part of Stage 1's error is what no refinement may change in Y and Z.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct PressSplit {
    /// Mean error of pressing fingertips, mm.
    pub pressing_mm: f64,
    /// Mean error of free fingertips, mm.
    pub free_mm: f64,
    /// Share of fingertip-frames that press.
    pub pressing_share: f64,
    #[serde(skip)]
    sums: [(f64, u64); 2],
}

impl PressSplit {
    /// Adds one frame of one hand: `tips` against `reference`, `pressing` per finger.
    pub fn add(
        &mut self,
        tips: &[glam::Vec3; 5],
        reference: &[glam::Vec3; 5],
        pressing: &[bool; 5],
    ) {
        for f in 0..5 {
            let slot = &mut self.sums[usize::from(pressing[f])];
            slot.0 += f64::from(tips[f].distance(reference[f]));
            slot.1 += 1;
        }
        let [(free, nf), (press, np)] = self.sums;
        let mean = |s: f64, n: u64| if n > 0 { 1000.0 * s / n as f64 } else { 0.0 };
        self.pressing_mm = mean(press, np);
        self.free_mm = mean(free, nf);
        self.pressing_share = np as f64 / (np + nf).max(1) as f64;
    }
}
