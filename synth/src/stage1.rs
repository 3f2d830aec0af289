//! Stage 1: fingertip trajectories from notes and fingering alone, through the prior.
//!
//! A pressing fingertip sits at the prior's median for its (hand, finger, key) for exactly
//! the frames its note sounds. A finger that is not pressing hovers at the prior's hover
//! height where the pressing fingers of its hand put it (their positions plus the prior's
//! lateral offsets), and near its own presses it blends towards them: it leaves a key by
//! rising and drifting back to the hand over [`TRANSITION_S`], and arrives the same way, so
//! nothing teleports and the hands move independently. The captured motion of the piece is
//! never read.

use data_schema::keyboard::Keyboard;
use data_schema::units::FrameRate;
use data_schema::{Finger, FingeringCode, Hand, Key};
use glam::{Vec2, Vec3};
use prior::Prior;

/// Time a finger takes to leave a key for its hover place, or to come down, seconds.
pub const TRANSITION_S: f64 = 0.1;
/// A finger hovering near a black key stays at least this far above its top, metres.
const BLACK_CLEARANCE: f32 = 0.004;
/// How far down a pressed key is at least, as a fraction of its travel (the Disklavier
/// thresholds sit at 12 % of a white key's travel and 26 % of a black key's).
const PRESSED_DEPTH: f32 = 0.4;
/// Half-width of the moving average that smooths where the hand puts a free finger, seconds.
const ANCHOR_SMOOTHING_S: f64 = 0.1;

/// A note to play: key, sounding time, and the finger chosen for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Press {
    /// The key.
    pub key: Key,
    /// Onset, seconds.
    pub onset_s: f64,
    /// Offset, seconds.
    pub offset_s: f64,
    /// The finger.
    pub code: FingeringCode,
    /// MIDI velocity (Stage 1 ignores it; the learned stages' context reads it).
    pub velocity: u8,
}

/// One press of one finger in frames `[on, off)`, at `target`.
#[derive(Clone, Copy, Debug)]
struct Span {
    on: usize,
    off: usize,
    key: Key,
    target: Vec3,
}

/// The frames `[on, off)` in which one finger presses `key`, as Stage 1 holds it there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PressSpan {
    /// First frame of the press.
    pub on: usize,
    /// First frame after it.
    pub off: usize,
    /// The key.
    pub key: Key,
}

/// Each finger's presses of `hand` (thumb first), in frames, sorted, never overlapping: one
/// finger presses one key at a time, so a press ends where the finger's next one starts. These
/// are the frames in which Stage 1 puts a fingertip on its key, and so the frames in which the
/// later stages hold its Y and Z.
pub fn press_spans(
    hand: Hand,
    presses: &[Press],
    fps: FrameRate,
    n_frames: usize,
) -> [Vec<PressSpan>; 5] {
    let at = |t: f64| (fps.frame_at_or_after(t) as usize).min(n_frames);
    let mut spans: [Vec<PressSpan>; 5] = Default::default();
    for p in presses {
        let Some((h, finger)) = p.code.assignment() else {
            continue;
        };
        if h != hand {
            continue;
        }
        let (on, off) = (at(p.onset_s), at(p.offset_s));
        if on >= off {
            continue;
        }
        spans[usize::from(finger.number()) - 1].push(PressSpan {
            on,
            off,
            key: p.key,
        });
    }
    for list in &mut spans {
        list.sort_by_key(|s| s.on);
        for i in 1..list.len() {
            let next_on = list[i].on;
            if list[i - 1].off > next_on {
                list[i - 1].off = next_on;
            }
        }
        list.retain(|s| s.on < s.off);
    }
    spans
}

