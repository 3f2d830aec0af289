//! Where a study's exercises meet in one hand's line, so that `auto` can finger each afresh:
//! study files put several exercises one after another (Beringer's scales: three, each ending
//! on a note four times as long as the others where it began, the next starting right after),
//! and ArGNN, carrying what it heard across the join, fingers the next exercise as the last
//! (an arpeggio's first inversion after its root position with the root position's 1 2 3).

use crate::argnn::CHORD_S;
use crate::planner::{self, PlanNote};

/// How many of the line's recent steps (onset to onset, a chord one onset) set its pulse.
const PULSE_STEPS: usize = 4;
/// How many times the pulse a step must last to be a pause: the line stops for at least three
/// of its beats (a held note or a rest), which a figure's own rhythm (a dotted note, a triplet
/// against duplets) does not.
const PAUSE_PULSES: f64 = 3.0;
/// How far, in semitones, an exercise's line must have travelled for its coming home to end it
/// without a pause: two octaves, the shortest arpeggio or scale of the technique books. A
/// piece's phrase seldom spans that and comes back to its first key at the end of its run (at
/// two octaves nothing in Für Elise, Mozart K. 265 or the Bach moves; at one octave, 21 notes
/// of Für Elise's right hand do).
const AFAR_SEMITONES: usize = 24;

