//! Stage 4.4: the hand kept a hand, in Rust after every network whatever its weights.
//!
//! Stage 4.3 holds Stage 3's anchors exactly, so when the fingering and timing ask for more
//! than a hand can do (a fingertip beyond its finger's reach from the wrist, two notes wider
//! apart than the hand spans) the bones between give, and the networks' own error stretches
//! and squeezes short bones by more than 5 % in about half the frames. Here each frame of each
//! hand is brought back within [`metrics::validity::THRESHOLDS`], the least that will do, in
//! this order (what gives first is what costs least):
//!
//! 1. **Reach.** A fingertip farther from its knuckle than its finger's length (its three
//!    bones, half [`BAND`] longer) moves the hand, not the tip: the wrist and the knuckles,
//!    as one, to a place where each knuckle reaches its tip, near where they were
//!    (alternating projections onto the five shells), and no nearer to a tip than its finger,
//!    curled as far as it goes, comes. Key contact depends on the tips alone, so this costs
//!    none; each finger turns about its knuckle to point at its tip again. Only where no
//!    place reaches every tip (a span wider than the hand's) is a tip pulled back towards its
//!    knuckle, the free ones where that lets the pressing ones be reached; a pressing tip
//!    pulled back leaves its key, and the report says when.
//! 2. **Bones and joint limits.** A finger with a bone beyond [`BAND`] of the hand's, or bent
//!    beyond a joint limit ([`skeleton::broken_fingers`]: backwards, or flexed beyond its
//!    range), gets each bone's length brought just onto the band, keeps its knuckle's
//!    direction, and bends (or straightens) at its middle and distal joints together, the
//!    least that brings it to its tip, each joint within its flexion range ([`fit_bones`]).
//!    The wrist stays, and a finger within the band and its limits is never touched, so the
//!    networks' pose is kept wherever it already is a hand's; where nothing within its range
//!    brings the finger to its tip, the tip moves onto the finger's end (the anchor relaxed by
//!    the least, counted with its time). (Tried first, on the demo's two test pieces, against
//!    Stage 4.3's 0.51 % of frames beyond a joint limit: moving joints along their bones
//!    alone, by position-based projection, 9.7 %; this bend without step 1 keeping the
//!    knuckles off tips nearer than a curled finger reaches, 4.5 %, nearly all of them
//!    overflexed; forcing a finger's miss into its last bone broke the most. A full fit of
//!    every finger to its exact bones was dropped earlier, see [`crate::stage4`]. Fitting only
//!    the fingers beyond the band kept the networks' own overflexed fingers and bent others
//!    past their range: 2.2 % of those pieces' frames beyond a limit on #29's networks, against
//!    1.3 % at Stage 4.3; with the fingers beyond a limit fitted too, 1 frame of 53 974.)
//! 3. **Hands apart.** A joint of one hand closer than [`APART_M`] to one of the other is
//!    pushed away along the line between them, the joints between the anchors most, a wrist
//!    or a fingertip that presses nothing less ([`FREE_ANCHOR`]), a pressing fingertip not at
//!    all, and the bones are fitted again, a few rounds; where the two still meet, a hand that
//!    presses nothing moves whole, bones and all.
//! 4. **Speed.** Where a joint would move faster than [`SPEED_SHARE`] of the 5 m/s limit to
//!    the next frame, the hand is moved towards its next frame, bone by bone, from the last
//!    frame back: it leaves for a far position early and arrives on time ([`limit_speed`]),
//!    its fingertips kept out of the keys; the frames moved are mended again (steps 1–3), a
//!    few rounds, and a last pass at 99 % of the limit takes what the mending left.
//!
//! Every frame repaired is counted, with its time ([`Repairs`]); what is still beyond a check
//! after the rounds (two pressing fingertips of different hands nearer than 10 mm, or joints
//! the pushes and fits did not part; a bone, a speed or a joint limit the last mending pushed
//! over) is counted as left, never hidden.

use data_schema::units::FrameRate;
use data_schema::{Finger, Hand, Joint};
use glam::Vec3;
use metrics::contact::ContactGeometry;
use metrics::skeleton::{self, BONES};
use metrics::validity::{Moment, THRESHOLDS, Tally, box_gap, inside_key, nearest_joints};

/// How far a bone may be from the hand's, as a share: 4 %, inside the 5 % a frame is checked
/// against, so rounding and the last round's residue stay within it.
pub const BAND: f32 = 0.04;
/// How far apart the two hands' joints are kept, metres: 12 mm, 2 mm beyond the 10 mm the
/// validity report checks, so that the bones fitted after a push stay beyond it.
pub const APART_M: f32 = 0.012;
/// How far a refitted finger's end may miss its tip, metres: 0.5 mm (2 % of a distal bone,
/// which takes up the miss where that keeps it within [`BAND`]); farther, the tip moves onto
/// the finger's end.
const MISS_M: f32 = 0.0005;
/// Steps a slowed frame's pose is searched in, from the most the speed allows towards the
/// next frame's, for one with no fingertip deeper in a key ([`limit_speed`]).
const DEPTH_STEPS: usize = 32;
/// Rounds of alternating projection of the wrist onto the tips' reach.
const REACH_ROUNDS: usize = 64;
/// Rounds of slowing the hands and mending the frames slowed.
const SPEED_ROUNDS: usize = 8;
/// Rounds of pushing the hands apart and fitting their bones again (each loop of [`mend`]).
/// The fitting gives back part of each push, the more so since fingers beyond a joint limit
/// are fitted too: 16 rounds left 9 frames of sim-124 (a test piece of the default corpus)
/// with the hands within 10 mm, 64 left 2, 256 only the one where two pressing fingertips
/// meet. Frames whose hands stay apart end after the first round.
const APART_ROUNDS: usize = 256;

/// The share of the speed limit a frame is brought within: 90 %, so the bones fitted again
/// after the hand is slowed (a few mm) keep it under [`THRESHOLDS`]'s 5 m/s.
const SPEED_SHARE: f32 = 0.9;
/// How much of a push between the hands a wrist or a fingertip that presses nothing takes,
/// against 1 for the joints between: the anchors give least (a pressing fingertip none).
const FREE_ANCHOR: f32 = 0.5;

/// The wrist, then each finger's MCP, PIP, DIP and tip, as indices into a 21-joint frame.
fn chain(finger: usize) -> [usize; 5] {
    [
        0,
        1 + 4 * finger,
        2 + 4 * finger,
        3 + 4 * finger,
        4 + 4 * finger,
    ]
}

/// Whether a joint is an anchor (the wrist or a fingertip), which only reach may move.
fn is_anchor(joint: usize) -> bool {
    joint.is_multiple_of(4)
}

