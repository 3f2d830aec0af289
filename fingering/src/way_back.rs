//! Where a run turns and comes back over the keys it went by (a scale or an arpeggio up and
//! down), the way back takes the fingers the way out gave each key. Piano methods finger each
//! key of a scale or an arpeggio alike both ways, and `auto`'s search, asked about the way
//! back long after it chose the way out, does not always: F harmonic minor's left hand went up
//! 5 4 3 2 1 3 2 1 4 3 … as the methods teach, and came down 3 1 2 3 4 1 from A♭ and ended
//! 3 1 2, where the methods come down 3 4 1 2 3 1 and end 3 4 5 (the keys' fingers going up);
//! the left hand's E♭ major arpeggio ended on the little finger where it had set out on the
//! index.

use crate::argnn::{self, Before, StepCost};
use crate::planner::PlanNote;
use crate::stretch::Line;
use data_schema::Finger;

/// How many notes on either side of a way back the hand's cost is weighed over, so that each
/// comparison does not walk the whole line (weighed over it, the simulated corpus's test split
/// took 17.4 s to finger at Stage 1, against 16.4 s without this step and 16.8 s with the
/// window; one run each, one after the other). A note's charge sees the fingers of the four
/// notes before it (`argnn::RECENT`) and the keys of the line no further than a run's thirteen
/// steps either side ([`Line::travels`]), so notes farther away pay the same however the way
/// back is fingered; only a key held down under the figure for longer is seen from further.
pub(crate) const AROUND: usize = 32;

/// What the hand pays for `fingers` (one per note of `sorted`, in the search's order) over the
/// notes `from..to` and [`AROUND`] notes on either side ([`argnn::weighed_cost`]).
pub(crate) fn weighed_around(
    sorted: &[PlanNote],
    fingers: &[Finger],
    (from, to): (usize, usize),
    cost: &StepCost,
) -> f64 {
    let near = from.saturating_sub(AROUND)..(to + AROUND).min(sorted.len());
    argnn::weighed_cost(&sorted[near.clone()], &fingers[near], cost)
}

/// `fingers` (one per note of `notes`, one hand's, in their order) with each way back over a
/// run's keys fingered as the way out, where the hand pays no more for it (`cost`, over the
/// way back and [`AROUND`] notes on either side: [`argnn::weighed_cost`]). A way back is the
/// notes in a row whose key the line last played one turn before ([`came_back_over`]); each
/// is changed whole or not at all, one after the other, so that a scale's second way out
/// follows its first way back.
pub(crate) fn as_the_way_out(notes: &[PlanNote], fingers: &mut [Finger], cost: &StepCost) {
    argnn::in_judged_order(notes, fingers, |sorted, in_order| {
        let back: Vec<Option<usize>> = (0..sorted.len())
            .map(|k| came_back_over(sorted, k))
            .collect();
        let mut k = 0;
        while k < sorted.len() {
            let end = k + back[k..].iter().take_while(|b| b.is_some()).count();
            if end == k {
                k += 1;
                continue;
            }
            let mut changed = in_order.to_vec();
            for (then, now) in back[k..end].iter().flatten().zip(k..end) {
                changed[now] = changed[*then];
            }
            let weighed = |fingers: &[Finger]| weighed_around(sorted, fingers, (k, end), cost);
            if changed != in_order && weighed(&changed) <= weighed(in_order) {
                in_order.copy_from_slice(&changed);
            }
            k = end;
        }
    });
}

