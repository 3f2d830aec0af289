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
    /// Mean fingertip error against the truth (or the capture where no truth), mm.
    pub tip_mm: Option<f64>,
    /// Mean wrist error, mm, where the motion has a wrist.
    pub wrist_mm: Option<f64>,
    /// Fingertip acceleration ratio against the reference.
    pub tip_accel: Option<f64>,
    /// Wrist acceleration ratio.
    pub wrist_accel: Option<f64>,
}

/// Scores each `(label, motion)` on `pieces`: key contact with [`TABLE_OPTIONS`], and the
/// fingertip error of both hands.
pub fn score(
    dataset: &Dataset,
    pieces: &[PieceMeta],
    motions: &[(String, MotionSource)],
) -> Result<Vec<MethodRow>, DataError> {
    motions
        .iter()
        .map(|(label, source)| {
            let contact = f1_report(dataset, pieces, source, TABLE_OPTIONS, None)?;
            let pose = pose_report(dataset, pieces, source)?;
            Ok(MethodRow {
                method: label.clone(),
                f1: contact.summary.both.prf,
                tip_mm: pose.error_mm(Group::Fingertips).both,
                wrist_mm: pose.error_mm(Group::Wrist).both,
                tip_accel: pose.accel_ratio(Group::Fingertips).both,
                wrist_accel: pose.accel_ratio(Group::Wrist).both,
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