/// A pressing fingertip is on its key and at least [`PRESSED_DEPTH`] of the key's travel
/// down: `median` as it is when it is, else moved onto the key's centre line and down. A prior median
/// breaks this where the fingering it was built from was wrong often enough for that entry
/// (few training frames, automatic fingering); the paper's later stages mask such positions
/// geometrically, Stage 1 keeps only this much of that rule.
pub fn on_key(median: Vec3, key: Key, keyboard: &Keyboard) -> Vec3 {
    let shape = keyboard.key(key);
    let mut p = median;
    if keyboard.key_at(p.truncate()) != Some(key) {
        let (min, max) = shape.outline.bounds();
        let inset = (max.x - min.x) * 0.1;
        p.x = p.x.clamp(min.x + inset, max.x - inset);
        p.y = shape.centre_y();
        if keyboard.key_at(p.truncate()) != Some(key) {
            p.x = (min.x + max.x) / 2.0;
        }
    }
    p.z = p.z.min(shape.top_z - PRESSED_DEPTH * shape.travel);
    p
}

/// The fingertip trajectories of `hand` over `n_frames` frames: `[frame][finger]`.
pub fn hand_tips(
    prior: &Prior,
    keyboard: &Keyboard,
    hand: Hand,
    presses: &[Press],
    fps: FrameRate,
    n_frames: usize,
) -> Vec<[Vec3; 5]> {
    let pressed = press_spans(hand, presses, fps, n_frames);
    let spans: [Vec<Span>; 5] = std::array::from_fn(|f| {
        let finger = Finger::ALL[f];
        pressed[f]
            .iter()
            .map(|s| Span {
                on: s.on,
                off: s.off,
                key: s.key,
                target: on_key(prior.entry(hand, finger, s.key).median(), s.key, keyboard),
            })
            .collect()
    });
    let hp = prior.hand(hand);
    let anchors = anchors(&spans, hp, hand, keyboard, fps, n_frames);
    let ramp = ((TRANSITION_S * fps.fps()).round() as usize).max(1);
    let mut out = vec![[Vec3::ZERO; 5]; n_frames];
    for f in 0..5 {
        let list = &spans[f];
        let mut next = 0; // first span with off > t
        for t in 0..n_frames {
            while next < list.len() && list[next].off <= t {
                next += 1;
            }
            let anchor = anchors[f][t];
            let free = |near: Option<&Span>, distance: usize| -> Vec3 {
                let Some(near) = near else {
                    return Vec3::new(anchor.x, anchor.y, hp.hover_z);
                };
                let u = smoothstep(distance as f32 / ramp as f32);
                let top = keyboard.key(near.key).top_z;
                let hover = if near.key.is_black() {
                    hp.hover_z.max(top + BLACK_CLEARANCE)
                } else {
                    hp.hover_z
                };
                let xy = near.target.truncate().lerp(anchor, u);
                Vec3::new(xy.x, xy.y, top + (hover - top) * u)
            };
            out[t][f] = match list.get(next) {
                Some(s) if s.on <= t => s.target,
                upcoming => {
                    let before = next.checked_sub(1).map(|i| &list[i]);
                    let d_before = before.map(|s| t + 1 - s.off);
                    let d_after = upcoming.map(|s| s.on - t);
                    match (d_before, d_after) {
                        (Some(a), Some(b)) if b < a => free(upcoming, b),
                        (Some(a), _) => free(before, a),
                        (None, Some(b)) => free(upcoming, b),
                        (None, None) => free(None, 0),
                    }
                }
            };
        }
    }
    out
}