/// Where note `k` of `sorted` (one hand's notes in the search's order) comes back over a key
/// the line played one turn before, that note's place: the line joined from there to here
/// ([`Line::step`]), moving at every step and turning once, both notes in a run that travels
/// ([`Line::travels`]: a scale's or an arpeggio's, not a five-finger position's, whose fingers
/// the rules of the hand's position choose). A run's ends count: the last note of a scale down
/// takes the finger its first note up took (counted only inside the runs, as `auto`'s octave
/// rule counts, the left hand's F harmonic minor kept the 1 2 that its search ended on, and the
/// way back as a whole cost the hand more than its own).
fn came_back_over(sorted: &[PlanNote], k: usize) -> Option<usize> {
    let then = sorted[..k].iter().rposition(|n| n.key == sorted[k].key)?;
    let before = Before::line_only(sorted, k);
    let line = Line::around(&before, &sorted[k]);
    let mut steps = (then..k).map(|i| line.step(i).filter(|d| d.is_ne()));
    let first = steps.next()??;
    let mut turns = 0;
    let mut direction = first;
    for step in steps {
        let step = step?;
        if step != direction {
            turns += 1;
            direction = step;
        }
        if turns > 1 {
            return None;
        }
    }
    (turns == 1 && line.travels(then) && line.travels(k)).then_some(then)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_lines::{fingers, line};

    /// C major's scale up two octaves from C4 and back.
    fn c_major() -> Vec<PlanNote> {
        let steps = [0, 2, 4, 5, 7, 9, 11];
        let mut up: Vec<i64> = (0..2)
            .flat_map(|octave| steps.map(|s| 60 + 12 * octave + s))
            .collect();
        up.push(84);
        let down: Vec<i64> = up.iter().rev().skip(1).copied().collect();
        line(&[up, down].concat())
    }

    #[test]
    fn a_scale_down_comes_back_over_each_key_of_its_way_up() {
        let notes = c_major();
        // 15 notes up (the top, C6, is note 14), 14 down: note 14 + d is the key of 14 − d.
        for k in 0..=14 {
            assert_eq!(came_back_over(&notes, k), None, "up, note {k}");
        }
        for d in 1..=14 {
            assert_eq!(
                came_back_over(&notes, 14 + d),
                Some(14 - d),
                "down, note {}",
                14 + d
            );
        }
    }

    #[test]
    fn a_five_finger_position_a_pause_or_a_second_turn_is_not_a_way_back() {
        // C D E F G and back: played where the hand stands, not a run that travels.
        let position = line(&[60, 62, 64, 65, 67, 65, 64, 62, 60]);
        assert!((0..position.len()).all(|k| came_back_over(&position, k).is_none()));
        // The scale with a pause at its top: the way down is a new phrase.
        let mut paused = c_major();
        for note in &mut paused[15..] {
            note.onset_s += 1.0;
            note.offset_s += 1.0;
        }
        assert!((0..paused.len()).all(|k| came_back_over(&paused, k).is_none()));
        // Up to C7, down to C5, up to A6 and down to C4: the last run comes back over G6 to
        // C5 one turn after the run up from C5 played them, but over B4 to C4 three turns
        // after the first run up did.
        let steps = [0, 2, 4, 5, 7, 9, 11];
        let key = |degree: usize| 60 + 12 * (degree / 7) as i64 + steps[degree % 7];
        let up = |from: usize, to: usize| (from..=to).map(key).collect::<Vec<_>>();
        let down = |from: usize, to: usize| (to..=from).rev().map(key).collect::<Vec<_>>();
        // Degrees from C4: C5 is 7, A6 19, C7 21.
        let pitches = [up(0, 21), down(20, 7), up(8, 19), down(18, 0)].concat();
        let notes = line(&pitches);
        let (from_c5, last_run) = (22 + 13, 22 + 14 + 12);
        for (k, note) in notes.iter().enumerate().skip(last_run) {
            let back = came_back_over(&notes, k);
            if note.key.midi() >= 72 {
                assert_eq!(back.map(|j| notes[j].key), Some(note.key), "note {k}");
                assert!(back.unwrap() >= from_c5, "note {k} from the run up from C5");
            } else {
                assert_eq!(back, None, "note {k}");
            }
        }
    }

    #[test]
    fn the_way_back_takes_the_way_outs_fingers_where_the_hand_pays_no_more() {
        let notes = c_major();
        let up = [1, 2, 3, 1, 2, 3, 4, 1, 2, 3, 1, 2, 3, 4, 5];
        // A way down that crosses elsewhere: 4 3 2 1 4 3 2 1 3 2 1 from B5.
        let down = [4, 3, 2, 1, 4, 3, 2, 1, 3, 2, 1, 3, 2, 1];
        let given = fingers(&[&up[..], &down[..]].concat());
        let taught =
            fingers(&[&up[..], &up[..14].iter().rev().copied().collect::<Vec<_>>()].concat());
        // The hand pays nothing either way: the way out's fingers.
        let free = |_: &Before, _: &PlanNote, _: Finger| 0.0;
        let mut out = given.clone();
        as_the_way_out(&notes, &mut out, &free);
        assert_eq!(out, taught);
        // The hand pays for the way out's third finger on the way down's E5 (note 19): the
        // way down as it was.
        let middle_on_e = |before: &Before, note: &PlanNote, finger: Finger| {
            let on_e = before.earlier.len() == 19 && note.key.midi() == 76;
            if on_e && finger == Finger::Middle {
                1.0
            } else {
                0.0
            }
        };
        let mut out = given.clone();
        as_the_way_out(&notes, &mut out, &middle_on_e);
        assert_eq!(out, given);
    }
}
