//! The stretches of one hand's line — its notes one at a time moving one way, from one turn to
//! the next — and which of them the hand plays where it stands: what `auto`'s rules of the
//! hand's position ([`crate::method`]) ask of a note.

use crate::argnn::Before;
use crate::planner::{self, PlanNote};
use data_schema::Key;
use std::cmp::Ordering;

/// The most notes, and the widest span in semitones, of a stretch the hand plays where it
/// stands: five fingers, an octave (a broken chord's C E G C, 1 2 3 5).
const IN_PLACE_NOTES: usize = 5;
const IN_PLACE_SPAN: usize = 12;
/// The fewest notes of a stretch that places the hand: two or three notes between turns (a
/// trill's, a turn's, a zigzag line's) leave it free to move on by crossings, as real music's
/// ornaments and sequences do (counted from two, `auto` left ArGNN on a quarter of Mozart
/// K. 265's right hand; fingering/README.md).
const PLACING_NOTES: usize = 4;
/// The fewest semitone steps one way that make a chromatic scale's run: five notes (C C♯ D D♯
/// E). Fewer are a turn's or a leading note's (Für Elise's E D♯ E, a B C♯ D upbeat), which
/// any finger plays.
const CHROMATIC_STEPS: usize = 4;
/// The notes of a broken chord's cell, which played twice running (an Alberti bass's C G E G)
/// or turning back to its middle key (C E G E) shows a hand standing over the chord
/// ([`Line::broken_chords`]).
const CELL_NOTES: usize = 4;

/// A hand's whole line around the note being priced, in the networks' order.
pub(crate) struct Line<'a> {
    before: &'a Before<'a>,
    note: &'a PlanNote,
}

impl<'a> Line<'a> {
    /// The line through `note`, with what `before` shows of either side of it.
    pub(crate) fn around(before: &'a Before<'a>, note: &'a PlanNote) -> Line<'a> {
        Line { before, note }
    }

    /// The note's place in the line.
    pub(crate) fn here(&self) -> usize {
        self.before.earlier.len()
    }

    /// How many notes the line has.
    pub(crate) fn len(&self) -> usize {
        self.here() + 1 + self.before.later.len()
    }

    /// The line's `i`-th note (`here()` is the one being priced).
    pub(crate) fn at(&self, i: usize) -> &'a PlanNote {
        match i.cmp(&self.here()) {
            Ordering::Less => &self.before.earlier[i],
            Ordering::Equal => self.note,
            Ordering::Greater => &self.before.later[i - self.here() - 1],
        }
    }

    /// Which way the line moves from note `i` to the next, where the two are one figure's
    /// steps in its time ([`Line::in_time`]), however detached: a five-finger position, a run or
    /// a broken chord's cell played staccato is fingered as it is legato. (Counted only where
    /// no rest was as long as the note, a line played staccato lost these rules: `auto` gave
    /// 76.0 % of the development set's notes their fingers, five-finger positions 52 %.)
    /// `None` at a break or the line's end.
    pub(crate) fn step(&self, i: usize) -> Option<Ordering> {
        (i + 1 < self.len() && self.in_time(i)).then(|| self.at(i + 1).key.cmp(&self.at(i).key))
    }

    /// Whether notes `i` and `i + 1` are steps of one figure: not struck together, and the
    /// rest between them shorter than `allowance_s`.
    fn joined(&self, i: usize, allowance_s: f64) -> bool {
        let (from, to) = (self.at(i), self.at(i + 1));
        !planner::struck_together(from, to) && to.onset_s - from.offset_s < allowance_s
    }

    /// The first and last notes of the stretch through the step from note `i` to the next,
    /// where the hand plays it where it stands: the steps on either side moving the same way,
    /// up to the turns, make [`PLACING_NOTES`] to [`IN_PLACE_NOTES`] notes within
    /// [`IN_PLACE_SPAN`] semitones (C D E F G and back; Hanon's C E F G A; a broken chord's
    /// C E G C). A scale's or an arpeggio's run, longer or wider, is not: it needs its
    /// crossings; nor is a chromatic scale's run ([`Line::chromatic`]) where a performance's
    /// short notes break it into stretches of five (Für Elise's E6 D♯6 D6 C♯6 C6, otherwise
    /// 5 4 3 2 1).
    pub(crate) fn in_place(&self, i: usize) -> Option<(usize, usize)> {
        let direction = self.step(i).filter(|d| d.is_ne())?;
        let (mut first, mut last) = (i, i + 1);
        while first > 0 && last - first < IN_PLACE_NOTES && self.step(first - 1) == Some(direction)
        {
            first -= 1;
        }
        while last - first < IN_PLACE_NOTES && self.step(last) == Some(direction) {
            last += 1;
        }
        let span = planner::semitones(self.at(first).key, self.at(last).key);
        let notes = last - first + 1;
        let fits = (PLACING_NOTES..=IN_PLACE_NOTES).contains(&notes) && span <= IN_PLACE_SPAN;
        (fits && !(self.chromatic(i) && self.chromatic(i + 1))).then_some((first, last))
    }

