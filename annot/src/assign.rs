//! Simultaneous notes, decided together: one fingertip presses one key, and within a hand the
//! fingers lie in order along the keyboard (thumb lowest in the right hand, highest in the
//! left) except in a crossing, which costs extra rather than being forbidden.
//!
//! Every assignment of the group's candidate tips is enumerated and weighed by its likelihood;
//! a note's marginal over the assignments is its distribution, the best assignment its choice.

use data_schema::{FingeringCode, Hand, Key};

/// Notes whose onsets lie within this of the group's first onset are one chord, seconds.
pub const CHORD_S: f64 = 0.035;
/// Candidates per note: tips beyond the first few never win.
const CANDIDATES: usize = 4;
/// Fewer candidates for large groups keep the enumeration small (4^6 = 4096).
const LARGE_GROUP: usize = 6;
/// Log-likelihood cost of two fingers of one hand out of keyboard order within a chord.
const CROSSING_COST: f64 = 4.0;

/// One note of a group: its key and its distribution over the ten tips (`code − 1`).
#[derive(Clone, Copy, Debug)]
pub struct GroupNote {
    /// The key.
    pub key: Key,
    /// Probabilities by tip.
    pub p: [f64; 10],
}

/// What the group decided for one note.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// Marginal probability by tip.
    pub marginal: [f64; 10],
    /// The tip of the best joint assignment.
    pub chosen: FingeringCode,
}

/// Whether two tips of one hand on keys `a` < `b` are out of keyboard order.
fn crossed(tip_a: usize, key_a: Key, tip_b: usize, key_b: Key) -> bool {
    let (ca, cb) = (FingeringCode::of_tip(tip_a), FingeringCode::of_tip(tip_b));
    if ca.hand() != cb.hand() || key_a == key_b {
        return false;
    }
    let (low, high) = if key_a < key_b {
        (tip_a, tip_b)
    } else {
        (tip_b, tip_a)
    };
    match ca.hand() {
        Some(Hand::Right) => low > high,
        _ => low < high,
    }
}

/// Decides a group of simultaneous notes jointly.
pub fn decide(group: &[GroupNote]) -> Vec<Decision> {
    let per_note = if group.len() > LARGE_GROUP {
        2
    } else {
        CANDIDATES
    };
    let candidates: Vec<Vec<usize>> = group
        .iter()
        .map(|n| {
            let mut order: Vec<usize> = (0..10).collect();
            order.sort_by(|&a, &b| n.p[b].total_cmp(&n.p[a]).then(a.cmp(&b)));
            order.truncate(per_note);
            order
        })
        .collect();
    let mut marginal = vec![[0.0f64; 10]; group.len()];
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut current = Vec::with_capacity(group.len());
    enumerate(
        group,
        &candidates,
        &mut current,
        0.0,
        &mut marginal,
        &mut best,
    );
    let (_, best) = best.expect("every note has candidates");
    let total: f64 = marginal[0].iter().sum();
    marginal
        .into_iter()
        .zip(best)
        .map(|(mut m, chosen)| {
            if total > 0.0 {
                for v in &mut m {
                    *v /= total;
                }
            }
            Decision {
                marginal: m,
                chosen: FingeringCode::of_tip(chosen),
            }
        })
        .collect()
}

/// Depth-first over assignments of distinct tips; `log_w` is the log weight so far.
fn enumerate(
    group: &[GroupNote],
    candidates: &[Vec<usize>],
    current: &mut Vec<usize>,
    log_w: f64,
    marginal: &mut [[f64; 10]],
    best: &mut Option<(f64, Vec<usize>)>,
) {
    let i = current.len();
    if i == group.len() {
        let w = log_w.exp();
        for (m, &tip) in marginal.iter_mut().zip(current.iter()) {
            m[tip] += w;
        }
        if best.as_ref().is_none_or(|(b, _)| log_w > *b) {
            *best = Some((log_w, current.clone()));
        }
        return;
    }
    for &tip in &candidates[i] {
        if current.contains(&tip) {
            continue;
        }
        let p = group[i].p[tip].max(1e-300);
        let crossings = current
            .iter()
            .enumerate()
            .filter(|&(j, &other)| crossed(other, group[j].key, tip, group[i].key))
            .count();
        current.push(tip);
        enumerate(
            group,
            candidates,
            current,
            log_w + p.ln() - CROSSING_COST * crossings as f64,
            marginal,
            best,
        );
        current.pop();
    }
    // A group with more notes than distinct candidates: a note may share its best tip (two
    // keys under one finger, a thumb on two white keys) rather than leave the group undecided.
    if current.len() == i && candidates[i].iter().all(|t| current.contains(t)) {
        let tip = candidates[i][0];
        current.push(tip);
        enumerate(
            group,
            candidates,
            current,
            log_w + group[i].p[tip].max(1e-300).ln() - CROSSING_COST,
            marginal,
            best,
        );
        current.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn note(key: i64, best: &[(usize, f64)]) -> GroupNote {
        let mut p = [1e-6; 10];
        for &(tip, v) in best {
            p[tip] = v;
        }
        GroupNote {
            key: Key::new(key).unwrap(),
            p,
        }
    }

    #[test]
    fn two_notes_wanting_one_tip_share_the_tips_out() {
        // Both notes prefer right index (code 7 = index 6); the second also fits right middle.
        let group = [
            note(40, &[(6, 0.9), (5, 0.1)]),
            note(42, &[(6, 0.6), (7, 0.4)]),
        ];
        let d = decide(&group);
        assert_eq!(d[0].chosen.get(), 7);
        assert_eq!(d[1].chosen.get(), 8);
        assert!(d[1].marginal[7] > d[1].marginal[6], "{:?}", d[1].marginal);
    }

    #[test]
    fn fingers_out_of_order_cost_a_crossing() {
        // Right thumb (code 6) on the higher key and index (7) on the lower is a crossing:
        // equally likely tips resolve to keyboard order.
        let group = [
            note(40, &[(5, 0.5), (6, 0.5)]),
            note(44, &[(5, 0.5), (6, 0.5)]),
        ];
        let d = decide(&group);
        assert_eq!((d[0].chosen.get(), d[1].chosen.get()), (6, 7));
        // Left hand: pinky (code 5) lowest.
        let group = [
            note(20, &[(4, 0.5), (3, 0.5)]),
            note(24, &[(4, 0.5), (3, 0.5)]),
        ];
        let d = decide(&group);
        assert_eq!((d[0].chosen.get(), d[1].chosen.get()), (5, 4));
    }
}
