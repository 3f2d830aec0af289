//! Whether a hand can play a fingering as written: no finger on two keys at once, and no two
//! keys held together further apart than their fingers reach.
//!
//! The reach is Parncutt et al.'s (1997) practical span for the finger pair (the planner's
//! table, `MinPrac`..`MaxPrac`): beyond it a pianist would have to move the hand, which two
//! keys held down at once do not allow. A key that comes up in legato as the next goes down
//! ([`crate::planner::released_in_legato`]) is passage work's step, with the thumb's passing
//! reach under the hand (the planner's `passing_spans`).

use crate::planner::{
    PlanNote, interval, is_held, passing_spans, released_in_legato, spans, struck_together,
};
use data_schema::{Finger, Hand};

/// What [`check`] found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Playability {
    /// Notes checked.
    pub notes: usize,
    /// Pairs of notes sounding together on one finger (different keys).
    pub finger_on_two_keys: usize,
    /// Pairs of notes sounding together whose keys lie beyond their fingers' practical span.
    pub beyond_reach: usize,
}

impl Playability {
    /// Pairs of notes the hand cannot play as fingered.
    pub fn problems(&self) -> usize {
        self.finger_on_two_keys + self.beyond_reach
    }

    /// Both counts added.
    pub fn add(&mut self, other: Playability) {
        self.notes += other.notes;
        self.finger_on_two_keys += other.finger_on_two_keys;
        self.beyond_reach += other.beyond_reach;
    }
}

/// Checks `fingers` (one per note) on `notes`, all played by `hand`.
pub fn check(hand: Hand, notes: &[PlanNote], fingers: &[Finger]) -> Playability {
    let mut out = Playability {
        notes: notes.len(),
        ..Playability::default()
    };
    problems(hand, notes, fingers, |problem, _, _| match problem {
        Problem::FingerOnTwoKeys => out.finger_on_two_keys += 1,
        Problem::BeyondReach { .. } => out.beyond_reach += 1,
    });
    out
}

/// Which of `notes` take part in a problem [`check`] counts.
pub fn offending(hand: Hand, notes: &[PlanNote], fingers: &[Finger]) -> Vec<bool> {
    let mut out = vec![false; notes.len()];
    problems(hand, notes, fingers, |_, a, b| {
        out[a] = true;
        out[b] = true;
    });
    out
}

/// Two notes sounding together whose keys lie beyond their fingers' practical span.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stretch {
    /// The pair (indices into the notes), the lower finger's first.
    pub notes: [usize; 2],
    /// When both sound first: the later onset, seconds.
    pub onset_s: f64,
    /// How far beyond the practical span, semitones.
    pub semitones_beyond: i32,
}

/// Every pair of `notes` held together beyond their fingers' practical span, by onset: when a
/// fingering asks a hand for more than it spans (the pairs [`check`] counts as
/// `beyond_reach`).
pub fn stretches(hand: Hand, notes: &[PlanNote], fingers: &[Finger]) -> Vec<Stretch> {
    let mut out = Vec::new();
    problems(hand, notes, fingers, |problem, a, b| {
        let Problem::BeyondReach { semitones_beyond } = problem else {
            return;
        };
        let (lo, hi) = if fingers[a].number() < fingers[b].number() {
            (a, b)
        } else {
            (b, a)
        };
        out.push(Stretch {
            notes: [lo, hi],
            onset_s: notes[a].onset_s.max(notes[b].onset_s),
            semitones_beyond,
        });
    });
    out.sort_by(|x, y| x.onset_s.total_cmp(&y.onset_s));
    out
}

/// What is wrong with a pair of notes sounding together.
enum Problem {
    FingerOnTwoKeys,
    /// The two keys lie this many semitones beyond their fingers' reach.
    BeyondReach {
        semitones_beyond: i32,
    },
}

