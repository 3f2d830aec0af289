//! Which hand plays each note, for MIDI that does not say (one track, no hand names).
//!
//! The notes are taken in onset groups (notes starting within [`GROUP_S`] of the group's
//! first); each group is split once by pitch, the lower notes to the left hand and the upper
//! to the right (hands do not cross inside one chord). A beam search over the splits keeps the
//! [`BEAM`] cheapest histories, each with where its two hands last were, and a split costs:
//!
//! - a hand's movement from where it last played, growing with the square of the distance and
//!   shrinking with the time it has had to get there (a hand not used yet moves for free);
//! - a stretch: a hand's chord wider than a fifth (a relaxed hand) costs more the wider it is,
//!   and beyond an octave much more; each note beyond five in one hand costs more than any
//!   stretch (a chord of more than ten notes still gets hands: a thumb on two keys, a rolled
//!   chord — what one hand cannot hold is split between the hands as evenly as its notes allow);
//! - the hands crossing (the left hand's place above the right's);
//! - a little for register: the left hand above middle C, the right below E4.
//!
//! The cheapest history at the end is the assignment. What the search knows is where a hand
//! can be, not music: where a line passes from one hand to the other in one register (the top
//! of a left-hand arpeggio that the right hand continues) it may hand it over a note early.
//! Measured with `tipiano corpus hands` (`fingering/README.md`).

use crate::Agreement;
use crate::planner::{PlanNote, onset_groups};
use data_schema::{DataError, Hand, PerHand};
use std::path::{Path, PathBuf};

/// Notes starting within this of a group's first note sound together.
pub const GROUP_S: f64 = 0.05;
/// Histories kept at each group.
const BEAM: usize = 64;
/// A hand's chord up to an octave is within reach; each semitone beyond it costs this.
const BEYOND_OCTAVE: f64 = 3.0;
/// A relaxed hand spans a fifth (7 semitones); each further 5 semitones cost 1.
const RELAXED_SPAN: i32 = 7;
/// Moving an octave costs 1 / (seconds the hand had, at most 2, + this).
const MOVE_TIME_S: f64 = 0.15;
/// The hands crossing (the left above the right) costs this × (0.2 + octaves crossed).
const CROSSING: f64 = 8.0;
/// Per octave of the left hand above C4 (MIDI 60) or the right below E4 (MIDI 64).
const REGISTER: f64 = 0.3;
/// A hand taking `n` notes beyond five costs this × n²: more than any stretch or move, so that
/// a hand takes a sixth note only where the group has more than ten, and growing faster than
/// linearly, so that what the hands cannot hold is shared between them evenly.
const BEYOND_FIVE: f64 = 1000.0;

/// One history of the search: its cost, where each hand last played (MIDI pitch, the middle
/// of its last chord) and when (`None`: not yet), and the split it made at each group.
#[derive(Clone)]
struct History {
    cost: f64,
    place: [f64; 2],
    last_s: [Option<f64>; 2],
    parent: usize,
    split: usize,
}

/// The hand of each of `notes` (in their order).
pub fn assign(notes: &[PlanNote]) -> Vec<Hand> {
    let groups = onset_groups(notes, GROUP_S, usize::MAX);
    // The search: one layer of histories per group, each pointing at its parent.
    let mut layers: Vec<Vec<History>> = vec![vec![History {
        cost: 0.0,
        place: [48.0, 72.0],
        last_s: [None, None],
        parent: 0,
        split: 0,
    }]];
    for g in &groups {
        let pitches: Vec<i32> = g.iter().map(|&i| i32::from(notes[i].key.midi())).collect();
        let at = notes[g[0]].onset_s;
        let previous = layers.last().expect("the start");
        let mut next: Vec<History> = Vec::new();
        for (parent, h) in previous.iter().enumerate() {
            for split in 0..=pitches.len() {
                next.push(step(h, parent, split, &pitches, at));
            }
        }
        next.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        // Histories with their hands in the same places go on alike: keep the cheapest.
        let mut seen = std::collections::HashSet::new();
        next.retain(|h| seen.insert(h.place.map(|p| p.round() as i32)));
        next.truncate(BEAM);
        layers.push(next);
    }
    let mut hands = vec![Hand::Right; notes.len()];
    let mut at = 0;
    for (g, layer) in groups.iter().zip(&layers[1..]).rev() {
        let h = &layer[at];
        for (k, &i) in g.iter().enumerate() {
            hands[i] = if k < h.split { Hand::Left } else { Hand::Right };
        }
        at = h.parent;
    }
    hands
}

