//! The fingering planner: for one hand's notes, the finger sequence of least biomechanical cost,
//! found by dynamic programming (Viterbi) over onset groups.
//!
//! The cost follows Parncutt et al. (1997), "An ergonomic model of keyboard fingering": finger
//! pair span limits (practical, comfortable, relaxed), weak fingers, three-to-four, four on
//! black, thumb and fifth finger on black keys, thumb-under and finger-over crossings, and the
//! rules on three notes (position-change count and size, three-four-five). Timing, which
//! Parncutt's model lacks, enters where it matters: the same finger may move to another key,
//! and the hand may leap beyond its span, only when there is time to get there; a fast repeated
//! note prefers a change of finger. Chords take fingers in keyboard order (the left hand's
//! pinky lowest), scored by the spans between adjacent chord fingers. A finger holding a key
//! does not take another: every key still held when a chord starts counts.
//!
//! The search's states are one chord's fingers, so what reaches further back — the first of
//! three notes, keys held from chords before the previous one — is read along the best way into
//! each state: exact for pairs, the usual Viterbi approximation beyond them. [`Rules`] says
//! which rules apply: all of them for users, the simulated pianist's older set (pairs only) for
//! the corpus, whose networks were trained on it.
//!
//! Intervals are in semitones and mirrored for the left hand, so one table serves both hands.

use data_schema::{Finger, Hand, Key};

/// One note to finger.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanNote {
    /// The key.
    pub key: Key,
    /// Key-down time, seconds.
    pub onset_s: f64,
    /// Key-up time, seconds.
    pub offset_s: f64,
}

impl From<&import::pig::PigNote> for PlanNote {
    fn from(n: &import::pig::PigNote) -> PlanNote {
        PlanNote {
            key: n.key,
            onset_s: n.onset_s,
            offset_s: n.offset_s,
        }
    }
}

impl From<&data_schema::tables::notes::Note> for PlanNote {
    fn from(n: &data_schema::tables::notes::Note) -> PlanNote {
        PlanNote {
            key: n.key,
            onset_s: n.onset_s,
            offset_s: n.offset_s,
        }
    }
}

impl From<&import::midi::MidiNote> for PlanNote {
    fn from(n: &import::midi::MidiNote) -> PlanNote {
        PlanNote {
            key: n.key,
            onset_s: n.onset_s,
            offset_s: n.offset_s,
        }
    }
}

/// Notes whose onsets lie this close belong to one chord.
const CHORD_WINDOW_S: f64 = 0.03;

/// Parncutt's span table for the right hand: for the finger pair (lower, higher) the interval in
/// semitones from the lower finger's key to the higher finger's key:
/// MinPrac, MinComf, MinRel, MaxRel, MaxComf, MaxPrac.
pub(crate) fn spans(lo: u8, hi: u8) -> [i32; 6] {
    match (lo, hi) {
        (1, 2) => [-5, -3, 1, 5, 8, 10],
        (1, 3) => [-4, -2, 3, 7, 10, 12],
        (1, 4) => [-3, -1, 5, 9, 12, 14],
        (1, 5) => [-1, 1, 7, 10, 13, 15],
        (2, 3) => [1, 1, 1, 2, 3, 5],
        (2, 4) => [1, 1, 3, 4, 5, 7],
        (2, 5) => [2, 2, 5, 6, 8, 10],
        (3, 4) => [1, 1, 1, 2, 2, 4],
        (3, 5) => [1, 1, 3, 4, 5, 7],
        (4, 5) => [1, 1, 1, 2, 3, 5],
        _ => unreachable!("spans are defined for two different fingers, lower first"),
    }
}

/// [`spans`] for one finger following another in passage work, where the thumb passes under a
/// finger (or a finger over the thumb) on its way: by a fourth under the third finger in every
/// root-position arpeggio (G to C in C major's 1 2 3 1), by a major third under the fourth in
/// every first inversion (C to E in 1 2 4 1). Parncutt's table, written for melodic fragments,
/// calls both impractical (its thumb-under limits are 4 and 3 semitones); here they are 5 and
/// 4. Only the thumb's passing reach differs; a chord and keys held together keep [`spans`].
pub(crate) fn passing_spans(lo: u8, hi: u8) -> [i32; 6] {
    let mut table = spans(lo, hi);
    match (lo, hi) {
        (1, 3) => table[0] = -5,
        (1, 4) => table[0] = -4,
        _ => {}
    }
    table
}

