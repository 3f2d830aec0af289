//! The performer: true 21-joint motion of one hand from its notes and fingering.
//!
//! 1. **Contacts.** A pressing fingertip lands on its key's top surface and goes down with the
//!    key: the key travels at a speed set by the velocity and has reached the Disklavier
//!    trigger point at the MIDI onset, stays down, and is back past it at the MIDI offset.
//!    MANO's tip joint sits a finger pad ([`PAD`]) above the contact, so at an onset it is
//!    −1.19 mm over a white key and 10.38 mm over a black one: the paper's calibrated
//!    thresholds are what the simulated fingers do.
//! 2. **Free fingers.** Between two contacts a finger lifts, travels and comes down on its next
//!    key (anticipation: it leaves as soon as it is free); a finger idle for long rests at its
//!    place in the hand, hovering ([`HOVER`]) in a relaxed curl.
//! 3. **Hand and wrist.** The hand's place on the keyboard follows the pressing fingers, smoothed
//!    forwards and backwards (it anticipates); the wrist follows the fingertips with a lag and
//!    rises between gestures, when the hand leaves the keys.
//! 4. **Joints.** Knuckles are rigid in the hand frame; each finger's inner joints come from
//!    inverse kinematics ([`ik`]) within natural flexion limits.

pub mod ik;

use crate::anthropometry::HandModel;
use crate::rng::Rng;
use data_schema::keyboard::Keyboard;
use data_schema::units::FrameRate;
use data_schema::{Finger, Hand, Joint, Key, Segment};
use glam::{Vec2, Vec3};
use ik::FingerChain;

/// MANO's tip joint above the skin's contact point, metres.
pub const PAD: f32 = 0.004;
/// Hover height of a resting fingertip above the white-key tops, metres.
pub const HOVER: f32 = 0.014;
/// Key depth at the MIDI onset, as a fraction of travel, white and black: the trigger points
/// that put the tip joint at the paper's thresholds (−1.19 mm and +10.38 mm) given [`PAD`].
const TRIGGER: [f32; 2] = [0.519, 0.765];
/// How high the wrist rises between gestures, metres.
const LIFT: f32 = 0.05;

/// One note as the performer plays it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Press {
    /// The finger.
    pub finger: Finger,
    /// The key.
    pub key: Key,
    /// MIDI onset, seconds.
    pub onset_s: f64,
    /// MIDI offset, seconds.
    pub offset_s: f64,
    /// MIDI velocity.
    pub velocity: u8,
}

/// A fingertip on a key, from touch to the key's return.
#[derive(Clone, Debug)]
struct Contact {
    key: Key,
    point: Vec2,
    surface: f32,
    travel: f32,
    pad: f32,
    /// Key motion: down from `down_start` over `down_s`, up ending at `up_end` over `up_s`.
    down_start: f64,
    down_s: f64,
    up_end: f64,
    up_s: f64,
    /// The finger is free from here (at most `up_end`, earlier if its next key needs it).
    leave: f64,
}

impl Contact {
    fn depth(&self, t: f64) -> f32 {
        let down = ((t - self.down_start) / self.down_s).clamp(0.0, 1.0);
        let up = ((self.up_end - t) / self.up_s).clamp(0.0, 1.0);
        self.travel * down.min(up) as f32
    }

    fn tip(&self, t: f64) -> Vec3 {
        self.point.extend(self.surface - self.depth(t) + self.pad)
    }
}

/// Lateral place of each fingertip in the hand, metres along Y for a right hand (mirrored for
/// the left), and how far towards the pianist it rests (the thumb is shorter).
const REST_Y: [f32; 5] = [-0.050, -0.024, 0.0, 0.022, 0.042];
const REST_X: [f32; 5] = [0.018, 0.004, 0.0, 0.003, 0.010];

fn rest_offset(hand: Hand, model: &HandModel, f: usize) -> Vec2 {
    let side = if hand == Hand::Right { 1.0 } else { -1.0 };
    Vec2::new(REST_X[f], side * REST_Y[f]) * model.scale
}

fn smoothstep(u: f64) -> f32 {
    let u = u.clamp(0.0, 1.0);
    (u * u * (3.0 - 2.0 * u)) as f32
}

/// Where a fingertip hovers over `x`: higher over the black keys' region.
fn hover_z(x: f32) -> f32 {
    HOVER + 0.0125 * smoothstep(((0.10 - x) / 0.02) as f64)
}

