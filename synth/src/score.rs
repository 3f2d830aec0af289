//! Scoring a stage's output beside other motions: the rows of the paper's table.

use data_schema::DataError;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::tables::metadata::PieceMeta;
use metrics::contact::Thresholds;
use metrics::evaluate::F1Options;
use metrics::pose::Group;
use metrics::report::{f1_report, pose_report};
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
    /// Key-contact precision / recall / F1 ([`TABLE_OPTIONS`]).
    pub f1: Prf,
    /// Errors and acceleration ratios against the dataset's reference motion (the truth, or
    /// the capture where there is no truth).
    pub vs_reference: PoseFigures,
    /// The same against the captured motion, where the reference is the truth: what a user
    /// with real data would measure. `None` for the captured motion itself.
    pub vs_captured: Option<PoseFigures>,
}

/// Both hands' position errors and acceleration ratios against one reference; `None` where
/// the motion lacks the joints.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct PoseFigures {
    /// Mean fingertip error, mm.
    pub tip_mm: Option<f64>,
    /// Mean wrist error, mm.
    pub wrist_mm: Option<f64>,
    /// MPJPE over all 21 joints, mm.
    pub mpjpe_mm: Option<f64>,
    /// Fingertip acceleration ratio.
    pub tip_accel: Option<f64>,
    /// Wrist acceleration ratio.
    pub wrist_accel: Option<f64>,
    /// Acceleration ratio of all 21 joints.
    pub full_accel: Option<f64>,
    /// Skeleton validity, where the motion has all 21 joints ([`metrics::skeleton`]).
    pub skeleton: Option<SkeletonFigures>,
}

/// A 21-joint motion's skeleton validity beside its reference's.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct SkeletonFigures {
    /// Mean bone-length error against the pianist's (the captured motion's), mm.
    pub bone_error_mm: f64,
    /// Share of frames breaking a joint limit the performer obeys.
    pub breaking_share: f64,
    /// The reference's share.
    pub reference_breaking_share: f64,
}

impl PoseFigures {
    fn measure(
        dataset: &Dataset,
        pieces: &[PieceMeta],
        motion: &MotionSource,
        reference: &MotionSource,
    ) -> Result<PoseFigures, DataError> {
        let pose = pose_report(dataset, pieces, motion, reference)?;
        Ok(PoseFigures {
            tip_mm: pose.error_mm(Group::Fingertips).both,
            wrist_mm: pose.error_mm(Group::Wrist).both,
            mpjpe_mm: pose.error_mm(Group::Full).both,
            tip_accel: pose.accel_ratio(Group::Fingertips).both,
            wrist_accel: pose.accel_ratio(Group::Wrist).both,
            full_accel: pose.accel_ratio(Group::Full).both,
            skeleton: pose.skeleton.map(|s| SkeletonFigures {
                bone_error_mm: s.bone_error_mm.both,
                breaking_share: s.breaking_share.both,
                reference_breaking_share: s.reference_breaking_share.both,
            }),
        })
    }
}

/// Scores each `(label, motion)` on `pieces`: key contact with [`TABLE_OPTIONS`], and the
/// fingertip and wrist figures of both hands against the reference and the capture.
pub fn score(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    motions: &[(String, MotionSource)],
) -> Result<Vec<MethodRow>, DataError> {
    let reference = dataset.reference_motion();
    motions
        .iter()
        .map(|(label, source)| {
            let contact = f1_report(dataset, pieces, source, TABLE_OPTIONS, None)?;
            let vs_captured = match (&reference, source) {
                (MotionSource::Captured, _) | (_, MotionSource::Captured) => None,
                _ => Some(PoseFigures::measure(
                    dataset,
                    pieces,
                    source,
                    &MotionSource::Captured,
                )?),
            };
            Ok(MethodRow {
                method: label.clone(),
                f1: contact.summary.both.prf,
                vs_reference: PoseFigures::measure(dataset, pieces, source, &reference)?,
                vs_captured,
            })
        })
        .collect()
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