/// Cost of the span `s` (semitones, lower finger to higher) between fingers `lo` < `hi`: the
/// stretch, small-span and large-span rules; `impractical` is what lies beyond the practical
/// limits (a hand shift, not a stretch).
fn span_cost(lo: u8, hi: u8, s: i32) -> (f64, f64) {
    span_cost_in(spans(lo, hi), lo, s)
}

/// [`span_cost`] by the limits of `table` (a row of [`spans`] or [`passing_spans`]).
fn span_cost_in(table: [i32; 6], lo: u8, s: i32) -> (f64, f64) {
    let [min_prac, min_comf, min_rel, max_rel, max_comf, max_prac] = table;
    let per = if lo == 1 { 1.0 } else { 2.0 };
    let mut cost = 0.0;
    cost += 2.0 * ((min_comf - s).max(0) + (s - max_comf).max(0)) as f64;
    cost += per * ((min_rel - s).max(0) + (s - max_rel).max(0)) as f64;
    let impractical = ((min_prac - s).max(0) + (s - max_prac).max(0)) as f64;
    (cost, impractical)
}

/// How many semitones apart two keys are, whichever is higher.
pub(crate) fn semitones(a: Key, b: Key) -> usize {
    a.index().abs_diff(b.index())
}

/// Interval from `a` to `b` as the right hand sees it (the left hand's is mirrored).
pub(crate) fn interval(hand: Hand, a: Key, b: Key) -> i32 {
    let d = b.index() as i32 - a.index() as i32;
    if hand == Hand::Right { d } else { -d }
}

/// The time a step has.
#[derive(Clone, Copy)]
struct Timing {
    /// From the previous note's release (or onset, if held) to the next one's onset, seconds.
    gap_s: f64,
    /// Between the two onsets, seconds.
    ioi_s: f64,
}

impl Timing {
    /// From `a` to `b` (struck after it).
    fn between(a: &PlanNote, b: &PlanNote) -> Timing {
        Timing {
            gap_s: if is_held(a, b.onset_s) {
                0.0
            } else {
                b.onset_s - a.offset_s
            },
            ioi_s: b.onset_s - a.onset_s,
        }
    }

    /// How much of the time a hand needs to move freely it has, 0..=1: with time to spare the
    /// hand simply moves, so leaps and same-finger shifts cost less.
    fn to_spare(self) -> f64 {
        (self.gap_s / 0.3).clamp(0.0, 1.0)
    }
}

/// One finger playing a note `d` semitones from its last: nothing for a slow repeated key, a
/// little for a fast one, `same_finger` and half a point a semitone for moving legato to
/// another key.
fn same_finger_cost(d: i32, timing: Timing, same_finger: f64) -> f64 {
    if d == 0 {
        if timing.ioi_s < 0.12 { 1.5 } else { 0.0 }
    } else {
        (same_finger + 0.5 * d.abs() as f64) * (1.0 - 0.7 * timing.to_spare())
    }
}

/// Fingers `fa` then `fb` (different) on keys `d` semitones apart, as [`Rules::Physical`]
/// weighs it: nothing within their practical span by `table`, a hand shift's cost beyond it.
fn beyond_reach_cost(
    table: fn(u8, u8) -> [i32; 6],
    (fa, fb): (u8, u8),
    d: i32,
    timing: Timing,
) -> f64 {
    let (lo, hi, s) = if fa < fb { (fa, fb, d) } else { (fb, fa, -d) };
    let (_, impractical) = span_cost_in(table(lo, hi), lo, s);
    if impractical > 0.0 {
        (10.0 + 2.0 * impractical) * (1.0 - 0.8 * timing.to_spare())
    } else {
        0.0
    }
}

