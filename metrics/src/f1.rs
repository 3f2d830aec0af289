//! Precision, recall and F1 of detected key presses against the sounding notes, at three
//! levels: summed over frames, averaged over frames (RoboPianist's), and per note.

use crate::frames::{Channel, ChannelMasks, Detail, KeyFrames, ScoredNote};
use data_schema::units::FrameRate;
use data_schema::{FingeringCode, Hand, PerHand};

/// How detections are compared with notes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Level {
    /// Per frame, detected key set against sounding key set; true and false positives and
    /// negatives summed over all frames. Frames where nothing sounds and nothing is detected
    /// add nothing: they are not free wins.
    Frame,
    /// Per-frame precision, recall and F1, averaged over frames, as RoboPianist's benchmark
    /// reports them (scikit-learn's binary scores with zero_division = 1). Silent frames with
    /// no detection count as perfect frames, so this is higher than `Frame` on sparse music.
    FrameMean,
    /// Per note: a note is recalled if its key is detected during [onset − 50 ms, offset]; a
    /// detected press (a run of pressed frames) is correct if it overlaps such a window of a
    /// note of its key.
    Note,
}

/// What must agree for a detection to count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Match {
    /// The key, by any finger (the paper's "key-only").
    Key,
    /// The key and the annotated finger. Notes without an annotated finger are left out.
    KeyFinger,
}

/// Which notes and detections are scored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// All of them.
    Both,
    /// Those of one hand (notes of unknown hand are left out).
    Hand(Hand),
}

/// How far before a note's onset a detection still recalls it (capture lags and leads).
pub const NOTE_LEAD_S: f64 = 0.050;

/// Sums from which precision, recall and F1 follow; they add over frames and pieces.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Tally {
    /// Detections that are right (frames × keys, or presses).
    pub tp_detected: u64,
    /// Detections that are wrong.
    pub fp: u64,
    /// Ground truth that was found (frames × keys, or notes).
    pub tp_truth: u64,
    /// Ground truth that was missed.
    pub fn_: u64,
    /// Frames scored (for the frame-mean level).
    pub frames: u64,
    /// Sums of per-frame precision, recall, F1 (for the frame-mean level).
    pub frame_sums: [f64; 3],
}

/// Precision, recall and F1.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Prf {
    /// Right detections / all detections.
    pub precision: f64,
    /// Found ground truth / all ground truth.
    pub recall: f64,
    /// Harmonic mean of the two.
    pub f1: f64,
}

impl Tally {
    /// Adds `other` into `self`.
    pub fn add(&mut self, other: &Tally) {
        self.tp_detected += other.tp_detected;
        self.fp += other.fp;
        self.tp_truth += other.tp_truth;
        self.fn_ += other.fn_;
        self.frames += other.frames;
        for (a, b) in self.frame_sums.iter_mut().zip(other.frame_sums) {
            *a += b;
        }
    }

    /// The scores at `level`. With nothing to score, a ratio is 0 (`NaN` would poison means).
    pub fn prf(&self, level: Level) -> Prf {
        if level == Level::FrameMean {
            let n = self.frames.max(1) as f64;
            return Prf {
                precision: self.frame_sums[0] / n,
                recall: self.frame_sums[1] / n,
                f1: self.frame_sums[2] / n,
            };
        }
        let ratio = |a: u64, b: u64| {
            if a + b == 0 {
                0.0
            } else {
                a as f64 / (a + b) as f64
            }
        };
        let (precision, recall) = (
            ratio(self.tp_detected, self.fp),
            ratio(self.tp_truth, self.fn_),
        );
        let f1 = if precision + recall == 0.0 {
            0.0
        } else {
            2.0 * precision * recall / (precision + recall)
        };
        Prf {
            precision,
            recall,
            f1,
        }
    }
}

impl Match {
    /// What the key frames must record for this matching.
    pub fn detail(self) -> Detail {
        match self {
            Match::Key => Detail::Hands,
            Match::KeyFinger => Detail::Fingers,
        }
    }
}

impl Scope {
    /// One hand's scope, or both hands' for `None` (as [`PerHand::from_fn`] asks).
    pub fn of(hand: Option<Hand>) -> Scope {
        hand.map_or(Scope::Both, Scope::Hand)
    }

    /// The channels compared for this scope under `matching`: one for key matching, one per
    /// finger for key-and-finger matching.
    fn channels(self, matching: Match) -> Vec<Channel> {
        let codes = match (matching, self) {
            (Match::Key, Scope::Both) => return vec![Channel::Any],
            (Match::Key, Scope::Hand(h)) => return vec![Channel::Hand(h)],
            (Match::KeyFinger, Scope::Both) => 1..=10,
            (Match::KeyFinger, Scope::Hand(Hand::Left)) => 1..=5,
            (Match::KeyFinger, Scope::Hand(Hand::Right)) => 6..=10,
        };
        codes
            .filter_map(|c| FingeringCode::new(c).map(Channel::Code))
            .collect()
    }
}

