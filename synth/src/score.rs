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
            })
        })
        .collect()
}
