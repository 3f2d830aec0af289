//! `auto` on figures whose fingering every piano method agrees on, judged by what those
//! methods teach (not by the fingers any code here gave): in passage work the thumb keeps to
//! the white keys, and a hand crosses as seldom as the figure lets it. ArGNN alone breaks
//! each on these figures, and the tests check that it does, so that they can fail: the thumb
//! on the white keys (from an arpeggio's first note, and where the index leads to it), a
//! crossing as seldom as the figure allows, the third or fourth finger the gap asks for, a
//! first inversion crossed within the hand's reach, the left hand's fingering repeated every
//! octave over four, a five-finger position played where the hand stands, a triad's fingers
//! in every inversion, a chromatic scale's 1 3 1 3, an Alberti bass's 5 1 3 1 and a triad
//! broken through its inversions, 1 3 5 3 1 2 5 2; four figures with the same fingers played
//! staccato and legato; a scale's way down on the fingers of its way up, and a scale from a
//! black key set out on its pattern's fingers. And what the search
//! charges for each of these — a crossing in an arpeggio and in a scale, the thumb under the
//! index on a white key, the thumb on a black key in a run that travels, the wrong one of
//! those two fingers, a finger beyond its reach of the position, a finger other than the one
//! an octave before inside a run, the hand moved for nothing, a triad's wrong fingers, struck
//! or broken (a cell repeated, or turned once), a finger not the chromatic scale's — each
//! priced on its own.

use data_schema::{Finger, Hand, Key};
use fingering::argnn::Before;
use fingering::method::{self, Method};
use fingering::planner::{self, PlanNote};
use onnx::{Backend, ModelStore};

/// The MIDI `pitches` one after another, one note every 0.125 s (sixteenths at 120 a minute).
fn line(pitches: impl IntoIterator<Item = i64>) -> Vec<PlanNote> {
    pitches
        .into_iter()
        .enumerate()
        .map(|(i, p)| PlanNote {
            key: Key::from_midi(p).unwrap(),
            onset_s: i as f64 * 0.125,
            offset_s: (i + 1) as f64 * 0.125,
        })
        .collect()
}

/// Two octaves of `chord` (semitones above `root`, an octave's worth) up and down, as a
/// [`line`].
fn arpeggio(root: i64, chord: &[i64]) -> Vec<PlanNote> {
    arpeggio_over(2, root, chord)
}

/// [`arpeggio`] over `octaves`.
fn arpeggio_over(octaves: i64, root: i64, chord: &[i64]) -> Vec<PlanNote> {
    let mut up: Vec<i64> = (0..octaves)
        .flat_map(|octave| chord.iter().map(move |c| root + 12 * octave + c))
        .collect();
    up.push(root + 12 * octaves);
    let down: Vec<i64> = up.iter().rev().skip(1).copied().collect();
    line(up.into_iter().chain(down))
}

/// `notes` played `semitones` lower, at the same times: a left hand's line under a right's.
fn lower(notes: &[PlanNote], semitones: i64) -> Vec<PlanNote> {
    notes
        .iter()
        .map(|n| PlanNote {
            key: Key::from_midi(i64::from(n.key.midi()) - semitones).unwrap(),
            ..*n
        })
        .collect()
}

/// `notes` with every one from the `from`-th on `by_s` seconds later: a rest before it.
fn later_from(notes: &[PlanNote], from: usize, by_s: f64) -> Vec<PlanNote> {
    notes
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let later = if i >= from { by_s } else { 0.0 };
            PlanNote {
                onset_s: n.onset_s + later,
                offset_s: n.offset_s + later,
                ..*n
            }
        })
        .collect()
}

fn finger(method: Method, hand: Hand, notes: &[PlanNote]) -> Vec<Finger> {
    let store = ModelStore::chosen(None);
    let mut fingerer = method.fingerer(&store, Backend::Tract).unwrap();
    fingerer.finger(hand, notes).unwrap()
}

/// [`finger`]'s fingers as numbers (thumb 1), to compare with a method's written fingering.
fn numbers(method: Method, hand: Hand, notes: &[PlanNote]) -> Vec<u8> {
    finger(method, hand, notes)
        .iter()
        .map(|f| f.number())
        .collect()
}

fn crossings(hand: Hand, notes: &[PlanNote], fingers: &[Finger]) -> usize {
    (1..notes.len())
        .filter(|&i| {
            planner::is_crossing(
                hand,
                (fingers[i - 1], &notes[i - 1]),
                (fingers[i], &notes[i]),
            )
        })
        .count()
}

/// How many of `notes` the `fingers` put the thumb on a black key.
fn thumbs_on_black(notes: &[PlanNote], fingers: &[Finger]) -> usize {
    notes
        .iter()
        .zip(fingers)
        .filter(|(n, f)| **f == Finger::Thumb && n.key.is_black())
        .count()
}

#[test]
fn in_an_arpeggio_of_e_flat_major_the_thumb_keeps_to_the_white_key() {
    // E♭ G B♭: the thumb takes G, the only white key, in either hand (right 2 1 2 4 1 2 4 up,
    // left 2 1 4 2 1 4 2, as piano methods teach it). ArGNN alone starts the left hand from
    // the little finger, 5 3 2 1, and its thumb lands on E♭; so did `auto` before the thumb
    // was charged for a black key where the run travels on without crossing.
    for (hand, root) in [(Hand::Right, 51), (Hand::Left, 39)] {
        let notes = arpeggio(root, &[0, 4, 7]);
        let auto = finger(Method::Auto, hand, &notes);
        assert_eq!(thumbs_on_black(&notes, &auto), 0, "{hand:?}: {auto:?}");
        assert!(auto.contains(&Finger::Thumb), "{hand:?}: {auto:?}");
        let alone = finger(Method::Argnn, hand, &notes);
        assert!(thumbs_on_black(&notes, &alone) > 0, "{hand:?}: {alone:?}");
    }
}

#[test]
fn the_thumb_on_a_black_key_is_charged_where_the_run_travels_not_where_the_hand_stands() {
    use Finger::{Index, Middle, Pinky, Ring, Thumb};
    let thumb = method::THUMB_ON_BLACK_CROSSING;
    // The left hand up A♭ C E♭ A♭, 5 4 3 and the thumb on A♭: in an arpeggio going on up
    // (two octaves), charged; the same four notes and back, a broken chord, not.
    let run = arpeggio(32, &[0, 4, 7]);
    let chord = line([32, 36, 39, 44, 39, 36, 32]);
    let thumb_after = |notes: &[PlanNote], fingers: &[Finger]| {
        hand_cost_in_line(Hand::Left, notes, fingers, Thumb)
    };
    assert_eq!(thumb_after(&run, &[Pinky, Ring, Middle]), thumb);
    assert_eq!(thumb_after(&chord, &[Pinky, Ring, Middle]), 0.0);
    // 5 4 2: the index on E♭, moving on towards the thumb, leaves it A♭, and is charged for it a
    // note early, where the search can still go another way; the thumb is not charged again.
    let index_after =
        |notes: &[PlanNote]| hand_cost_in_line(Hand::Left, notes, &[Pinky, Ring], Index);
    assert_eq!(index_after(&run) - index_after(&chord), thumb);
    assert_eq!(thumb_after(&run, &[Pinky, Ring, Index]), 0.0);
}

