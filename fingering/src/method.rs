//! The ways to finger a hand's notes from the notes alone, behind one small trait: the planner
//! (Parncutt's biomechanics, [`crate::planner`]), the published ArGNN networks
//! ([`crate::argnn`]), and `auto`, the two combined ([`Auto`]).

use crate::Agreement;
use crate::argnn::{self, ArGnn, Before};
use crate::exercise;
use crate::opening;
use crate::planner::{self, PlanNote};
use crate::repair::{self, Repair};
use crate::stretch::Line;
use crate::way_back;
use data_schema::{DataError, Finger, Hand, Key, PerHand};
use onnx::{Backend, ModelStore};
use std::path::PathBuf;

/// Which way of fingering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The best combination of the others ([`Auto`]).
    Auto,
    /// The planner alone.
    Planner,
    /// ArGNN alone, as its authors decode it.
    Argnn,
}

impl Method {
    /// Every method, `auto` first.
    pub const ALL: [Method; 3] = [Method::Auto, Method::Planner, Method::Argnn];

    /// `auto`, `planner` or `argnn`.
    pub fn parse(text: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.as_str() == text)
    }

    /// Its name on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Planner => "planner",
            Method::Argnn => "argnn",
        }
    }

    /// A fingerer of this method; ArGNN's networks come from `store`, run on `backend`.
    pub fn fingerer(
        self,
        store: &ModelStore,
        backend: Backend,
    ) -> Result<Box<dyn Fingerer>, DataError> {
        Ok(match self {
            Method::Planner => Box::new(Planner),
            Method::Argnn => Box::new(ArGnn::load(store, backend)?),
            Method::Auto => Box::new(Auto {
                networks: ArGnn::load(store, backend)?,
            }),
        })
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Fingers one hand's notes.
pub trait Fingerer {
    /// A finger for each of `notes` (all played by `hand`), in their order, as the method
    /// gives it.
    fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError>;

    /// [`Fingerer::finger`] made playable ([`repair`]): what every user of a method gets.
    fn finger_playably(
        &mut self,
        hand: Hand,
        notes: &[PlanNote],
    ) -> Result<(Vec<Finger>, Repair), DataError> {
        let mut fingers = self.finger(hand, notes)?;
        let repair = repair::repair(hand, notes, &mut fingers);
        Ok((fingers, repair))
    }
}

/// The planner with every rule.
pub struct Planner;

impl Fingerer for Planner {
    fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError> {
        Ok(planner::plan(hand, notes))
    }
}

impl Fingerer for ArGnn {
    fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError> {
        ArGnn::finger(self, hand, notes)
    }
}

/// ArGNN and the hand's mechanics in one search: the networks' beam ([`ArGnn::beam_weighed`],
/// width [`argnn::BEAM`]) where each finger's probability is weighed by e^−cost, the cost being
/// what the hand pays for it after the sequence's previous note and under the keys it still
/// holds ([`passage_cost`]). The
/// network decides what a pianist would choose, the hand vetoes what no pianist plays legato,
/// and because the network is asked about the fingers the search keeps, a finger the hand
/// changes changes the network's next guesses too.
///
/// Where a file puts a study's exercises one after another ([`exercise::exercises`]: the line
/// back where it set out, then a pause or a run home from two octaves away), each exercise is
/// searched alone as well, and
/// its own fingering taken where the hand pays less for it than for the whole search's: the
/// network carries what it heard across the join (a first inversion after the root position
/// fingered with the root position's 1 2 3), where alone it starts afresh; where the two cost
/// the same, the whole search's stands (Beringer's second scale starts mid-key on the finger
/// the first taught the network, 3 1 2 3 4 from E, where alone it starts on the thumb).
///
/// Last, in each exercise, two steps keep a run's fingers as piano methods keep them, each
/// where the hand pays no more for it: a run that travels and sets out with the thumb on a
/// black key takes, up to the thumb's first white key, the fingers its keys take an octave on
/// ([`opening::as_an_octave_on`]: C♯ minor's 3 4 1, not the network's 1 2 1); and where a run
/// turns and comes back over the keys it went by, the way back takes the way out's fingers
/// ([`way_back::as_the_way_out`]): the search, asked about the way back long after it chose
/// the way out, does not always finger a key alike both ways.
///
/// Chosen on a development set of our own (`bench/fingering_dev/`: arpeggios of every kind,
/// inversions, sevenths, Hanon's first exercise, chromatic scales, five-finger positions,
/// triads solid and broken, Alberti bass, harmonic minor scales, with the fingerings piano
/// methods teach), not on the
/// test fixtures (though some decisions were taken with their
/// figures in sight: the thumb is charged for a black key only where it passes onto it, and
/// the others fingering/README.md names); fingering/README.md has the figures and what else
/// was tried.
pub struct Auto {
    networks: ArGnn,
}

/// What passing the thumb under a finger or a finger over the thumb costs in a figure of leaps
/// ([`among_leaps`]: an arpeggio's), in nats of the network's surprise: there each crossing is
/// a shift of the whole hand across a gap, which a pianist makes as seldom as the figure lets
/// them (1 2 3 4 for a seventh's four notes, not 1 2 3 and a crossing more). Chosen on the
/// development set with [`THUMB_ON_BLACK_CROSSING`], among the pairs (0, 5), (1, 2), (1, 5),
/// (1.5, 3), (2, 2) and (2, 5).
///
/// In an arpeggio's run that travels ([`Line::travels`]), a crossing between the thumb and
/// the index with the index on a white key costs twice as much: piano methods pass the thumb
/// under the third or fourth finger, and under the index only to keep it off a black key
/// (E♭ major's right hand 2 1 2 4, the index on E♭). Without it, over four octaves, the left
/// hand's D7 and G7 passed the thumb under the index on the second note down from the top
/// (2 1, both keys white) and went on a note off, and C minor's went a third off for the whole
/// run around such a crossing (4 2 1 3 2 1 …, the thumb on G, where the methods keep it on C:
/// 5 4 2 1 4 2 1); on the development set only G7's left hand moves (4 → 12 of 17 notes;
/// weights 1, 1.5 and 2 alike there, 3 and 5 a note less).
///
/// In stepwise passage (a scale's seconds, a chromatic scale's semitones) a crossing costs
/// nothing: the thumb passes under as the line moves on, every few notes whatever the
/// fingering, and where it does is the key's pattern (C major's 1 2 3 1 2 3 4), which the
/// network knows. Charged there too, the search turned a chromatic scale (1 3 1 3 1 2 3 as
/// piano methods teach it) into runs of 1 2 3 4 that cross less (the development set's
/// chromatic scales: 37.2 % charged, 50.3 % not).
pub const CROSSING: f64 = 1.5;

/// The narrowest interval that makes a figure one of leaps, in semitones: a minor third. A
/// scale moves by semitones and tones, an arpeggio by thirds and fourths.
pub const LEAP_SEMITONES: usize = 3;

/// What a crossing onto or off a black key with the thumb costs, in any figure (on top of
/// [`CROSSING`] in one of leaps), and the thumb on a black key without crossing in an
/// arpeggio's run that travels ([`thumb_on_a_black_key`]: from the run's first note on, F♯7
/// is 2 3 4 1 from F♯ with the thumb on E; charged at the index that leads the thumb there):
/// in passage work the thumb keeps to the white keys (E♭ major's arpeggio is 2 1 2 4, thumb on
/// G, not C major's 1 2 3 on E♭, B♭; the left hand's A♭ major 2 1 4 2 1 4 2, thumb on C, not
/// 5 4 2 1 onto A♭; no scale's thumb takes a black key); where every key is black the cost
/// falls on every fingering alike. Where the hand stands (a broken chord, a five-finger
/// position) the thumb takes a black key as any other finger does, and is not charged. Chosen
/// with [`CROSSING`]; raised from 3 to 4 with [`SHAPE`] (the development set, 3 / 4 / 5 / 8:
/// 80.9 / 83.2 / 82.6 / 82.7 %): the shape rule takes from E♭ major's right hand the
/// 2 1 2 3 1 that had kept its thumb on G, and at 3 the search then went back to the
/// network's 1 2 3 1 on E♭.
pub const THUMB_ON_BLACK_CROSSING: f64 = 4.0;

/// What taking the wrong one of the third and fourth fingers costs in an arpeggio's hand shape
/// ([`against_the_shape`]), and a triad's fingers against the methods' ([`triad_finger`]: the
/// same choice of the middle finger by its gap, in a chord struck, [`against_the_triad`], or
/// broken where the hand stands over it, [`Line::broken_chords`]; at the same weight, not
/// chosen apart), in nats. Chosen on the development set among 3, 5 and 8 (82.6,
/// 83.2, 83.2 %, with [`THUMB_ON_BLACK_CROSSING`] 4): the smallest that the network's habit
/// (its C-major 1 2 3 in every inversion) does not outweigh.
pub const SHAPE: f64 = 5.0;

/// What moving the hand costs where it could play the stretch of the line it is in where it
/// stands ([`Line::in_place`]), in nats, in any figure: a crossing there, or a finger that
/// leaves fewer fingers beyond it than the stretch has notes left ([`out_of_room`], which
/// forces a crossing or a jump later). A five-finger position's or Hanon's five notes up and
/// back are 1 2 3 4 5 4 3 2 1 whatever the keys' colours, where the network, used to scales,
/// crosses its thumb under to keep it off a black key (the development set's five-finger
/// positions: 52.3 % with `auto` before this, 100 % after).
pub const MOVED_FOR_NOTHING: f64 = 5.0;

/// What a finger beyond its practical span from a key another finger still stands on costs
/// ([`beyond_the_hand`]: 5 4 3 2 over an octave), in nats, in any figure: the hand would have
/// to move within what the fingering plays as one position. Chosen on the development set
/// among 3, 5 and 8, with the thumb's rule of a travelling run beside it (94.0, 94.2, 94.3 %;
/// at 8 the Bach's left hand moves 9 notes more for two of ours), the same weight as the
/// other rules of the hand's position.
pub const BEYOND_THE_HAND: f64 = 5.0;

/// What a finger other than the one an octave before costs inside an arpeggio's run
/// ([`off_the_octave`]), in nats, in a run that travels: the methods finger every octave of an
/// arpeggio alike (the thumb on each C of C7's 1 2 3 4 1 2 3 4), its ends aside. Over four
/// octaves, without it, the network's habits drifted the left hand a note off for whole runs
/// (G7's 5 4 2 1 4 3 2 1 …, then two crossings running at the top, 4 3 1 2 1; F♯ major's
/// 4 3 2 1 4 3 2 1 4 2 1 2 1). Chosen on the development set among 1.5, 3 and 5 (94.5, 94.6,
/// 94.6 %; its arpeggios over four octaves 99.6 % at each), before the thumb's rules of the
/// eighth round: the smallest that holds.
pub const OFF_THE_OCTAVE: f64 = 3.0;

/// What a finger other than the chromatic scale's costs on a note of one ([`Line::chromatic`],
/// [`chromatic_finger`]), in nats. Without it `auto` kept the network's habit there, a
/// diatonic scale's 1 2 3 1 2 3 4 or 1 2 1 2 3 with the index on black keys (the development
/// set's chromatic scales: 51.8 % without it, 99.7 % with it; nothing else there or in
/// Beringer's studies moved).
pub const NOT_CHROMATIC: f64 = 5.0;

/// What `auto`'s search charges for playing `note` with `finger` after the notes it shows
/// ([`Before`]): the hand's physical cost in passage work from the previous note
/// ([`planner::passage_cost`]), the crossing's ([`CROSSING`] in a figure of leaps,
/// [`THUMB_ON_BLACK_CROSSING`]), the arpeggio shape's and the triad's ([`SHAPE`], the wrong
/// one of the third and fourth fingers: [`against_the_shape`]; the wrong fingers of a triad,
/// struck ([`against_the_triad`]) or broken over a hand that stands ([`Line::broken_chords`],
/// [`triad_finger`])), the hand's position's ([`MOVED_FOR_NOTHING`], a crossing or a finger
/// without room where the stretch of the line fits the hand), the chromatic scale's
/// ([`NOT_CHROMATIC`], a finger other than its own in a run of semitones), a finger beyond
/// its reach of the position's other keys ([`BEYOND_THE_HAND`]), a finger other than the one an
/// octave before inside an arpeggio's run ([`OFF_THE_OCTAVE`]) — the planner's cost not asked
/// where a key played again starts a broken triad ([`Line::turned_cell`]); against every
/// earlier key still sounding, what the playability check counts ([`planner::holding_cost`]:
/// its finger asked for a second key, or the two fingers beyond their practical span).
pub fn passage_cost(hand: Hand, before: &Before, note: &PlanNote, finger: Finger) -> f64 {
    let line = Line::around(before, note);
    let mut placed = 0.0;
    if out_of_room(hand, &line, finger) {
        placed += MOVED_FOR_NOTHING;
    }
    if line.chromatic(line.here()) && finger != chromatic_finger(hand, &line) {
        placed += NOT_CHROMATIC;
    }
    let key = note.key;
    if line
        .broken_chords(line.here())
        .any(|chord| finger != triad_finger(hand, chord, key))
    {
        placed += SHAPE;
    }
    if off_the_octave(before, &line, note, finger) {
        placed += OFF_THE_OCTAVE;
    }
    if thumb_on_a_black_key(hand, before, &line, finger) {
        placed += THUMB_ON_BLACK_CROSSING;
    }
    let Some((previous, was)) = before.previous() else {
        return placed;
    };
    // A key played again as a broken triad's first note ([`Line::turned_cell`]): the hand moves
    // to stand over the triad in the note's time, and another finger on the key is that move
    // (the left hand's C E G E, then E G C G, changes 3 to 5 on E), not the stretch between two
    // fingers that the planner's table prices it as.
    let moving_over_a_triad = previous.key == note.key && line.turned_cell(line.here()).is_some();
    let mut cost = placed;
    if !moving_over_a_triad {
        cost += planner::passage_cost(hand, (was, previous), (finger, note));
    }
    if planner::is_crossing(hand, (was, previous), (finger, note)) {
        // The thumb's key, and the other finger with its key.
        let (thumbs_key, (other, others_key)) = if finger == Finger::Thumb {
            (note.key, (was, previous.key))
        } else {
            (previous.key, (finger, note.key))
        };
        if among_leaps(&before.recent, note) {
            cost += CROSSING;
            if other == Finger::Index && !others_key.is_black() && line.travels(line.here()) {
                // The index's crossing, made for nothing: a second crossing's worth.
                cost += CROSSING;
            }
        }
        if thumbs_key.is_black() {
            cost += THUMB_ON_BLACK_CROSSING;
        }
        let step = line.here().checked_sub(1);
        if step.is_some_and(|previous| line.in_place(previous).is_some()) {
            cost += MOVED_FOR_NOTHING;
        }
    }
    if against_the_shape(hand, &before.recent, note, finger)
        || against_the_triad(hand, &line, &before.recent, finger)
    {
        cost += SHAPE;
    }
    if beyond_the_hand(hand, &line, &before.recent, note, finger) {
        cost += BEYOND_THE_HAND;
    }
    for &(held, held_finger) in &before.sounding {
        cost += planner::holding_cost(hand, (held_finger, held), (finger, note));
    }
    cost
}

/// Whether `finger` on the line's note leaves too few fingers on the side the line goes on to
/// for the rest of a stretch played in place ([`Line::in_place`]): C D E F G begun with the
/// second finger runs out of fingers at G.
fn out_of_room(hand: Hand, line: &Line, finger: Finger) -> bool {
    let here = line.here();
    let Some((_, last)) = line.in_place(here) else {
        return false;
    };
    let left = (last - here) as u8;
    let f = finger.number();
    if planner::interval(hand, line.at(here).key, line.at(here + 1).key) > 0 {
        f + left > 5
    } else {
        f < left + 1
    }
}

/// Whether `finger` on `note` lies beyond its practical span ([`planner::spans`]) from a key
/// another finger still stands on: going back over the `recent` notes as long as the hand has
/// not moved — each joined to the next as the line's steps are ([`Line::step`]), the fingers
/// in the keys' order, no finger on two keys, no thumb. The left hand's 5 4 3 2 over
/// A♭ C E♭ A♭ puts the little finger and the index an octave apart, two semitones beyond their
/// reach, though each step on its own is within its two fingers'
/// (what the search returned for the black-key triads' arpeggios before; and the right hand's
/// 1 2 3 4 over G B E G puts the index and the fourth finger a sixth apart, where the methods
/// cross after the fourth finger, 1 2 4 1). The note just before is not judged here:
/// [`planner::passage_cost`] prices that step with the time it has. Nor is the thumb, whose
/// reach under the hand and away from it is what passage work stretches (and a rule that
/// judged it too moved real music: fingering/README.md).
fn beyond_the_hand(
    hand: Hand,
    line: &Line,
    recent: &[(&PlanNote, Finger)],
    note: &PlanNote,
    finger: Finger,
) -> bool {
    if finger == Finger::Thumb {
        return false;
    }
    // The key each finger stands on in the position, as far back as it holds.
    let mut placed: [Option<Key>; 5] = [None; 5];
    let slot = |f: Finger| usize::from(f.number() - 1);
    placed[slot(finger)] = Some(note.key);
    let mut later = (note, finger);
    for (back, &(earlier, earlier_finger)) in recent.iter().rev().enumerate() {
        let (next, next_finger) = later;
        let step = planner::interval(hand, earlier.key, next.key);
        let order = i32::from(next_finger.number()) - i32::from(earlier_finger.number());
        // (A `before` showing recent notes beyond the line's earlier ones has no steps there.)
        let joined = line
            .here()
            .checked_sub(back + 1)
            .is_some_and(|i| line.step(i).is_some());
        let moved = placed[slot(earlier_finger)].is_some_and(|k| k != earlier.key);
        if earlier_finger == Finger::Thumb || !joined || moved || (order != 0 && step * order <= 0)
        {
            return false;
        }
        placed[slot(earlier_finger)] = Some(earlier.key);
        if back > 0 && earlier_finger != finger {
            let (low, high) = if earlier_finger.number() < finger.number() {
                ((earlier_finger, earlier), (finger, note))
            } else {
                ((finger, note), (earlier_finger, earlier))
            };
            let span = planner::interval(hand, low.1.key, high.1.key);
            let [.., practical] = planner::spans(low.0.number(), high.0.number());
            if span > practical {
                return true;
            }
        }
        later = (earlier, earlier_finger);
    }
    false
}

/// Whether `finger` on `note` breaks the fingering an arpeggio's run repeats every octave:
/// one of the [`Before::recent`] notes lies an octave from it, inside the same run
/// ([`Line::inside_one_run`], which leaves out the notes where the run sets out or turns),
/// in a run that travels ([`Line::travels`]), and took another finger. The search shows the
/// four notes before ([`argnn::RECENT`]): an arpeggio's octave (three or four notes), not a
/// scale's seven, whose pattern is the key's and the network's to know.
fn off_the_octave(before: &Before, line: &Line, note: &PlanNote, finger: Finger) -> bool {
    let here = line.here();
    // The recent notes' places in the line (none where the line does not show them).
    let Some(first) = here.checked_sub(before.recent.len()) else {
        return false;
    };
    // The keys first: most notes have no octave among the four before them.
    let octave_off = |(m, &(earlier, was)): (usize, &(&PlanNote, Finger))| {
        was != finger
            && planner::semitones(earlier.key, note.key) == 12
            && line.inside_one_run(first + m, here)
    };
    before.recent.iter().enumerate().any(octave_off) && line.travels(here)
}

/// The finger piano methods teach first for the line's note in a chromatic scale, the same
/// either way the scale goes: the third finger on a black key, the thumb on a white one, and
/// where two white keys follow each other (E F, B C) the index on the one on the little
/// finger's side (right hand C C♯ D D♯ E F 1 3 1 3 1 2 and B C 1 2 at the octave, but the C a
/// scale starts or ends on with the thumb; left hand C C♯ D D♯ E F 1 3 1 3 2 1).
fn chromatic_finger(hand: Hand, line: &Line) -> Finger {
    let here = line.here();
    let key = line.at(here).key;
    if key.is_black() {
        return Finger::Middle;
    }
    let towards_the_thumb = |other: Key| {
        !other.is_black()
            && planner::semitones(key, other) == 1
            && planner::interval(hand, other, key) > 0
    };
    let neighbours = [
        here.checked_sub(1),
        Some(here + 1).filter(|&i| i < line.len()),
    ];
    if neighbours
        .into_iter()
        .flatten()
        .any(|i| towards_the_thumb(line.at(i).key))
    {
        Finger::Index
    } else {
        Finger::Thumb
    }
}

/// Whether `note`, after the `recent` notes, belongs to a figure of leaps: some step among them
/// and to `note` spans [`LEAP_SEMITONES`] or more (notes struck together are a chord, not a
/// step of the figure).
fn among_leaps(recent: &[(&PlanNote, Finger)], note: &PlanNote) -> bool {
    let line = recent.iter().map(|&(n, _)| n).chain([note]);
    line.clone().zip(line.skip(1)).any(|(a, b)| is_leap(a, b))
}

/// Whether `a` to `b` is a step of a figure of leaps: [`LEAP_SEMITONES`] or more, and not a
/// chord's two notes.
fn is_leap(a: &PlanNote, b: &PlanNote) -> bool {
    !planner::struck_together(a, b) && planner::semitones(a.key, b.key) >= LEAP_SEMITONES
}

/// Whether `finger` on the line's note puts the thumb on a black key without crossing where an
/// arpeggio's run goes on past the hand's five fingers ([`in_a_run_of_leaps`]), or is the
/// index that leaves the thumb such a key next, moving on towards it: the charge falls a note
/// early there (and not again on the thumb), where the search can still take another way
/// before the beam holds only fingerings that lead to it (5 4 3 2 up E♭ G B♭ D♭ in the left
/// hand leaves the thumb E♭; 2 1 4 3 keeps it on G).
fn thumb_on_a_black_key(hand: Hand, before: &Before, line: &Line, finger: Finger) -> bool {
    let here = line.here();
    let black_in_a_run = |i: usize| line.at(i).key.is_black() && in_a_run_of_leaps(line, i);
    let towards_the_thumb = |i: usize| {
        line.step(i).is_some() && planner::interval(hand, line.at(i).key, line.at(i + 1).key) < 0
    };
    match (finger, before.previous()) {
        (Finger::Index, _) => towards_the_thumb(here) && black_in_a_run(here + 1),
        (Finger::Thumb, Some((previous, was))) => {
            let crossing = planner::is_crossing(hand, (was, previous), (finger, line.at(here)));
            let from_the_index = was == Finger::Index && here > 0 && towards_the_thumb(here - 1);
            !crossing && !from_the_index && black_in_a_run(here)
        }
        (Finger::Thumb, None) => black_in_a_run(here),
        _ => false,
    }
}

/// Whether the line's note `i` lies in an arpeggio's run that travels ([`Line::travels`]): a
/// leap ([`LEAP_SEMITONES`]) among the four steps into it, as [`among_leaps`] asks, or the four
/// out of it, so that a run's first note is one too.
fn in_a_run_of_leaps(line: &Line, i: usize) -> bool {
    let steps = i.saturating_sub(argnn::RECENT)..(line.len() - 1).min(i + argnn::RECENT);
    let leap = steps
        .into_iter()
        .any(|a| is_leap(line.at(a), line.at(a + 1)));
    leap && line.travels(i)
}

/// Whether `finger` on `note` ends three notes of an arpeggio's hand shape with the wrong one
/// of the third and fourth fingers in the middle. The shape is the index, then the third or
/// fourth finger, then the little finger or the thumb passing under (or the same the other way
/// round), the keys moving one way by leaps ([`LEAP_SEMITONES`]): 1 2 3 5 or 1 2 4 5 over an
/// octave's four notes, 1 2 3 1 or 1 2 4 1 in an arpeggio. Piano methods choose the middle
/// finger by the gap on its far side: the fourth finger reaches a third from the little finger,
/// or from the thumb that passes under it, and the third a fourth (right hand: C E G C is
/// 1 2 3 5, E G C E and G C E G are 1 2 4 5; left hand, root position 5 4 2 1, second inversion
/// 5 3 2 1). Beringer's broken chords follow it in both hands; the network, without it, fingers
/// every inversion as it fingers C major (1 2 3 in the right hand, 5 3 2 1 in the left).
fn against_the_shape(
    hand: Hand,
    recent: &[(&PlanNote, Finger)],
    note: &PlanNote,
    finger: Finger,
) -> bool {
    let [.., (first, first_finger), (middle, middle_finger)] = *recent else {
        return false;
    };
    if !matches!(middle_finger, Finger::Middle | Finger::Ring)
        || planner::struck_together(first, middle)
        || planner::struck_together(middle, note)
    {
        return false;
    }
    let outer = |f: Finger| matches!(f, Finger::Thumb | Finger::Pinky);
    let (index, outside) = match (first_finger, finger) {
        (Finger::Index, last) if outer(last) => (first, note),
        (earlier, Finger::Index) if outer(earlier) => (note, first),
        _ => return false,
    };
    let gap = |a: &PlanNote, b: &PlanNote| planner::semitones(a.key, b.key);
    // The middle finger on its own side of the index, and the far note beyond it: one way.
    let in_shape = planner::interval(hand, index.key, middle.key) > 0
        && planner::interval(hand, middle.key, outside.key) > 0;
    if !in_shape || gap(index, middle) < LEAP_SEMITONES {
        return false;
    }
    match (middle_finger, gap(middle, outside)) {
        (Finger::Middle, 3..=4) => true,
        (Finger::Ring, far) => far >= 5,
        _ => false,
    }
}

/// The finger piano methods teach for `key` of a triad (`chord`'s three keys, low to high,
/// a fifth to an octave) the hand plays where it stands: the thumb and the little finger on the
/// outer keys, and on the middle one the index where its gap to the little finger's key is a
/// fourth or more, the third finger where it is a third (right hand C E G 1 3 5, E G C 1 2 5;
/// left hand C E G 5 3 1, G C E 5 2 1).
fn triad_finger(hand: Hand, chord: [Key; 3], key: Key) -> Finger {
    let [low, middle, high] = chord;
    let (thumbs, pinkys) = match hand {
        Hand::Right => (low, high),
        Hand::Left => (high, low),
    };
    if key == thumbs {
        Finger::Thumb
    } else if key == pinkys {
        Finger::Pinky
    } else if key == middle && planner::semitones(middle, pinkys) >= 5 {
        Finger::Index
    } else {
        Finger::Middle
    }
}

/// Whether `finger` on the line's note ends a triad struck within the hand (three keys
/// together and no more, a fifth to an octave from the lowest to the highest; the search takes
/// a chord lowest first)
/// fingered against what piano methods teach: the thumb and the little finger on the outer
/// keys, and on the middle one the index where its gap to the little finger's key is a fourth,
/// the third finger where it is a third (right hand C E G 1 3 5, E G C 1 2 5, G C E 1 3 5;
/// left hand C E G 5 3 1, E G C 5 3 1, G C E 5 2 1). The network, without it, strikes every
/// inversion as the root position.
fn against_the_triad(
    hand: Hand,
    line: &Line,
    recent: &[(&PlanNote, Finger)],
    finger: Finger,
) -> bool {
    let [.., (low, low_finger), (middle, middle_finger)] = *recent else {
        return false;
    };
    let here = line.here();
    if here < 2 {
        return false;
    }
    let note = line.at(here);
    // Three keys and no more: the notes on either side are not struck with them.
    let joined = |a: usize, b: usize| planner::struck_together(line.at(a), line.at(b));
    let more_below = here >= 3 && joined(here - 3, here - 2);
    let more_above = here + 1 < line.len() && joined(here, here + 1);
    let struck = joined(here - 2, here - 1) && joined(here - 1, here) && !more_below && !more_above;
    let gap = |a: &PlanNote, b: &PlanNote| planner::semitones(a.key, b.key);
    let triad = struck
        && low.key < middle.key
        && middle.key < note.key
        && (7..=12).contains(&gap(low, note));
    if !triad {
        return false;
    }
    let chord = [low.key, middle.key, note.key];
    [(low, low_finger), (middle, middle_finger), (note, finger)]
        .into_iter()
        .any(|(n, f)| f != triad_finger(hand, chord, n.key))
}

impl Fingerer for Auto {
    fn finger(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError> {
        let mut fingers = self.searched(hand, notes)?;
        let exercises = exercise::exercises(notes);
        let cost = hand_costs(hand);
        for exercise in &exercises {
            let part: Vec<PlanNote> = exercise.iter().map(|&i| notes[i]).collect();
            let mut own: Vec<Finger> = exercise.iter().map(|&i| fingers[i]).collect();
            if exercises.len() > 1 {
                own = self.alone_if_cheaper(hand, &part, own)?;
            }
            opening::as_an_octave_on(&part, &mut own, &cost);
            way_back::as_the_way_out(&part, &mut own, &cost);
            for (&i, finger) in exercise.iter().zip(own) {
                fingers[i] = finger;
            }
        }
        Ok(fingers)
    }
}

impl Auto {
    /// An exercise's fingering searched alone, where the hand pays less for it than for
    /// `in_context`, the whole search's; else `in_context`.
    fn alone_if_cheaper(
        &mut self,
        hand: Hand,
        part: &[PlanNote],
        in_context: Vec<Finger>,
    ) -> Result<Vec<Finger>, DataError> {
        let cost = hand_costs(hand);
        let paid = argnn::weighed_cost(part, &in_context, &cost);
        // Every charge is a cost (none is negative): where the hand pays nothing, no
        // fingering alone can pay less, and the search alone is not needed.
        if paid <= 0.0 {
            return Ok(in_context);
        }
        let alone = self.searched(hand, part)?;
        Ok(if argnn::weighed_cost(part, &alone, &cost) < paid {
            alone
        } else {
            in_context
        })
    }

    /// The best fingering of `notes` by the networks' search weighed by [`passage_cost`].
    fn searched(&mut self, hand: Hand, notes: &[PlanNote]) -> Result<Vec<Finger>, DataError> {
        let best = self
            .networks
            .beam_weighed(hand, notes, argnn::BEAM, &hand_costs(hand))?
            .into_iter()
            .next();
        Ok(best.map_or_else(Vec::new, |c| c.fingers))
    }
}

/// [`passage_cost`] for `hand`: what the search weighs each step by, and what an exercise's
/// fingering is weighed by afterwards ([`argnn::weighed_cost`]).
fn hand_costs(hand: Hand) -> impl Fn(&Before, &PlanNote, Finger) -> f64 {
    move |before, note, finger| passage_cost(hand, before, note, finger)
}

/// A method's fingering of some notes against a reference's.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Judged {
    /// How often the fingering (repaired) is the reference's: per hand and both.
    pub agreement: PerHand<Agreement>,
    /// What the repair did.
    pub repair: Repair,
}

/// Fingers the notes of each PIG file with `fingerer` (made playable) and counts how often it
/// gives the file's finger (the general match rate of the PIG literature), file by file.
pub fn agreement_with_pig(
    files: &[PathBuf],
    fingerer: &mut dyn Fingerer,
) -> Result<Vec<(PathBuf, Judged)>, DataError> {
    files
        .iter()
        .map(|path| {
            let notes: Vec<_> = import::pig::read(path)?
                .iter()
                .map(|n| (n.hand, PlanNote::from(n), n.finger))
                .collect();
            Ok((path.clone(), agreement(&notes, fingerer)?))
        })
        .collect()
}

/// Fingers each hand of `notes` (`(hand, note, reference finger)`) with `fingerer` (made
/// playable) and counts the agreement with the reference, per hand and for both.
pub fn agreement(
    notes: &[(Hand, PlanNote, Finger)],
    fingerer: &mut dyn Fingerer,
) -> Result<Judged, DataError> {
    let mut per = [Agreement::default(); 2];
    let mut repairs = Repair::default();
    for hand in Hand::BOTH {
        let mine: Vec<&(Hand, PlanNote, Finger)> = notes.iter().filter(|n| n.0 == hand).collect();
        let plain: Vec<PlanNote> = mine.iter().map(|n| n.1).collect();
        let (fingers, repair) = fingerer.finger_playably(hand, &plain)?;
        repairs.add(repair);
        per[hand.index()] = Agreement {
            matched: fingers
                .iter()
                .zip(&mine)
                .filter(|(f, n)| **f == n.2)
                .count(),
            notes: mine.len(),
        };
    }
    let [left, right] = per;
    let mut both = left;
    both.add(right);
    Ok(Judged {
        agreement: PerHand { left, right, both },
        repair: repairs,
    })
}