/// `frames`' masks of `channel`. Evaluations build their frames with [`Match::detail`], which
/// records every channel that matching reads.
fn masks(frames: &KeyFrames, channel: Channel) -> ChannelMasks<'_> {
    frames
        .masks(channel)
        .expect("key frames are built with the detail their matching needs")
}

/// Scores the frame and frame-mean levels: `detected` against `sounding`, frame by frame, for
/// each hand and both.
///
/// # Panics
/// With key-and-finger matching, if either was built without [`Detail::Fingers`] (build both
/// with [`Match::detail`]).
pub fn frame_tallies(
    detected: &KeyFrames,
    sounding: &KeyFrames,
    matching: Match,
) -> PerHand<Tally> {
    PerHand::from_fn(|hand| {
        let scope = Scope::of(hand);
        let pairs: Vec<_> = scope
            .channels(matching)
            .into_iter()
            .map(|c| (masks(detected, c), masks(sounding, c)))
            .collect();
        let mut tally = Tally::default();
        let n = detected.len().min(sounding.len());
        for f in 0..n {
            let (mut tp, mut fp, mut fn_) = (0u64, 0u64, 0u64);
            for (d, s) in &pairs {
                let (dm, sm) = (d.get(f), s.get(f));
                tp += u64::from((dm & sm).count_ones());
                fp += u64::from((dm & !sm).count_ones());
                fn_ += u64::from((sm & !dm).count_ones());
            }
            tally.tp_detected += tp;
            tally.fp += fp;
            tally.fn_ += fn_;
            // scikit-learn's binary scores with zero_division = 1.
            let ratio = |a: u64, b: u64| {
                if a + b == 0 {
                    1.0
                } else {
                    a as f64 / (a + b) as f64
                }
            };
            let f1 = if 2 * tp + fp + fn_ == 0 {
                1.0
            } else {
                2.0 * tp as f64 / (2 * tp + fp + fn_) as f64
            };
            tally.frame_sums[0] += ratio(tp, fp);
            tally.frame_sums[1] += ratio(tp, fn_);
            tally.frame_sums[2] += f1;
        }
        tally.tp_truth = tally.tp_detected;
        tally.frames = n as u64;
        tally
    })
}

/// Which detection channel a note is looked for in, for `scope` and `matching`; `None` when the
/// note is not scored there.
fn note_channel(note: &ScoredNote, scope: Scope, matching: Match) -> Option<Channel> {
    if let Scope::Hand(h) = scope
        && note.owner() != Some(h)
    {
        return None;
    }
    match matching {
        Match::Key => Some(match scope {
            Scope::Both => Channel::Any,
            Scope::Hand(h) => Channel::Hand(h),
        }),
        Match::KeyFinger => note.code.filter(|c| c.get() > 0).map(Channel::Code),
    }
}