#[test]
fn where_an_arpeggio_sets_out_from_a_black_key_the_thumb_waits_for_the_white_one() {
    use Finger::Thumb;
    // F♯7 (F♯ A♯ C♯ E) in the right hand, two octaves up and back: the thumb on E, the one
    // white key, from the first note on (2 3 4 1 2 3 4 1 …). Before the first note was charged
    // for the thumb on a black key, `auto` played C7's 1 2 3 4 from F♯, as ArGNN alone does:
    // the search looked for leaps only in the steps into a note, and the first has none.
    let notes = arpeggio(54, &[0, 4, 7, 10]);
    let auto = finger(Method::Auto, Hand::Right, &notes);
    assert_eq!(thumbs_on_black(&notes, &auto), 0, "{auto:?}");
    assert!(auto.contains(&Thumb), "{auto:?}");
    let alone = finger(Method::Argnn, Hand::Right, &notes);
    assert!(thumbs_on_black(&notes, &alone) > 0, "{alone:?}");
    // Priced on its own: the thumb on the first F♯ where the arpeggio travels, not where the
    // same keys are a broken chord, F♯ A♯ C♯ A♯ F♯.
    assert_eq!(
        cost_in_line(&notes, &[], Thumb),
        method::THUMB_ON_BLACK_CROSSING
    );
    assert_eq!(cost_in_line(&line([54, 58, 61, 58, 54]), &[], Thumb), 0.0);
}

#[test]
fn the_index_does_not_leave_the_thumb_a_black_key() {
    // E♭7 (E♭ G B♭ D♭) in the left hand, two octaves up and back from E♭1: the thumb on G, the
    // one white key, in every octave (… 1 4 3 2 1 4 3 2 up, as the methods teach it). Before the
    // thumb's black key was charged at the index that leads to it, `auto` played C7's
    // 5 4 3 2 1 from E♭1, its thumb on E♭: by the time the thumb came, every fingering the beam
    // still held led there (an octave higher it found G). ArGNN alone does the same.
    let notes = arpeggio(27, &[0, 4, 7, 10]);
    let auto = finger(Method::Auto, Hand::Left, &notes);
    assert_eq!(thumbs_on_black(&notes, &auto), 0, "{auto:?}");
    assert!(auto.contains(&Finger::Thumb), "{auto:?}");
    let alone = finger(Method::Argnn, Hand::Left, &notes);
    assert!(thumbs_on_black(&notes, &alone) > 0, "{alone:?}");
}

#[test]
fn a_four_note_figure_crosses_once_each_way() {
    // C7 (C E G B♭) over two octaves, up and down: four notes to a hand position, so one
    // crossing each way (1 2 3 4 1 2 3 4 5 right, 5 4 3 2 1 4 3 2 1 left, and back) — two in
    // all; with three notes to a position the hand crosses more often.
    let right = arpeggio(60, &[0, 4, 7, 10]);
    let left = lower(&right, 24);
    for (hand, notes) in [(Hand::Right, &right), (Hand::Left, &left)] {
        let auto = finger(Method::Auto, hand, notes);
        assert_eq!(crossings(hand, notes, &auto), 2, "{hand:?}: {auto:?}");
    }
    let alone = finger(Method::Argnn, Hand::Left, &left);
    assert!(crossings(Hand::Left, &left, &alone) > 2, "{alone:?}");
}

#[test]
fn an_arpeggio_repeats_its_fingers_every_octave_inside_its_run() {
    use Finger::{Index, Middle, Pinky, Ring, Thumb};
    // The right hand up C7 (C E G B♭), 1 2 3 4 1 2 3 4: on the next C inside a run over three
    // octaves the little finger breaks the octave's fingering (the thumb on the C below) and is
    // charged; on the top C of a run over two, where the run turns, it is what the methods
    // play, and free. What the note costs otherwise is the same in both.
    let seventh = [0, 4, 7, 10];
    let fingers = [Thumb, Index, Middle, Ring, Thumb, Index, Middle, Ring];
    let cost = |octaves| cost_in_line(&arpeggio_over(octaves, 48, &seventh), &fingers, Pinky);
    assert_eq!(cost(3) - cost(2), method::OFF_THE_OCTAVE);
    // The left hand up G7, 5 4 3 2 and the thumb on the next G: the run set out from the
    // little finger, and where it sets out the hand takes its outer finger; nothing charged.
    let left = arpeggio_over(4, 31, &seventh);
    let set_out = [Pinky, Ring, Middle, Index];
    assert_eq!(hand_cost_in_line(Hand::Left, &left, &set_out, Thumb), 0.0);
}

#[test]
fn over_four_octaves_the_left_hand_keeps_the_octaves_fingering() {
    // G7 and E7 (5 4 3 2 1 4 3 2 1 … up, the thumb on every G or E) and F♯ major (5 4 2 1 4 2
    // 1 …, every key black) in the left hand, four octaves up and back. Before the octave's
    // fingering was charged, `auto` began G7 and E7 5 4 2 1 4 3 2 1 and crossed twice running
    // at the top (4 3 1 2 1), and went off F♯ major's shape from the first note (4 3 2 1 4 3
    // 2 1 4 2 1 2 1); ArGNN alone plays 5 3 2 1 4 3 2 1 … and 5 3 2 1 3 2 1 ….
    let both_ways =
        |up: Vec<u8>| -> Vec<u8> { up.iter().chain(up.iter().rev().skip(1)).copied().collect() };
    let sevenths = both_ways(
        [5, 4, 3, 2]
            .into_iter()
            .chain([1, 4, 3, 2].repeat(3))
            .chain([1])
            .collect(),
    );
    let triads = both_ways(
        [5, 4, 2]
            .into_iter()
            .chain([1, 4, 2].repeat(3))
            .chain([1])
            .collect(),
    );
    for (root, chord, taught) in [
        (31, &[0, 4, 7, 10][..], &sevenths),
        (28, &[0, 4, 7, 10][..], &sevenths),
        (30, &[0, 4, 7][..], &triads),
    ] {
        let notes = arpeggio_over(4, root, chord);
        assert_eq!(&numbers(Method::Auto, Hand::Left, &notes), taught, "{root}");
        assert_ne!(
            &numbers(Method::Argnn, Hand::Left, &notes),
            taught,
            "{root}"
        );
    }
}