/// Where the hand puts each finger when it is free: per frame, the mean over the hand's
/// pressing fingers of their target plus the prior's lateral offset to this finger; filled in
/// linearly between frames with no press, and smoothed.
fn anchors(
    spans: &[Vec<Span>; 5],
    hp: &prior::HandPrior,
    hand: Hand,
    keyboard: &Keyboard,
    fps: FrameRate,
    n_frames: usize,
) -> [Vec<Vec2>; 5] {
    let mut sum = vec![[Vec2::ZERO; 5]; n_frames];
    let mut count = vec![[0u32; 5]; n_frames];
    for (g, list) in spans.iter().enumerate() {
        for s in list {
            for t in s.on..s.off {
                for f in 0..5 {
                    let offset = if f == g {
                        Vec2::ZERO
                    } else {
                        prior::vec3(hp.lateral[g][f]).truncate()
                    };
                    sum[t][f] += s.target.truncate() + offset;
                    count[t][f] += 1;
                }
            }
        }
    }
    let radius = (ANCHOR_SMOOTHING_S * fps.fps()).round() as usize;
    std::array::from_fn(|f| {
        let known: Vec<Option<Vec2>> = (0..n_frames)
            .map(|t| (count[t][f] > 0).then(|| sum[t][f] / count[t][f] as f32))
            .collect();
        let filled = fill_gaps(&known, rest(hand, f, keyboard), |a, b, k, n| {
            a.lerp(b, k as f32 / n as f32)
        });
        moving_average(&filled, radius)
    })
}

/// Where a hand that plays nothing in the piece waits: around C3 (left) or C5 (right), its
/// fingers a white key apart.
fn rest(hand: Hand, f: usize, keyboard: &Keyboard) -> Vec2 {
    let (c, step) = match hand {
        Hand::Left => (Key::new(27).expect("C3"), -1.0),
        Hand::Right => (Key::new(51).expect("C5"), 1.0),
    };
    let shape = keyboard.key(c);
    Vec2::new(
        0.12,
        shape.centre_y() + step * f as f32 * data_schema::keyboard::layout::WHITE_PITCH,
    )
}

/// `known` with gaps filled between known neighbours by `between(a, b, k, n)`, the value `k`
/// frames of `n` from `a` to `b` (held at the ends; `rest` when nothing is known).
pub(crate) fn fill_gaps<T: Copy>(
    known: &[Option<T>],
    rest: T,
    between: impl Fn(T, T, usize, usize) -> T,
) -> Vec<T> {
    let mut out = vec![rest; known.len()];
    let mut last: Option<(usize, T)> = None;
    for (t, k) in known.iter().enumerate() {
        if let Some(v) = *k {
            match last {
                Some((lt, lv)) => {
                    for (i, slot) in out.iter_mut().enumerate().take(t).skip(lt + 1) {
                        *slot = between(lv, v, i - lt, t - lt);
                    }
                }
                None => out[..t].fill(v),
            }
            out[t] = v;
            last = Some((t, v));
        }
    }
    if let Some((lt, lv)) = last {
        out[lt + 1..].fill(lv);
    }
    out
}

/// Centred moving average over `2 · radius + 1` frames (shorter at the ends).
fn moving_average(values: &[Vec2], radius: usize) -> Vec<Vec2> {
    let mut prefix = vec![Vec2::ZERO; values.len() + 1];
    for (i, v) in values.iter().enumerate() {
        prefix[i + 1] = prefix[i] + *v;
    }
    (0..values.len())
        .map(|t| {
            let (a, b) = (t.saturating_sub(radius), (t + radius + 1).min(values.len()));
            (prefix[b] - prefix[a]) / (b - a) as f32
        })
        .collect()
}