/// Scores the note level.
///
/// # Panics
/// With key-and-finger matching, if `detected` was built without [`Detail::Fingers`].
pub fn note_tally(
    detected: &KeyFrames,
    notes: &[ScoredNote],
    fps: FrameRate,
    scope: Scope,
    matching: Match,
) -> Tally {
    let n = detected.len();
    let mut tally = Tally::default();
    for channel in scope.channels(matching) {
        let pressed = masks(detected, channel);
        // Frames inside the window of some note of each key, for judging presses.
        let mut windows = vec![0u128; n];
        for note in notes
            .iter()
            .filter(|note| note_channel(note, scope, matching) == Some(channel))
        {
            let bit = 1u128 << note.key.index();
            let lead = ScoredNote {
                onset_s: note.onset_s - NOTE_LEAD_S,
                ..*note
            };
            let range = lead.frames(fps, n);
            // A window always holds at least the onset frame, however short the note.
            let range = range.start..range.end.max((range.start + 1).min(n));
            let recalled = range.clone().any(|f| pressed.get(f) & bit != 0);
            if recalled {
                tally.tp_truth += 1;
            } else {
                tally.fn_ += 1;
            }
            for w in &mut windows[range] {
                *w |= bit;
            }
        }
        // Presses: maximal runs of a key's bit; each is right if any of its frames is in a window.
        let mut open = 0u128; // keys in a run
        let mut hit = 0u128; // runs (by key) that touched a window so far
        // A frame with nothing pressed after the last one ends the runs still open.
        let frames = windows
            .iter()
            .enumerate()
            .map(|(f, &w)| (pressed.get(f), w));
        for (now, window) in frames.chain([(0, 0)]) {
            let ended = open & !now;
            tally.tp_detected += u64::from((ended & hit).count_ones());
            tally.fp += u64::from((ended & !hit).count_ones());
            hit &= !ended;
            open = now;
            hit |= now & window;
        }
    }
    tally
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::{Finger, Key};

    /// Frames holding the listed keys, each with its hand and finger.
    fn frames(list: &[&[(&str, Hand, Finger)]]) -> KeyFrames {
        let mut frames = KeyFrames::new(list.len(), Detail::Fingers);
        for (f, keys) in list.iter().enumerate() {
            for &(name, hand, finger) in *keys {
                frames.add(
                    f..f + 1,
                    name.parse::<Key>().unwrap(),
                    Some(hand),
                    Some(FingeringCode::of(hand, finger)),
                );
            }
        }
        frames
    }

    /// Four frames worked by hand.
    ///
    /// | frame | sounding                 | detected                  |
    /// |-------|--------------------------|---------------------------|
    /// | 0     | –                        | –                         |
    /// | 1     | C4 (R1)                  | C4 (R1)                   |
    /// | 2     | C4 (R1), E2 (L5)         | C4 (R2), D2 (L4)          |
    /// | 3     | E2 (L5)                  | –                         |
    ///
    /// Key matching, both hands: TP = 1 + 1 = 2 (C4, C4); FP = 1 (D2); FN = 2 (E2, E2).
    /// Key-and-finger: frame 2's C4 is pressed by R2, not R1: TP 1, FP 2, FN 3.
    #[test]
    fn frame_counts_match_a_worked_example() {
        use Finger::*;
        use Hand::*;
        let sounding = frames(&[
            &[],
            &[("C4", Right, Thumb)],
            &[("C4", Right, Thumb), ("E2", Left, Pinky)],
            &[("E2", Left, Pinky)],
        ]);
        let detected = frames(&[
            &[],
            &[("C4", Right, Thumb)],
            &[("C4", Right, Index), ("D2", Left, Ring)],
            &[],
        ]);
        let PerHand {
            both: t,
            left,
            right,
        } = frame_tallies(&detected, &sounding, Match::Key);
        assert_eq!((t.tp_detected, t.fp, t.fn_), (2, 1, 2));
        let prf = t.prf(Level::Frame);
        assert!((prf.precision - 2.0 / 3.0).abs() < 1e-12 && (prf.recall - 0.5).abs() < 1e-12);
        assert!((prf.f1 - 4.0 / 7.0).abs() < 1e-12);
        let t = frame_tallies(&detected, &sounding, Match::KeyFinger).both;
        assert_eq!((t.tp_detected, t.fp, t.fn_), (1, 2, 3));
        assert_eq!((right.tp_detected, right.fp, right.fn_), (2, 0, 0));
        assert_eq!((left.tp_detected, left.fp, left.fn_), (0, 1, 2));
        // Frame-mean: frame 0 is a "free" 1.0; frame 1 is 1.0; frame 2: P 1/2, R 1/2, F1 1/2;
        // frame 3: P 1 (nothing detected), R 0, F1 0.
        let mean = frame_tallies(&detected, &sounding, Match::Key)
            .both
            .prf(Level::FrameMean);
        assert!((mean.precision - 3.5 / 4.0).abs() < 1e-12);
        assert!((mean.recall - 2.5 / 4.0).abs() < 1e-12);
        assert!((mean.f1 - 2.5 / 4.0).abs() < 1e-12);
    }

    #[test]
    fn note_level_recalls_within_the_lead_window_and_judges_runs() {
        let fps = FrameRate::new(10, 1).unwrap(); // 10 fps: frame f at f/10 s
        let c4 = Key::C4;
        let note = |onset: f64, offset: f64| ScoredNote {
            key: c4,
            onset_s: onset,
            offset_s: offset,
            hand: Some(Hand::Right),
            code: None,
        };
        // Notes at 0.5–0.8 s (frames 5..8, window from 0.45 s = frame 5) and 1.5–1.6 s (frame 15).
        let notes = [note(0.5, 0.8), note(1.5, 1.6)];
        let mut detected = KeyFrames::new(20, Detail::Hands);
        detected.add(6..9, c4, Some(Hand::Right), None); // overlaps the first note: a right press, recalls it
        detected.add(11..13, c4, Some(Hand::Right), None); // touches no note: a wrong press
        let t = note_tally(&detected, &notes, fps, Scope::Both, Match::Key);
        assert_eq!((t.tp_detected, t.fp, t.tp_truth, t.fn_), (1, 1, 1, 1));
        let prf = t.prf(Level::Note);
        assert_eq!((prf.precision, prf.recall), (0.5, 0.5));
    }
}