#[test]
fn the_thumb_passes_under_the_index_only_to_keep_off_a_black_key() {
    use Finger::{Index, Thumb};
    let crossing = method::CROSSING;
    // The right hand's thumb under the index, E to G after C, in an arpeggio over two octaves:
    // a crossing, and a second one's worth for the index's, which the methods leave to the
    // third or fourth finger; from E♭ to G, the index on the black key, a crossing only
    // (E♭ major's 2 1 2 4); in C E G F E, which does not travel, a crossing only (in
    // C E G E C, a broken triad, the thumb on G is the triad's wrong finger too).
    let cost = |notes: &[PlanNote], fingers: &[Finger]| cost_in_line(notes, fingers, Thumb);
    assert_eq!(
        cost(&arpeggio(60, &[0, 4, 7]), &[Thumb, Index]),
        2.0 * crossing
    );
    assert_eq!(cost(&arpeggio(51, &[0, 4, 7]), &[Index]), crossing);
    assert_eq!(cost(&line([60, 64, 67, 65, 64]), &[Thumb, Index]), crossing);
    // C minor over four octaves in the left hand, 5 4 2 1 4 2 1 … with the thumb on C: without
    // the index's charge `auto` went a third off for the whole run (4 2 1 3 2 1 …, the thumb on
    // G); ArGNN alone plays 5 3 2 1 3 2 1.
    let notes = arpeggio_over(4, 36, &[0, 3, 7]);
    let up = [5, 4, 2].into_iter().chain([1, 4, 2].repeat(3)).chain([1]);
    let taught: Vec<u8> = {
        let up: Vec<u8> = up.collect();
        up.iter().chain(up.iter().rev().skip(1)).copied().collect()
    };
    assert_eq!(numbers(Method::Auto, Hand::Left, &notes), taught);
    assert_ne!(numbers(Method::Argnn, Hand::Left, &notes), taught);
}

#[test]
fn a_crossing_is_charged_among_an_arpeggios_leaps_not_in_a_scales_seconds() {
    // The thumb passing under the third finger to the next key up, after three notes played
    // 1 2 3: after C E G (thirds) to C, an arpeggio's shift of the hand, charged; after C D E
    // to F, a scale's, free — and after F G A to B♭, free but for the thumb on a black key.
    let cost = |keys: [i64; 4]| {
        let notes = line(keys);
        let before = Before {
            recent: vec![
                (&notes[0], Finger::Thumb),
                (&notes[1], Finger::Index),
                (&notes[2], Finger::Middle),
            ],
            ..Before::default()
        };
        method::passage_cost(Hand::Right, &before, &notes[3], Finger::Thumb)
    };
    assert_eq!(cost([60, 64, 67, 72]), method::CROSSING);
    assert_eq!(cost([60, 62, 64, 65]), 0.0);
    assert_eq!(cost([65, 67, 69, 70]), method::THUMB_ON_BLACK_CROSSING);
}

/// What the search charges for the third of three `notes` with the third of `fingers`, the
/// first two fingered with the others and shown as the notes before it.
fn third_note_cost(hand: Hand, notes: &[PlanNote], fingers: [Finger; 3]) -> f64 {
    let before = Before {
        recent: vec![(&notes[0], fingers[0]), (&notes[1], fingers[1])],
        earlier: &notes[..2],
        ..Before::default()
    };
    method::passage_cost(hand, &before, &notes[2], fingers[2])
}

#[test]
fn the_finger_beside_the_little_finger_or_the_passing_thumb_is_chosen_by_the_gap() {
    // Index, then the third or fourth finger, then the little finger or the thumb passing
    // under: the fourth for a third on the far side, the third for a fourth.
    let cost = |hand: Hand, keys: [i64; 3], fingers: [Finger; 3]| {
        third_note_cost(hand, &line(keys), fingers)
    };
    use Finger::{Index, Middle, Pinky, Ring, Thumb};
    // Right hand, up: E G C (G to C a fourth) is 2 3 5; G C E (C to E a third) is 2 4 5.
    assert_eq!(cost(Hand::Right, [64, 67, 72], [Index, Middle, Pinky]), 0.0);
    assert_eq!(
        cost(Hand::Right, [64, 67, 72], [Index, Ring, Pinky]),
        method::SHAPE
    );
    assert_eq!(
        cost(Hand::Right, [67, 72, 76], [Index, Middle, Pinky]),
        method::SHAPE
    );
    assert_eq!(cost(Hand::Right, [67, 72, 76], [Index, Ring, Pinky]), 0.0);
    // The thumb passing under the fourth finger by a third (C major's first inversion,
    // 1 2 4 1), and under the third by one (charged, beside the crossing's own cost).
    let crossing = method::CROSSING;
    assert_eq!(
        cost(Hand::Right, [67, 72, 76], [Index, Ring, Thumb]),
        crossing
    );
    assert_eq!(
        cost(Hand::Right, [67, 72, 76], [Index, Middle, Thumb]),
        crossing + method::SHAPE
    );
    // The other way round, down from the little finger: C G E is 5 3 2, E C A is 5 4 2.
    assert_eq!(cost(Hand::Right, [72, 67, 64], [Pinky, Middle, Index]), 0.0);
    assert_eq!(
        cost(Hand::Right, [76, 72, 69], [Pinky, Middle, Index]),
        method::SHAPE
    );
    // Left hand, up from the little finger: C E G is 5 4 2 (a third), G C E is 5 3 2.
    assert_eq!(cost(Hand::Left, [48, 52, 55], [Pinky, Ring, Index]), 0.0);
    assert_eq!(
        cost(Hand::Left, [48, 52, 55], [Pinky, Middle, Index]),
        method::SHAPE
    );
    assert_eq!(cost(Hand::Left, [43, 48, 52], [Pinky, Middle, Index]), 0.0);
    // Not an arpeggio's shape: a tone from the index (F♯ G♯ B, 2 3 5), or keys turning back
    // (E A F, 2 3 1, the thumb a third below the third finger).
    assert_eq!(cost(Hand::Right, [66, 68, 71], [Index, Middle, Pinky]), 0.0);
    assert_eq!(cost(Hand::Right, [64, 69, 65], [Index, Middle, Thumb]), 0.0);
}

#[test]
fn arpeggios_take_the_third_or_fourth_finger_the_methods_teach() {
    // C major's root position in the left hand, 5 4 2 1 4 2 1 up (and back), and its first
    // inversion in the right, 1 2 4 1 2 4 5: ArGNN alone fingers both as the other hand's root
    // position (5 3 2 1, 1 2 3 1).
    let taught: [(Hand, Vec<PlanNote>, [u8; 13]); 2] = [
        (
            Hand::Left,
            arpeggio(36, &[0, 4, 7]),
            [5, 4, 2, 1, 4, 2, 1, 2, 4, 1, 2, 4, 5],
        ),
        (
            Hand::Right,
            arpeggio(64, &[0, 3, 8]),
            [1, 2, 4, 1, 2, 4, 5, 4, 2, 1, 4, 2, 1],
        ),
    ];
    for (hand, notes, fingers) in &taught {
        assert_eq!(numbers(Method::Auto, *hand, notes), fingers, "{hand:?}");
        assert_ne!(numbers(Method::Argnn, *hand, notes), fingers, "{hand:?}");
    }
}

