//! A fingering made playable by the smallest change: what [`crate::playability::check`] finds
//! (a finger on two keys at once, two keys held together beyond their fingers' reach) is
//! re-fingered by the planner's physical costs ([`Rules::Physical`]) on the offending notes
//! alone, every other note keeping its finger.
//!
//! The offending notes are freed first; where the hand still cannot play them with their
//! neighbours as they are, the notes within [`WIDER_S`] of them are freed too, then every
//! note. Among the fingerings of the freed notes the planner takes the one of least physical
//! cost plus [`CHANGE`] per note it changes, so a note changes only where that removes more
//! than a change costs; a round's result is kept only where it leaves fewer problems in the whole
//! hand. What stays is counted: what no fingering of this hand's notes can play (two keys held
//! further apart than thumb and pinky reach, six keys held at once: the hand, not the fingers,
//! is wrong there), and what a round could only remove by adding problems elsewhere.

use crate::planner::{self, PlanNote, Rules};
use crate::playability::{self, Playability};
use data_schema::{Finger, Hand};

/// What changing one note's finger costs, in the planner's physical costs: a quarter of what
/// a finger asked to leave a held key costs (20), so one change always beats leaving a
/// problem, and more than a leap with time to make it (2 to 10), so a playable passage is not
/// re-fingered to the planner's taste.
pub const CHANGE: f64 = 5.0;

/// The second round frees the notes whose onsets lie this close to an offending note's,
/// seconds: a beat or two, the neighbours a hand's position is shared with.
pub const WIDER_S: f64 = 1.0;

/// What [`repair`] did to a hand's fingering.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Repair {
    /// The fingering as it came.
    pub found: Playability,
    /// Notes whose finger was changed.
    pub changed: usize,
    /// What remains: problems the repair found no playable fingering for. Some no fingering
    /// of the hand removes (six keys held at once, keys further apart than the hand's
    /// span); others a whole re-planning might, where it would leave more problems
    /// elsewhere in the hand's notes (a round is kept only where the hand's count falls).
    pub left: Playability,
}

impl Repair {
    /// Both counts added.
    pub fn add(&mut self, other: Repair) {
        self.found.add(other.found);
        self.changed += other.changed;
        self.left.add(other.left);
    }
}

/// Repairs `fingers` (one per note of `notes`, all played by `hand`) in place.
pub fn repair(hand: Hand, notes: &[PlanNote], fingers: &mut [Finger]) -> Repair {
    let found = playability::check(hand, notes, fingers);
    let mut left = found;
    let given = fingers.to_vec();
    for round in 0..3 {
        if left.problems() == 0 {
            break;
        }
        let offending = playability::offending(hand, notes, fingers);
        let free: Vec<bool> = match round {
            0 => offending,
            1 => near(notes, &offending),
            _ => vec![true; notes.len()],
        };
        let current = fingers.to_vec();
        let planned = planner::plan_preferring(hand, notes, Rules::Physical, &|i, f| {
            match (free[i], f == current[i]) {
                (_, true) => 0.0,
                (true, false) => CHANGE,
                // A note kept as it is: no other finger (its neighbours are planned around it).
                (false, false) => 1e6,
            }
        });
        let candidate: Vec<Finger> = (0..notes.len())
            .map(|i| if free[i] { planned[i] } else { current[i] })
            .collect();
        let judged = playability::check(hand, notes, &candidate);
        if judged.problems() < left.problems() {
            fingers.copy_from_slice(&candidate);
            left = judged;
        }
    }
    Repair {
        found,
        changed: fingers.iter().zip(&given).filter(|(a, b)| a != b).count(),
        left,
    }
}

/// The notes whose onsets lie within [`WIDER_S`] of a note `marked`.
fn near(notes: &[PlanNote], marked: &[bool]) -> Vec<bool> {
    let mut onsets: Vec<f64> = (0..notes.len())
        .filter(|&i| marked[i])
        .map(|i| notes[i].onset_s)
        .collect();
    onsets.sort_by(f64::total_cmp);
    notes
        .iter()
        .map(|n| {
            let at = onsets.partition_point(|&t| t < n.onset_s - WIDER_S);
            onsets.get(at).is_some_and(|&t| t <= n.onset_s + WIDER_S)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::Key;

    fn note(midi: i64, onset_s: f64, offset_s: f64) -> PlanNote {
        PlanNote {
            key: Key::from_midi(midi).unwrap(),
            onset_s,
            offset_s,
        }
    }

    #[test]
    fn a_finger_asked_for_a_second_held_key_is_changed_and_nothing_else() {
        // A held C under the thumb, then D, E, F over it, the D wrongly on the thumb too.
        let notes = [
            note(60, 0.0, 2.0),
            note(62, 0.5, 1.0),
            note(64, 1.0, 1.5),
            note(65, 1.5, 2.0),
        ];
        use Finger::*;
        let mut fingers = [Thumb, Thumb, Middle, Ring];
        let repair = repair(Hand::Right, &notes, &mut fingers);
        assert_eq!(repair.found.finger_on_two_keys, 1);
        assert_eq!(repair.left.problems(), 0, "{repair:?}");
        // One of the two thumbs moves (either is one change); E and F keep theirs.
        assert_eq!(repair.changed, 1);
        assert_eq!(fingers[2..], [Middle, Ring]);
        assert_ne!(fingers[0], fingers[1]);
    }

    #[test]
    fn a_playable_fingering_is_left_as_it_is() {
        // 1-2-3 for C-D-E then 1 again (a thumb under): playable, and not the planner's own
        // choice of everything, so a repair that re-planned would change it.
        let notes = [
            note(60, 0.0, 0.25),
            note(62, 0.25, 0.5),
            note(64, 0.5, 0.75),
            note(65, 0.75, 1.0),
        ];
        use Finger::*;
        let mut fingers = [Index, Middle, Ring, Pinky];
        let before = fingers;
        let repair = repair(Hand::Right, &notes, &mut fingers);
        assert_eq!((repair.changed, repair.found.problems()), (0, 0));
        assert_eq!(fingers, before);
    }

    #[test]
    fn what_no_fingering_can_play_is_counted_not_hidden() {
        // C4 and A5 held together in one hand: 21 semitones, beyond thumb and pinky (15).
        let notes = [note(60, 0.0, 1.0), note(81, 0.0, 1.0)];
        let mut fingers = [Finger::Thumb, Finger::Index];
        let repair = repair(Hand::Right, &notes, &mut fingers);
        assert_eq!(repair.found.beyond_reach, 1);
        assert_eq!(repair.left.beyond_reach, 1);
        assert!(repair.changed <= 2);
    }

    #[test]
    fn a_chord_on_repeated_fingers_is_spread_over_the_hand() {
        // A network's slip: C-E-G struck together, all on the middle finger.
        let notes = [note(60, 0.0, 1.0), note(64, 0.0, 1.0), note(67, 0.0, 1.0)];
        let mut fingers = [Finger::Middle; 3];
        let repair = repair(Hand::Right, &notes, &mut fingers);
        assert_eq!(repair.found.finger_on_two_keys, 3);
        assert_eq!(repair.left.problems(), 0, "{fingers:?}");
        // The smallest change keeps one of the three on the middle finger.
        assert_eq!(repair.changed, 2);
        assert!(fingers.contains(&Finger::Middle));
    }
}