/// Contact points: white keys on their front part (further in when the hand is among black
/// keys, never in a notch), black keys in their middle, each touch a little different.
fn contacts(keyboard: &Keyboard, presses: &[Press], rng: &mut Rng) -> Vec<Contact> {
    let black_share = |i: usize| {
        let lo = i.saturating_sub(3);
        let hi = (i + 4).min(presses.len());
        presses[lo..hi].iter().filter(|p| p.key.is_black()).count() as f32 / (hi - lo) as f32
    };
    presses
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let shape = keyboard.key(p.key);
            let (min, max) = shape.outline.bounds();
            let black = p.key.is_black();
            let centre = shape.centre_y();
            let mut point = if black {
                Vec2::new(
                    rng.uniform(0.045, 0.075) as f32,
                    centre + rng.gauss(0.0, 0.001).clamp(-0.003, 0.003) as f32,
                )
            } else {
                let thumb = if p.finger == Finger::Thumb {
                    0.012
                } else {
                    0.0
                };
                let x = 0.122 + thumb - 0.02 * black_share(i) + rng.gauss(0.0, 0.006) as f32;
                Vec2::new(
                    x.clamp(0.095, 0.145),
                    centre + rng.gauss(0.0, 0.0015).clamp(-0.006, 0.006) as f32,
                )
            };
            if keyboard.key_at(point) != Some(p.key) {
                point = Vec2::new(if black { 0.06 } else { 0.125 }, (min.y + max.y) / 2.0);
            }
            let travel = shape.travel;
            let trigger = TRIGGER[black as usize] as f64;
            let loud = p.velocity as f64 / 127.0;
            let down_s = 0.045 - 0.025 * loud;
            let up_s = 0.035;
            let down_start = p.onset_s - trigger * down_s;
            let up_end = p.offset_s + trigger * up_s;
            Contact {
                key: p.key,
                point,
                surface: shape.top_z,
                travel,
                pad: PAD + rng.gauss(0.0, 0.0003) as f32,
                down_start,
                down_s,
                up_end,
                up_s,
                leave: up_end,
            }
        })
        .collect()
}

/// The true motion of one hand: 21 joints per frame, MANO order.
pub struct HandPerformer<'a> {
    /// Which hand.
    pub hand: Hand,
    /// Its dimensions.
    pub model: &'a HandModel,
    /// The piano.
    pub keyboard: &'a Keyboard,
    /// Sample rate.
    pub fps: FrameRate,
    /// Frames to produce.
    pub n_frames: usize,
    /// Gestures (placed, lifted) in seconds: outside them the hand is lifted.
    pub gestures: &'a [(f64, f64)],
}