#[test]
fn a_first_inversion_crosses_after_the_fourth_finger_not_beyond_its_reach() {
    // G major's B D G and E minor's G B E in the right hand, 1 2 4 1 2 4 5 up and back: the
    // fourth finger takes the key a fourth above the index, where 1 2 3 4 would put the two a
    // sixth apart (their practical span a fifth). `auto` played 1 2 3 4 1 2 4 … before the
    // hand's reach over the position was charged; ArGNN alone plays C major's 1 2 3 1.
    let taught = [1, 2, 4, 1, 2, 4, 5, 4, 2, 1, 4, 2, 1];
    for (root, chord) in [(59, [0, 3, 8]), (67, [0, 4, 9])] {
        let notes = arpeggio(root, &chord);
        assert_eq!(numbers(Method::Auto, Hand::Right, &notes), taught, "{root}");
        assert_ne!(
            numbers(Method::Argnn, Hand::Right, &notes),
            taught,
            "{root}"
        );
    }
}

#[test]
fn a_finger_beyond_its_reach_of_a_key_the_hand_still_stands_on_is_charged() {
    use Finger::{Index, Middle, Pinky, Ring};
    // The left hand up A♭ D♭ F A♭, 5 4 3 2: the little finger and the index an octave apart,
    // two semitones beyond their practical span, though each step is within its two fingers'
    // and the fourth finger's D♭ within the index's reach. From B♭ (a minor seventh) the same
    // fingers reach. What the last note costs otherwise is the same in both: its step from F
    // and the line around it.
    let fingers = [Pinky, Ring, Middle];
    let cost = |notes: &[PlanNote]| hand_cost_in_line(Hand::Left, notes, &fingers, Index);
    let octave = line([32, 37, 41, 44]);
    let seventh = line([34, 37, 41, 44]);
    assert_eq!(cost(&octave) - cost(&seventh), method::BEYOND_THE_HAND);
    // A rest as long as a note after D♭ frees the hand to move: nothing charged.
    let rested = |notes: &[PlanNote]| later_from(notes, 2, 0.125);
    assert_eq!(cost(&rested(&octave)), cost(&rested(&seventh)));
}

#[test]
fn a_five_finger_position_is_played_where_the_hand_stands_whatever_the_keys() {
    // A♭ B♭ C D♭ E♭ up and back, twice: 1 2 3 4 5 4 3 2 1 … in the right hand, 5 4 3 2 1 … in
    // the left, the thumb on a black key; ArGNN alone passes its thumb under to keep it off.
    // (`auto` plays every major and minor position so; ArGNN misses 20 of the 48.)
    let degrees = [0, 1, 2, 3, 4, 3, 2, 1, 0, 1, 2, 3, 4, 3, 2, 1, 0];
    let steps = [0, 2, 4, 5, 7];
    for (hand, tonic) in [(Hand::Right, 68), (Hand::Left, 44)] {
        let notes = line(degrees.iter().map(|&d| tonic + steps[d]));
        let taught: Vec<u8> = degrees
            .iter()
            .map(|&d| match hand {
                Hand::Right => d as u8 + 1,
                Hand::Left => 5 - d as u8,
            })
            .collect();
        assert_eq!(numbers(Method::Auto, hand, &notes), taught, "{hand:?}");
        assert_ne!(numbers(Method::Argnn, hand, &notes), taught, "{hand:?}");
    }
}

/// `notes` each `length_s` long from its onset, at the same times: a [`line`] played staccato
/// (shorter than its step of 0.125 s) or legato (each key held into the next).
fn articulated(notes: &[PlanNote], length_s: f64) -> Vec<PlanNote> {
    notes
        .iter()
        .map(|n| PlanNote {
            offset_s: n.onset_s + length_s,
            ..*n
        })
        .collect()
}

/// [`numbers`], made playable as every user of a method gets it
/// ([`method::Fingerer::finger_playably`]).
fn playable_numbers(method: Method, hand: Hand, notes: &[PlanNote]) -> Vec<u8> {
    let store = ModelStore::chosen(None);
    let mut fingerer = method.fingerer(&store, Backend::Tract).unwrap();
    let (fingers, _) = fingerer.finger_playably(hand, notes).unwrap();
    fingers.iter().map(|f| f.number()).collect()
}

#[test]
fn a_figure_takes_the_same_fingers_staccato_legato_or_held_into_the_next() {
    // Four right-hand figures with the fingering every method teaches, played with no gap
    // between notes, then staccato (each note half its step: the rest as long as the note),
    // then with each key held 30 ms into the next (a performance's legato): the same fingers
    // every time, made playable as every user gets them. Before, staccato switched off the
    // hand's rules (a rest as long as the note broke the line: the Alberti figure and the
    // first inversion went wrong), and a key held into the next made the thumb passing under
    // a stretch between two keys held together, which the repair undid (C major's
    // arpeggio).
    let steps = [0, 2, 4, 5, 7];
    let degrees = [0, 1, 2, 3, 4, 3, 2, 1, 0, 1, 2, 3, 4, 3, 2, 1, 0];
    let five_finger: Vec<i64> = degrees.iter().map(|&d| 61 + steps[d]).collect();
    // C major's I IV I V I from C4, each chord's cell (low, high, middle, high) twice.
    let alberti: Vec<i64> = [0, 5, 0, 7, 0]
        .iter()
        .flat_map(|root| [*root, root + 7, root + 4, root + 7].repeat(2))
        .map(|d| 60 + d)
        .collect();
    let figures = [
        // C♯ major's five-finger position up and back twice, the thumb on the tonic.
        (
            Hand::Right,
            line(five_finger),
            degrees.iter().map(|&d| d as u8 + 1).collect(),
        ),
        // That Alberti figure, 1 5 3 5.
        (Hand::Right, line(alberti), [1, 5, 3, 5].repeat(10)),
        // E minor's first inversion over two octaves from G3, 1 2 4 1 2 4 5 up and back.
        (
            Hand::Right,
            arpeggio(55, &[0, 4, 9]),
            vec![1, 2, 4, 1, 2, 4, 5, 4, 2, 1, 4, 2, 1],
        ),
        // C major's arpeggio over two octaves, 1 2 3 1 2 3 5 up and back.
        (
            Hand::Right,
            arpeggio(60, &[0, 4, 7]),
            vec![1, 2, 3, 1, 2, 3, 5, 3, 2, 1, 3, 2, 1],
        ),
    ];
    let mut wrong = Vec::new();
    for (hand, notes, taught) in figures {
        for length_s in [0.125, 0.0625, 0.155] {
            let got = playable_numbers(Method::Auto, hand, &articulated(&notes, length_s));
            if got != taught {
                wrong.push((hand, length_s, got));
            }
        }
    }
    assert!(wrong.is_empty(), "{wrong:?}");
}

/// What the search charges a right hand for `finger` on the note after those the `fingers`
/// took, the whole line shown around it.
fn cost_in_line(notes: &[PlanNote], fingers: &[Finger], finger: Finger) -> f64 {
    hand_cost_in_line(Hand::Right, notes, fingers, finger)
}