/// The notes of each exercise of `notes` (one hand's, in any order), as indices into them in
/// onset order. A new one starts at a note where three things meet: the line before it came
/// back to the key it set out from (an exercise's run up and back; a piece's phrase seldom
/// ends where it began); it pauses there (the step from the previous onset lasts
/// [`PAUSE_PULSES`] times the median of the [`PULSE_STEPS`] steps before it or more) or came
/// home from afar ([`came_home_from_afar`]: a study written without its exercises' held last
/// notes); and nothing earlier still sounds (a bass held under a figure is the figure's).
pub(crate) fn exercises(notes: &[PlanNote]) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..notes.len()).collect();
    order.sort_by(|&a, &b| notes[a].onset_s.total_cmp(&notes[b].onset_s));
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut current: Vec<usize> = Vec::new();
    // The current exercise's steps between onsets and its last onset.
    let mut steps: Vec<f64> = Vec::new();
    let mut onset = f64::NEG_INFINITY;
    for i in order {
        let note = &notes[i];
        let step = note.onset_s - onset;
        if step >= CHORD_S {
            let pause = steps.len() >= PULSE_STEPS
                && step >= PAUSE_PULSES * median(&steps[steps.len() - PULSE_STEPS..]);
            let came_back = current
                .first()
                .zip(current.last())
                .is_some_and(|(&first, &last)| notes[first].key == notes[last].key);
            let ends = came_back && (pause || came_home_from_afar(notes, &current));
            if ends && !still_sounding(notes, &current, note) {
                out.push(std::mem::take(&mut current));
                steps.clear();
            } else if onset.is_finite() {
                steps.push(step);
            }
            onset = note.onset_s;
        }
        current.push(i);
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Whether the line of `current` (an exercise so far, back on its first key) spans
/// [`AFAR_SEMITONES`] or more and its last key is its lowest or its highest: the run's far turn
/// home, as C major's arpeggio over two octaves comes back down to its C (the next exercise
/// may start anywhere: A minor's below it, C major's first inversion above).
fn came_home_from_afar(notes: &[PlanNote], current: &[usize]) -> bool {
    let keys = current.iter().map(|&j| notes[j].key);
    let (Some(lowest), Some(highest), Some(&last)) =
        (keys.clone().min(), keys.max(), current.last())
    else {
        return false;
    };
    let last = notes[last].key;
    planner::semitones(lowest, highest) >= AFAR_SEMITONES && (last == lowest || last == highest)
}

/// Whether a note of `current` (an exercise so far, in onset order) still sounds as `next` is
/// struck: held past it (beyond a key's lag, [`planner::is_held`]), and for the last notes
/// struck, the exercise's held ending, longer than a legato overlap
/// ([`planner::released_in_legato`]: a performance holds the last note into the next
/// exercise's first).
fn still_sounding(notes: &[PlanNote], current: &[usize], next: &PlanNote) -> bool {
    let Some(&last) = current.last() else {
        return false;
    };
    let last_onset = notes[last].onset_s;
    current.iter().any(|&j| {
        let note = &notes[j];
        let ending = note.onset_s > last_onset - CHORD_S;
        planner::is_held(note, next.onset_s) && !(ending && planner::released_in_legato(note, next))
    })
}

/// The median of a few steps.
fn median(steps: &[f64]) -> f64 {
    let mut sorted = steps.to_vec();
    sorted.sort_by(f64::total_cmp);
    let middle = sorted.len() / 2;
    if sorted.len().is_multiple_of(2) {
        (sorted[middle - 1] + sorted[middle]) / 2.0
    } else {
        sorted[middle]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::Key;

    /// `(midi, onset, offset)` as plan notes.
    fn notes(spec: &[(i64, f64, f64)]) -> Vec<PlanNote> {
        spec.iter()
            .map(|&(midi, onset_s, offset_s)| PlanNote {
                key: Key::from_midi(midi).unwrap(),
                onset_s,
                offset_s,
            })
            .collect()
    }

    /// `keys` one after another from `at`, sixteenths at 120 a minute.
    fn sixteenths(at: f64, keys: &[i64]) -> Vec<(i64, f64, f64)> {
        keys.iter()
            .enumerate()
            .map(|(k, &midi)| (midi, at + 0.125 * k as f64, at + 0.125 * (k + 1) as f64))
            .collect()
    }

    /// C E G C G E and back to C, from `at`, sixteenths at 120 a minute, the last note `last_s`
    /// long.
    fn up_and_back(at: f64, last_s: f64) -> Vec<(i64, f64, f64)> {
        let mut notes = sixteenths(at, &[60, 64, 67, 72, 67, 64, 60]);
        let last = notes.last_mut().expect("seven notes");
        last.2 = last.1 + last_s;
        notes
    }

    #[test]
    fn exercises_part_where_a_held_last_note_or_a_rest_ends_a_run_back_home() {
        // Ended on a note four beats long, the next exercise straight after: two.
        let held = [up_and_back(0.0, 0.5), up_and_back(1.25, 0.125)].concat();
        assert_eq!(exercises(&notes(&held)).len(), 2);
        assert_eq!(exercises(&notes(&held))[1][0], 7);
        // Ended on a sixteenth, a rest of three beats, the next: two.
        let rested = [up_and_back(0.0, 0.125), up_and_back(1.125, 0.125)].concat();
        assert_eq!(exercises(&notes(&rested)).len(), 2);
        // No pause: one.
        let joined = [up_and_back(0.0, 0.125), up_and_back(0.875, 0.125)].concat();
        assert_eq!(exercises(&notes(&joined)).len(), 1);
    }

    #[test]
    fn a_run_over_two_octaves_home_ends_an_exercise_without_a_pause() {
        // C E G C E G C and back, over two octaves, then its first inversion straight after:
        // two, where they meet.
        let over_two = |at: f64, keys: &[i64]| {
            let up_and_back: Vec<i64> = keys
                .iter()
                .chain(keys.iter().rev().skip(1))
                .copied()
                .collect();
            sixteenths(at, &up_and_back)
        };
        let root = over_two(0.0, &[60, 64, 67, 72, 76, 79, 84]);
        let joined = [root.clone(), over_two(1.625, &[64, 67, 72, 76, 79, 84, 88])].concat();
        let found = exercises(&notes(&joined));
        assert_eq!(found.len(), 2);
        assert_eq!(found[1][0], root.len());
        // Back on its first key over two octaves, but not at the run's far turn (the line went
        // below it first): one. (From an octave away it is one too:
        // `exercises_part_where_a_held_last_note_or_a_rest_ends_a_run_back_home`'s last.)
        let through = notes(&sixteenths(0.0, &[60, 55, 60, 72, 84, 72, 60, 64, 67]));
        assert_eq!(exercises(&through).len(), 1);
    }

    #[test]
    fn a_last_note_held_into_the_next_exercise_in_legato_still_ends_it() {
        // Played legato, the held C comes up 40 ms after the next exercise's first note: two.
        let legato = [up_and_back(0.0, 0.54), up_and_back(1.25, 0.125)].concat();
        assert_eq!(exercises(&notes(&legato)).len(), 2);
        // Held on for more than half the pause (0.3 s of it): it sounds with the next, one.
        let kept = [up_and_back(0.0, 0.8), up_and_back(1.25, 0.125)].concat();
        assert_eq!(exercises(&notes(&kept)).len(), 1);
    }

    #[test]
    fn a_pause_away_from_home_or_under_a_held_bass_does_not_part_them() {
        // The run pauses on G, not on the C it set out from: one.
        let mut away = up_and_back(0.0, 0.125);
        away.truncate(5);
        away[4].2 = away[4].1 + 0.5;
        away.extend(up_and_back(0.5 + away[4].1, 0.125));
        assert_eq!(exercises(&notes(&away)).len(), 1);
        // Home and held, but a bass from the second beat still sounds into the next: one.
        let mut under = [up_and_back(0.0, 0.5), up_and_back(1.25, 0.125)].concat();
        under.insert(2, (48, 0.25, 2.0));
        assert_eq!(exercises(&notes(&under)).len(), 1);
        // A dotted rhythm's long note is no pause (twice the pulse): one.
        let dotted = notes(&[
            (60, 0.0, 0.125),
            (62, 0.125, 0.25),
            (64, 0.25, 0.375),
            (62, 0.375, 0.5),
            (60, 0.5, 0.75),
            (60, 0.75, 0.875),
        ]);
        assert_eq!(exercises(&dotted).len(), 1);
    }
}