/// What the hand pays for playing `b` with finger `fb` right after `a` with `fa` in passage
/// work, by [`Rules::Physical`] with the thumb's passing reach of arpeggios
/// ([`passing_spans`]): a finger moving legato to another key (and one asked to leave a key
/// that still sounds), keys beyond the two fingers' practical span. Nothing of taste. Two
/// notes struck together are a chord's: one finger cannot take both, and their fingers' span
/// is a chord's ([`spans`], as [`Rules::Physical`] weighs a chord).
pub fn passage_cost(hand: Hand, (fa, a): (Finger, &PlanNote), (fb, b): (Finger, &PlanNote)) -> f64 {
    let d = interval(hand, a.key, b.key);
    let (fa, fb) = (fa.number(), fb.number());
    if struck_together(a, b) {
        // A chord's two notes: as a key held while the other is struck.
        return held_cost(hand, (fa, a.key), (fb, b.key));
    }
    let timing = Timing::between(a, b);
    if fa == fb {
        let holding = if is_held(a, b.onset_s) && d != 0 {
            FINGER_HOLDING
        } else {
            0.0
        };
        return same_finger_cost(d, timing, SAME_FINGER) + holding;
    }
    beyond_reach_cost(passing_spans, (fa, fb), d, timing)
}

/// Whether `b` starts within the chord window of `a`: two notes of one chord.
pub fn struck_together(a: &PlanNote, b: &PlanNote) -> bool {
    (b.onset_s - a.onset_s).abs() < CHORD_WINDOW_S
}

/// Whether playing `b` with `fb` right after `a` with `fa` passes the thumb under a finger or a
/// finger over the thumb: one of them is the thumb, the thumb's key lies beyond the other
/// finger's (above it for the right hand, below for the left), and the two are not struck
/// together (a chord's fingers do not cross on the way).
pub fn is_crossing(hand: Hand, (fa, a): (Finger, &PlanNote), (fb, b): (Finger, &PlanNote)) -> bool {
    if struck_together(a, b) {
        return false;
    }
    let d = interval(hand, a.key, b.key);
    match (fa, fb) {
        (Finger::Thumb, Finger::Thumb) => false,
        (_, Finger::Thumb) => d > 0,
        (Finger::Thumb, _) => d < 0,
        _ => false,
    }
}

/// Cost of playing `b` with finger `fb` after `a` with finger `fa`.
fn step_cost(
    hand: Hand,
    (fa, a): (u8, Key),
    (fb, b): (u8, Key),
    timing: Timing,
    rules: Rules,
) -> f64 {
    let Timing { ioi_s, .. } = timing;
    let time = timing.to_spare();
    let d = interval(hand, a, b);
    if fa == fb {
        return same_finger_cost(d, timing, rules.same_finger());
    }
    if rules == Rules::Physical {
        return beyond_reach_cost(spans, (fa, fb), d, timing);
    }
    let mut cost = if d == 0 {
        if ioi_s < 0.12 { 0.0 } else { 1.0 }
    } else {
        0.0
    };
    let (lo, hi, s, lo_key, hi_key) = if fa < fb {
        (fa, fb, d, a, b)
    } else {
        (fb, fa, -d, b, a)
    };
    let (span, impractical) = span_cost(lo, hi, s);
    cost += span;
    if impractical > 0.0 {
        cost += (10.0 + 2.0 * impractical) * (1.0 - 0.8 * time);
    }
    if fa == 3 && fb == 4 {
        cost += 1.0;
    }
    if (fa, fb) == (3, 4) && !a.is_black() && b.is_black()
        || (fa, fb) == (4, 3) && a.is_black() && !b.is_black()
    {
        cost += 1.0;
    }
    // Thumb-under / finger-over: the thumb's key lies beyond the other finger's.
    if lo == 1 && s < 0 {
        let (lower, upper) = if interval(hand, lo_key, hi_key) < 0 {
            (hi_key, lo_key)
        } else {
            (lo_key, hi_key)
        };
        cost += if !lower.is_black() && upper.is_black() {
            3.0
        } else if lower.is_black() == upper.is_black() {
            1.0
        } else {
            0.0
        };
    }
    // Thumb and fifth finger on a black key next to a white one.
    for (f, k, other) in [(fa, a, b), (fb, b, a)] {
        if k.is_black() && !other.is_black() {
            cost += match f {
                1 => 2.0,
                5 => 2.0,
                _ => 0.0,
            };
        }
    }
    cost
}