/// [`cost_in_line`] for either hand.
fn hand_cost_in_line(hand: Hand, notes: &[PlanNote], fingers: &[Finger], finger: Finger) -> f64 {
    let k = fingers.len();
    let before = Before {
        recent: (k.saturating_sub(4)..k)
            .map(|j| (&notes[j], fingers[j]))
            .collect(),
        earlier: &notes[..k],
        later: &notes[k + 1..],
        ..Before::default()
    };
    method::passage_cost(hand, &before, &notes[k], finger)
}

#[test]
fn moving_the_hand_is_charged_only_where_the_stretch_fits_under_it() {
    use Finger::{Index, Middle, Thumb};
    let cost = cost_in_line;
    let moved = method::MOVED_FOR_NOTHING;
    // C D E F G and back fits the hand: the thumb passing under at E (2 3 1) moves it for
    // nothing; in a scale's run, C D E F G A B C, the same step is its crossing.
    let position = line([60, 62, 64, 65, 67, 65, 64, 62, 60]);
    let scale = line([60, 62, 64, 65, 67, 69, 71, 72]);
    let crossing = [Index, Middle];
    assert_eq!(
        cost(&position, &crossing, Thumb) - cost(&scale, &crossing, Thumb),
        moved
    );
    // Begun with the index, the position runs out of fingers at G: charged at its first note.
    assert_eq!(cost(&position, &[], Index), moved);
    assert_eq!(cost(&position, &[], Thumb), 0.0);
    assert_eq!(cost(&scale, &[], Index), 0.0);
    // A rest as long as a note between D and E ends the stretch: C D, then E F G and back.
    let rested = later_from(&position, 2, 0.125);
    assert_eq!(
        cost(&rested, &crossing, Thumb),
        cost(&scale, &crossing, Thumb)
    );
    // Three notes between turns (C D E D C) do not place the hand: free to cross.
    let turn = line([60, 62, 64, 62, 60]);
    assert_eq!(
        cost(&turn, &crossing, Thumb),
        cost(&scale, &crossing, Thumb)
    );
}

/// The MIDI `pitches` struck together, lowest first (the order the search takes a chord in).
fn chord<const N: usize>(pitches: [i64; N]) -> Vec<PlanNote> {
    pitches
        .into_iter()
        .map(|p| PlanNote {
            key: Key::from_midi(p).unwrap(),
            onset_s: 0.0,
            offset_s: 0.5,
        })
        .collect()
}

#[test]
fn a_triads_middle_finger_is_chosen_by_its_gap_to_the_little_finger() {
    use Finger::{Index, Middle, Pinky, Ring, Thumb};
    // What the search charges for the chord's top note beyond what the hand pays for its
    // span from the middle one.
    let cost = |hand: Hand, pitches: [i64; 3], fingers: [Finger; 3]| {
        let notes = chord(pitches);
        third_note_cost(hand, &notes, fingers)
            - planner::passage_cost(hand, (fingers[1], &notes[1]), (fingers[2], &notes[2]))
    };
    let shape = method::SHAPE;
    // Right hand: E G C (a fourth to the little finger) 1 2 5, not 1 3 5; C E G 1 3 5.
    assert_eq!(cost(Hand::Right, [64, 67, 72], [Thumb, Index, Pinky]), 0.0);
    assert_eq!(
        cost(Hand::Right, [64, 67, 72], [Thumb, Middle, Pinky]),
        shape
    );
    assert_eq!(cost(Hand::Right, [60, 64, 67], [Thumb, Middle, Pinky]), 0.0);
    assert_eq!(
        cost(Hand::Right, [60, 64, 67], [Thumb, Index, Pinky]),
        shape
    );
    // A triad over a fifth or more takes the thumb and the little finger: 1 2 4 is charged.
    assert_eq!(cost(Hand::Right, [64, 67, 72], [Thumb, Index, Ring]), shape);
    // Left hand, the little finger below: G C E (a fourth to it) 5 2 1, E G C 5 3 1.
    assert_eq!(cost(Hand::Left, [43, 48, 52], [Pinky, Index, Thumb]), 0.0);
    assert_eq!(
        cost(Hand::Left, [43, 48, 52], [Pinky, Middle, Thumb]),
        shape
    );
    assert_eq!(cost(Hand::Left, [40, 43, 48], [Pinky, Middle, Thumb]), 0.0);
    assert_eq!(cost(Hand::Left, [40, 43, 48], [Pinky, Index, Thumb]), shape);
    // In a chord of four (C E G C, 1 2 3 5) the lowest three are no triad of their own.
    let four = chord([60, 64, 67, 72]);
    let before = Before {
        recent: vec![(&four[0], Thumb), (&four[1], Index)],
        earlier: &four[..2],
        later: &four[3..],
        ..Before::default()
    };
    assert_eq!(
        method::passage_cost(Hand::Right, &before, &four[2], Middle),
        planner::passage_cost(Hand::Right, (Index, &four[1]), (Middle, &four[2]))
    );
}

#[test]
fn solid_triads_take_the_fingers_the_methods_teach_in_every_inversion() {
    // C major's triad through its inversions and back, each struck together: right hand
    // 1 3 5, 1 2 5, 1 3 5, 1 3 5, …; left hand 5 3 1, 5 3 1, 5 2 1, 5 3 1, …; ArGNN alone
    // fingers every inversion as the root position.
    let positions = [[0, 4, 7], [4, 7, 12], [7, 12, 16], [12, 16, 19]];
    let order = [0, 1, 2, 3, 2, 1, 0];
    let right = [[1, 3, 5], [1, 2, 5], [1, 3, 5], [1, 3, 5]];
    let left = [[5, 3, 1], [5, 3, 1], [5, 2, 1], [5, 3, 1]];
    for (hand, root, taught) in [(Hand::Right, 60, right), (Hand::Left, 36, left)] {
        let notes: Vec<PlanNote> = order
            .iter()
            .enumerate()
            .flat_map(|(i, &k)| {
                positions[k].map(|s| PlanNote {
                    key: Key::from_midi(root + s).unwrap(),
                    onset_s: i as f64 * 0.5,
                    offset_s: (i + 1) as f64 * 0.5,
                })
            })
            .collect();
        let expected: Vec<u8> = order.iter().flat_map(|&k| taught[k]).collect();
        assert_eq!(numbers(Method::Auto, hand, &notes), expected, "{hand:?}");
        assert_ne!(numbers(Method::Argnn, hand, &notes), expected, "{hand:?}");
    }
}

