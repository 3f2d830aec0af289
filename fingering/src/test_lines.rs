//! Lines and fingerings for the unit tests of the steps after `auto`'s search
//! ([`crate::way_back`], [`crate::opening`]).

use crate::planner::PlanNote;
use data_schema::{Finger, Key};

/// `pitches` a sixteenth apart (0.125 s), each as long as its step.
pub(crate) fn line(pitches: &[i64]) -> Vec<PlanNote> {
    pitches
        .iter()
        .enumerate()
        .map(|(i, &p)| PlanNote {
            key: Key::from_midi(p).unwrap(),
            onset_s: i as f64 * 0.125,
            offset_s: (i + 1) as f64 * 0.125,
        })
        .collect()
}

/// Fingers by their numbers, the thumb 1.
pub(crate) fn fingers(numbers: &[i64]) -> Vec<Finger> {
    numbers
        .iter()
        .map(|&n| Finger::from_number(n).unwrap())
        .collect()
}