    /// Whether note `i` is in a run one way that the hand cannot play where it stands: more
    /// notes than [`IN_PLACE_NOTES`] over more than [`IN_PLACE_SPAN`] semitones, joined as a
    /// figure's steps are ([`Line::step`]). An arpeggio over two octaves travels; a five-finger
    /// position, a broken chord and the step from one position to the next do not.
    pub(crate) fn travels(&self, i: usize) -> bool {
        // Every step of a run moves a semitone or more, so past this many the span is wider
        // than the hand's whatever the keys: no need to look further.
        let enough = IN_PLACE_SPAN + 1;
        let run = |direction: Ordering| {
            let one_way = |j: &usize| self.step(*j) == Some(direction);
            let back = (0..i).rev().take(enough).take_while(one_way).count();
            let on = (i..self.len()).take(enough).take_while(one_way).count();
            back + on + 1 > IN_PLACE_NOTES
                && planner::semitones(self.at(i - back).key, self.at(i + on).key) > IN_PLACE_SPAN
        };
        run(Ordering::Less) || run(Ordering::Greater)
    }

    /// Whether notes `from` and `to` (later) lie inside one run, strictly between its turns:
    /// every step from `from` to `to` moves the same way ([`Line::step`]), and so do the step
    /// into `from` and the step out of `to`. A run's first and last notes, where the hand turns
    /// or sets out, are left out: there it takes its outer fingers.
    pub(crate) fn inside_one_run(&self, from: usize, to: usize) -> bool {
        let Some(direction) = self.step(from).filter(|d| d.is_ne()) else {
            return false;
        };
        from > 0 && (from - 1..=to).all(|j| self.step(j) == Some(direction))
    }

    /// Whether note `i` is in a chromatic scale's run: [`CHROMATIC_STEPS`] or more semitone
    /// steps one way, joined as a figure's are ([`Line::step`]), pass through it or end at it.
    pub(crate) fn chromatic(&self, i: usize) -> bool {
        let semitone = |j: usize| {
            let (from, to) = (self.at(j), self.at(j + 1));
            (planner::semitones(from.key, to.key) == 1 && self.in_time(j))
                .then(|| to.key.cmp(&from.key))
        };
        [Ordering::Less, Ordering::Greater]
            .into_iter()
            .any(|direction| {
                let one_way = |j: &usize| semitone(*j) == Some(direction);
                let before = (0..i)
                    .rev()
                    .take(CHROMATIC_STEPS)
                    .take_while(one_way)
                    .count();
                let after = (i..self.len() - 1)
                    .take(CHROMATIC_STEPS)
                    .take_while(one_way)
                    .count();
                before + after >= CHROMATIC_STEPS
            })
    }

    /// Whether the line goes on from note `i` to the next in the run's time: not struck
    /// together, and no rest between them longer than the first note or than the step before
    /// it. A performance's fast run has short notes whose rests are as long as they are (Für
    /// Elise's chromatic descent: F6 44 ms, then 78 ms to E6), and a study played staccato
    /// has them at every step; the hand has no time there to move as it could after a rest.
    fn in_time(&self, i: usize) -> bool {
        let from = self.at(i);
        let pulse_s = i
            .checked_sub(1)
            .map_or(0.0, |p| from.onset_s - self.at(p).onset_s);
        self.joined(i, (from.offset_s - from.onset_s).max(pulse_s))
    }

