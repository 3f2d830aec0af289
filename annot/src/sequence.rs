//! A Viterbi pass over one hand's notes: the geometric evidence of each note, plus what one
//! finger can do after another. A finger cannot leave one key and press another a few
//! frames later, and a hand playing up the keyboard does not step down its fingers unless the
//! thumb passes under (or a finger over it).
//!
//! States are the fingers of the hand with any evidence for the note; the emission is the
//! note's marginal probability of that finger; transitions add the costs below.

use data_schema::{Hand, Key};

/// A finger that pressed one key cannot press another this soon after, seconds.
const SAME_FINGER_S: f64 = 0.150;
/// Log cost of one finger on two different keys within [`SAME_FINGER_S`].
const SAME_FINGER_COST: f64 = 3.0;
/// Log cost of moving along the keyboard against the finger order without the thumb.
const AGAINST_ORDER_COST: f64 = 1.0;
/// Fingers below this marginal probability are not states.
const MIN_P: f64 = 0.01;

/// One note of a hand's sequence.
#[derive(Clone, Copy, Debug)]
pub struct SequenceNote {
    /// The key.
    pub key: Key,
    /// Onset, seconds.
    pub onset_s: f64,
    /// Marginal probability of each finger of this hand (thumb first).
    pub p: [f64; 5],
    /// The finger decided so far (0-based, thumb = 0).
    pub chosen: usize,
}

/// The log cost of finger `fb` on `b` after finger `fa` on `a`, in `hand`.
fn transition(hand: Hand, a: &SequenceNote, fa: usize, b: &SequenceNote, fb: usize) -> f64 {
    let gap = b.onset_s - a.onset_s;
    if a.key == b.key {
        return 0.0;
    }
    let mut cost = 0.0;
    if fa == fb && gap < SAME_FINGER_S {
        cost += SAME_FINGER_COST;
    }
    // Up the keyboard the right hand's finger number rises, the left hand's falls.
    let up = b.key > a.key;
    let finger_up = fb > fa;
    let in_order = match hand {
        Hand::Right => up == finger_up,
        Hand::Left => up != finger_up,
    };
    if fa != fb && !in_order && fa != 0 && fb != 0 {
        cost += AGAINST_ORDER_COST;
    }
    cost
}

/// The most likely fingers (0-based) of a hand's notes in onset order.
pub fn viterbi(hand: Hand, notes: &[SequenceNote]) -> Vec<usize> {
    if notes.is_empty() {
        return Vec::new();
    }
    let states = |n: &SequenceNote| -> Vec<usize> {
        (0..5)
            .filter(|&f| f == n.chosen || n.p[f] >= MIN_P)
            .collect()
    };
    let emission = |n: &SequenceNote, f: usize| n.p[f].max(1e-12).ln();
    let mut layers: Vec<Vec<(usize, f64, usize)>> = Vec::with_capacity(notes.len());
    layers.push(
        states(&notes[0])
            .into_iter()
            .map(|f| (f, emission(&notes[0], f), 0))
            .collect(),
    );
    for i in 1..notes.len() {
        let prev = &layers[i - 1];
        let layer = states(&notes[i])
            .into_iter()
            .map(|f| {
                let (back, score) = prev
                    .iter()
                    .enumerate()
                    .map(|(j, &(pf, s, _))| {
                        (j, s - transition(hand, &notes[i - 1], pf, &notes[i], f))
                    })
                    .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                    .expect("every layer has a state");
                (f, score + emission(&notes[i], f), back)
            })
            .collect();
        layers.push(layer);
    }
    let mut at = layers
        .last()
        .expect("non-empty")
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.1.total_cmp(&b.1.1).then(b.0.cmp(&a.0)))
        .map(|(j, _)| j)
        .expect("non-empty layer");
    let mut path = vec![0; notes.len()];
    for i in (0..notes.len()).rev() {
        let (f, _, back) = layers[i][at];
        path[i] = f;
        at = back;
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    fn note(key: i64, onset_s: f64, p: [f64; 5]) -> SequenceNote {
        let chosen = (0..5).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
        SequenceNote {
            key: Key::new(key).unwrap(),
            onset_s,
            p,
            chosen,
        }
    }

    #[test]
    fn a_finger_cannot_press_two_keys_in_a_few_frames() {
        // Fast notes a tone apart: the second looks slightly more like the index again, but
        // the index just pressed the first key; the middle finger is the reading that fits.
        let notes = [
            note(40, 0.0, [0.0, 0.95, 0.05, 0.0, 0.0]),
            note(42, 0.08, [0.0, 0.55, 0.45, 0.0, 0.0]),
        ];
        assert_eq!(viterbi(Hand::Right, &notes), vec![1, 2]);
        // Slow enough, the evidence stands.
        let slow = [
            notes[0],
            SequenceNote {
                onset_s: 0.5,
                ..notes[1]
            },
        ];
        assert_eq!(viterbi(Hand::Right, &slow), vec![1, 1]);
    }
}
