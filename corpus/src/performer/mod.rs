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
//! 3. **Hand and wrist.** The hand's place on the keyboard follows the pressing fingers, planned
//!    ahead: most of a shift is done before the first note of the new place is touched (the
//!    share is reported, [`Shifts`]); the wrist follows the fingertips with a lag and rises
//!    between gestures, when the hand leaves the keys.
//! 4. **Joints.** Knuckles are rigid in the hand frame; each finger's inner joints come from
//!    inverse kinematics ([`ik`]) within natural flexion limits.
//! 5. **A hand's speed.** No joint moves faster than [`SPEED_LIMIT`]: the few frames where the
//!    plan would (a leap with no time for it) are slowed to it, and counted.

pub mod ik;

use crate::anthropometry::{HandModel, Touch};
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
/// that put the tip joint at the paper's thresholds (−1.19 mm and +10.38 mm) given [`PAD`],
/// where `metrics calibrate` reads them (the first frame at or after the onset, which is on
/// average half a frame later: the key a little further down).
const TRIGGER: [f32; 2] = [0.25, 0.20];
/// The fastest any joint of a hand moves, m/s: under the 5 m/s that `metrics validity` calls
/// implausible, with room for the motion file's rounding.
pub const SPEED_LIMIT: f32 = 4.8;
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

/// Where the black keys are: their front edge (x) and top height, metres.
#[derive(Clone, Copy)]
struct BlackKeys {
    front: f32,
    top: f32,
}

impl BlackKeys {
    fn of(keyboard: &Keyboard) -> BlackKeys {
        let shape = keyboard.key(Key::new(1).expect("A#0"));
        BlackKeys {
            front: shape.outline.bounds().1.x,
            top: shape.top_z,
        }
    }

    /// Where a fingertip hovers over `x`: higher over the black keys' region.
    fn hover_z(self, x: f32) -> f32 {
        HOVER + self.top * smoothstep(((self.front + 0.004 - x) / 0.02) as f64)
    }
}

/// Contact points: white keys on their front part at the pianist's distance in from the edge
/// (further in when the hand is among black keys, the thumb nearer the edge; never in a
/// notch), black keys likewise from their own front edge, each touch a little different.
fn contacts(keyboard: &Keyboard, touch: &Touch, presses: &[Press], rng: &mut Rng) -> Vec<Contact> {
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
            let front = max.x;
            let spread = rng.gauss(0.0, touch.spread as f64) as f32;
            let mut point = if black {
                let depth = (touch.black_in + 0.6 * spread).clamp(0.008, 0.07);
                Vec2::new(
                    front - depth,
                    centre + rng.gauss(0.0, 0.001).clamp(-0.003, 0.003) as f32,
                )
            } else {
                let thumb = if p.finger == Finger::Thumb {
                    -0.012
                } else {
                    0.0
                };
                let depth = touch.white_in + thumb + 0.02 * black_share(i) + spread;
                Vec2::new(
                    front - depth.clamp(0.004, 0.058),
                    centre + rng.gauss(0.0, 0.0015).clamp(-0.006, 0.006) as f32,
                )
            };
            if keyboard.key_at(point) != Some(p.key) {
                let depth = if black { 0.03 } else { 0.025 };
                point = Vec2::new(front - depth, (min.y + max.y) / 2.0);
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
                pad: PAD + rng.gauss(0.0, 0.0003).clamp(-0.0009, 0.0009) as f32,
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
    /// Where on the keys it plays.
    pub touch: &'a Touch,
    /// The piano.
    pub keyboard: &'a Keyboard,
    /// Sample rate.
    pub fps: FrameRate,
    /// Frames to produce.
    pub n_frames: usize,
    /// Gestures (placed, lifted) in seconds: outside them the hand is lifted.
    pub gestures: &'a [(f64, f64)],
}

/// How a hand moved to its places: each shift of the hand's place along the keyboard by more
/// than [`SHIFT_MIN`], and how much of it was done when the first note of the new place was
/// touched (the experts' first complaint about synthesised motion is that it does not move
/// ahead).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Shifts {
    /// Shifts counted.
    pub count: usize,
    /// Sum over them of the share done before the first note (0–1 each).
    pub share_before_sum: f64,
}

impl Shifts {
    /// Adds another hand's or piece's shifts.
    pub fn add(&mut self, other: Shifts) {
        self.count += other.count;
        self.share_before_sum += other.share_before_sum;
    }

    /// The mean share of a shift done before its first note, if there was a shift.
    pub fn share_before(&self) -> Option<f64> {
        (self.count > 0).then(|| self.share_before_sum / self.count as f64)
    }
}

/// A move of the hand's place along the keyboard that counts as a shift, metres (about a white
/// key).
pub const SHIFT_MIN: f32 = 0.02;

/// One hand's true motion, and how it moved.
pub struct Performance {
    /// 21 joints per frame, MANO order.
    pub joints: Vec<[Vec3; Joint::COUNT]>,
    /// Its shifts of place.
    pub shifts: Shifts,
    /// Frames slowed to [`SPEED_LIMIT`].
    pub slowed: usize,
}