/// What Stage 4.4 changed in one hand of one piece.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct HandRepairs {
    /// Frames where the wrist and knuckles moved to bring the fingertips within reach (mm
    /// moved).
    pub wrist_moved: Tally,
    /// Frames where a fingertip was pulled back within reach (mm; `what` says whether it
    /// pressed a key, which it then leaves).
    pub tips_pulled: Tally,
    /// Of those, frames where a pressing fingertip was pulled back.
    pub pressing_tips_pulled: usize,
    /// Frames where a finger was fitted: a bone brought back within [`BAND`], or a finger
    /// bent back within its joint limits.
    pub bones_fitted: usize,
    /// Frames where a fingertip moved onto the end of its finger, fitted as near to it as its
    /// bones and range allow (mm; `what` says whether it pressed a key).
    pub tips_to_bones: Tally,
    /// Frames where the hand was moved towards its next frame to stay within the speed limit
    /// (mm, the most a joint moved).
    pub slowed: Tally,
    /// Frames where the wrist or a fingertip is not where Stage 3 put it, for any of the
    /// repairs above.
    pub anchors_moved: usize,
    /// Frames still with a bone beyond ±5 %.
    pub bones_left: usize,
    /// Frames still with a joint faster than 5 m/s.
    pub speed_left: usize,
    /// Frames still with a finger beyond a joint limit (`metrics validity`'s joint limits).
    pub limits_left: usize,
    /// Mean distance a joint moved, mm, over every joint of every frame.
    pub mean_change_mm: f64,
}

/// What Stage 4.4 changed in one piece.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Repairs {
    /// Left, right.
    pub hands: [HandRepairs; 2],
    /// Frames where joints of the two hands were pushed apart (mm pushed).
    pub hands_parted: Tally,
    /// Frames still with the hands' joints nearer than 10 mm (`metrics validity`'s hands
    /// through each other: two pressing fingertips that meet, or joints the rounds of pushes
    /// and fits did not part).
    pub hands_left: usize,
}

impl Repairs {
    /// Whether anything was changed or left.
    pub fn any(&self) -> bool {
        self.hands_parted.frames > 0
            || self.hands_left > 0
            || self.hands.iter().any(|h| {
                h.wrist_moved.frames
                    + h.tips_pulled.frames
                    + h.bones_fitted
                    + h.tips_to_bones.frames
                    + h.slowed.frames
                    + h.bones_left
                    + h.speed_left
                    + h.limits_left
                    > 0
            })
    }
}

/// A fingertip moved: the finger, how far (mm), whether it pressed a key.
type TipMove = (usize, f64, bool);

/// What mending one frame of both hands did ([`mend`]), left first; merged over the passes.
#[derive(Clone, Copy, Debug, Default)]
struct Mended {
    /// How far the wrist and knuckles moved into reach, mm.
    wrist_mm: [f64; 2],
    /// The fingertip pulled back farthest into reach.
    pulled: [Option<TipMove>; 2],
    /// Whether a bone was fitted.
    fitted: [bool; 2],
    /// The fingertip moved farthest onto its fitted finger.
    to_bones: [Option<TipMove>; 2],
    /// How far the hands' joints were pushed apart in all, mm.
    pushed_mm: f64,
}

impl Mended {
    /// What either pass did: the larger move of each.
    fn merge(&mut self, other: Mended) {
        for h in 0..2 {
            self.wrist_mm[h] = self.wrist_mm[h].max(other.wrist_mm[h]);
            self.pulled[h] = farther(self.pulled[h], other.pulled[h]);
            self.fitted[h] |= other.fitted[h];
            self.to_bones[h] = farther(self.to_bones[h], other.to_bones[h]);
        }
        self.pushed_mm = self.pushed_mm.max(other.pushed_mm);
    }
}

/// The farther of two fingertip moves.
fn farther(a: Option<TipMove>, b: Option<TipMove>) -> Option<TipMove> {
    match (a, b) {
        (Some(x), Some(y)) => Some(if y.1 > x.1 { y } else { x }),
        (x, y) => x.or(y),
    }
}

/// Keeps both hands' frames (21 joints in MANO order, left first) hands: `bones` each hand's
/// own lengths ([`metrics::skeleton::bones`] order), `pressing` which fingertips press a key in
/// each frame, `keys` the piano (a hand slowed keeps its fingertips out of the keys), `rate`
/// the frames' rate (for the speed limit and the moments' times).
pub fn keep(
    frames: [&mut [[Vec3; Joint::COUNT]]; 2],
    bones: &[[f32; BONES]; 2],
    pressing: [&[[bool; 5]]; 2],
    keys: &ContactGeometry,
    rate: FrameRate,
) -> Repairs {
    let [left, right] = frames;
    let n = left.len().min(right.len());
    let (left, right) = (&mut left[..n], &mut right[..n]);
    let original = [left.to_vec(), right.to_vec()];
    let press = |h: usize, t: usize| pressing[h].get(t).copied().unwrap_or([false; 5]);
    let mut mended: Vec<Mended> = (0..n)
        .map(|t| {
            mend(
                &mut left[t],
                &mut right[t],
                bones,
                [press(0, t), press(1, t)],
            )
        })
        .collect();
    let slowed = slow(left, right, bones, &press, keys, rate, &mut mended);
    let mut repairs = Repairs::default();
    for (h, frames) in [&*left, &*right].into_iter().enumerate() {
        let hand = Hand::BOTH[h];
        let moment = |t: usize, what: String, value: f64| Moment {
            time_s: rate.time_of(t as u32),
            frame: t,
            hand: hand.word(),
            what,
            value,
        };
        let tip = |(finger, mm, pressed): TipMove, t: usize| {
            let name = Joint::fingertips()[finger];
            let what = if pressed {
                format!("{name} (pressing: leaves its key)")
            } else {
                name.to_string()
            };
            moment(t, what, mm)
        };
        let r = &mut repairs.hands[h];
        for (t, m) in mended.iter().enumerate() {
            if m.wrist_mm[h] > 0.0 {
                r.wrist_moved
                    .count(moment(t, "wrist".into(), m.wrist_mm[h]));
            }
            if let Some(p) = m.pulled[h] {
                r.tips_pulled.count(tip(p, t));
                r.pressing_tips_pulled += usize::from(p.2);
            }
            if let Some(p) = m.to_bones[h] {
                r.tips_to_bones.count(tip(p, t));
            }
            r.bones_fitted += usize::from(m.fitted[h]);
        }
        for &(t, mm) in &slowed[h] {
            let what = "the hand, ahead of its next frame".to_string();
            r.slowed.count(moment(t, what, f64::from(mm) * 1000.0));
        }
        let limit = THRESHOLDS.speed_m_s / rate.fps() as f32;
        for (t, frame) in frames.iter().enumerate() {
            let anchor_moved = (0..Joint::COUNT)
                .filter(|&j| is_anchor(j))
                .any(|j| frame[j] != original[h][t][j]);
            r.anchors_moved += usize::from(anchor_moved);
            r.bones_left += usize::from(beyond(frame, &bones[h], THRESHOLDS.bone_share));
            r.limits_left +=
                usize::from(skeleton::broken(frame, hand, &skeleton::HAND_LIMITS).any());
            let fastest = t
                .checked_sub(1)
                .map_or(0.0, |s| farthest(frame, &frames[s]));
            r.speed_left += usize::from(fastest > limit);
        }
        let change: f64 = frames
            .iter()
            .flatten()
            .zip(original[h].iter().flatten())
            .map(|(a, b)| f64::from(a.distance(*b)))
            .sum();
        r.mean_change_mm = if n > 0 {
            change / (n * Joint::COUNT) as f64 * 1000.0
        } else {
            0.0
        };
    }
    for (t, m) in mended.iter().enumerate() {
        if m.pushed_mm > 0.0 {
            repairs.hands_parted.count(Moment {
                time_s: rate.time_of(t as u32),
                frame: t,
                hand: "both",
                what: "joints pushed apart".into(),
                value: m.pushed_mm,
            });
        }
        repairs.hands_left += usize::from(nearest(&left[t], &right[t]) < THRESHOLDS.hands_apart_m);
    }
    repairs
}