impl HandPerformer<'_> {
    /// Plays `presses` (this hand's notes with their fingers, any order).
    pub fn perform(&self, presses: &[Press], rng: &mut Rng) -> Vec<[Vec3; Joint::COUNT]> {
        let mut presses = presses.to_vec();
        presses.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
        let all = contacts(self.keyboard, &presses, rng);
        // Per finger, its contacts in time order, each leaving in time for the next.
        let mut by_finger: [Vec<Contact>; 5] = Default::default();
        for (c, p) in all.into_iter().zip(&presses) {
            by_finger[p.finger.number() as usize - 1].push(c);
        }
        for list in &mut by_finger {
            for i in 1..list.len() {
                let (next_start, next_key) = (list[i].down_start, list[i].key);
                let prev = &mut list[i - 1];
                if prev.key != next_key || prev.up_end > next_start {
                    prev.leave = prev
                        .leave
                        .min(next_start - 0.015)
                        .max(prev.down_start + 0.02);
                }
            }
        }
        let times: Vec<f64> = (0..self.n_frames)
            .map(|f| self.fps.time_of(f as u32))
            .collect();
        let lift: Vec<f32> = times.iter().map(|&t| self.lift(t)).collect();
        let centre = self.centre(&by_finger, &times);
        let dt = 1.0 / self.fps.fps();

        // Fingertip targets, then which of them are pressing.
        let mut tips = vec![[Vec3::ZERO; 5]; self.n_frames];
        let mut pressing = vec![[false; 5]; self.n_frames];
        for (f, list) in by_finger.iter().enumerate() {
            let offset = rest_offset(self.hand, self.model, f);
            let home = |i: usize| {
                let xy = centre[i] + offset;
                xy.extend(hover_z(xy.x) + lift[i])
            };
            let mut next = 0; // first contact not yet finished
            for (i, &t) in times.iter().enumerate() {
                while next < list.len() && list[next].leave <= t {
                    next += 1;
                }
                let current = list.get(next).filter(|c| c.down_start <= t);
                tips[i][f] = match current {
                    Some(c) => {
                        pressing[i][f] = true;
                        c.tip(t)
                    }
                    None => {
                        let prev = next.checked_sub(1).map(|p| &list[p]);
                        let upcoming = list.get(next);
                        free_tip(t, prev, upcoming, &|at: f64| {
                            home(((at / dt).round() as usize).min(self.n_frames - 1))
                        })
                    }
                };
            }
        }

        // Wrist: behind and above the fingertips, where every fingertip can reach comfortably,
        // lagging them.
        let model = self.model;
        let chains: [FingerChain; 5] = std::array::from_fn(|f| {
            FingerChain::new(model.segments[f], if f == 0 { 90.0 } else { 110.0 })
        });
        let mut wrist = Vec::with_capacity(self.n_frames);
        let alpha = (dt / 0.04).min(1.0) as f32;
        let mut state: Option<Vec3> = None;
        for i in 0..self.n_frames {
            let mean = tips[i].iter().copied().sum::<Vec3>() / 5.0;
            let mut target = Vec3::new(
                mean.x + 0.125 * model.scale,
                mean.y,
                0.05 * model.scale + lift[i],
            );
            for _ in 0..3 {
                target += self.reach_shift(&chains, target, &tips[i], &[true; 5], 0.9);
            }
            let w = match state {
                None => target,
                Some(prev) => prev + (target - prev) * alpha,
            };
            state = Some(w);
            wrist.push(w);
        }

        // The lagging wrist may leave a pressing fingertip out of reach. Find how far it must
        // move at each frame, and spread that correction smoothly over the frames around it
        // (the hand starts to reach before it has to); `pose` fixes whatever is left.
        let needed: Vec<Vec3> = (0..self.n_frames)
            .map(|i| {
                let mut w = wrist[i];
                for _ in 0..4 {
                    w += self.reach_shift(&chains, w, &tips[i], &pressing[i], 0.95);
                }
                w - wrist[i]
            })
            .collect();
        let spread = smooth_both_ways(&needed, (dt / 0.05).min(1.0) as f32);
        (0..self.n_frames)
            .map(|i| self.pose(&chains, wrist[i] + spread[i], &tips[i], &pressing[i]))
            .collect()
    }

    /// Height the hand is lifted at `t`: zero during gestures, [`LIFT`] between them, with
    /// 0.2 s ramps outside each gesture.
    fn lift(&self, t: f64) -> f32 {
        let ramp = 0.2;
        let on = self
            .gestures
            .iter()
            .map(|&(a, b)| {
                smoothstep((t - (a - ramp)) / ramp).min(smoothstep(((b + ramp) - t) / ramp))
            })
            .fold(0.0f32, f32::max);
        LIFT * (1.0 - on)
    }

    /// The hand's place on the keyboard per frame: the mean of where its pressing fingers put
    /// it, held between notes and smoothed forwards and backwards (so it moves before a shift).
    fn centre(&self, by_finger: &[Vec<Contact>; 5], times: &[f64]) -> Vec<Vec2> {
        let n = times.len();
        let mut sum = vec![Vec2::ZERO; n];
        let mut count = vec![0u32; n];
        let dt = 1.0 / self.fps.fps();
        for (f, list) in by_finger.iter().enumerate() {
            let offset = rest_offset(self.hand, self.model, f);
            for c in list {
                let from = (c.down_start / dt).ceil().max(0.0) as usize;
                let to = ((c.leave / dt).floor().max(0.0) as usize).min(n.saturating_sub(1));
                for i in from..=to.min(n.saturating_sub(1)) {
                    if from <= to {
                        sum[i] += c.point - offset;
                        count[i] += 1;
                    }
                }
            }
        }
        let mut raw: Vec<Option<Vec2>> = (0..n)
            .map(|i| (count[i] > 0).then(|| sum[i] / count[i] as f32))
            .collect();
        let first = raw
            .iter()
            .flatten()
            .next()
            .copied()
            .unwrap_or(Vec2::new(0.10, 0.61));
        let mut last = first;
        for v in raw.iter_mut() {
            match v {
                Some(p) => last = *p,
                None => *v = Some(last),
            }
        }
        let held: Vec<Vec2> = raw.into_iter().flatten().collect();
        smooth_both_ways(&held, (dt / 0.1).min(1.0) as f32)
    }

    /// Maps hand-frame offsets (forward, lateral, up) to the piano frame for a wrist at `wrist`
    /// facing the fingertips `tips`.
    fn hand_frame(&self, wrist: Vec3, tips: &[Vec3; 5]) -> impl Fn(Vec3) -> Vec3 {
        let mean = tips.iter().copied().sum::<Vec3>() / 5.0;
        let forward = (mean - wrist).with_z(0.0).normalize_or(Vec3::NEG_X);
        let up = Vec3::Z;
        let lateral = forward.cross(up) * if self.hand == Hand::Right { 1.0 } else { -1.0 };
        move |b: Vec3| wrist + forward * b.x + lateral * b.y + up * b.z
    }

    /// How far to move the wrist so that each fingertip of `which` lies within `margin` of its
    /// chain's longest reach (and not too close to bend to): the sum of each finger's shortfall
    /// along its direction, so that the shift changes smoothly as the tips move.
    fn reach_shift(
        &self,
        chains: &[FingerChain; 5],
        wrist: Vec3,
        tips: &[Vec3; 5],
        which: &[bool; 5],
        margin: f32,
    ) -> Vec3 {
        let place = self.hand_frame(wrist, tips);
        let mut shift = Vec3::ZERO;
        for f in (0..5).filter(|&f| which[f]) {
            let to = tips[f] - place(self.model.bases[f]);
            let (min, max) = chains[f].reach_range();
            let d = to.length();
            let excess = if d > margin * max {
                d - margin * max
            } else if d < 1.05 * min {
                d - 1.05 * min
            } else {
                0.0
            };
            shift += to.normalize_or_zero() * excess;
        }
        shift
    }

    /// All 21 joints of one frame.
    fn pose(
        &self,
        chains: &[FingerChain; 5],
        mut wrist: Vec3,
        tips: &[Vec3; 5],
        pressing: &[bool; 5],
    ) -> [Vec3; Joint::COUNT] {
        // The lagging wrist may leave a pressing fingertip out of reach: move it the rest of
        // the way, so that pressing tips stay exactly on their keys.
        for _ in 0..4 {
            let shift = self.reach_shift(chains, wrist, tips, pressing, 0.97);
            if shift == Vec3::ZERO {
                break;
            }
            wrist += shift;
        }
        let place = self.hand_frame(wrist, tips);
        let mut joints = [Vec3::ZERO; Joint::COUNT];
        joints[Joint::WRIST.index()] = wrist;
        for (f, finger) in Finger::ALL.into_iter().enumerate() {
            let base = place(self.model.bases[f]);
            let [middle, distal, tip] = chains[f].solve(base, tips[f], Vec3::Z);
            for (segment, p) in Segment::ALL.into_iter().zip([base, middle, distal, tip]) {
                joints[Joint::of(finger, segment).index()] = p;
            }
        }
        joints
    }
}

