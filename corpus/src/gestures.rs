//! Gesture boundaries: when a hand is placed on the keys and when it is lifted off.
//!
//! A hand stays on the keys while it keeps playing; a silence of more than [`LIFT_GAP_S`]
//! between its releases and its next note lets it leave. The hand arrives a little before its
//! first note of a gesture and leaves a little after its last release.

use crate::music::ms;

/// A silence longer than this, seconds, ends a gesture.
pub const LIFT_GAP_S: f64 = 0.8;
const ARRIVE_S: f64 = 0.25;
const LEAVE_S: f64 = 0.15;

/// Gestures `(placed_s, lifted_s)` of one hand from its notes `(onset, offset)`, in time order,
/// within `0..=duration_s`.
pub fn gestures(notes: &[(f64, f64)], duration_s: f64) -> Vec<(f64, f64)> {
    let mut sorted = notes.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::new();
    let mut current: Option<(f64, f64)> = None;
    for (onset, offset) in sorted {
        current = match current {
            Some((start, end)) if onset - end <= LIFT_GAP_S => Some((start, end.max(offset))),
            Some((start, end)) => {
                out.push((start, end));
                Some((onset, offset))
            }
            None => Some((onset, offset)),
        };
    }
    out.extend(current);
    out.into_iter()
        .map(|(a, b)| {
            (
                ms((a - ARRIVE_S).max(0.0)),
                ms((b + LEAVE_S).min(duration_s)),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_silence_splits_gestures_a_short_one_does_not() {
        let notes = [(1.0, 1.5), (1.9, 2.4), (4.0, 4.5), (0.5, 0.9)];
        assert_eq!(gestures(&notes, 10.0), vec![(0.25, 2.55), (3.75, 4.65)]);
        assert_eq!(gestures(&[(0.1, 9.95)], 10.0), vec![(0.0, 10.0)]);
        assert!(gestures(&[], 10.0).is_empty());
    }
}