impl HandPerformer<'_> {
    /// Plays `presses` (this hand's notes with their fingers, any order).
    pub fn perform(&self, presses: &[Press], rng: &mut Rng) -> Performance {
        let mut presses = presses.to_vec();
        presses.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
        let all = contacts(self.keyboard, self.touch, &presses, rng);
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
        let (centre, shifts) = self.centre(&by_finger, &times);
        let black = BlackKeys::of(self.keyboard);
        let dt = 1.0 / self.fps.fps();

        // Fingertip targets, then which of them are pressing.
        let mut tips = vec![[Vec3::ZERO; 5]; self.n_frames];
        let mut pressing = vec![[false; 5]; self.n_frames];
        for (f, list) in by_finger.iter().enumerate() {
            let offset = rest_offset(self.hand, self.model, f);
            let home = |i: usize| {
                let xy = centre[i] + offset;
                xy.extend(black.hover_z(xy.x) + lift[i])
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

        // No fingertip travels faster than a hand can move it (the wrist's path is slowed
        // likewise below, and the poses between them, whose knuckles may swing further than
        // either, by `slowed_poses`).
        let max_step = SPEED_LIMIT * dt as f32;
        let mut slowed = vec![false; self.n_frames];
        for f in 0..5 {
            let mut path: Vec<Vec3> = tips.iter().map(|t| t[f]).collect();
            limit_speed(&mut path, max_step, &mut slowed);
            for (t, p) in tips.iter_mut().zip(path) {
                t[f] = p;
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
        // (the hand starts to reach before it has to); again on the result, since spreading
        // takes the edge off a short reach, until what `pose` must still fix is small (a
        // wrist jumping there would be slowed to the speed limit with a pose half-way between
        // two, its tips off their keys).
        for margin in [0.95, 0.96, 0.97] {
            let needed = self.reach_needed(&chains, &wrist, &tips, &pressing, margin);
            let spread = smooth_both_ways(&needed, (dt / 0.05).min(1.0) as f32);
            for (w, s) in wrist.iter_mut().zip(spread) {
                *w += s;
            }
        }
        // What is still missing, reached for ahead of time and let go after, at a speed a hand
        // can move, so that `pose` seldom has to jump.
        let missing = self.reach_needed(&chains, &wrist, &tips, &pressing, 0.97);
        for (w, c) in wrist
            .iter_mut()
            .zip(reach_ahead(&missing, 0.5 * max_step / 3f32.sqrt()))
        {
            *w += c;
        }
        limit_speed(&mut wrist, max_step, &mut slowed);
        let joints = self.slowed_poses(&chains, &wrist, &tips, &pressing, max_step, &mut slowed);
        Performance {
            joints,
            shifts,
            slowed: slowed.iter().filter(|&&s| s).count(),
        }
    }

    /// How far each frame's wrist must move for its pressing fingertips to lie within `margin`
    /// of their reach.
    fn reach_needed(
        &self,
        chains: &[FingerChain; 5],
        wrist: &[Vec3],
        tips: &[[Vec3; 5]],
        pressing: &[[bool; 5]],
        margin: f32,
    ) -> Vec<Vec3> {
        (0..wrist.len())
            .map(|i| {
                let mut w = wrist[i];
                for _ in 0..4 {
                    w += self.reach_shift(chains, w, &tips[i], &pressing[i], margin);
                }
                w - wrist[i]
            })
            .collect()
    }

    /// The pose of every frame, none of its joints moving more than `max_step` from the frame
    /// before: where one would (the knuckles swing further than the tips and the wrist, which
    /// are already slowed), the frame's wrist and fingertip targets are moved back towards the
    /// last frame's and the pose solved again, so that bones keep their lengths and a tip that
    /// stays on its key stays there (or, where that cannot help, the joints moved at the limit
    /// towards the planned pose); the next frames catch up. Marks the frames slowed.
    fn slowed_poses(
        &self,
        chains: &[FingerChain; 5],
        wrist: &[Vec3],
        tips: &[[Vec3; 5]],
        pressing: &[[bool; 5]],
        max_step: f32,
        slowed: &mut [bool],
    ) -> Vec<[Vec3; Joint::COUNT]> {
        let mut poses: Vec<[Vec3; Joint::COUNT]> = Vec::with_capacity(wrist.len());
        let mut last: Option<(Vec3, [Vec3; 5])> = None;
        for i in 0..wrist.len() {
            let (mut w, mut t) = (wrist[i], tips[i]);
            let mut pose = self.pose(chains, w, &t, &pressing[i]);
            if let (Some((last_w, last_t)), Some(before)) = (last, poses.last().copied()) {
                let mut keep = 1.0f32;
                // Each try moves less.
                for _ in 0..12 {
                    let moved = largest_step(&pose, &before);
                    if moved <= max_step {
                        break;
                    }
                    slowed[i] = true;
                    keep *= 0.9 * max_step / moved;
                    w = last_w.lerp(wrist[i], keep);
                    t = std::array::from_fn(|f| last_t[f].lerp(tips[i][f], keep));
                    pose = self.pose(chains, w, &t, &pressing[i]);
                }
                // Where solving again cannot help (a finger starting to press out of reach makes
                // the wrist jump however little the targets move), the pose itself moves at
                // the limit towards the one planned, joint by joint: bones may shorten for a
                // frame or two (putting them back would move joints faster than the limit).
                let moved = largest_step(&pose, &before);
                if moved > max_step {
                    let planned = self.pose(chains, wrist[i], &tips[i], &pressing[i]);
                    let share = max_step / largest_step(&planned, &before);
                    pose = std::array::from_fn(|j| before[j].lerp(planned[j], share));
                    (w, t) = (
                        last_w.lerp(wrist[i], share),
                        std::array::from_fn(|f| last_t[f].lerp(tips[i][f], share)),
                    );
                }
            }
            last = Some((w, t));
            poses.push(pose);
        }
        poses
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
    /// it, held between notes and smoothed, a little forwards and more backwards, so that it
    /// moves ahead of a shift and settles quickly after it; with the shifts it made.
    fn centre(&self, by_finger: &[Vec<Contact>; 5], times: &[f64]) -> (Vec<Vec2>, Shifts) {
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
        let mut place = held.clone();
        let (settle, ahead) = ((dt / 0.025).min(1.0) as f32, (dt / 0.12).min(1.0) as f32);
        for i in 1..n {
            place[i] = place[i - 1] + (place[i] - place[i - 1]) * settle;
        }
        for i in (0..n.saturating_sub(1)).rev() {
            place[i] = place[i + 1] + (place[i] - place[i + 1]) * ahead;
        }
        let mut shifts = Shifts::default();
        for i in 1..n {
            let step = held[i].y - held[i - 1].y;
            if step.abs() > SHIFT_MIN {
                let done = (place[i].y - held[i - 1].y) / step;
                shifts.count += 1;
                shifts.share_before_sum += f64::from(done.clamp(0.0, 1.0));
            }
        }
        (place, shifts)
    }

    /// Maps hand-frame offsets (forward, lateral, up) to the piano frame for a wrist at `wrist`
    /// facing the fingertips `tips`.
    fn hand_frame(&self, wrist: Vec3, tips: &[Vec3; 5]) -> impl Fn(Vec3) -> Vec3 {
        let mean = tips.iter().copied().sum::<Vec3>() / 5.0;
        // Towards the fingers, and so always towards the back of the keys: within 60° of −X,
        // so that a wrist right over its fingertips cannot spin the hand round.
        let mut forward = (mean - wrist).with_z(0.0).normalize_or(Vec3::NEG_X);
        if forward.x > -0.5 {
            forward = Vec3::new(-0.5, 0.75f32.sqrt().copysign(forward.y), 0.0);
        }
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
        // A hand reaches a few centimetres at a time, never across the keyboard.
        shift.clamp_length_max(MAX_REACH_SHIFT)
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

/// The most one step of the reach correction moves the wrist, metres.
const MAX_REACH_SHIFT: f32 = 0.03;

/// Slows a path so that it moves at most `max_step` a frame (the next points catch up),
/// marking the frames slowed.
fn limit_speed(path: &mut [Vec3], max_step: f32, slowed: &mut [bool]) {
    for i in 1..path.len() {
        let step = path[i] - path[i - 1];
        if step.length() > max_step {
            path[i] = path[i - 1] + step.clamp_length_max(max_step);
            slowed[i] = true;
        }
    }
}

/// A correction that covers `needed` on every axis (at least as far, the same way) and changes
/// by at most `step` a frame on each: the upper envelope of each axis's positive part and of
/// its negative part, each falling off by `step` a frame before and after the frames that
/// need it.
fn reach_ahead(needed: &[Vec3], step: f32) -> Vec<Vec3> {
    let envelope = |part: &dyn Fn(Vec3) -> Vec3| -> Vec<Vec3> {
        let mut e: Vec<Vec3> = needed.iter().map(|&v| part(v)).collect();
        for i in 1..e.len() {
            e[i] = e[i].max(e[i - 1] - Vec3::splat(step));
        }
        for i in (0..e.len().saturating_sub(1)).rev() {
            e[i] = e[i].max(e[i + 1] - Vec3::splat(step));
        }
        e
    };
    let up = envelope(&|v: Vec3| v.max(Vec3::ZERO));
    let down = envelope(&|v: Vec3| (-v).max(Vec3::ZERO));
    up.into_iter().zip(down).map(|(u, d)| u - d).collect()
}

/// The largest distance a joint moves between two poses.
fn largest_step(a: &[Vec3; Joint::COUNT], b: &[Vec3; Joint::COUNT]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0f32, f32::max)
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