fn smoothstep(u: f32) -> f32 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// The fingers in motion-file order for Stage 1 output.
pub fn tip_joints() -> [data_schema::Joint; 5] {
    Finger::ALL.map(data_schema::Joint::tip)
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::tables::prior::{Basis, PriorEntry};
    use prior::{HandPrior, PriorExtras, PriorInfo, WristRegion};

    /// A prior whose every median is the key's centre, pressed 6 mm (white) or 4 mm (black)
    /// down; fingers a white key apart; hovering at 14 mm.
    fn prior(keyboard: &Keyboard) -> Prior {
        let mut entries = Vec::new();
        for hand in Hand::BOTH {
            for finger in Finger::ALL {
                for key in Key::all() {
                    let s = keyboard.key(key);
                    let (min, max) = s.outline.bounds();
                    let down = if key.is_black() { 0.004 } else { 0.006 };
                    let p = Vec3::new((min.x + max.x) / 2.0 + 0.02, s.centre_y(), s.top_z - down);
                    entries.push(PriorEntry {
                        hand,
                        finger,
                        key,
                        n: 100,
                        basis: Basis::Measured,
                        stats: [p, Vec3::splat(0.005), p, p, p],
                    });
                }
            }
        }
        let lateral = std::array::from_fn(|g| {
            std::array::from_fn(|f| [0.0, (f as f32 - g as f32) * 0.0235, 0.0])
        });
        let hand = HandPrior {
            hover_z: 0.014,
            lateral,
            wrist: [WristRegion {
                n: 0,
                offset: [0.0; 3],
            }; 8],
        };
        Prior {
            entries,
            extras: PriorExtras {
                info: PriorInfo {
                    fingering: "truth".into(),
                    min_count: 10,
                    pieces: Vec::new(),
                    leakage: false,
                },
                hands: [hand.clone(), hand],
                table: None,
            },
        }
    }

    #[test]
    fn a_finger_presses_exactly_while_its_note_sounds_and_hovers_otherwise() {
        let keyboard = Keyboard::standard();
        let prior = prior(&keyboard);
        let fps = FrameRate::FURELISE;
        let c4 = Key::new(39).unwrap();
        let e4 = Key::new(43).unwrap();
        let index = FingeringCode::new(7).unwrap();
        let presses = [
            Press {
                key: c4,
                onset_s: 0.5,
                offset_s: 0.8,
                code: index,
                velocity: 64,
            },
            Press {
                key: e4,
                onset_s: 1.5,
                offset_s: 1.7,
                code: index,
                velocity: 64,
            },
        ];
        let n = 150;
        let tips = hand_tips(&prior, &keyboard, Hand::Right, &presses, fps, n);
        let at = |t: f64| fps.frame_at_or_after(t) as usize;
        let f = 1; // index finger
        for (t, frame) in tips.iter().enumerate() {
            let p = frame[f];
            let sounding = (at(0.5)..at(0.8)).contains(&t) || (at(1.5)..at(1.7)).contains(&t);
            let on = keyboard.key_at(p.truncate());
            if sounding {
                assert!(on == Some(c4) || on == Some(e4), "frame {t}: {p}");
                assert!(p.z < -0.00119, "frame {t}: {p}");
            } else {
                assert!(
                    p.z >= 0.0,
                    "frame {t}: a free finger never goes below the key tops: {p}"
                );
            }
        }
        // Between the presses it rises to the hover height and travels C4 → E4 without jumps.
        let mid = tips[at(1.15)][f];
        assert!((mid.z - 0.014).abs() < 1e-4, "{mid}");
        let fastest = tips
            .windows(2)
            .map(|w| w[1][f].distance(w[0][f]))
            .fold(0.0, f32::max)
            * fps.fps() as f32;
        assert!(fastest < 1.0, "{fastest} m/s");
        // The thumb, which plays nothing, hovers a white key below the index.
        let thumb = tips[at(0.6)][0];
        assert!(
            (thumb.y - (keyboard.key(c4).centre_y() - 0.0235)).abs() < 0.003,
            "{thumb}"
        );
        assert!((thumb.z - 0.014).abs() < 1e-4);
    }

    #[test]
    fn a_median_off_its_key_is_moved_onto_it() {
        let keyboard = Keyboard::standard();
        let c4 = Key::new(39).unwrap();
        let off = Vec3::new(0.12, keyboard.key(c4).centre_y() + 0.015, 0.004);
        let p = on_key(off, c4, &keyboard);
        assert_eq!(keyboard.key_at(p.truncate()), Some(c4));
        assert!(p.z <= -0.004 + 1e-6, "{p}");
        let fine = Vec3::new(0.12, keyboard.key(c4).centre_y() + 0.003, -0.007);
        assert_eq!(on_key(fine, c4, &keyboard), fine);
    }
}