/// Cost of a single group's own fingering: weak fingers, the thumb on black, and the spans
/// between adjacent fingers of a chord.
fn group_cost(hand: Hand, keys: &[Key], fingers: &[u8], rules: Rules) -> f64 {
    let mut cost = 0.0;
    if rules == Rules::Physical {
        for i in 1..keys.len() {
            let (fa, fb) = (fingers[i - 1], fingers[i]);
            let (lo, hi, s) = if fa < fb {
                (fa, fb, interval(hand, keys[i - 1], keys[i]))
            } else {
                (fb, fa, interval(hand, keys[i], keys[i - 1]))
            };
            cost += 20.0 * span_cost(lo, hi, s).1;
        }
        return cost;
    }
    for (&k, &f) in keys.iter().zip(fingers) {
        if f >= 4 {
            cost += 1.0;
        }
        if f == 1 && k.is_black() {
            cost += 1.0;
        }
    }
    for i in 1..keys.len() {
        let (fa, fb) = (fingers[i - 1], fingers[i]);
        let (lo, hi, s) = if fa < fb {
            (fa, fb, interval(hand, keys[i - 1], keys[i]))
        } else {
            (fb, fa, interval(hand, keys[i], keys[i - 1]))
        };
        let (span, impractical) = span_cost(lo, hi, s);
        cost += span + 20.0 * impractical;
    }
    // A chord of a fifth or more sits in the whole hand: its outer notes go to the outer
    // fingers (C–E–G is 1-3-5, not 1-2-4), half a point per finger short of them.
    if keys.len() >= 2 && keys[keys.len() - 1].index() - keys[0].index() >= 7 {
        let (lo, hi) = (fingers.iter().min().unwrap(), fingers.iter().max().unwrap());
        cost += 0.5 * ((lo - 1) + (5 - hi)) as f64;
    }
    cost
}

/// Every way to give `m` keys (ascending) fingers in keyboard order: ascending fingers for the
/// right hand, descending for the left.
fn assignments(hand: Hand, m: usize) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for mask in 0u8..32 {
        if mask.count_ones() as usize == m {
            let mut fingers: Vec<u8> = (1..=5).filter(|f| mask & (1 << (f - 1)) != 0).collect();
            if hand == Hand::Left {
                fingers.reverse();
            }
            out.push(fingers);
        }
    }
    out
}

/// Notes grouped into chords: indices into the input, each group ascending by key, groups in
/// onset order; a group takes notes starting within `window_s` of its first, at most `most`.
pub(crate) fn onset_groups(notes: &[PlanNote], window_s: f64, most: usize) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..notes.len()).collect();
    order.sort_by(|&a, &b| {
        notes[a]
            .onset_s
            .total_cmp(&notes[b].onset_s)
            .then(notes[a].key.cmp(&notes[b].key))
    });
    let mut out: Vec<Vec<usize>> = Vec::new();
    for i in order {
        match out.last_mut() {
            Some(g) if notes[i].onset_s - notes[g[0]].onset_s < window_s && g.len() < most => {
                g.push(i)
            }
            _ => out.push(vec![i]),
        }
    }
    for g in &mut out {
        g.sort_by_key(|&i| notes[i].key);
    }
    out
}

/// Which of the planner's rules apply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rules {
    /// The simulated pianist's (`corpus`), as the default corpus — and the networks trained on
    /// it — were made: pairs of notes only, a finger kept off the next notes only by the keys
    /// of the previous chord (this pianist lets go of a key as soon as its finger moves on),
    /// and a finger moving legato to another key costing [`SAME_FINGER_SIMULATED`].
    Simulated,
    /// Every rule: every key still held keeps its finger, however many chords ago it was
    /// struck (a bass note under a melody); Parncutt's three-note rules ([`triple_cost`]); a
    /// finger moving legato to another key costing [`SAME_FINGER`].
    Full,
    /// What a hand cannot do, and nothing of taste: a finger on a key still held by another
    /// note, a finger moving legato to another key, keys beyond the practical span of their
    /// fingers (each with [`Rules::Full`]'s costs). For weighing another judge's fingering
    /// ([`plan_preferring`]) only where the hand objects.
    Physical,
}

impl Rules {
    /// What a finger moving to another key with no time between costs at least.
    fn same_finger(self) -> f64 {
        match self {
            Rules::Simulated => SAME_FINGER_SIMULATED,
            Rules::Full | Rules::Physical => SAME_FINGER,
        }
    }
}

/// A finger moving legato to another key, as the simulated pianist weighs it.
pub const SAME_FINGER_SIMULATED: f64 = 6.0;