/// Each note's hand: `named[i]` where its source names it, else the one [`assign`] gives it
/// (the search runs only when some note has no hand).
pub fn complete(named: &[Option<Hand>], notes: &[PlanNote]) -> Vec<Hand> {
    if let Some(all) = named.iter().copied().collect::<Option<Vec<Hand>>>() {
        return all;
    }
    let assigned = assign(notes);
    named
        .iter()
        .zip(assigned)
        .map(|(n, a)| n.unwrap_or(a))
        .collect()
}

/// `h` after a group of `pitches` (ascending) at `at` s, the lowest `split` to the left hand.
fn step(h: &History, parent: usize, split: usize, pitches: &[i32], at: f64) -> History {
    let mut out = History {
        parent,
        split,
        ..h.clone()
    };
    for (side, chord) in [&pitches[..split], &pitches[split..]]
        .into_iter()
        .enumerate()
    {
        let (Some(&low), Some(&high)) = (chord.first(), chord.last()) else {
            continue;
        };
        let beyond = chord.len().saturating_sub(5) as f64;
        out.cost += BEYOND_FIVE * beyond * beyond;
        let span = high - low;
        out.cost += BEYOND_OCTAVE * f64::from((span - 12).max(0));
        out.cost += f64::from((span - RELAXED_SPAN).max(0)) / 5.0;
        let middle = f64::from(low + high) / 2.0;
        if let Some(last) = h.last_s[side] {
            let octaves = (middle - h.place[side]) / 12.0;
            out.cost += octaves * octaves / ((at - last).clamp(0.0, 2.0) + MOVE_TIME_S);
        }
        out.cost += REGISTER
            * if side == 0 {
                (middle - 60.0).max(0.0)
            } else {
                (64.0 - middle).max(0.0)
            }
            / 12.0;
        out.place[side] = middle;
        out.last_s[side] = Some(at);
    }
    let crossed = out.place[0] - out.place[1];
    if crossed > 0.0 {
        out.cost += CROSSING * (0.2 + crossed / 12.0);
    }
    out
}

/// How often [`assign`] gives the hand that `notes` carry: per hand of the truth, and all.
pub fn agreement(notes: &[(Hand, PlanNote)]) -> PerHand<Agreement> {
    let plain: Vec<PlanNote> = notes.iter().map(|(_, n)| *n).collect();
    let mut out = PerHand::<Agreement>::default();
    for ((truth, _), got) in notes.iter().zip(assign(&plain)) {
        let hit = Agreement {
            matched: usize::from(got == *truth),
            notes: 1,
        };
        match truth {
            Hand::Left => out.left.add(hit),
            Hand::Right => out.right.add(hit),
        }
        out.both.add(hit);
    }
    out
}

/// [`agreement`] on each of `files`, which say who plays what: MIDI files (`.mid`, `.midi`)
/// whose tracks are named for the hands, or PIG files.
pub fn agreement_with_files(
    files: &[PathBuf],
) -> Result<Vec<(PathBuf, PerHand<Agreement>)>, DataError> {
    files
        .iter()
        .map(|path| Ok((path.clone(), agreement(&labelled(path)?))))
        .collect()
}

