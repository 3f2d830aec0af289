//! Where a run that travels sets out with the thumb on a black key, its first notes take the
//! fingers its keys take an octave on: no scale's thumb takes a black key, and a scale sets
//! out on its pattern's fingers (C♯ minor's right hand 3 4 1 2 3 1 2 from C♯, as it goes on
//! from the next C♯). The network starts a run on the thumb wherever it starts, and the
//! charge on the thumb's black key (`method::thumb_on_a_black_key`) is for an arpeggio's run;
//! in a scale's, the search took 1 2 from C♯ and G♯ and kept its thumb on the black key.

use crate::argnn::{self, Before, StepCost};
use crate::planner::{self, PlanNote};
use crate::stretch::Line;
use crate::way_back::weighed_around;
use data_schema::Finger;

/// `fingers` (one per note of `notes`, one hand's, in their order) with each run that travels
/// and sets out with the thumb on a black key given, for its notes before the thumb's first
/// white key, the fingers those keys take an octave on in the same run ([`an_octave_on`]), where
/// the hand pays no more for them (`cost`, around them: [`weighed_around`]).
pub(crate) fn as_an_octave_on(notes: &[PlanNote], fingers: &mut [Finger], cost: &StepCost) {
    argnn::in_judged_order(notes, fingers, |sorted, in_order| {
        for start in 0..sorted.len() {
            let on_black = in_order[start] == Finger::Thumb && sorted[start].key.is_black();
            let Some(changed) = on_black
                .then(|| an_octave_on(sorted, in_order, start))
                .flatten()
            else {
                continue;
            };
            let end = start + changed.len();
            let mut proposed = in_order.to_vec();
            proposed[start..end].copy_from_slice(&changed);
            let weighed = |fingers: &[Finger]| weighed_around(sorted, fingers, (start, end), cost);
            if weighed(&proposed) <= weighed(in_order) {
                in_order.copy_from_slice(&proposed);
            }
        }
    });
}

/// Where note `start` of `sorted` sets out a run that travels ([`Line::travels`]: no step into
/// it the way the step out of it goes), the fingers `fingers` give the keys an octave on in
/// the run, for each note from `start` up to the first white key's thumb; `None` where the run
/// turns or breaks before those keys come round again.
fn an_octave_on(sorted: &[PlanNote], fingers: &[Finger], start: usize) -> Option<Vec<Finger>> {
    let before = Before::line_only(sorted, start);
    let line = Line::around(&before, &sorted[start]);
    let direction = line.step(start).filter(|d| d.is_ne())?;
    let sets_out = start == 0 || line.step(start - 1) != Some(direction);
    if !sets_out || !line.travels(start) {
        return None;
    }
    let one_way = |from: usize, to: usize| (from..to).all(|i| line.step(i) == Some(direction));
    let white_thumb = |i: usize| fingers[i] == Finger::Thumb && !sorted[i].key.is_black();
    (start..sorted.len())
        .take_while(|&i| !white_thumb(i))
        .map(|i| {
            let octave = (i + 1..sorted.len())
                .find(|&j| planner::semitones(sorted[i].key, sorted[j].key) == 12)?;
            one_way(start, octave).then(|| fingers[octave])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_lines::{fingers, line};

    /// C♯ harmonic minor up two octaves from C♯4.
    fn c_sharp_minor() -> Vec<PlanNote> {
        let steps = [0, 2, 3, 5, 7, 8, 11];
        let mut up: Vec<i64> = (0..2)
            .flat_map(|octave| steps.map(|s| 61 + 12 * octave + s))
            .collect();
        up.push(85);
        line(&up)
    }

    const FREE: &StepCost = &|_: &Before, _: &PlanNote, _: Finger| 0.0;

    #[test]
    fn a_scale_set_out_on_the_thumbs_black_key_takes_its_fingers_an_octave_on() {
        let notes = c_sharp_minor();
        // As the search gave it: 1 2 from C♯, then the books' 1 2 3 1 2 3 4 … from E.
        let mut out = fingers(&[1, 2, 1, 2, 3, 1, 2, 3, 4, 1, 2, 3, 1, 2, 3]);
        as_an_octave_on(&notes, &mut out, FREE);
        assert_eq!(out, fingers(&[3, 4, 1, 2, 3, 1, 2, 3, 4, 1, 2, 3, 1, 2, 3]));
    }

    #[test]
    fn a_white_keys_thumb_a_hand_in_place_or_a_dearer_hand_keep_their_fingers() {
        // The run set out on a white key's thumb.
        let notes = c_sharp_minor();
        let white = line(
            &notes[2..]
                .iter()
                .map(|n| i64::from(n.key.midi()))
                .collect::<Vec<_>>(),
        );
        let given = fingers(&[1, 2, 3, 1, 2, 3, 4, 1, 2, 3, 1, 2, 3]);
        let mut out = given.clone();
        as_an_octave_on(&white, &mut out, FREE);
        assert_eq!(out, given);
        // C♯ D♯ E F♯ G♯ and back on the thumb's black key: the hand stands, it does not travel.
        let position = line(&[61, 63, 64, 66, 68, 66, 64, 63, 61]);
        let given = fingers(&[1, 2, 3, 4, 5, 4, 3, 2, 1]);
        let mut out = given.clone();
        as_an_octave_on(&position, &mut out, FREE);
        assert_eq!(out, given);
        // The hand pays for the third finger on C♯: the scale as it was.
        let dearer = |_: &Before, note: &PlanNote, finger: Finger| {
            if note.key.midi() == 61 && finger == Finger::Middle {
                1.0
            } else {
                0.0
            }
        };
        let given = fingers(&[1, 2, 1, 2, 3, 1, 2, 3, 4, 1, 2, 3, 1, 2, 3]);
        let mut out = given.clone();
        as_an_octave_on(&notes, &mut out, &dearer);
        assert_eq!(out, given);
    }
}