#[test]
fn a_chromatic_scale_takes_the_third_finger_on_every_black_key() {
    // Two octaves up from D and back, as piano methods teach it first: the third finger on
    // every black key, the thumb on the white ones, and of two white neighbours the one on the
    // little finger's side with the index (right hand F and C, left hand E and B). ArGNN alone
    // plays it as a diatonic scale, 1 2 3 1 2 3 4 in the right hand. Played as a performance
    // plays a fast run, every fifth note short (40 ms, the rest after it longer than the note)
    // and the stretches between them five notes within the hand, it is still a chromatic scale.
    let up: Vec<i64> = (62..=86).collect();
    let pitches: Vec<i64> = up.iter().chain(up.iter().rev().skip(1)).copied().collect();
    let played = |mut notes: Vec<PlanNote>| {
        for note in notes.iter_mut().skip(4).step_by(5) {
            note.offset_s = note.onset_s + 0.04;
        }
        notes
    };
    let hands = [(Hand::Right, 0, [5, 0]), (Hand::Left, 2, [4, 11])];
    for ((hand, octaves_down, index_on), performed) in
        hands.into_iter().flat_map(|h| [(h, false), (h, true)])
    {
        let written = line(pitches.iter().map(|p| p - 12 * octaves_down));
        let notes = if performed { played(written) } else { written };
        let taught: Vec<u8> = notes
            .iter()
            .map(|n| match n.key.midi() % 12 {
                _ if n.key.is_black() => 3,
                class if index_on.contains(&class) => 2,
                _ => 1,
            })
            .collect();
        assert_eq!(
            numbers(Method::Auto, hand, &notes),
            taught,
            "{hand:?}, performed {performed}"
        );
        assert_ne!(
            numbers(Method::Argnn, hand, &notes),
            taught,
            "{hand:?}, performed {performed}"
        );
    }
}

#[test]
fn the_chromatic_fingering_is_charged_in_a_run_of_five_notes_not_fewer() {
    use Finger::{Index, Middle, Thumb};
    let not_chromatic = method::NOT_CHROMATIC;
    // G A B C, then C♯ priced: in G A B C C♯ D D♯ E (a run of five semitones through it) the
    // index on C♯ is charged and the third finger is not; in G A B C C♯ D E F♯ (three) neither.
    let run = line([55, 57, 59, 60, 61, 62, 63, 64]);
    let short = line([55, 57, 59, 60, 61, 62, 64, 66]);
    let fingers = [Thumb, Index, Middle, Thumb];
    assert_eq!(
        cost_in_line(&run, &fingers, Index) - cost_in_line(&short, &fingers, Index),
        not_chromatic
    );
    assert_eq!(
        cost_in_line(&run, &fingers, Middle),
        cost_in_line(&short, &fingers, Middle)
    );
    // A performance's short C, its rest longer than the note but within the run's pulse,
    // does not break the run (Für Elise's descent); a rest longer than the pulse does.
    let clipped = |notes: &[PlanNote]| -> Vec<PlanNote> {
        let mut notes = notes.to_vec();
        notes[3].offset_s = notes[3].onset_s + 0.04;
        notes
    };
    assert_eq!(
        cost_in_line(&clipped(&run), &fingers, Index)
            - cost_in_line(&clipped(&short), &fingers, Index),
        not_chromatic
    );
    let (rested_run, rested_short) = (later_from(&run, 4, 0.2), later_from(&short, 4, 0.2));
    assert_eq!(
        cost_in_line(&rested_run, &fingers, Index),
        cost_in_line(&rested_short, &fingers, Index)
    );
}

#[test]
fn an_alberti_bass_is_played_where_the_hand_stands() {
    // D major's I IV I V I, each chord's cell (low, high, middle, high) twice: left hand
    // 5 1 3 1, right hand 1 5 3 5, as piano methods teach it; ArGNN alone does not.
    let cells: Vec<i64> = [0, 5, 0, 7, 0]
        .iter()
        .flat_map(|root| [*root, root + 7, root + 4, root + 7].repeat(2))
        .collect();
    for (hand, tonic, taught) in [
        (Hand::Left, 38, [5, 1, 3, 1]),
        (Hand::Right, 62, [1, 5, 3, 5]),
    ] {
        let notes = line(cells.iter().map(|c| tonic + c));
        let expected: Vec<u8> = taught.repeat(cells.len() / 4);
        assert_eq!(numbers(Method::Auto, hand, &notes), expected, "{hand:?}");
        assert_ne!(numbers(Method::Argnn, hand, &notes), expected, "{hand:?}");
    }
}

#[test]
fn a_broken_chord_is_charged_where_its_cell_is_repeated_or_turned_not_in_other_figures() {
    use Finger::{Index, Middle, Pinky, Thumb};
    // C G E G C G E G in the right hand: E, the third note, wants the third finger (a third
    // below the little finger's G); the index there is charged.
    let alberti = line([60, 67, 64, 67, 60, 67, 64, 67]);
    // Played once, and the next cell on other keys (C G E G D A F A, as a pedal figure's
    // other voice moves on), the same cell is no chord the hand stands over: nothing charged.
    let once = line([60, 67, 64, 67, 62, 69, 65, 69]);
    let fingers = [Thumb, Pinky];
    let index_over_middle = |notes: &[PlanNote]| {
        cost_in_line(notes, &fingers, Index) - cost_in_line(notes, &fingers, Middle)
    };
    assert_eq!(
        index_over_middle(&alberti) - index_over_middle(&once),
        method::SHAPE
    );
    assert_eq!(
        cost_in_line(&alberti, &fingers, Middle),
        cost_in_line(&once, &fingers, Middle)
    );

    // E G C and back to G, once, the hand come from C E G E (1 3 5 3): G, the middle key a
    // fourth below the little finger's C, wants the index, and the third finger there is
    // charged (the eighth note, after 1 2 5).
    let middle_over_index = |notes: &[PlanNote], fingers: &[Finger]| {
        cost_in_line(notes, fingers, Middle) - cost_in_line(notes, fingers, Index)
    };
    let turned = line([60, 64, 67, 64, 64, 67, 72, 67, 67, 72, 76, 72]);
    let from_c_e_g_e = [Thumb, Middle, Pinky, Middle, Thumb, Index, Pinky];
    assert_eq!(middle_over_index(&turned, &from_c_e_g_e), method::SHAPE);
    // The same four notes where G is a pedal the line returns to every other note
    // (G E G C G E G): no chord the hand stands over, nothing charged. (An arpeggio's top,
    // C E G C E G C G E, where the run comes up to the cell, is not one either: the arpeggios'
    // tests above hold it.)
    let pedal = line([67, 64, 67, 72, 67, 76, 67]);
    assert_eq!(
        middle_over_index(&pedal, &[Index, Thumb, Index, Pinky]),
        0.0
    );

    // The left hand's C E G E (5 3 1 3), then E G C G: the little finger takes E again as the
    // hand moves over the next triad, which costs nothing; where E G C D follows, no triad,
    // the same change is the planner's stretch between the third finger and the little one.
    let left = [Pinky, Middle, Thumb, Middle];
    let change = |pitches: [i64; 8]| hand_cost_in_line(Hand::Left, &line(pitches), &left, Pinky);
    assert_eq!(change([36, 40, 43, 40, 40, 43, 48, 43]), 0.0);
    assert!(change([36, 40, 43, 40, 40, 43, 48, 50]) > 10.0);
    // Near the line's end, too few notes for a cell: the planner's stretch, and no panic.
    for end in 5..8 {
        let notes = line([36, 40, 43, 40, 40, 43, 48, 43][..end].iter().copied());
        assert!(
            hand_cost_in_line(Hand::Left, &notes, &left, Pinky) > 10.0,
            "{end}"
        );
    }
}