/// The notes of `path` with the hands the file gives them.
fn labelled(path: &Path) -> Result<Vec<(Hand, PlanNote)>, DataError> {
    let midi = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mid") || e.eq_ignore_ascii_case("midi"));
    if !midi {
        return Ok(import::pig::read(path)?
            .iter()
            .map(|n| (n.hand, PlanNote::from(n)))
            .collect());
    }
    let performance = import::midi::read(path)?;
    performance
        .notes
        .iter()
        .map(|n| {
            let hand = n.hand.ok_or_else(|| {
                DataError::invalid(
                    path,
                    format!(
                        "the {} at {:.3} s is on a track named for no hand (`Right Hand` / \
                         `Left Hand`), and the file's tracks are not two that keep to their \
                         registers: there is nothing to compare the assignment with",
                        n.key.name(),
                        n.onset_s
                    ),
                )
            })?;
            Ok((hand, PlanNote::from(n)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::Key;

    fn note(midi: i64, onset_s: f64) -> PlanNote {
        PlanNote {
            key: Key::from_midi(midi).unwrap(),
            onset_s,
            offset_s: onset_s + 0.2,
        }
    }

    #[test]
    fn a_bass_under_a_melody_goes_to_the_left_hand() {
        // An Alberti-less waltz: a low note on each beat, a melody two octaves up between.
        let mut notes = Vec::new();
        for bar in 0..4 {
            let t = bar as f64 * 1.5;
            notes.push(note(43, t));
            notes.push(note(76 + bar, t + 0.5));
            notes.push(note(74 + bar, t + 1.0));
        }
        let hands = assign(&notes);
        for (n, h) in notes.iter().zip(&hands) {
            let expected = if n.key.midi() < 60 {
                Hand::Left
            } else {
                Hand::Right
            };
            assert_eq!(*h, expected, "{n:?}");
        }
    }

    #[test]
    fn parallel_octaves_take_one_note_in_each_hand() {
        // Both hands play the same scale an octave apart, as Beringer's studies do.
        let scale = [60, 62, 64, 65, 67, 69, 71, 72];
        let played: Vec<(Hand, PlanNote)> = scale
            .iter()
            .enumerate()
            .flat_map(|(i, &p)| {
                let t = i as f64 * 0.125;
                [(Hand::Left, note(p - 12, t)), (Hand::Right, note(p, t))]
            })
            .collect();
        let notes: Vec<PlanNote> = played.iter().map(|(_, n)| *n).collect();
        let hands: Vec<Hand> = played.iter().map(|(h, _)| *h).collect();
        assert_eq!(assign(&notes), hands);
        assert_eq!(agreement(&played).both.rate(), Some(1.0));
    }

    #[test]
    fn named_hands_are_kept_and_only_the_others_assigned() {
        let notes = [note(40, 0.0), note(76, 0.0), note(72, 0.5)];
        // The source says the low note is the right hand's (a crossing): that stands.
        let named = [Some(Hand::Right), None, None];
        assert_eq!(
            complete(&named, &notes),
            [Hand::Right, Hand::Right, Hand::Right]
        );
        let all = [Some(Hand::Left); 3];
        assert_eq!(complete(&all, &notes), [Hand::Left; 3]);
    }

    #[test]
    fn a_chord_wider_than_a_hand_is_split() {
        let notes = [
            note(36, 0.0),
            note(48, 0.0),
            note(64, 0.0),
            note(67, 0.0),
            note(72, 0.0),
        ];
        assert_eq!(
            assign(&notes),
            [
                Hand::Left,
                Hand::Left,
                Hand::Right,
                Hand::Right,
                Hand::Right
            ]
        );
        assert!(assign(&[]).is_empty());
    }

    #[test]
    fn chords_of_more_than_ten_notes_are_split_between_the_hands() {
        // Found by a user: 11 notes within 50 ms panicked (no split gave each hand five).
        for size in [10usize, 11, 12, 20] {
            let notes: Vec<PlanNote> = (0..size)
                .map(|i| note(36 + 3 * i as i64, 0.001 * i as f64))
                .collect();
            let hands = assign(&notes);
            let left = hands.iter().filter(|h| **h == Hand::Left).count();
            // The lower notes to the left hand, as evenly as the notes allow.
            assert!(left.abs_diff(size - left) <= 1, "{size}: {hands:?}");
            assert!(hands[..left].iter().all(|h| *h == Hand::Left), "{hands:?}");
        }
    }
}