/// A finger moving legato to another key, in [`Rules::Full`]: fitted on Beringer's studies
/// (the only parameter fitted there), chosen as 14 by every fold of a leave-one-file-out run
/// over 6, 10, 14 and 20 (fingering/README.md has the figures).
pub const SAME_FINGER: f64 = 14.0;

/// A finger holding a key cannot take another: the cost of asking it to.
const FINGER_HOLDING: f64 = 20.0;

/// What striking `key` with finger `f` costs while finger `held_f` holds `held_key`: a finger
/// cannot take a second key ([`FINGER_HOLDING`]), and two fingers cannot hold keys beyond
/// their practical span (as a chord's fingers: 20 a semitone), the held key being fixed.
fn held_cost(hand: Hand, (held_f, held_key): (u8, Key), (f, key): (u8, Key)) -> f64 {
    if held_f == f {
        return if held_key == key { 0.0 } else { FINGER_HOLDING };
    }
    let (lo, hi, s) = if held_f < f {
        (held_f, f, interval(hand, held_key, key))
    } else {
        (f, held_f, interval(hand, key, held_key))
    };
    20.0 * span_cost(lo, hi, s).1
}

/// [`held_cost`] of striking `note` with `finger` while `held_finger` holds `held`.
pub fn holding_cost(
    hand: Hand,
    (held_finger, held): (Finger, &PlanNote),
    (finger, note): (Finger, &PlanNote),
) -> f64 {
    held_cost(
        hand,
        (held_finger.number(), held.key),
        (finger.number(), note.key),
    )
}

/// The planned finger of every note of `notes`, all played by `hand`, in input order, by every
/// rule ([`Rules::Full`]).
pub fn plan(hand: Hand, notes: &[PlanNote]) -> Vec<Finger> {
    plan_with(hand, notes, Rules::Full)
}

/// [`plan`] by `rules`.
pub fn plan_with(hand: Hand, notes: &[PlanNote], rules: Rules) -> Vec<Finger> {
    plan_preferring(hand, notes, rules, &|_, _| 0.0)
}