/// Step 4 (module doc) on both hands' frames, the frames slowed mended again into `mended`:
/// the frames slowed in each hand, with the most a joint of each moved (m).
fn slow(
    left: &mut [[Vec3; Joint::COUNT]],
    right: &mut [[Vec3; Joint::COUNT]],
    bones: &[[f32; BONES]; 2],
    press: &dyn Fn(usize, usize) -> [bool; 5],
    keys: &ContactGeometry,
    rate: FrameRate,
    mended: &mut [Mended],
) -> [Vec<(usize, f32)>; 2] {
    // Each hand slowed where it moves faster than a hand can, then the frames it changed
    // mended again, a few rounds (mending moves a joint a few mm, which can take a step just
    // over the limit again).
    let step_m = SPEED_SHARE * THRESHOLDS.speed_m_s / rate.fps() as f32;
    let mut slowed: [Vec<(usize, f32)>; 2] = [Vec::new(), Vec::new()];
    for _ in 0..SPEED_ROUNDS {
        let now = [
            limit_speed(left, step_m, keys),
            limit_speed(right, step_m, keys),
        ];
        let mut again: Vec<usize> = now.iter().flatten().map(|&(t, _)| t).collect();
        if again.is_empty() {
            break;
        }
        again.sort_unstable();
        again.dedup();
        for t in again {
            let m = mend(
                &mut left[t],
                &mut right[t],
                bones,
                [press(0, t), press(1, t)],
            );
            mended[t].merge(m);
        }
        for (all, now) in slowed.iter_mut().zip(now) {
            all.extend(now);
        }
    }
    // Last, at 99 % of the limit, whatever the mending left over it, with nothing mended
    // after: a hand moved bone by bone between two frames whose bones are within the band
    // keeps them so ([`towards`]).
    let last_m = 0.99 * THRESHOLDS.speed_m_s / rate.fps() as f32;
    for (all, frames) in slowed.iter_mut().zip([&mut *left, &mut *right]) {
        all.extend(limit_speed(frames, last_m, keys));
    }
    // A frame slowed in more than one round is counted once, with the most it moved.
    for s in &mut slowed {
        s.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
        s.dedup_by_key(|m| m.0);
    }
    slowed
}

/// Steps 1–3 (module doc) on one frame of both hands: reach, bones, the hands apart.
fn mend(
    left: &mut [Vec3; Joint::COUNT],
    right: &mut [Vec3; Joint::COUNT],
    bones: &[[f32; BONES]; 2],
    press: [[bool; 5]; 2],
) -> Mended {
    let mut m = Mended::default();
    let with_press = |fit: Fit, h: usize| fit.tip.map(|(f, mm)| (f, mm, press[h][f]));
    for (h, frame) in [&mut *left, &mut *right].into_iter().enumerate() {
        let (wrist_mm, pulled) = into_reach(frame, &bones[h], &press[h]);
        m.wrist_mm[h] = wrist_mm;
        m.pulled[h] = pulled;
        let fit = fit_bones(frame, &bones[h], Hand::BOTH[h]);
        m.fitted[h] = fit.changed;
        m.to_bones[h] = with_press(fit, h);
    }
    for _ in 0..APART_ROUNDS {
        let moved = part(left, right, &press);
        m.pushed_mm += f64::from(moved) * 1000.0;
        if moved == 0.0 {
            break;
        }
        for (h, frame) in [&mut *left, &mut *right].into_iter().enumerate() {
            let fit = fit_bones(frame, &bones[h], Hand::BOTH[h]);
            m.fitted[h] |= fit.changed;
            m.to_bones[h] = farther(m.to_bones[h], with_press(fit, h));
        }
    }
    // Where the pushes and the bones undo each other (a joint pushed off, its finger bent back
    // onto its tip), a hand that presses nothing moves whole, bones and all (half each where
    // neither presses); where both press, each moves half but for its pressing fingertips,
    // and its bones are fitted again.
    let free = press.map(|p| !p.iter().any(|&b| b));
    for _ in 0..APART_ROUNDS {
        let Some((d, from, to)) = closest_pair(left, right) else {
            break;
        };
        let pressing = |h: usize, j: usize| is_anchor(j) && j > 0 && press[h][j / 4 - 1];
        if d >= THRESHOLDS.hands_apart_m || (pressing(0, from) && pressing(1, to)) {
            break;
        }
        let away = (right[to] - left[from]).normalize_or(Vec3::Y) * (APART_M - d);
        let shares = match free {
            [true, false] => [1.0, 0.0],
            [false, true] => [0.0, 1.0],
            _ => [0.5, 0.5],
        };
        for (h, (frame, sign)) in [(&mut *left, -1.0), (&mut *right, 1.0)]
            .into_iter()
            .enumerate()
        {
            if shares[h] == 0.0 {
                continue;
            }
            for (j, p) in frame.iter_mut().enumerate() {
                if !pressing(h, j) {
                    *p += away * (sign * shares[h]);
                }
            }
            if !free[h] {
                let fit = fit_bones(frame, &bones[h], Hand::BOTH[h]);
                m.fitted[h] |= fit.changed;
                m.to_bones[h] = farther(m.to_bones[h], with_press(fit, h));
            }
        }
        m.pushed_mm += f64::from(APART_M - d) * 1000.0;
    }
    m
}

/// The two nearest joints of the hands, where nearer than [`APART_M`]: how far apart, the
/// left's joint, the right's.
fn closest_pair(
    left: &[Vec3; Joint::COUNT],
    right: &[Vec3; Joint::COUNT],
) -> Option<(f32, usize, usize)> {
    (box_gap(left, right) < APART_M).then(|| nearest_joints(left, right))
}