#[test]
fn broken_triads_through_their_inversions_take_the_triads_fingers() {
    // C major's triad broken (low, middle, high, middle) in root position, both inversions and
    // the octave, as the technique books set it: each cell once, the triads' fingers (the
    // middle key a fourth from the little finger's, the index). The right hand up and back,
    // 1 3 5 3 on root positions and second inversions, 1 2 5 2 on first inversions; the left
    // hand up, two octaves lower, 5 3 1 3 on root positions and first inversions, 5 2 1 2 on
    // the second inversion, changing from 3 to 5 on the key two cells share (E, then G, then
    // C). ArGNN alone does neither.
    let positions = [[0, 4, 7], [4, 7, 12], [7, 12, 16], [12, 16, 19]];
    let cells = |order: &[usize], last: i64, semitones_down: i64| {
        let pitches = order
            .iter()
            .flat_map(|&k| [0, 1, 2, 1].map(|i| positions[k][i]));
        line(pitches.chain([last]).map(|p| 60 + p - semitones_down))
    };
    let right = cells(&[0, 1, 2, 3, 2, 1, 0], 0, 0);
    let left = cells(&[0, 1, 2, 3], 12, 24);
    for (hand, notes, order, taught, last) in [
        (
            Hand::Right,
            right,
            &[0, 1, 2, 3, 2, 1, 0][..],
            [[1, 3, 5, 3], [1, 2, 5, 2], [1, 3, 5, 3], [1, 3, 5, 3]],
            1,
        ),
        (
            Hand::Left,
            left,
            &[0, 1, 2, 3][..],
            [[5, 3, 1, 3], [5, 3, 1, 3], [5, 2, 1, 2], [5, 3, 1, 3]],
            5,
        ),
    ] {
        let expected: Vec<u8> = order
            .iter()
            .flat_map(|&k| taught[k])
            .chain([last])
            .collect();
        assert_eq!(numbers(Method::Auto, hand, &notes), expected, "{hand:?}");
        assert_ne!(numbers(Method::Argnn, hand, &notes), expected, "{hand:?}");
    }
}

#[test]
fn a_scales_way_down_takes_the_fingers_its_way_up_gave_each_key() {
    // Harmonic minor scales over two octaves, up and down, with the fingering the scale books
    // give, each key alike both ways (bench/fingering_dev/make_studies.py, the fifth part).
    // The search went up as they do and came down otherwise: F minor's left hand 3 1 2 3 4 1
    // from A♭ and ending 3 1 2 (the books 3 4 1 2 3 1, ending 3 4 5), G minor's the same way
    // from B♭, D minor's right hand 1 3 2 1 4 3 2 1 down from D5 (the books 1 4 3 2 1 3 2 1).
    // ArGNN alone does not finger them as the books do either.
    let harmonic = [0, 2, 3, 5, 7, 8, 11];
    let scale = |tonic: i64| {
        let mut up: Vec<i64> = (0..2)
            .flat_map(|octave| harmonic.map(|step| tonic + 12 * octave + step))
            .collect();
        up.push(tonic + 24);
        let down: Vec<i64> = up.iter().rev().skip(1).copied().collect();
        line(up.into_iter().chain(down))
    };
    let both_ways =
        |up: [u8; 15]| -> Vec<u8> { up.iter().chain(up.iter().rev().skip(1)).copied().collect() };
    let white_left = [5, 4, 3, 2, 1, 3, 2, 1, 4, 3, 2, 1, 3, 2, 1];
    for (hand, tonic, up) in [
        (Hand::Left, 41, white_left),
        (Hand::Left, 31, white_left),
        (
            Hand::Right,
            62,
            [1, 2, 3, 1, 2, 3, 4, 1, 2, 3, 1, 2, 3, 4, 5],
        ),
    ] {
        let notes = scale(tonic);
        let taught = both_ways(up);
        assert_eq!(
            numbers(Method::Auto, hand, &notes),
            taught,
            "{hand:?} from {tonic}"
        );
        assert_ne!(
            numbers(Method::Argnn, hand, &notes),
            taught,
            "{hand:?} from {tonic}"
        );
    }
}

#[test]
fn a_scale_from_a_black_key_sets_out_on_its_patterns_fingers_not_the_thumb() {
    // C♯ and G♯ harmonic minor in the right hand over two octaves, up and down: the scale
    // books' 3 4 1 2 3 1 2 from the tonic, each key alike both ways
    // (bench/fingering_dev/make_studies.py, the fifth part). The search set out on the thumb,
    // 1 2 on C♯ D♯ (G♯ A♯), and came back to it. ArGNN alone does the same.
    let harmonic = [0, 2, 3, 5, 7, 8, 11];
    let pattern = [3, 4, 1, 2, 3, 1, 2, 3, 4, 1, 2, 3, 1, 2, 3];
    let taught: Vec<u8> = pattern
        .iter()
        .chain(pattern.iter().rev().skip(1))
        .copied()
        .collect();
    for tonic in [61, 56] {
        let mut up: Vec<i64> = (0..2)
            .flat_map(|octave| harmonic.map(|step| tonic + 12 * octave + step))
            .collect();
        up.push(tonic + 24);
        let down: Vec<i64> = up.iter().rev().skip(1).copied().collect();
        let notes = line(up.into_iter().chain(down));
        assert_eq!(
            numbers(Method::Auto, Hand::Right, &notes),
            taught,
            "from {tonic}"
        );
        assert_ne!(
            numbers(Method::Argnn, Hand::Right, &notes),
            taught,
            "from {tonic}"
        );
    }
}

