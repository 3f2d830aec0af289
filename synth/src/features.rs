//! What the learned stages read of the music, per hand and frame, beside the fingertips.
//!
//! Two groups, both computed here and only here, so that the windows a network is trained on
//! (`tipiano synth windows`) and the windows it later runs on are the same numbers:
//!
//! - **fingering** ([`FINGERING_WIDTH`] values): per finger, thumb first — pressing (0/1), on a
//!   black key (0/1), seconds to its next press and since its last one (each clipped at
//!   [`HORIZON_S`]). The paper conditions on the fingering matrix F (T × 88); per hand, which
//!   finger presses and when is that matrix, and where it presses is already in the Stage-1
//!   fingertips.
//! - **context** ([`CONTEXT_WIDTH`] values): the MIDI around the frame. The paper uses 512-d
//!   Aria embeddings of the MIDI, which cannot be had here; these are built from the notes
//!   themselves (see [`CONTEXT_NAMES`]). A user with such embeddings hands them over as a
//!   Parquet file (`--embeddings`, [`data_schema::tables::embeddings`]): their values follow
//!   these in every frame's context ([`crate::inputs::Context`]), for training and synthesis
//!   alike, and networks trained on them take the wider context.

use crate::stage1::{Press, PressSpan};
use data_schema::Hand;
use data_schema::units::FrameRate;

/// Values per frame in the fingering group.
pub const FINGERING_WIDTH: usize = 20;
/// Values per frame in the notes-built context.
pub const CONTEXT_WIDTH: usize = 12;
/// Times to and since a press are clipped here, seconds: beyond it a finger is simply free.
pub const HORIZON_S: f32 = 1.0;

/// The names of the context values, in order (model cards list them).
pub const CONTEXT_NAMES: [&str; CONTEXT_WIDTH] = [
    "sounding notes of the hand / 5",
    "onsets of the hand within ±0.25 s / 5",
    "onsets of the hand within ±1 s / 10",
    "mean velocity of the hand's sounding notes / 127",
    "sustain pedal down (0/1)",
    "seconds to the hand's next onset (clipped at 1)",
    "seconds since the hand's last onset (clipped at 1)",
    "sounding notes of the other hand / 5",
    "onsets of the other hand within ±1 s / 10",
    "mean key of the hand's sounding notes / 88 (0 when none)",
    "key span of the hand's sounding notes / 24",
    "an onset of the hand in this frame (0/1)",
];

/// The names of the fingering values, in order.
pub fn fingering_names() -> Vec<String> {
    let per_finger = [
        "pressing (0/1)",
        "on a black key (0/1)",
        "seconds to its next press (clipped at 1)",
        "seconds since its last press (clipped at 1)",
    ];
    per_finger
        .iter()
        .flat_map(|what| (1..=5).map(move |f| format!("finger {f}: {what}")))
        .collect()
}

/// Per frame, which fingers press: the frames the masking holds.
pub fn press_mask(spans: &[Vec<PressSpan>; 5], n_frames: usize) -> Vec<[bool; 5]> {
    let mut mask = vec![[false; 5]; n_frames];
    for (f, list) in spans.iter().enumerate() {
        for s in list {
            for m in &mut mask[s.on..s.off] {
                m[f] = true;
            }
        }
    }
    mask
}

/// The fingering group of one hand, from its press spans.
pub fn fingering(
    spans: &[Vec<PressSpan>; 5],
    fps: FrameRate,
    n_frames: usize,
) -> Vec<[f32; FINGERING_WIDTH]> {
    let dt = 1.0 / fps.fps() as f32;
    let mut out = vec![[0.0f32; FINGERING_WIDTH]; n_frames];
    for (f, list) in spans.iter().enumerate() {
        let mut next = 0; // first span with off > t
        for (t, row) in out.iter_mut().enumerate() {
            while next < list.len() && list[next].off <= t {
                next += 1;
            }
            let (to_next, since_last) = match list.get(next) {
                Some(s) if s.on <= t => {
                    row[f] = 1.0;
                    row[5 + f] = f32::from(u8::from(s.key.is_black()));
                    (0.0, 0.0)
                }
                upcoming => {
                    let to = upcoming.map_or(HORIZON_S, |s| (s.on - t) as f32 * dt);
                    let since = next
                        .checked_sub(1)
                        .map_or(HORIZON_S, |i| (t + 1 - list[i].off) as f32 * dt);
                    (to.min(HORIZON_S), since.min(HORIZON_S))
                }
            };
            row[10 + f] = to_next;
            row[15 + f] = since_last;
        }
    }
    out
}