/// Calls `found` with every pair of notes (indices into `notes`) that sound together and that
/// `fingers` cannot play.
fn problems(
    hand: Hand,
    notes: &[PlanNote],
    fingers: &[Finger],
    mut found: impl FnMut(Problem, usize, usize),
) {
    let mut order: Vec<usize> = (0..notes.len()).collect();
    order.sort_by(|&a, &b| notes[a].onset_s.total_cmp(&notes[b].onset_s));
    for (k, &a) in order.iter().enumerate() {
        // Every later note that starts while `a` is held sounds with it: a release less than
        // 20 ms after the next strike is the key coming up as the next goes down (a finger
        // sliding off a black key to the white one beside it, the key's own lag), as the
        // planner counts it.
        for (n, &b) in order[k + 1..]
            .iter()
            .take_while(|&&b| is_held(&notes[a], notes[b].onset_s))
            .enumerate()
        {
            let (fa, fb) = (fingers[a].number(), fingers[b].number());
            if fa == fb {
                if notes[a].key != notes[b].key {
                    found(Problem::FingerOnTwoKeys, a, b);
                }
                continue;
            }
            let (lo, hi) = if fa < fb { (a, b) } else { (b, a) };
            // The next note struck as `a`'s key comes up is passage work's step, with the
            // thumb's passing reach (a root-position arpeggio's 3 to 1 a fourth up, played
            // legato).
            let legato = n == 0
                && !struck_together(&notes[a], &notes[b])
                && released_in_legato(&notes[a], &notes[b]);
            let table = if legato { passing_spans } else { spans };
            let [min_prac, .., max_prac] = table(fa.min(fb), fa.max(fb));
            let span = interval(hand, notes[lo].key, notes[hi].key);
            if span < min_prac || span > max_prac {
                let semitones_beyond = (min_prac - span).max(span - max_prac);
                found(Problem::BeyondReach { semitones_beyond }, a, b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::Key;

    fn held(midi: i64, onset_s: f64, offset_s: f64) -> PlanNote {
        PlanNote {
            key: Key::from_midi(midi).unwrap(),
            onset_s,
            offset_s,
        }
    }

    #[test]
    fn a_triad_under_thumb_middle_and_pinky_is_playable() {
        let notes = [held(60, 0.0, 1.0), held(64, 0.0, 1.0), held(67, 0.0, 1.0)];
        let fingers = [Finger::Thumb, Finger::Middle, Finger::Pinky];
        let found = check(Hand::Right, &notes, &fingers);
        assert_eq!((found.finger_on_two_keys, found.beyond_reach), (0, 0));
        // The left hand plays the same triad pinky to thumb: reversed, it is the same hand.
        let left = [Finger::Pinky, Finger::Middle, Finger::Thumb];
        assert_eq!(check(Hand::Left, &notes, &left).beyond_reach, 0);
        // The right hand with its fingers the left hand's way round is not: the pinky cannot
        // be below the middle finger or the thumb, though the thumb may sit a third under the
        // middle finger (Parncutt's MinPrac of −4 for that pair).
        assert_eq!(check(Hand::Right, &notes, &left).beyond_reach, 2);
        // Which pairs, and by how much: the pinky's C4 lies 4 below the middle finger's E4
        // (MinPrac 1 for that pair: 5 semitones beyond) and 7 below the thumb's G4 (MinPrac
        // −1: 6 beyond); the lower finger's note first.
        let found = stretches(Hand::Right, &notes, &left);
        let pairs: Vec<([usize; 2], i32)> = found
            .iter()
            .map(|s| (s.notes, s.semitones_beyond))
            .collect();
        assert_eq!(pairs, [([1, 0], 5), ([2, 0], 6)]);
    }

    #[test]
    fn a_key_coming_up_as_the_next_goes_down_is_not_two_keys_held() {
        // A pinky sliding from D♯ to E: the D♯ is released 10 ms after the E is struck.
        let slide = [held(75, 0.0, 0.21), held(76, 0.2, 0.4)];
        let pinky = [Finger::Pinky, Finger::Pinky];
        assert_eq!(check(Hand::Right, &slide, &pinky).finger_on_two_keys, 0);
        // Held 100 ms into the next note, it is.
        let held_on = [held(75, 0.0, 0.3), held(76, 0.2, 0.4)];
        assert_eq!(check(Hand::Right, &held_on, &pinky).finger_on_two_keys, 1);
    }

    #[test]
    fn a_thumb_passing_under_in_legato_is_passage_work_not_two_keys_held() {
        // C major's arpeggio: G4 under the third finger, then C5 a fourth above with the thumb
        // passed under, G4 released 30 ms after the C5 is struck (a performance's legato):
        // the thumb's passing reach (a fourth), playable.
        let thumb_under = [Finger::Middle, Finger::Thumb];
        let legato = [held(67, 0.0, 0.155), held(72, 0.125, 0.25)];
        assert_eq!(check(Hand::Right, &legato, &thumb_under).beyond_reach, 0);
        // G4 kept down under the C5 for most of its length: held together, a fourth beyond
        // the thumb's reach under the third finger (a third, Parncutt's MinPrac of −4).
        let kept = [held(67, 0.0, 0.2), held(72, 0.125, 0.25)];
        assert_eq!(check(Hand::Right, &kept, &thumb_under).beyond_reach, 1);
        // Nor does legato let one finger take the next key while its own is down.
        let middles = [Finger::Middle, Finger::Middle];
        assert_eq!(check(Hand::Right, &legato, &middles).finger_on_two_keys, 1);
    }

    #[test]
    fn one_finger_on_two_held_keys_and_a_twelfth_are_caught() {
        // A held C under the thumb while the thumb takes D: a finger on two keys.
        let notes = [held(60, 0.0, 1.0), held(62, 0.5, 1.5)];
        let thumbs = [Finger::Thumb, Finger::Thumb];
        assert_eq!(check(Hand::Right, &notes, &thumbs).finger_on_two_keys, 1);
        // Released first, the same fingering is a plain repetition of the thumb.
        let legato = [held(60, 0.0, 0.5), held(62, 0.5, 1.5)];
        assert_eq!(check(Hand::Right, &legato, &thumbs).finger_on_two_keys, 0);
        // C4 and G5 together (19 semitones) are beyond thumb and pinky (15 at most).
        let wide = [held(60, 0.0, 1.0), held(79, 0.0, 1.0)];
        assert_eq!(
            check(Hand::Right, &wide, &[Finger::Thumb, Finger::Pinky]).beyond_reach,
            1
        );
    }
}