/// [`plan_with`], with `preference(i, finger)` added to the cost of giving note `i` (of `notes`)
/// `finger`: another judge's opinion of each note, weighed with the hand's mechanics.
pub fn plan_preferring(
    hand: Hand,
    notes: &[PlanNote],
    rules: Rules,
    preference: &dyn Fn(usize, Finger) -> f64,
) -> Vec<Finger> {
    let finger = |f: u8| Finger::from_number(i64::from(f)).expect("fingers are 1..=5");
    let preferred = |g: &[usize], fingers: &[u8]| -> f64 {
        g.iter()
            .zip(fingers)
            .map(|(&i, &f)| preference(i, finger(f)))
            .sum()
    };
    // At most five notes to a chord: one hand's fingers.
    let groups = onset_groups(notes, CHORD_WINDOW_S, 5);
    let mut fingers = vec![Finger::Thumb; notes.len()];
    if groups.is_empty() {
        return fingers;
    }
    let options: Vec<Vec<Vec<u8>>> = groups.iter().map(|g| assignments(hand, g.len())).collect();
    let longest_s = notes
        .iter()
        .map(|n| n.offset_s - n.onset_s)
        .fold(0.0, f64::max);
    let keys = |g: usize| -> Vec<Key> { groups[g].iter().map(|&i| notes[i].key).collect() };
    // Viterbi: cost[g][s] = least cost of groups 0..=g with group g fingered by option s.
    let mut cost: Vec<Vec<f64>> = Vec::with_capacity(groups.len());
    let mut back: Vec<Vec<usize>> = Vec::with_capacity(groups.len());
    let first_keys = keys(0);
    cost.push(
        options[0]
            .iter()
            .map(|f| group_cost(hand, &first_keys, f, rules) + preferred(&groups[0], f))
            .collect(),
    );
    back.push(vec![0; options[0].len()]);
    for g in 1..groups.len() {
        let (prev, next) = (&groups[g - 1], &groups[g]);
        let next_keys = keys(g);
        let onset = notes[next[0]].onset_s;
        let prev_onset = notes[prev[0]].onset_s;
        let mut row = Vec::with_capacity(options[g].len());
        let mut from = Vec::with_capacity(options[g].len());
        // With every held key: per state of the previous chord, the fingers still holding a
        // key at this onset along the best way into that state.
        let holding: Vec<Vec<(u8, Key)>> = match rules {
            Rules::Simulated => Vec::new(),
            Rules::Full | Rules::Physical => (0..options[g - 1].len())
                .map(|s| holding_at(notes, &groups, &options, &back, g, s, longest_s))
                .collect(),
        };
        for fb in &options[g] {
            let own = group_cost(hand, &next_keys, fb, rules) + preferred(next, fb);
            let mut best = (f64::INFINITY, 0);
            for (s, fa) in options[g - 1].iter().enumerate() {
                let mut t = 0.0;
                if let Some(holding) = holding.get(s) {
                    for (j, &b) in next.iter().enumerate() {
                        for &(f, k) in holding {
                            t += held_cost(hand, (f, k), (fb[j], notes[b].key));
                        }
                    }
                }
                for (j, &b) in next.iter().enumerate() {
                    // Pair each new note with the previous note nearest in finger number.
                    let (i, &f_prev) = fa
                        .iter()
                        .enumerate()
                        .min_by_key(|(_, f)| (**f as i32 - fb[j] as i32).abs())
                        .unwrap();
                    let a = prev[i];
                    let sounding = is_held(&notes[a], onset);
                    let held_pair = sounding && rules == Rules::Simulated;
                    let gap = if sounding {
                        0.0
                    } else {
                        onset - notes[a].offset_s
                    };
                    let timing = Timing {
                        gap_s: gap,
                        ioi_s: onset - prev_onset,
                    };
                    let mut c = step_cost(
                        hand,
                        (f_prev, notes[a].key),
                        (fb[j], notes[b].key),
                        timing,
                        rules,
                    );
                    // (With every held key, `holding` has counted this one already.)
                    if held_pair && f_prev == fb[j] && notes[a].key != notes[b].key {
                        c += FINGER_HOLDING;
                    }
                    t += c;
                }
                if rules == Rules::Full && g >= 2 && prev.len() == 1 && next.len() == 1 {
                    let before = &groups[g - 2];
                    if before.len() == 1 {
                        let f1 = options[g - 2][back[g - 1][s]][0];
                        t += triple_cost(
                            hand,
                            [f1, fa[0], fb[0]],
                            [notes[before[0]].key, notes[prev[0]].key, notes[next[0]].key],
                        );
                    }
                }
                let total = cost[g - 1][s] + t / next.len() as f64;
                if total < best.0 {
                    best = (total, s);
                }
            }
            row.push(best.0 + own);
            from.push(best.1);
        }
        cost.push(row);
        back.push(from);
    }
    let last = groups.len() - 1;
    let mut s = (0..options[last].len())
        .min_by(|&a, &b| cost[last][a].total_cmp(&cost[last][b]))
        .unwrap();
    for g in (0..groups.len()).rev() {
        for (j, &i) in groups[g].iter().enumerate() {
            fingers[i] = Finger::from_number(options[g][s][j] as i64).expect("fingers are 1..=5");
        }
        s = back[g][s];
    }
    fingers
}

/// Parncutt et al.'s (1997) rules on three consecutive notes of one hand, fingers `f` on keys
/// `k`: position-change count (2 for a full change of hand position, 1 for a half: the first
/// and third notes span more or less than their fingers' comfortable span; full when the middle
/// finger is the thumb, the middle key lies between and the span is beyond the practical one),
/// position-change size (the semitones beyond the comfortable span), and three-four-five (1
/// when fingers 3, 4 and 5 follow each other in any order). A finger on the first and the third
/// key spans nothing: any interval between them is a change.
fn triple_cost(hand: Hand, f: [u8; 3], k: [Key; 3]) -> f64 {
    let mut cost = 0.0;
    let (lo, hi, s) = if f[0] <= f[2] {
        (f[0], f[2], interval(hand, k[0], k[2]))
    } else {
        (f[2], f[0], interval(hand, k[2], k[0]))
    };
    let [min_prac, min_comf, .., max_comf, max_prac] =
        if lo == hi { [0; 6] } else { spans(lo, hi) };
    let beyond_comf = (min_comf - s).max(0) + (s - max_comf).max(0);
    if beyond_comf > 0 {
        let between = {
            let (a, b, c) = (k[0].index(), k[1].index(), k[2].index());
            (a < b && b < c) || (c < b && b < a)
        };
        let full = f[1] == 1 && between && (s < min_prac || s > max_prac);
        cost += if full { 2.0 } else { 1.0 };
        cost += beyond_comf as f64;
    }
    let mut sorted = f;
    sorted.sort_unstable();
    if sorted == [3, 4, 5] {
        cost += 1.0;
    }
    cost
}