/// The notes-built context of `hand`: `presses` are the piece's notes with their fingering
/// (both hands), `pedal` its sustain events `(time_s, value)` in time order.
pub fn context(
    hand: Hand,
    presses: &[Press],
    pedal: &[(f64, u8)],
    fps: FrameRate,
    n_frames: usize,
) -> Vec<[f32; CONTEXT_WIDTH]> {
    let frame_of = |t: f64| (fps.frame_at_or_after(t) as usize).min(n_frames);
    let of_hand = |h: Hand| {
        presses
            .iter()
            .filter(move |p| p.code.assignment().map(|(ph, _)| ph) == Some(h))
    };
    let per_s = fps.fps();
    let window = |seconds: f64| (seconds * per_s).round() as usize;
    // Onsets per frame, and per-frame sums over sounding notes, by a difference array each.
    let mut onsets = [vec![0u32; n_frames + 1], vec![0u32; n_frames + 1]];
    let mut sounding = [vec![0i32; n_frames + 1], vec![0i32; n_frames + 1]];
    let mut velocity = vec![0i64; n_frames + 1];
    let mut key_sum = vec![0i64; n_frames + 1];
    for h in Hand::BOTH {
        let mine = h == hand;
        for p in of_hand(h) {
            let (on, off) = (frame_of(p.onset_s), frame_of(p.offset_s));
            if on < n_frames {
                onsets[usize::from(mine)][on] += 1;
            }
            if on >= off {
                continue;
            }
            let s = &mut sounding[usize::from(mine)];
            s[on] += 1;
            s[off] -= 1;
            if mine {
                velocity[on] += i64::from(p.velocity);
                velocity[off] -= i64::from(p.velocity);
                key_sum[on] += p.key.index() as i64;
                key_sum[off] -= p.key.index() as i64;
            }
        }
    }
    let running = |d: &[i64]| -> Vec<i64> {
        d.iter()
            .scan(0i64, |acc, v| {
                *acc += v;
                Some(*acc)
            })
            .collect()
    };
    let count = |d: &[i32]| running(&d.iter().map(|&v| i64::from(v)).collect::<Vec<_>>());
    let (mine_sounding, other_sounding) = (count(&sounding[1]), count(&sounding[0]));
    let (velocity, key_sum) = (running(&velocity), running(&key_sum));
    let prefix = |o: &[u32]| -> Vec<u32> {
        std::iter::once(0)
            .chain(o.iter().scan(0u32, |acc, v| {
                *acc += v;
                Some(*acc)
            }))
            .collect()
    };
    let (mine_onsets, other_onsets) = (prefix(&onsets[1]), prefix(&onsets[0]));
    let within = |p: &[u32], t: usize, r: usize| {
        let (a, b) = (t.saturating_sub(r), (t + r + 1).min(n_frames));
        (p[b] - p[a]) as f32
    };
    // Key span needs the lowest and highest sounding key: per frame from the hand's notes.
    let mut low = vec![u8::MAX; n_frames];
    let mut high = vec![0u8; n_frames];
    for p in of_hand(hand) {
        let (on, off) = (frame_of(p.onset_s), frame_of(p.offset_s));
        for t in on..off {
            low[t] = low[t].min(p.key.index() as u8);
            high[t] = high[t].max(p.key.index() as u8);
        }
    }
    let onset_frames: Vec<usize> = {
        let mut v: Vec<usize> = (0..n_frames).filter(|&t| onsets[1][t] > 0).collect();
        v.dedup();
        v
    };
    let dt = 1.0 / per_s as f32;
    let pedal_at = {
        let mut down = vec![0.0f32; n_frames];
        let mut state = 0.0;
        let mut events = pedal.iter().peekable();
        for (t, d) in down.iter_mut().enumerate() {
            let time = t as f64 / per_s;
            while let Some(&&(at, value)) = events.peek() {
                if at > time {
                    break;
                }
                state = f32::from(u8::from(value >= 64));
                events.next();
            }
            *d = state;
        }
        down
    };
    let (quarter, second) = (window(0.25), window(1.0));
    let mut next_onset = 0; // index into onset_frames of the first onset at or after t
    (0..n_frames)
        .map(|t| {
            while next_onset < onset_frames.len() && onset_frames[next_onset] < t {
                next_onset += 1;
            }
            let to_next = onset_frames
                .get(next_onset)
                .map_or(HORIZON_S, |&o| (o - t) as f32 * dt);
            let last = if onset_frames.get(next_onset) == Some(&t) {
                Some(t)
            } else {
                next_onset.checked_sub(1).map(|i| onset_frames[i])
            };
            let since = last.map_or(HORIZON_S, |o| (t - o) as f32 * dt);
            let n = mine_sounding[t].max(0) as f32;
            let (mean_velocity, mean_key, span) = if n > 0.0 {
                (
                    velocity[t] as f32 / n / 127.0,
                    key_sum[t] as f32 / n / 88.0,
                    f32::from(high[t].saturating_sub(low[t])) / 24.0,
                )
            } else {
                (0.0, 0.0, 0.0)
            };
            [
                n / 5.0,
                within(&mine_onsets, t, quarter) / 5.0,
                within(&mine_onsets, t, second) / 10.0,
                mean_velocity,
                pedal_at[t],
                to_next.min(HORIZON_S),
                since.min(HORIZON_S),
                other_sounding[t].max(0) as f32 / 5.0,
                within(&other_onsets, t, second) / 10.0,
                mean_key,
                span,
                f32::from(u8::from(onsets[1][t] > 0)),
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage1::press_spans;
    use data_schema::{FingeringCode, Key};

    fn press(key: i64, on: f64, off: f64, code: i64) -> Press {
        Press {
            key: Key::new(key).unwrap(),
            onset_s: on,
            offset_s: off,
            code: FingeringCode::new(code).unwrap(),
            velocity: 100,
        }
    }

    #[test]
    fn the_fingering_group_says_which_finger_presses_and_how_far_its_presses_are() {
        let fps = FrameRate::FURELISE;
        // Right index (7) on C4 at 1.0–1.5 s and on C#4 (black) at 3.0–3.2 s.
        let presses = [press(39, 1.0, 1.5, 7), press(40, 3.0, 3.2, 7)];
        let n = 300;
        let spans = press_spans(Hand::Right, &presses, fps, n);
        let g = fingering(&spans, fps, n);
        let at = |t: f64| fps.frame_at_or_after(t) as usize;
        let f = 1;
        assert_eq!(g[at(1.2)][f], 1.0);
        assert_eq!(g[at(1.2)][5 + f], 0.0, "C4 is white");
        assert_eq!(g[at(3.1)][5 + f], 1.0, "C#4 is black");
        assert_eq!(g[at(1.2)][0], 0.0, "the thumb does not press");
        // Half a second before the first press: 0.5 s to go, nothing before it.
        let before = g[at(0.5)];
        assert!((before[10 + f] - 0.5).abs() < 0.02, "{}", before[10 + f]);
        assert_eq!(before[15 + f], HORIZON_S);
        // Between the presses, 1.5 s apart: more than a second to go is clipped.
        assert_eq!(g[at(1.8)][10 + f], HORIZON_S);
        assert!((g[at(2.5)][10 + f] - 0.5).abs() < 0.02);
        assert!((g[at(1.7)][15 + f] - 0.2).abs() < 0.02);
        let mask = press_mask(&spans, n);
        assert!(mask[at(1.2)][f] && !mask[at(2.0)][f]);
        assert_eq!(
            mask.iter().filter(|m| m[f]).count(),
            spans[f].iter().map(|s| s.off - s.on).sum::<usize>()
        );
    }

    #[test]
    fn the_context_counts_the_hands_notes_apart() {
        let fps = FrameRate::FURELISE;
        // A right-hand C major triad at 1 s, a left-hand note at 1.1 s, pedal down at 0.5 s.
        let presses = [
            press(39, 1.0, 2.0, 6),
            press(43, 1.0, 2.0, 8),
            press(46, 1.0, 2.0, 10),
            press(15, 1.1, 1.4, 5),
        ];
        let n = 200;
        let c = context(Hand::Right, &presses, &[(0.5, 100)], fps, n);
        let at = |t: f64| fps.frame_at_or_after(t) as usize;
        let frame = c[at(1.5)];
        assert!((frame[0] - 3.0 / 5.0).abs() < 1e-6, "three sounding");
        assert!((frame[3] - 100.0 / 127.0).abs() < 1e-6);
        assert_eq!(frame[4], 1.0, "pedal down");
        assert_eq!(frame[7], 0.0, "the left note is over");
        assert!((frame[9] - (39.0 + 43.0 + 46.0) / 3.0 / 88.0).abs() < 1e-6);
        assert!((frame[10] - 7.0 / 24.0).abs() < 1e-6);
        assert_eq!(c[at(0.2)][4], 0.0, "pedal up before 0.5 s");
        assert_eq!(c[at(1.0)][11], 1.0, "an onset in that frame");
        assert!((c[at(0.5)][5] - 0.5).abs() < 0.02, "half a second to go");
        let left = context(Hand::Left, &presses, &[], fps, n);
        assert!((left[at(1.2)][0] - 0.2).abs() < 1e-6);
        assert!((left[at(1.2)][7] - 0.6).abs() < 1e-6, "the right's three");
    }
}
