//! Per-frame key states: which keys sound (from the notes) and which the fingertips press
//! (from the motion), each as 128-bit masks by hand and by finger.

use crate::contact::{ContactGeometry, Thresholds};
use data_schema::tables::motion::Motion;
use data_schema::units::FrameRate;
use data_schema::{Finger, FingeringCode, Hand, Joint, Key};

/// The keys down in one frame. Bit `k` of a mask is key `k`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameKeys {
    /// Down, by anyone.
    pub any: u128,
    /// Down, by each hand (`Hand::index`); keys whose hand is unknown are only in `any`.
    pub hand: [u128; 2],
    /// Down, by each fingering code 1..=10 (index `code − 1`); keys whose finger is unknown
    /// are only in `any` and `hand`.
    pub code: [u128; 10],
}

impl FrameKeys {
    /// Marks `key` down, held by `hand` with `code` where known.
    pub fn add(&mut self, key: Key, hand: Option<Hand>, code: Option<FingeringCode>) {
        let bit = 1u128 << key.index();
        self.any |= bit;
        let hand = code.and_then(FingeringCode::hand).or(hand);
        if let Some(h) = hand {
            self.hand[h.index()] |= bit;
        }
        if let Some(c) = code.filter(|c| c.get() > 0) {
            self.code[usize::from(c.get()) - 1] |= bit;
        }
    }
}

/// A note as the scorer needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScoredNote {
    /// The key.
    pub key: Key,
    /// Key-down time, seconds.
    pub onset_s: f64,
    /// Key-up time, seconds.
    pub offset_s: f64,
    /// The hand, from the fingering or the notes table, if known.
    pub hand: Option<Hand>,
    /// The annotated finger, if known.
    pub code: Option<FingeringCode>,
}

impl ScoredNote {
    /// The hand that plays it: the fingering's if known, else the notes table's.
    pub fn owner(&self) -> Option<Hand> {
        self.code.and_then(FingeringCode::hand).or(self.hand)
    }

    /// Frames `start..end` during which the note sounds: those sampled at or after the onset
    /// and before the offset, within `0..n_frames`.
    pub fn frames(&self, fps: FrameRate, n_frames: usize) -> std::ops::Range<usize> {
        let at = |t: f64| (fps.frame_at_or_after(t) as usize).min(n_frames);
        at(self.onset_s)..at(self.offset_s)
    }
}

/// The keys sounding in each of `n_frames` frames.
pub fn sounding(notes: &[ScoredNote], fps: FrameRate, n_frames: usize) -> Vec<FrameKeys> {
    let mut frames = vec![FrameKeys::default(); n_frames];
    for note in notes {
        for f in note.frames(fps, n_frames) {
            frames[f].add(note.key, note.hand, note.code);
        }
    }
    frames
}

/// The keys the fingertips of `motion` press in each frame. A motion without fingertips
/// presses nothing.
pub fn detected(
    motion: &Motion,
    geometry: &ContactGeometry,
    thresholds: &Thresholds,
) -> Vec<FrameKeys> {
    let mut frames = vec![FrameKeys::default(); motion.n_frames()];
    for hand in Hand::BOTH {
        for finger in Finger::ALL {
            let Some(slot) = motion.slot(Joint::tip(finger)) else {
                continue;
            };
            let code = FingeringCode::of(hand, finger);
            let mut last = None;
            for (f, keys) in frames.iter_mut().enumerate() {
                let tip = motion.frame(hand, f)[slot];
                if let Some(key) = geometry.pressed_key_near(tip, thresholds, &mut last) {
                    keys.add(key, Some(hand), Some(code));
                }
            }
        }
    }
    frames
}