/// Step 4 (module doc): where a joint of the hand moves more than `step_m` to the next frame,
/// the frame is moved towards the next one ([`towards`]) as little as brings every joint
/// within `step_m` of it and no fingertip deeper into a key than either frame has it: from
/// the last frame back, so the hand leaves for a far position early and arrives
/// on time, as a pianist's hand does ahead of a leap. Returns the frames moved, and the most a
/// joint of each moved (m).
fn limit_speed(
    frames: &mut [[Vec3; Joint::COUNT]],
    step_m: f32,
    keys: &ContactGeometry,
) -> Vec<(usize, f32)> {
    // How deep each fingertip is inside a key (below its fully pressed top; −∞ over none).
    let depths = |frame: &[Vec3; Joint::COUNT]| {
        Joint::fingertips().map(|tip| {
            inside_key(keys, frame[tip.index()], None).map_or(f32::NEG_INFINITY, |(_, d)| d)
        })
    };
    let mut slowed = Vec::new();
    for t in (0..frames.len().saturating_sub(1)).rev() {
        let next = frames[t + 1];
        let now = frames[t];
        if farthest(&now, &next) <= step_m {
            continue;
        }
        // No fingertip deeper inside a key than in either frame, or than half the depth
        // `metrics validity` allows (so that rounding leaves it within).
        let deepest: [f32; 5] = {
            let (a, b) = (depths(&now), depths(&next));
            std::array::from_fn(|f| a[f].max(b[f]).max(THRESHOLDS.key_depth_m / 2.0))
        };
        let fits = |pose: &[Vec3; Joint::COUNT]| {
            farthest(pose, &next) <= step_m
                && depths(pose).iter().zip(&deepest).all(|(d, most)| d <= most)
        };
        // The most of its own pose the frame keeps (1: all of it, 0: the next frame's, which
        // fits): the most the speed allows, found by halving, then the most of that below
        // which no fingertip is deeper in a key, in steps. A fingertip can sweep through a key
        // only part of the way between two poses, so halving on both at once could settle on
        // the next frame where a pose nearer this one fits, and then the frame before it, the
        // hand frozen for dozens of frames.
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..24 {
            let mid = 0.5 * (lo + hi);
            if farthest(&towards(&next, &now, mid), &next) <= step_m {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let keep = (0..=DEPTH_STEPS)
            .map(|i| lo * (1.0 - i as f32 / DEPTH_STEPS as f32))
            .find(|&keep| fits(&towards(&next, &now, keep)))
            .unwrap_or(0.0);
        let to = towards(&next, &now, keep);
        slowed.push((t, farthest(&to, &now)));
        frames[t] = to;
    }
    slowed.reverse();
    slowed
}

/// The pose `keep` of the way from `from` to `to` (0: `from`, 1: `to`), bone by bone: the
/// wrist along the line between, each bone turned between its two directions and its length
/// between its two lengths, so that a hand whose bones are within [`BAND`] in both frames
/// stays so between them (a straight blend of the joints would shorten a bone that turns).
fn towards(
    from: &[Vec3; Joint::COUNT],
    to: &[Vec3; Joint::COUNT],
    keep: f32,
) -> [Vec3; Joint::COUNT] {
    let mut out = *from;
    out[0] = from[0].lerp(to[0], keep);
    for f in 0..5 {
        let c = chain(f);
        for k in 1..5 {
            let (a, b) = (from[c[k]] - from[c[k - 1]], to[c[k]] - to[c[k - 1]]);
            let length = a.length() + (b.length() - a.length()) * keep;
            let direction = a
                .normalize_or_zero()
                .lerp(b.normalize_or_zero(), keep)
                .normalize_or(a.normalize_or(Vec3::X));
            out[c[k]] = out[c[k - 1]] + direction * length;
        }
    }
    out
}

/// The farthest any joint lies from the same joint of `other`, metres.
fn farthest(frame: &[Vec3; Joint::COUNT], other: &[Vec3; Joint::COUNT]) -> f32 {
    frame
        .iter()
        .zip(other)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f32::max)
}

/// How far each finger reaches from its knuckle: its three bones end to end, each half
/// [`BAND`] longer (the rest of the band is left for fitting it).
fn reach(bones: &[f32; BONES]) -> [f32; 5] {
    std::array::from_fn(|f| bones[4 * f + 1..4 * f + 4].iter().sum::<f32>() * (1.0 + BAND / 2.0))
}

/// How near its knuckle each fingertip can come: the finger curled as far as its middle and
/// distal joints go, its bones half [`BAND`] shorter.
fn nearest_reach(bones: &[f32; BONES]) -> [f32; 5] {
    let limits = &skeleton::HAND_LIMITS;
    std::array::from_fn(|f| {
        let l = |k: usize| bones[4 * f + k] * (1.0 - BAND / 2.0);
        let (m, d) = (
            limits.middle_max_deg[f].to_radians(),
            limits.distal_max_deg[f].to_radians(),
        );
        let along = |angle: f32| glam::Vec2::new(angle.cos(), angle.sin());
        (along(0.0) * l(1) + along(m) * l(2) + along(m + d) * l(3)).length()
    })
}

/// Step 1 (module doc): the wrist and knuckles moved as one so each knuckle is within reach
/// of its tip, else tips pulled back towards their knuckles. Returns how far the hand moved,
/// mm, and the tip pulled back farthest (finger, mm, whether it pressed).
fn into_reach(
    frame: &mut [Vec3; Joint::COUNT],
    bones: &[f32; BONES],
    pressing: &[bool; 5],
) -> (f64, Option<(usize, f64, bool)>) {
    let (reach, nearest) = (reach(bones), nearest_reach(bones));
    let (mcps, tips): ([usize; 5], [usize; 5]) = (
        std::array::from_fn(|f| 1 + 4 * f),
        std::array::from_fn(|f| 4 + 4 * f),
    );
    // Each tip asks the palm's move `v` to lie within its reach of `tip - mcp`, and no
    // nearer to it than a curled finger comes: how far it lies outside that shell.
    let short = |frame: &[Vec3; Joint::COUNT], v: Vec3, f: usize| {
        let l = (frame[tips[f]] - frame[mcps[f]] - v).length();
        (l - reach[f]).max(nearest[f] - l)
    };
    if (0..5).all(|f| short(frame, Vec3::ZERO, f) <= 0.0) {
        return (0.0, None);
    }
    // Alternating projections of `v` onto the shells of the tips `which` asks for; whether
    // they all reach.
    let project = |frame: &[Vec3; Joint::COUNT], v: &mut Vec3, which: &dyn Fn(usize) -> bool| {
        for _ in 0..REACH_ROUNDS {
            let mut moved = false;
            for f in (0..5).filter(|&f| which(f)) {
                let centre = frame[tips[f]] - frame[mcps[f]];
                let d = *v - centre;
                let l = d.length();
                if l > reach[f] {
                    *v = centre + d * (reach[f] / l);
                    moved = true;
                } else if l < nearest[f] {
                    // The knuckle away from its tip (up, where they coincide).
                    *v = centre + d.normalize_or(Vec3::Z) * nearest[f];
                    moved = true;
                }
            }
            if !moved {
                break;
            }
        }
        (0..5).all(|f| !which(f) || short(frame, *v, f) <= reach[f] * 1e-4)
    };
    let before = *frame;
    let mut v = Vec3::ZERO;
    let mut pulled: Option<(usize, f64, bool)> = None;
    if !project(frame, &mut v, &|_| true) {
        // No place reaches every tip: one that reaches the pressing ones, where there is one,
        // and the rest pulled back to it; else every tip beyond reach pulled back.
        let reaches_pressing = project(frame, &mut v, &|f| pressing[f]);
        for f in (0..5).filter(|&f| !(reaches_pressing && pressing[f])) {
            let from = frame[mcps[f]] + v;
            let d = frame[tips[f]] - from;
            let l = d.length();
            if l > reach[f] {
                frame[tips[f]] = from + d * (reach[f] / l);
                let mm = f64::from(l - reach[f]) * 1000.0;
                if pulled.is_none_or(|p| mm > p.1) {
                    pulled = Some((f, mm, pressing[f]));
                }
            }
        }
    }
    // The wrist and knuckles move by `v`; each finger turns about its knuckle to point at its
    // tip as before, so it keeps its shape for step 2.
    frame[0] += v;
    for f in 0..5 {
        let c = chain(f);
        let mcp = before[c[1]] + v;
        let turn = glam::Quat::from_rotation_arc(
            (before[c[4]] - before[c[1]]).normalize_or(Vec3::X),
            (frame[c[4]] - mcp).normalize_or(Vec3::X),
        );
        frame[c[1]] = mcp;
        for j in [c[2], c[3]] {
            frame[j] = mcp + turn * (before[j] - before[c[1]]);
        }
    }
    (f64::from(v.length()) * 1000.0, pulled)
}

/// What fitting one hand's bones did.
#[derive(Clone, Copy, Debug, Default)]
struct Fit {
    /// Whether any joint moved.
    changed: bool,
    /// The fingertip moved farthest onto its finger's end (finger, mm), where no bend within
    /// the finger's range brought the finger to it.
    tip: Option<(usize, f64)>,
}

/// Step 2 (module doc): every bone of `frame` brought within [`BAND`] of `bones` and every
/// finger within its joint limits, the wrist held. A finger whose bones are all within the
/// band and that breaks no limit is left as it is; one that is not keeps its knuckle's
/// direction from the wrist and its bones' plane, each bone's length brought to the band, and
/// bends or straightens at its middle and distal joints together (the distal by ⅔ of the
/// middle's turn, as tendons couple them), the least that brings its end to the fingertip,
/// each joint's angle kept between straight and its range's end (one beyond them brought back
/// to them); then the finger turns about its knuckle onto the tip. Where nothing within its
/// range reaches the tip exactly, or the tip kept where it is would bend the last joint beyond
/// a limit, the tip moves onto the finger's end, along the line to its knuckle (the least move
/// of the anchor that keeps the bones and the range; forcing the miss into the last bone
/// instead broke the most limits).
fn fit_bones(frame: &mut [Vec3; Joint::COUNT], bones: &[f32; BONES], hand: Hand) -> Fit {
    // Knuckles in one place (no axis) flex about the keyboard's length.
    let axis = skeleton::flexion_axis(frame, hand)
        .try_normalize()
        .unwrap_or(Vec3::Y);
    let limits = &skeleton::HAND_LIMITS;
    let broken = skeleton::broken_fingers(frame, hand, limits);
    let mut fit = Fit::default();
    for f in 0..5 {
        let c = chain(f);
        let b = &bones[4 * f..4 * f + 4];
        let length = |k: usize, frame: &[Vec3; Joint::COUNT]| frame[c[k]].distance(frame[c[k + 1]]);
        let within = (0..4).all(|k| {
            let l = length(k, frame);
            l >= b[k] * (1.0 - BAND) && l <= b[k] * (1.0 + BAND)
        });
        if within && !broken[f].any() {
            continue;
        }
        let band = |k: usize, l: f32| l.clamp(b[k] * (1.0 - BAND), b[k] * (1.0 + BAND));
        let along = |k: usize| {
            let d = frame[c[k + 1]] - frame[c[k]];
            d.try_normalize()
                .unwrap_or_else(|| (frame[c[4]] - frame[c[0]]).normalize_or(Vec3::X))
        };
        // The knuckle along its own direction from the wrist.
        let palm = along(0);
        let mcp = frame[c[0]] + palm * band(0, length(0, frame));
        let u = [along(1), along(2), along(3)];
        let mut l = [1, 2, 3].map(|k| band(k, length(k, frame)));
        let tip = frame[c[4]];
        let reach = tip.distance(mcp);
        // The finger bends in its own plane, towards the palm's side where the knuckles' line
        // tells it (a finger turned across the hand keeps the way it bends); a straight
        // finger about the knuckles' line, made square to it.
        let own = u[0].cross(u[1]) + u[1].cross(u[2]);
        let axis = if own.length() > 1e-3 {
            let own = own.normalize();
            if own.dot(axis) < -0.2 { -own } else { own }
        } else {
            (axis - axis.dot(u[0]) * u[0]).normalize_or(axis)
        };
        // Its bones laid into that plane, so a turn about the axis is the joint's whole angle
        // and the ranges below hold as `metrics pose` measures them.
        let u = u.map(|d| (d - d.dot(axis) * axis).normalize_or(d));
        let (middle_now, distal_now) = (flexion(u[0], u[1], axis), flexion(u[1], u[2], axis));
        let (middle_max, distal_max) = (
            limits.middle_max_deg[f].to_radians(),
            limits.distal_max_deg[f].to_radians(),
        );
        let middle_room = (middle_max - middle_now).max(0.0);
        let distal_room = (distal_max - distal_now).max(0.0);
        // `turn` bends the middle joint by `turn` and the distal by ⅔ of it, each joint's angle
        // kept within its range: a joint bent backwards comes to straight at once, one flexed
        // beyond its range back to the range's end, whatever the turn.
        let bend = |turn: f32| {
            let middle = (middle_now + turn).clamp(0.0, middle_max);
            let distal = (distal_now + turn * 2.0 / 3.0).clamp(0.0, distal_max);
            [
                u[0],
                glam::Quat::from_axis_angle(axis, middle) * u[0],
                glam::Quat::from_axis_angle(axis, middle + distal) * u[0],
            ]
        };
        let span = |turn: f32, l: &[f32; 3]| {
            let d = bend(turn);
            (d[0] * l[0] + d[1] * l[1] + d[2] * l[2]).length()
        };
        let most = middle_room.max(1.5 * distal_room);
        let least = -(middle_now.max(1.5 * distal_now)).max(0.0);
        // Where even the straightest (or most bent) finger falls short of (or beyond) its tip,
        // its bones are stretched (or shortened) as far as the band lets them, those with room
        // taking up what the others cannot.
        for _ in 0..4 {
            let (straightest, most_bent) = (span(least, &l), span(most, &l));
            let scale = if straightest < reach {
                reach / straightest
            } else if most_bent > reach {
                reach / most_bent
            } else {
                break;
            };
            l = [0, 1, 2].map(|k| band(k + 1, l[k] * scale));
        }
        // More bend, a shorter span: bisect towards the tip's distance from the knuckle.
        let (mut lo, mut hi) = if span(0.0, &l) > reach {
            (0.0, most)
        } else {
            (least, 0.0)
        };
        for _ in 0..32 {
            let mid = 0.5 * (lo + hi);
            if span(mid, &l) > reach {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let turn = 0.5 * (lo + hi);
        let miss = (span(turn, &l) - reach).abs();
        fit.changed = true;
        let d = bend(turn);
        let points_at = d[0] * l[0] + d[1] * l[1] + d[2] * l[2];
        let onto = glam::Quat::from_rotation_arc(
            points_at.normalize_or(Vec3::X),
            (tip - mcp).normalize_or(Vec3::X),
        );
        frame[c[1]] = mcp;
        frame[c[2]] = mcp + onto * d[0] * l[0];
        frame[c[3]] = frame[c[2]] + onto * d[1] * l[1];
        // The distal bone as it ends up takes up a miss under [`MISS_M`], unless that would
        // bring it halfway from the band to the 5 % checked.
        let last = frame[c[3]].distance(tip) / b[3];
        if miss > MISS_M
            || (last - 1.0).abs() > (BAND + THRESHOLDS.bone_share) / 2.0
            || skeleton::broken_finger(frame, hand, Finger::ALL[f], limits).any()
        {
            frame[c[4]] = mcp + onto * points_at;
            let mm = f64::from(miss) * 1000.0;
            if fit.tip.is_none_or(|(_, most)| mm > most) {
                fit.tip = Some((f, mm));
            }
        }
    }
    fit
}

/// The flexion from bone `a` to the next bone `b`, radians, positive towards the palm (turning
/// about `axis`, [`skeleton::flexion_axis`]).
fn flexion(a: Vec3, b: Vec3, axis: Vec3) -> f32 {
    a.cross(b).dot(axis).atan2(a.dot(b))
}

/// How much of a push between the hands a joint takes: a pressing fingertip none, the wrist
/// and a free fingertip [`FREE_ANCHOR`], the joints between 1.
fn weight(joint: usize, press: &[bool; 5]) -> f32 {
    match joint {
        0 => FREE_ANCHOR,
        j if is_anchor(j) && press[j / 4 - 1] => 0.0,
        j if is_anchor(j) => FREE_ANCHOR,
        _ => 1.0,
    }
}

/// Whether a bone of `frame` is more than `share` longer or shorter than in `bones`.
fn beyond(frame: &[Vec3; Joint::COUNT], bones: &[f32; BONES], share: f32) -> bool {
    skeleton::lengths(frame)
        .iter()
        .zip(bones)
        .any(|(l, b)| (l / b - 1.0).abs() > share)
}

/// Step 3 (module doc): pushes apart every pair of joints of the two hands nearer than
/// [`APART_M`] but two pressing fingertips, each by its share ([`weight`]); how far it pushed.
// Both hands' joints change inside the loop over their pairs, so it runs over indices.
#[allow(clippy::needless_range_loop)]
fn part(
    left: &mut [Vec3; Joint::COUNT],
    right: &mut [Vec3; Joint::COUNT],
    press: &[[bool; 5]; 2],
) -> f32 {
    if box_gap(left, right) >= APART_M {
        return 0.0;
    }
    let mut pushed = 0.0;
    for a in 0..Joint::COUNT {
        for b in 0..Joint::COUNT {
            let d = right[b] - left[a];
            let l = d.length();
            if l >= APART_M {
                continue;
            }
            let (wa, wb) = (weight(a, &press[0]), weight(b, &press[1]));
            if wa + wb == 0.0 {
                continue;
            }
            // Coincident joints: the left hand goes towards the bass (−y).
            let dir = if l > 1e-9 { d / l } else { Vec3::Y };
            let gap = APART_M - l;
            left[a] -= dir * (gap * wa / (wa + wb));
            right[b] += dir * (gap * wb / (wa + wb));
            pushed += gap;
        }
    }
    pushed
}

/// The nearest any joint of `left` comes to one of `right`, metres (infinite where farther
/// than [`APART_M`]).
fn nearest(left: &[Vec3; Joint::COUNT], right: &[Vec3; Joint::COUNT]) -> f32 {
    closest_pair(left, right).map_or(f32::INFINITY, |c| c.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::Segment;

    /// A hand palm down with its fingers along −x, knuckles 20 mm apart (the thumb's towards
    /// the bass for the right hand, the treble for the left), each finger curling down (3, 12,
    /// 27 mm below its knuckle), the wrist 80 mm behind the knuckles (`at`: the middle
    /// knuckle).
    fn flat(at: Vec3, hand: Hand) -> [Vec3; Joint::COUNT] {
        let side = if hand == Hand::Right { 1.0 } else { -1.0 };
        let mut frame = [Vec3::ZERO; Joint::COUNT];
        frame[0] = at + Vec3::new(0.08, 0.0, 0.0);
        for (f, finger) in Finger::ALL.into_iter().enumerate() {
            let y = side * (-0.04 + 0.02 * f as f32);
            for (s, segment) in Segment::ALL.into_iter().enumerate() {
                frame[Joint::of(finger, segment).index()] =
                    at + Vec3::new(-0.025 * s as f32, y, -0.003 * (s * s) as f32);
            }
        }
        frame
    }

    #[test]
    fn each_frame_is_mended_the_least_way_and_every_repair_is_counted_at_its_frame() {
        let home = Vec3::new(0.05, 0.5, 0.05);
        let hand = flat(home, Hand::Left);
        let bones = skeleton::lengths(&hand);
        let thumb_tip = Joint::of(Finger::Thumb, Segment::Tip).index();
        let pinky_tip = Joint::of(Finger::Pinky, Segment::Tip).index();
        let index_pip = Joint::of(Finger::Index, Segment::Pip).index();
        let middle_tip = Joint::of(Finger::Middle, Segment::Tip).index();
        let mut left = vec![hand; 6];
        // Frame 1: the index finger's middle joint 8 mm up, stretching both its bones 5 %.
        left[1][index_pip].z += 0.008;
        // Frame 2: the thumb's tip 40 mm further out, beyond its finger's reach.
        left[2][thumb_tip].x -= 0.04;
        // Frame 3: the thumb's tip and the pinky's 0.40 m apart, wider than any wrist reaches.
        left[3][thumb_tip].y -= 0.2;
        left[3][pinky_tip].y += 0.2;
        // The right hand far away, but in frames 4 and 5, where it lies 5 mm above the left
        // (its middle finger over the left's).
        let mut right = vec![flat(home + Vec3::new(0.0, 0.4, 0.0), Hand::Right); 6];
        right[4] = flat(home + Vec3::new(0.0, 0.0, 0.005), Hand::Right);
        right[5] = right[4];
        let mut pressing = vec![[false; 5]; 6];
        pressing[3][4] = true;
        // Frame 5: both middle fingers press.
        pressing[5][2] = true;
        let before = (left.clone(), right.clone());
        // One frame a second, so that no jump here is faster than a hand (step 4: its own
        // test below).
        let rate = FrameRate::new(1, 1).unwrap();
        let r = keep(
            [&mut left, &mut right],
            &[bones, bones],
            [&pressing, &pressing],
            &ContactGeometry::new(&data_schema::mesh::PianoMesh::standard()),
            rate,
        );
        let frames = |t: &Tally| {
            let mut at: Vec<usize> = t.worst.iter().map(|m| m.frame).collect();
            at.sort();
            at
        };
        let l = &r.hands[0];
        // Frame 0 was a hand already: untouched.
        assert_eq!(left[0], before.0[0]);
        // Frame 1: the anchors stay, the joint comes back within the band.
        assert_eq!((left[1][0], left[1][thumb_tip]), (hand[0], hand[thumb_tip]));
        assert!(!beyond(&left[1], &bones, THRESHOLDS.bone_share));
        assert!(left[1][index_pip].distance(before.0[1][index_pip]) < 0.008);
        // Frame 2: the wrist moves, the tips stay.
        assert_eq!(frames(&l.wrist_moved), [2, 3]);
        assert_eq!(left[2][thumb_tip], before.0[2][thumb_tip]);
        assert!(left[2][0].distance(hand[0]) > 0.001);
        assert!(!beyond(&left[2], &bones, THRESHOLDS.bone_share));
        // Frame 3: the free thumb is pulled back, the pressing pinky stays on its key.
        assert_eq!(frames(&l.tips_pulled), [3]);
        assert_eq!(l.tips_pulled.worst[0].what, "thumb_tip");
        assert_eq!(l.pressing_tips_pulled, 0);
        assert_eq!(left[3][pinky_tip], before.0[3][pinky_tip]);
        assert!(!beyond(&left[3], &bones, THRESHOLDS.bone_share));
        // Frames 4 and 5: the hands pushed apart, fingertips and wrists too where they press
        // nothing: in frame 4 every joint ends at least 10 mm from the other hand's; in frame
        // 5 the two pressing middle fingertips stay where they are, 5 mm apart, and the frame
        // is counted as left.
        assert_eq!(frames(&r.hands_parted), [4, 5]);
        assert_eq!(r.hands_left, 1);
        assert!(nearest(&left[4], &right[4]) >= THRESHOLDS.hands_apart_m);
        assert_eq!(left[5][middle_tip], before.0[5][middle_tip]);
        assert_eq!(right[5][middle_tip], before.1[5][middle_tip]);
        for (a, p) in left[5].iter().enumerate() {
            for (b, q) in right[5].iter().enumerate() {
                if !(a == middle_tip && b == middle_tip) {
                    assert!(p.distance(*q) >= 0.008, "joints {a} and {b}");
                }
            }
        }
        for h in 0..2 {
            assert_eq!(r.hands[h].bones_left, 0, "{:?}", r.hands[h]);
            assert_eq!(r.hands[h].slowed.frames, 0, "{:?}", r.hands[h]);
        }
        assert_eq!(&frames_fitted(&before.0, &left), &[1, 2, 3, 4, 5]);
    }

    #[test]
    fn a_finger_beyond_its_range_with_its_bones_right_is_bent_back_within_it_onto_its_tip() {
        let hand = flat(Vec3::new(0.05, 0.3, 0.05), Hand::Right);
        let bones = skeleton::lengths(&hand);
        let axis = skeleton::flexion_axis(&hand, Hand::Right).normalize();
        let limits = &skeleton::HAND_LIMITS;
        // The index finger laid out again with its own bones, bent at its middle and distal
        // joints by `middle` and `distal` degrees (negative: towards the back of the hand).
        let bent = |middle: f32, distal: f32| {
            let mut frame = hand;
            let c = chain(1);
            let forward = (hand[c[2]] - hand[c[1]]).normalize();
            let turns = [0.0, middle, middle + distal];
            for k in 1..4 {
                let d = glam::Quat::from_axis_angle(axis, turns[k - 1].to_radians()) * forward;
                frame[c[k + 1]] = frame[c[k]] + d * bones[4 + k];
            }
            frame
        };
        let index_tip = Joint::of(Finger::Index, Segment::Tip).index();
        for (middle, distal, what) in [(125.0, 20.0, "overflexed"), (-15.0, 10.0, "backwards")] {
            let frame = bent(middle, distal);
            assert!(
                !beyond(&frame, &bones, BAND),
                "{what}: its bones are the hand's"
            );
            let before = skeleton::broken(&frame, Hand::Right, limits);
            assert!(before.any(), "{what}: {before:?}");
            let mut right = vec![frame];
            let mut left = vec![flat(Vec3::new(0.05, -0.2, 0.05), Hand::Left)];
            let r = keep(
                [&mut left, &mut right],
                &[bones, bones],
                [&[[false; 5]], &[[false; 5]]],
                &ContactGeometry::new(&data_schema::mesh::PianoMesh::standard()),
                FrameRate::new(1, 1).unwrap(),
            );
            let after = skeleton::broken(&right[0], Hand::Right, limits);
            assert!(!after.any(), "{what}: {after:?}");
            assert_eq!(
                right[0][index_tip], frame[index_tip],
                "{what}: the tip stays"
            );
            assert_eq!(right[0][0], frame[0], "{what}: the wrist stays");
            assert!(!beyond(&right[0], &bones, BAND), "{what}");
            // The other fingers were a hand's already: untouched.
            for j in (1..Joint::COUNT).filter(|j| !(5..=8).contains(j)) {
                assert_eq!(right[0][j], frame[j], "{what}: joint {j}");
            }
            assert_eq!(r.hands[1].bones_fitted, 1, "{what}");
            assert_eq!(r.hands[1].tips_to_bones.frames, 0, "{what}");
        }
    }

    #[test]
    fn a_slowed_frame_keeps_what_the_speed_allows_though_the_way_nearer_the_next_runs_in_a_key() {
        use data_schema::Key;
        use data_schema::keyboard::Keyboard;
        let keyboard = Keyboard::standard();
        let keys = ContactGeometry::new(&data_schema::mesh::PianoMesh::standard());
        let rate = FrameRate::new(60000, 1001).unwrap();
        let step_m = SPEED_SHARE * THRESHOLDS.speed_m_s / rate.fps() as f32;
        let bounds = |midi: i64| keyboard.key(Key::from_midi(midi).unwrap()).outline.bounds();
        // The right middle fingertip 8 mm down in C4, at the front end of C#4 and just beside
        // it, the other fingers raised 40 mm. A frame before, the whole hand was 100 mm away
        // (6 m/s): 99 mm towards the back along C#4, 5 mm over it and 14.9 mm higher. The way
        // from the pressed frame back towards it runs low through C#4 from a tenth of the way
        // to six tenths, and a hand may keep three quarters of it.
        let ((white_lo, white_hi), (black_lo, black_hi)) = (bounds(60), bounds(61));
        let back_is_high = (black_hi.x - white_hi.x).abs() < (black_lo.x - white_lo.x).abs();
        let (front_x, to_back) = if back_is_high {
            (black_lo.x, 1.0)
        } else {
            (black_hi.x, -1.0)
        };
        let press = Vec3::new(front_x + to_back * 0.002, black_lo.y - 0.0005, -0.008);
        let (dy, dz) = (0.005f32, 0.0149f32);
        let dx = (0.1f32 * 0.1 - dy * dy - dz * dz).sqrt() * to_back;
        let middle_tip = Joint::of(Finger::Middle, Segment::Tip).index();
        let raised = middle_finger_down();
        let pressed = raised.map(|p| p + press - raised[middle_tip]);
        let before = pressed.map(|p| p + Vec3::new(dx, dy, dz));
        let deepest = |frame: &[Vec3; Joint::COUNT]| {
            Joint::fingertips()
                .iter()
                .filter_map(|tip| inside_key(&keys, frame[tip.index()], None).map(|(_, d)| d))
                .fold(f32::NEG_INFINITY, f32::max)
        };
        let allowed = THRESHOLDS.key_depth_m / 2.0;
        assert!(deepest(&pressed) <= allowed && deepest(&before) <= allowed);
        // Halving on the speed and the keys at once tries a half, a quarter and an eighth of
        // its own pose, each with the fingertip in C#4, and so settles within a tenth of the
        // way from the next frame.
        for share in [0.5, 0.25, 0.125] {
            let d = deepest(&towards(&pressed, &before, share));
            assert!(d > allowed, "{share}: {d}");
        }
        let mut frames = vec![before, pressed];
        let slowed = limit_speed(&mut frames, step_m, &keys);
        assert_eq!(slowed.len(), 1);
        assert_eq!(frames[1], pressed);
        assert!(farthest(&frames[0], &frames[1]) <= step_m);
        assert!(deepest(&frames[0]) <= allowed);
        // Over 70 mm of the 100 kept.
        assert!(farthest(&frames[0], &pressed) > 0.07, "{:?}", frames[0][0]);
    }

    /// [`flat`]'s right hand at the origin with every finger but the middle raised 40 mm.
    fn middle_finger_down() -> [Vec3; Joint::COUNT] {
        let mut hand = flat(Vec3::ZERO, Hand::Right);
        for (j, p) in hand.iter_mut().enumerate() {
            if j > 0 && !(9..=12).contains(&j) {
                p.z += 0.04;
            }
        }
        hand
    }

    /// The frames where any joint moved.
    fn frames_fitted(
        before: &[[Vec3; Joint::COUNT]],
        after: &[[Vec3; Joint::COUNT]],
    ) -> Vec<usize> {
        (0..before.len())
            .filter(|&t| before[t] != after[t])
            .collect()
    }

    #[test]
    fn a_leap_faster_than_a_hand_starts_early_and_lands_on_time() {
        let rate = FrameRate::new(60000, 1001).unwrap();
        let home = Vec3::new(0.05, 0.3, 0.05);
        let hand = flat(home, Hand::Right);
        let bones = skeleton::lengths(&hand);
        // The right hand 0.30 m up the keyboard at frame 10 (18 m/s), the left far away.
        let mut right: Vec<_> = (0..20)
            .map(|t| flat(home + Vec3::Y * if t < 10 { 0.0 } else { 0.3 }, Hand::Right))
            .collect();
        let mut left = vec![flat(home - Vec3::Y * 0.4, Hand::Left); 20];
        let before = right.clone();
        let pressing = vec![[false; 5]; 20];
        let r = keep(
            [&mut left, &mut right],
            &[bones, bones],
            [&pressing, &pressing],
            &ContactGeometry::new(&data_schema::mesh::PianoMesh::standard()),
            rate,
        );
        let limit = THRESHOLDS.speed_m_s / rate.fps() as f32;
        for t in 1..20 {
            assert!(farthest(&right[t], &right[t - 1]) <= limit, "frame {t}");
            assert!(
                !beyond(&right[t], &bones, THRESHOLDS.bone_share),
                "frame {t}"
            );
        }
        // 0.30 m at 90 % of 83 mm a frame (75 mm): the three frames before the leap move
        // ahead of it, the frame it lands in and those after stay.
        assert_eq!(frames_fitted(&before, &right), [7, 8, 9]);
        assert_eq!(r.hands[1].slowed.frames, 3);
        assert_eq!(right[10..], before[10..]);
        assert_eq!(r.hands[1].speed_left, 0);
        assert_eq!(r.hands[0], HandRepairs::default());
    }

    #[test]
    fn a_hand_slowed_along_the_keys_keeps_its_fingertips_out_of_them() {
        use data_schema::Key;
        use data_schema::keyboard::Keyboard;
        let keyboard = Keyboard::standard();
        let keys = ContactGeometry::new(&data_schema::mesh::PianoMesh::standard());
        let rate = FrameRate::new(60000, 1001).unwrap();
        let key = |midi: i64| keyboard.key(Key::from_midi(midi).unwrap()).clone();
        // The middle fingertip as deep as a pressed white key goes (8 mm down), as far from
        // the front as the middle of the black keys, the other fingers raised 40 mm: the right
        // hand leaps from C4 to C5 in one frame (10 m/s), and every way between at that height
        // runs through black keys.
        let (lo, hi) = key(61).outline.bounds();
        let x = (lo.x + hi.x) / 2.0;
        let middle_tip = Joint::of(Finger::Middle, Segment::Tip).index();
        let raised = middle_finger_down();
        // Over a white key's own top, not a black key's, near the centre of `midi`.
        let over_white = |midi: i64| {
            (0..24)
                .map(|mm| key(midi).centre_y() + 0.001 * mm as f32 - 0.012)
                .map(|y| Vec3::new(x, y, -0.008))
                .find(|p| {
                    inside_key(&keys, *p, None).is_some_and(|(k, _)| k.index() as i64 == midi - 21)
                })
                .unwrap()
        };
        let hand = |midi: i64| raised.map(|p| p + over_white(midi) - raised[middle_tip]);
        let bones = skeleton::lengths(&hand(60));
        let mut right: Vec<_> = (0..12).map(|t| hand(if t < 6 { 60 } else { 72 })).collect();
        let mut left = vec![flat(Vec3::new(x, 0.2, 0.05), Hand::Left); 12];
        let tips_inside = |frame: &[Vec3; Joint::COUNT]| {
            Joint::fingertips()
                .iter()
                .filter(|tip| {
                    inside_key(&keys, frame[tip.index()], None)
                        .is_some_and(|(_, d)| d > THRESHOLDS.key_depth_m)
                })
                .count()
        };
        assert_eq!(tips_inside(&right[0]) + tips_inside(&right[11]), 0);
        // The way between, as a slowing that ignored the keys would take it, runs the
        // fingertip through black keys.
        let through = (1..20)
            .filter(|&i| tips_inside(&towards(&right[6], &right[5], i as f32 / 20.0)) > 0)
            .count();
        assert!(through > 0);
        let pressing = vec![[false; 5]; 12];
        let r = keep(
            [&mut left, &mut right],
            &[bones, bones],
            [&pressing, &pressing],
            &keys,
            rate,
        );
        assert!(r.hands[1].slowed.frames >= 2, "{:?}", r.hands[1]);
        let limit = THRESHOLDS.speed_m_s / rate.fps() as f32;
        for t in 0..12 {
            assert_eq!(tips_inside(&right[t]), 0, "frame {t}");
            if t > 0 {
                assert!(farthest(&right[t], &right[t - 1]) <= limit, "frame {t}");
            }
        }
    }
}
