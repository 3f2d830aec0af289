//! Per-frame key states: which keys sound (from the notes) and which the fingertips press
//! (from the motion), as 128-bit masks by hand and, when finger matching asks, by finger.

use crate::contact::{ContactGeometry, Thresholds};
use data_schema::tables::motion::Motion;
use data_schema::units::FrameRate;
use data_schema::{Finger, FingeringCode, Hand, Joint, Key};

/// How finely a [`KeyFrames`] records who holds a key. The per-finger masks are ten times the
/// memory and the work of the rest, and only key-and-finger matching reads them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Detail {
    /// By key, and by hand where known.
    Hands,
    /// Also by fingering code.
    Fingers,
}

/// One of the masks a frame has. Bit `k` of a mask is key `k`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Keys down, by anyone.
    Any,
    /// Keys down by this hand; keys whose hand is unknown are only in [`Channel::Any`].
    Hand(Hand),
    /// Keys down by this finger (code 1..=10); keys whose finger is unknown are only in
    /// [`Channel::Any`] and [`Channel::Hand`]. Recorded only with [`Detail::Fingers`].
    Code(FingeringCode),
}

/// The keys down in each frame of a piece, one mask per [`Channel`] and frame, stored channel
/// by channel so that scoring one channel reads one contiguous slice.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyFrames {
    any: Vec<u128>,
    hand: [Vec<u128>; 2],
    /// `[frame][code − 1]`, with [`Detail::Fingers`] only.
    code: Option<Vec<[u128; 10]>>,
}

impl KeyFrames {
    /// `n_frames` frames with no key down.
    pub fn new(n_frames: usize, detail: Detail) -> KeyFrames {
        KeyFrames {
            any: vec![0; n_frames],
            hand: [vec![0; n_frames], vec![0; n_frames]],
            code: (detail == Detail::Fingers).then(|| vec![[0; 10]; n_frames]),
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.any.len()
    }

    /// Marks `key` down in `frames`, held by `hand` with `code` where known (a code's own hand
    /// wins over `hand`).
    pub fn add(
        &mut self,
        frames: std::ops::Range<usize>,
        key: Key,
        hand: Option<Hand>,
        code: Option<FingeringCode>,
    ) {
        let bit = 1u128 << key.index();
        for m in &mut self.any[frames.clone()] {
            *m |= bit;
        }
        if let Some(h) = code.and_then(FingeringCode::hand).or(hand) {
            for m in &mut self.hand[h.index()][frames.clone()] {
                *m |= bit;
            }
        }
        if let (Some(codes), Some(c)) = (&mut self.code, code.filter(|c| c.get() > 0)) {
            for m in &mut codes[frames] {
                m[usize::from(c.get()) - 1] |= bit;
            }
        }
    }

    /// The `channel` masks of every frame, or `None` for a finger's channel when fingers were
    /// not recorded.
    pub fn masks(&self, channel: Channel) -> Option<ChannelMasks<'_>> {
        Some(match channel {
            Channel::Any => ChannelMasks::Plain(&self.any),
            Channel::Hand(h) => ChannelMasks::Plain(&self.hand[h.index()]),
            Channel::Code(c) => {
                ChannelMasks::Code(self.code.as_deref()?, usize::from(c.get()).checked_sub(1)?)
            }
        })
    }
}

/// One channel's masks over a piece's frames.
#[derive(Clone, Copy, Debug)]
pub enum ChannelMasks<'a> {
    /// Stored as one slice.
    Plain(&'a [u128]),
    /// One code of the per-finger masks.
    Code(&'a [[u128; 10]], usize),
}

impl ChannelMasks<'_> {
    /// The mask of `frame`.
    pub fn get(&self, frame: usize) -> u128 {
        match *self {
            ChannelMasks::Plain(m) => m[frame],
            ChannelMasks::Code(m, c) => m[frame][c],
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
pub fn sounding(
    notes: &[ScoredNote],
    fps: FrameRate,
    n_frames: usize,
    detail: Detail,
) -> KeyFrames {
    let mut frames = KeyFrames::new(n_frames, detail);
    for note in notes {
        frames.add(note.frames(fps, n_frames), note.key, note.hand, note.code);
    }
    frames
}

/// The keys the fingertips of `motion` press in each frame. A motion without fingertips
/// presses nothing.
pub fn detected(
    motion: &Motion,
    geometry: &ContactGeometry,
    thresholds: &Thresholds,
    detail: Detail,
) -> KeyFrames {
    let n = motion.n_frames();
    let mut frames = KeyFrames::new(n, detail);
    let tips: Vec<(usize, Finger)> = Finger::ALL
        .into_iter()
        .filter_map(|finger| Some((motion.slot(Joint::tip(finger))?, finger)))
        .collect();
    let stride = motion.joints().len();
    for hand in Hand::BOTH {
        let positions = motion.positions(hand);
        let held = &mut frames.hand[hand.index()];
        // The key each tip was last over: tried first, since a tip stays over one key for
        // many frames.
        let mut last = [None; 5];
        for (f, keys) in held.iter_mut().enumerate() {
            let frame = &positions[f * stride..(f + 1) * stride];
            for (&(slot, finger), last) in tips.iter().zip(&mut last) {
                if let Some(key) = geometry.pressed_key_near(frame[slot], thresholds, last) {
                    let bit = 1u128 << key.index();
                    *keys |= bit;
                    if let Some(codes) = &mut frames.code {
                        codes[f][usize::from(FingeringCode::of(hand, finger).get()) - 1] |= bit;
                    }
                }
            }
        }
    }
    let [left, right] = &frames.hand;
    for ((any, l), r) in frames.any.iter_mut().zip(left).zip(right) {
        *any = l | r;
    }
    frames
}