/// Whether `note` still sounds at `onset`: released more than 20 ms after it (a legato overlap
/// shorter than that is the key coming up as the next goes down).
pub(crate) fn is_held(note: &PlanNote, onset: f64) -> bool {
    note.offset_s > onset + 0.02
}

/// Whether `a`, struck before `later`, comes up as `later` goes down: released before half the
/// step between their onsets is over. A performance's legato holds each key a little into the
/// next (the right hand of our Für Elise: 17 % of its steps by more than 20 ms, a tenth by
/// more than 34), and the hand meanwhile moves on as in passage work; a key held longer (a
/// bass under a figure, a melody note kept down) is held with the next.
pub(crate) fn released_in_legato(a: &PlanNote, later: &PlanNote) -> bool {
    a.offset_s - later.onset_s < 0.5 * (later.onset_s - a.onset_s)
}

/// The fingers (and keys) still holding at group `g`'s onset, struck in the groups before it,
/// on the best way into state `s` of group `g − 1` (followed back through `back`); groups
/// further back than the longest note cannot hold anything.
fn holding_at(
    notes: &[PlanNote],
    groups: &[Vec<usize>],
    options: &[Vec<Vec<u8>>],
    back: &[Vec<usize>],
    g: usize,
    s: usize,
    longest_s: f64,
) -> Vec<(u8, Key)> {
    let onset = notes[groups[g][0]].onset_s;
    let mut out = Vec::new();
    let (mut k, mut state) = (g - 1, s);
    loop {
        for (j, &i) in groups[k].iter().enumerate() {
            if is_held(&notes[i], onset) {
                out.push((options[k][state][j], notes[i].key));
            }
        }
        if k == 0 || notes[groups[k][0]].onset_s < onset - longest_s {
            return out;
        }
        state = back[k][state];
        k -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(pitches: &[u8], step_s: f64) -> Vec<PlanNote> {
        pitches
            .iter()
            .enumerate()
            .map(|(i, &p)| PlanNote {
                key: Key::from_midi(p as i64).unwrap(),
                onset_s: i as f64 * step_s,
                offset_s: (i as f64 + 0.95) * step_s,
            })
            .collect()
    }

    fn numbers(f: &[Finger]) -> Vec<u8> {
        f.iter().map(|f| f.number()).collect()
    }

    #[test]
    fn c_major_scale_uses_the_textbook_thumb_under() {
        let up = line(&[60, 62, 64, 65, 67, 69, 71, 72], 0.15);
        assert_eq!(numbers(&plan(Hand::Right, &up)), [1, 2, 3, 1, 2, 3, 4, 5]);
        let left_up = line(&[48, 50, 52, 53, 55, 57, 59, 60], 0.15);
        assert_eq!(
            numbers(&plan(Hand::Left, &left_up)),
            [5, 4, 3, 2, 1, 3, 2, 1]
        );
    }

    #[test]
    fn a_two_octave_scale_crosses_the_thumb_once_a_group_not_every_other_note() {
        // Parncutt's three-note rules see the hand's position change at each crossing; on
        // pairs alone, thumb and index taking turns (1 2 1 2 …) looked cheaper.
        let up = line(
            &[60, 62, 64, 65, 67, 69, 71, 72, 74, 76, 77, 79, 81, 83, 84],
            0.125,
        );
        let textbook = [1, 2, 3, 1, 2, 3, 4, 1, 2, 3, 1, 2, 3, 4, 5];
        assert_eq!(numbers(&plan(Hand::Right, &up)), textbook);
        let pairs_only = numbers(&plan_with(Hand::Right, &up, Rules::Simulated));
        assert_ne!(pairs_only, textbook);
    }

    #[test]
    fn the_thumb_passes_under_the_third_finger_by_a_fourth_in_a_passage_not_in_a_chord() {
        let note = |p: i64, onset_s: f64| PlanNote {
            key: Key::from_midi(p).unwrap(),
            onset_s,
            offset_s: onset_s + 0.12,
        };
        let (g, c) = (note(67, 0.0), note(72, 0.125));
        let under = ((Finger::Middle, &g), (Finger::Thumb, &c));
        // G to C, 3 then 1: C major's arpeggio, free of cost, and a crossing.
        assert_eq!(passage_cost(Hand::Right, under.0, under.1), 0.0);
        assert!(is_crossing(Hand::Right, under.0, under.1));
        // Parncutt's table calls it impractical: the planner's own rules charge it.
        let timing = Timing::between(&g, &c);
        let parncutt = step_cost(Hand::Right, (3, g.key), (1, c.key), timing, Rules::Physical);
        assert!(parncutt >= 10.0, "{parncutt}");
        // By a tritone it is beyond the passing reach as well.
        let f_sharp = note(66, 0.0);
        assert!(passage_cost(Hand::Right, (Finger::Middle, &f_sharp), (Finger::Thumb, &c)) > 0.0);
        // Struck together, the two are a chord with the thumb above the third finger: no
        // crossing on the way, and Parncutt's chord limits.
        let c_with_g = note(72, 0.0);
        let chord = ((Finger::Middle, &g), (Finger::Thumb, &c_with_g));
        assert!(!is_crossing(Hand::Right, chord.0, chord.1));
        assert!(passage_cost(Hand::Right, chord.0, chord.1) > 0.0);
        // The left hand is the mirror: C down to G, 3 then 1, is its crossing.
        let (c3, g2) = (note(48, 0.0), note(43, 0.125));
        let left = ((Finger::Middle, &c3), (Finger::Thumb, &g2));
        assert_eq!(passage_cost(Hand::Left, left.0, left.1), 0.0);
        assert!(is_crossing(Hand::Left, left.0, left.1));
        // The right hand going down from C to G with 3 then 1 crosses nothing.
        assert!(!is_crossing(Hand::Right, left.0, left.1));
    }

    #[test]
    fn chords_take_fingers_in_keyboard_order() {
        let chord: Vec<PlanNote> = [60u8, 64, 67]
            .iter()
            .map(|&p| PlanNote {
                key: Key::from_midi(p as i64).unwrap(),
                onset_s: 0.0,
                offset_s: 0.5,
            })
            .collect();
        assert_eq!(numbers(&plan(Hand::Right, &chord)), [1, 3, 5]);
        assert_eq!(numbers(&plan(Hand::Left, &chord)), [5, 3, 1]);
    }

    #[test]
    fn a_bass_note_held_under_an_arpeggio_keeps_its_finger() {
        // Für Elise's left hand as Cancino-Chacón played it (tests/fixtures/performances/,
        // 24.6–29.3 s): the E–D♯ turn this edition gives it, then A2 held while E3 and A3
        // follow, the A2 still down at A3.
        let note = |p: i64, onset_s: f64, offset_s: f64| PlanNote {
            key: Key::from_midi(p).unwrap(),
            onset_s,
            offset_s,
        };
        let notes = [
            note(64, 24.600, 24.659),
            note(76, 24.827, 24.871),
            note(75, 25.569, 25.819),
            note(76, 25.806, 25.917),
            note(75, 26.395, 26.602),
            note(76, 26.595, 26.807),
            note(45, 28.691, 29.317),
            note(52, 28.965, 29.319),
            note(57, 29.186, 29.295),
        ];
        let fingers = plan(Hand::Left, &notes);
        let found = crate::playability::check(Hand::Left, &notes, &fingers);
        assert_eq!(found.finger_on_two_keys, 0, "{fingers:?}");
        // The simulated pianist, looking back one chord only, gives A3 the held A2's finger
        // (and would let go of the A2 as that finger moves on).
        let simulated = plan_with(Hand::Left, &notes, Rules::Simulated);
        assert_eq!(simulated[8], simulated[6], "{simulated:?}");
    }

    #[test]
    fn fast_repeated_notes_change_finger_slow_ones_do_not() {
        let fast = plan(Hand::Right, &line(&[64, 64, 64, 64], 0.08));
        assert!(fast.windows(2).any(|w| w[0] != w[1]), "{fast:?}");
        let slow = plan(Hand::Right, &line(&[64, 64, 64], 0.6));
        assert!(slow.windows(2).all(|w| w[0] == w[1]), "{slow:?}");
    }
}