#[test]
fn exercises_one_after_another_are_fingered_each_as_on_its_own() {
    // C major's arpeggio over two octaves, then its first inversion, then its second, as a
    // study file puts them: each ends on a note held four beats and the next starts right
    // after (and, below, with no held note between them). Each inversion takes the methods'
    // fingering (right hand 1 2 3 1 2 3 5 on the root position, 1 2 4 1 2 4 5 on both
    // inversions), as `auto` gives it each exercise on its own; ArGNN alone, hearing the root
    // position before, fingers the inversions with its 1 2 3.
    let held = |notes: Vec<PlanNote>| {
        let mut notes = notes;
        let last = notes.last_mut().unwrap();
        last.offset_s = last.onset_s + 0.5;
        notes
    };
    let exercises = [
        held(arpeggio(60, &[0, 4, 7])),
        held(arpeggio(64, &[0, 3, 8])),
        held(arpeggio(67, &[0, 5, 9])),
    ];
    let mut study: Vec<PlanNote> = Vec::new();
    for exercise in &exercises {
        let from_s = study.last().map_or(0.0, |n| n.offset_s);
        study.extend(later_from(exercise, 0, from_s));
    }
    let taught: Vec<u8> = [
        [1, 2, 3, 1, 2, 3, 5],
        [1, 2, 4, 1, 2, 4, 5],
        [1, 2, 4, 1, 2, 4, 5],
    ]
    .iter()
    .flat_map(|up| up.iter().chain(up.iter().rev().skip(1)).copied())
    .collect();
    assert_eq!(numbers(Method::Auto, Hand::Right, &study), taught);
    // Played legato, each key held 30 ms into the next within an exercise: the same. (Not
    // the held last notes: the thumb ends one exercise and starts the next, and must let go
    // of its key first.)
    let legato: Vec<PlanNote> = study
        .iter()
        .map(|n| PlanNote {
            offset_s: n.offset_s
                + if n.offset_s - n.onset_s < 0.5 {
                    0.03
                } else {
                    0.0
                },
            ..*n
        })
        .collect();
    assert_eq!(playable_numbers(Method::Auto, Hand::Right, &legato), taught);
    // Written without the held last notes, the next exercise on the next sixteenth: the same,
    // each run over two octaves coming home to its first key.
    let joined: Vec<PlanNote> = [
        arpeggio(60, &[0, 4, 7]),
        arpeggio(64, &[0, 3, 8]),
        arpeggio(67, &[0, 5, 9]),
    ]
    .iter()
    .fold(Vec::new(), |mut study, exercise| {
        let from_s = study.last().map_or(0.0, |n: &PlanNote| n.offset_s);
        study.extend(later_from(exercise, 0, from_s));
        study
    });
    assert_eq!(numbers(Method::Auto, Hand::Right, &joined), taught);
    let alone: Vec<u8> = exercises
        .iter()
        .flat_map(|e| numbers(Method::Auto, Hand::Right, e))
        .collect();
    assert_eq!(alone, taught);
    assert_ne!(numbers(Method::Argnn, Hand::Right, &study), taught);
}

/// What a fingering of an arpeggio's run does that no piano method does, counted: the thumb
/// on a black key where the figure has a white one, more crossings than one an octave each
/// way, and an octave inside one run (neither note where it sets out or turns) fingered
/// otherwise than the note an octave before, up to four notes back.
fn against_the_methods(
    hand: Hand,
    notes: &[PlanNote],
    fingers: &[Finger],
    octaves: usize,
) -> usize {
    let black_thumbs = if notes.iter().any(|n| !n.key.is_black()) {
        thumbs_on_black(notes, fingers)
    } else {
        0
    };
    let extra_crossings = crossings(hand, notes, fingers).saturating_sub(2 * octaves);
    let pitch = |i: usize| i64::from(notes[i].key.midi());
    let one_way = |from: usize, to: usize| {
        let up = pitch(from) < pitch(from + 1);
        (from - 1..=to).all(|k| (pitch(k) < pitch(k + 1)) == up && pitch(k) != pitch(k + 1))
    };
    let octaves_apart = (1..notes.len() - 1)
        .flat_map(|i| (i.saturating_sub(4).max(1)..i).map(move |j| (j, i)))
        .filter(|&(j, i)| {
            (pitch(i) - pitch(j)).abs() == 12 && fingers[i] != fingers[j] && one_way(j, i)
        })
        .count();
    black_thumbs + extra_crossings + octaves_apart
}

#[test]
fn every_arpeggio_in_every_key_keeps_to_the_methods_ways() {
    // The major and minor triads in root position and both inversions, the dominant seventh
    // in root position and its three inversions, and the diminished seventh, on all twelve
    // roots, four octaves up and back in either hand (the right from A1 up, the left an
    // octave below): 264 hands, none doing what no method does (`against_the_methods`). The
    // seventh round's `auto`, judged the same way by a script of ours, did in 75 of them (the
    // octave fingered otherwise 192 times, the thumb on a black key 24); ArGNN alone does in
    // 189.
    let shapes: [&[i64]; 4] = [&[0, 4, 7], &[0, 3, 7], &[0, 4, 7, 10], &[0, 3, 6, 9]];
    let store = ModelStore::chosen(None);
    let mut auto = Method::Auto.fingerer(&store, Backend::Tract).unwrap();
    let mut alone = Method::Argnn.fingerer(&store, Backend::Tract).unwrap();
    let (mut hands, mut auto_wrong, mut alone_wrong) = (0, Vec::new(), 0);
    for root in 33..45 {
        for (kind, chord) in shapes.iter().enumerate() {
            let inversions = if kind == 3 { 1 } else { chord.len() };
            for inversion in 0..inversions {
                let bass = chord[inversion];
                let mut shape: Vec<i64> = chord.iter().map(|c| (c - bass).rem_euclid(12)).collect();
                shape.sort();
                let right = arpeggio_over(4, root + bass, &shape);
                let left = lower(&right, 12);
                for (hand, notes) in [(Hand::Right, right), (Hand::Left, left)] {
                    hands += 1;
                    let fingers = auto.finger(hand, &notes).unwrap();
                    if against_the_methods(hand, &notes, &fingers, 4) > 0 {
                        auto_wrong.push((root, kind, inversion, hand, fingers));
                    }
                    let fingers = alone.finger(hand, &notes).unwrap();
                    alone_wrong += usize::from(against_the_methods(hand, &notes, &fingers, 4) > 0);
                }
            }
        }
    }
    assert_eq!(hands, 264);
    assert!(auto_wrong.is_empty(), "{auto_wrong:?}");
    assert!(
        alone_wrong > hands / 2,
        "ArGNN alone: {alone_wrong} of {hands}"
    );
}

#[test]
fn any_line_is_fingered_whole_without_a_panic() {
    // Lines no study has: 300 of them, seeded, 0 to 40 notes each, on few keys so that keys
    // repeat, cells turn and pedals return at every place in the line (its very end too), with
    // chords, rests and held notes among them. Every rule looks at notes either side of the
    // one priced; none may look past the line's ends. Each gets a finger per note.
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = |below: u64| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 33) % below
    };
    let store = ModelStore::chosen(None);
    let mut auto = Method::Auto.fingerer(&store, Backend::Tract).unwrap();
    for _ in 0..300 {
        let (mut notes, mut onset_s) = (Vec::new(), 0.0);
        for _ in 0..next(41) {
            let key = Key::from_midi(48 + 3 * next(6) as i64 + next(2) as i64).unwrap();
            let length_s = [0.06, 0.125, 0.125, 0.5][next(4) as usize];
            notes.push(PlanNote {
                key,
                onset_s,
                offset_s: onset_s + length_s,
            });
            // Most notes follow the last; some are struck with it, some after a rest.
            onset_s += [0.125, 0.125, 0.0, 0.375][next(4) as usize];
        }
        for hand in Hand::BOTH {
            let (fingers, _) = auto.finger_playably(hand, &notes).unwrap();
            assert_eq!(fingers.len(), notes.len());
        }
    }
}