    /// The triads note `i` is played in as a broken chord with the hand standing over it, each
    /// as its three keys low to high (a third or more apart, a fifth to an octave from the
    /// lowest to the highest), from two kinds of cell of [`CELL_NOTES`] notes through it, one
    /// note at a time with no break ([`Line::step`]):
    ///
    /// - a cell played twice running ([`Line::repeated_cell`]): an Alberti bass's C G E G
    ///   C G E G;
    /// - a cell that climbs (or falls) over the three keys and turns back to the middle one
    ///   ([`Line::turned_cell`]): C E G E, the broken triads of the technique books, each
    ///   played once as the hand moves from one inversion to the next.
    ///
    /// Other cells once are not enough: between one pedal and the next the Bach's pedal
    /// figures make such cells (G♯3 D♯3 G♯3 C4, then G♯3 C♯4), which the hand does not play as
    /// a chord (charged, they moved 92 of its 810 notes: fingering/README.md).
    pub(crate) fn broken_chords(&self, i: usize) -> impl Iterator<Item = [Key; 3]> + '_ {
        let cells = |notes: usize| {
            i.saturating_sub(notes - 1)..(i + 1).min((self.len() + 1).saturating_sub(notes))
        };
        let repeated = cells(2 * CELL_NOTES).filter_map(|start| self.repeated_cell(start));
        let turned = cells(CELL_NOTES).filter_map(|start| self.turned_cell(start));
        repeated.chain(turned)
    }

    /// The triad of the cell of [`CELL_NOTES`] notes from `start`, where the next cell repeats
    /// it.
    fn repeated_cell(&self, start: usize) -> Option<[Key; 3]> {
        let key = |k: usize| self.at(start + k).key;
        // The keys first: most cells are not repeated, and the steps cost more to judge.
        let repeated = (0..CELL_NOTES).all(|k| key(k) == key(CELL_NOTES + k));
        if !repeated || !(start..start + 2 * CELL_NOTES - 1).all(|j| self.step(j).is_some()) {
            return None;
        }
        let mut keys: [Key; CELL_NOTES] = std::array::from_fn(key);
        keys.sort();
        if keys.windows(2).filter(|pair| pair[0] != pair[1]).count() != 2 {
            return None;
        }
        let (low, high) = (keys[0], keys[CELL_NOTES - 1]);
        let middle = keys.into_iter().find(|&k| k != low && k != high)?;
        triad([low, middle, high])
    }

    /// The triad of the cell of [`CELL_NOTES`] notes from `start` where it climbs or falls over
    /// three keys and turns back to the middle one (C E G E, G E C E), as a hand standing over
    /// the chord plays it: the line comes to the cell from elsewhere, not on its way the same
    /// direction (an arpeggio's top, C E G C E G C G E, is a run's turn), and the middle key
    /// is no pedal sounding either side of the cell (the Bach's D♯5 F5 F♯5 D♯5 A♯4 D♯5 F♯5
    /// D♯5 G♯5 D♯5 returns to its D♯5 every other note; the technique books' next cell starts
    /// on one of the cell's keys or a new one: C E G E, E G C G, G C E C). `None` where the
    /// line has no cell's worth of notes from `start`.
    pub(crate) fn turned_cell(&self, start: usize) -> Option<[Key; 3]> {
        if start + CELL_NOTES > self.len() {
            return None;
        }
        let key = |k: usize| self.at(start + k).key;
        let [first, middle, last] = [key(0), key(1), key(2)];
        let one_way = (first < middle && middle < last) || (first > middle && middle > last);
        if !one_way || key(3) != middle {
            return None;
        }
        let into = start.checked_sub(1);
        let pedal = [
            into,
            Some(start + CELL_NOTES + 1).filter(|&j| j < self.len()),
        ]
        .into_iter()
        .flatten()
        .any(|j| self.at(j).key == middle);
        let on_its_way = into.is_some_and(|j| self.step(j) == self.step(start));
        if pedal || on_its_way || !(start..start + CELL_NOTES - 1).all(|j| self.step(j).is_some()) {
            return None;
        }
        triad([first.min(last), middle, first.max(last)])
    }
}

/// `keys`, low to high, where they make a triad the hand stands over: a third or more apart, a
/// fifth to an octave from the lowest to the highest.
fn triad(keys: [Key; 3]) -> Option<[Key; 3]> {
    let [low, middle, high] = keys;
    let thirds = planner::semitones(low, middle) >= 3 && planner::semitones(middle, high) >= 3;
    (thirds && (7..=12).contains(&planner::semitones(low, high))).then_some(keys)
}