/// `values` low-passed forwards then backwards (zero phase) with smoothing factor `alpha`.
fn smooth_both_ways<T>(values: &[T], alpha: f32) -> Vec<T>
where
    T: Copy
        + std::ops::Add<Output = T>
        + std::ops::Sub<Output = T>
        + std::ops::Mul<f32, Output = T>,
{
    let mut out = values.to_vec();
    for i in 1..out.len() {
        out[i] = out[i - 1] + (out[i] - out[i - 1]) * alpha;
    }
    for i in (0..out.len().saturating_sub(1)).rev() {
        out[i] = out[i + 1] + (out[i] - out[i + 1]) * alpha;
    }
    out
}

/// A free fingertip at `t`, between the contact it left (`prev`) and its next one (`next`);
/// `home` is its resting place at a time.
fn free_tip(
    t: f64,
    prev: Option<&Contact>,
    next: Option<&Contact>,
    home: &dyn Fn(f64) -> Vec3,
) -> Vec3 {
    const SETTLE: f64 = 0.3;
    match (prev, next) {
        (Some(a), Some(b)) if b.down_start - a.leave <= 2.0 * SETTLE => {
            let g = (b.down_start - a.leave).max(1e-3);
            let height = HOVER * ((g / 0.15) as f32).clamp(0.35, 1.0);
            arc(
                a.tip(a.leave),
                b.tip(b.down_start),
                (t - a.leave) / g,
                height,
            )
        }
        _ => {
            if let Some(a) = prev
                && t < a.leave + SETTLE
            {
                return arc(
                    a.tip(a.leave),
                    home(a.leave + SETTLE),
                    (t - a.leave) / SETTLE,
                    0.3 * HOVER,
                );
            }
            if let Some(b) = next
                && t > b.down_start - SETTLE
            {
                let start = b.down_start - SETTLE;
                return arc(
                    home(start),
                    b.tip(b.down_start),
                    (t - start) / SETTLE,
                    0.3 * HOVER,
                );
            }
            home(t)
        }
    }
}

/// From `a` to `b` as `u` goes 0 → 1: smooth in XY, lifted `height` at mid-way.
fn arc(a: Vec3, b: Vec3, u: f64, height: f32) -> Vec3 {
    let s = smoothstep(u);
    let mut p = a.lerp(b, s);
    p.z += (height + (a.z - b.z).abs() * 0.5)
        * (std::f64::consts::PI * u.clamp(0.0, 1.0)).sin() as f32;
    p
}
