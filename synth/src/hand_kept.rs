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
//! 2. **Bones.** A finger with a bone beyond [`BAND`] of the hand's gets each bone's length
//!    brought just onto the band, keeps its bones' directions, and bends (or straightens) at
//!    its middle and distal joints together, the least that brings it to its tip, within its
//!    flexion range ([`fit_bones`]). The wrist and tips stay, and a finger within the band is
//!    never touched, so the networks' pose is kept wherever it already is a hand's; a finger
//!    that nothing within its range brings to its tip is left as it was. (Tried first, on the
//!    demo's two test pieces, against Stage 4.3's 0.51 % of frames beyond a joint limit:
//!    moving joints along their bones alone, by position-based projection, 9.7 %; this bend
//!    without step 1 keeping the knuckles off tips nearer than a curled finger reaches, 4.5 %,
//!    nearly all of them overflexed; forcing a finger's miss into its last bone broke the
//!    most. A full fit of every finger to its exact bones was dropped earlier, see
//!    [`crate::pose`].)
//! 3. **Hands apart.** A joint of one hand closer than [`APART_M`] to one of the other is
//!    pushed away along the line between them (the anchors stay), and the bones are fitted
//!    again, a few rounds.
//!
//! Every frame repaired is counted, with its time ([`Repairs`]); what is still beyond a check
//! after the rounds (a finger left as it was; two anchors of different hands nearer than
//! 10 mm) is counted as left, never hidden. On the default corpus's test split that is 2.5 /
//! 1.7 % of frames (left / right) with a bone beyond ±5 %, down from 54.7 / 51.7 % (README).

use data_schema::units::FrameRate;
use data_schema::{Hand, Joint};
use glam::Vec3;
use metrics::skeleton::{self, BONES};
use metrics::validity::{Moment, THRESHOLDS, Tally, box_gap};

/// How far a bone may be from the hand's, as a share: 4 %, inside the 5 % a frame is checked
/// against, so rounding and the last round's residue stay within it.
pub const BAND: f32 = 0.04;
/// How far apart the two hands' joints are kept, metres: 11 mm, 1 mm beyond the 10 mm the
/// validity report checks.
pub const APART_M: f32 = 0.011;
/// How far a refitted finger's end may miss its tip, metres: 0.5 mm (2 % of a distal bone,
/// which takes up the miss).
const MISS_M: f32 = 0.0005;
/// A bone this far off its length (a share) is no finger's: a refit that misses its tip by
/// less is kept even so.
const LOST: f32 = 0.2;
/// Rounds of alternating projection of the wrist onto the tips' reach.
const REACH_ROUNDS: usize = 64;
/// Rounds of pushing the hands apart and fitting their bones again.
const APART_ROUNDS: usize = 8;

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
    /// Frames where a bone was brought back within [`BAND`].
    pub bones_fitted: usize,
    /// Frames still with a bone beyond ±5 % (a finger nothing within its range brings to its
    /// tip, left as it was).
    pub bones_left: usize,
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
    /// through each other: their anchors are).
    pub hands_left: usize,
}

impl Repairs {
    /// Whether anything was changed or left.
    pub fn any(&self) -> bool {
        self.hands_parted.frames > 0
            || self.hands_left > 0
            || self.hands.iter().any(|h| {
                h.wrist_moved.frames + h.tips_pulled.frames + h.bones_fitted + h.bones_left > 0
            })
    }
}

/// Keeps both hands' frames (21 joints in MANO order, left first) hands: `bones` each hand's
/// own lengths ([`metrics::skeleton::bones`] order), `pressing` which fingertips press a key in
/// each frame, `rate` the frames' rate (for the moments' times).
pub fn keep(
    frames: [&mut [[Vec3; Joint::COUNT]]; 2],
    bones: &[[f32; BONES]; 2],
    pressing: [&[[bool; 5]]; 2],
    rate: FrameRate,
) -> Repairs {
    let [left, right] = frames;
    let mut repairs = Repairs::default();
    let mut change = [0.0f64; 2];
    let n = left.len().min(right.len());
    for t in 0..n {
        let time_s = rate.time_of(t as u32);
        let before = [left[t], right[t]];
        let mut fitted = [false; 2];
        for (h, frame) in [&mut left[t], &mut right[t]].into_iter().enumerate() {
            let hand = Hand::BOTH[h];
            let moment = |what: String, value: f64| Moment {
                time_s,
                frame: t,
                hand: hand.word(),
                what,
                value,
            };
            let r = &mut repairs.hands[h];
            let press = pressing[h].get(t).copied().unwrap_or([false; 5]);
            let (wrist_mm, pulled) = into_reach(frame, &bones[h], &press);
            if wrist_mm > 0.0 {
                r.wrist_moved.count(moment("wrist".into(), wrist_mm));
            }
            if let Some((finger, mm, pressed)) = pulled {
                let tip = Joint::fingertips()[finger];
                let what = if pressed {
                    format!("{tip} (pressing: leaves its key)")
                } else {
                    tip.to_string()
                };
                r.tips_pulled.count(moment(what, mm));
                r.pressing_tips_pulled += usize::from(pressed);
            }
            fitted[h] = fit_bones(frame, &bones[h], hand);
        }
        let (l, r) = (&mut left[t], &mut right[t]);
        let mut pushed = 0.0f32;
        for _ in 0..APART_ROUNDS {
            let moved = part(l, r);
            pushed += moved;
            if moved == 0.0 {
                break;
            }
            fitted[0] |= fit_bones(l, &bones[0], Hand::Left);
            fitted[1] |= fit_bones(r, &bones[1], Hand::Right);
        }
        if pushed > 0.0 {
            repairs.hands_parted.count(Moment {
                time_s,
                frame: t,
                hand: "both",
                what: "joints pushed apart".into(),
                value: f64::from(pushed) * 1000.0,
            });
        }
        if nearest(l, r) < THRESHOLDS.hands_apart_m {
            repairs.hands_left += 1;
        }
        for (h, frame) in [&*l, &*r].into_iter().enumerate() {
            repairs.hands[h].bones_fitted += usize::from(fitted[h]);
            if beyond(frame, &bones[h], THRESHOLDS.bone_share) {
                repairs.hands[h].bones_left += 1;
            }
            change[h] += frame
                .iter()
                .zip(&before[h])
                .map(|(a, b)| f64::from(a.distance(*b)))
                .sum::<f64>();
        }
    }
    for (r, c) in repairs.hands.iter_mut().zip(change) {
        r.mean_change_mm = if n > 0 {
            c / (n * Joint::COUNT) as f64 * 1000.0
        } else {
            0.0
        };
    }
    repairs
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

/// Step 2 (module doc): every bone of `frame` brought within [`BAND`] of `bones`, the anchors
/// held; whether any joint moved. A finger whose bones are all within the band is left as it
/// is; one that is not keeps its knuckle's direction from the wrist and its bones'
/// directions, each bone's length brought to the band, and bends or straightens at its middle
/// and distal joints together (the distal by ⅔ of the middle's turn, as tendons couple them),
/// the least that brings its end to the fixed tip, never backwards past straight nor beyond
/// its flexion range; then the finger turns about its knuckle onto the tip. A finger nothing
/// within its range brings to its tip is left as it was.
fn fit_bones(frame: &mut [Vec3; Joint::COUNT], bones: &[f32; BONES], hand: Hand) -> bool {
    // Knuckles in one place (no axis) flex about the keyboard's length.
    let axis = skeleton::flexion_axis(frame, hand)
        .try_normalize()
        .unwrap_or(Vec3::Y);
    let mut changed = false;
    for f in 0..5 {
        let c = chain(f);
        let b = &bones[4 * f..4 * f + 4];
        let length = |k: usize, frame: &[Vec3; Joint::COUNT]| frame[c[k]].distance(frame[c[k + 1]]);
        let within = (0..4).all(|k| {
            let l = length(k, frame);
            l >= b[k] * (1.0 - BAND) && l <= b[k] * (1.0 + BAND)
        });
        if within {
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
        let limits = &skeleton::HAND_LIMITS;
        let middle_room = (limits.middle_max_deg[f].to_radians() - middle_now).max(0.0);
        let distal_room = (limits.distal_max_deg[f].to_radians() - distal_now).max(0.0);
        // `turn` bends the middle joint by `turn` and the distal by ⅔ of it, each only as far
        // as it may go: never backwards past straight, never beyond its range.
        let bend = |turn: f32| {
            let middle = turn.clamp(-middle_now.max(0.0), middle_room);
            let distal = (turn * 2.0 / 3.0).clamp(-distal_now.max(0.0), distal_room);
            [
                u[0],
                glam::Quat::from_axis_angle(axis, middle) * u[1],
                glam::Quat::from_axis_angle(axis, middle + distal) * u[2],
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
        let worst_now = (0..4)
            .map(|k| (length(k, frame) / b[k] - 1.0).abs())
            .fold(0.0, f32::max);
        if miss > MISS_M && !(worst_now > LOST && miss / b[3] < worst_now) {
            // No bend within the finger's range and no length within the band brings it to
            // its tip: it is left as it was (counted in `bones_left`), since forcing the gap
            // into its last bone would bend that past its range — unless it was no finger
            // at all (a bone off by more than [`LOST`]) and the gap is the smaller harm.
            continue;
        }
        changed = true;
        let d = bend(turn);
        let points_at = d[0] * l[0] + d[1] * l[1] + d[2] * l[2];
        let onto = glam::Quat::from_rotation_arc(
            points_at.normalize_or(Vec3::X),
            (tip - mcp).normalize_or(Vec3::X),
        );
        frame[c[1]] = mcp;
        frame[c[2]] = mcp + onto * d[0] * l[0];
        frame[c[3]] = frame[c[2]] + onto * d[1] * l[1];
    }
    changed
}

/// The flexion from bone `a` to the next bone `b`, radians, positive towards the palm (turning
/// about `axis`, [`skeleton::flexion_axis`]).
fn flexion(a: Vec3, b: Vec3, axis: Vec3) -> f32 {
    a.cross(b).dot(axis).atan2(a.dot(b))
}

/// How much of a correction a joint takes: none for an anchor.
fn weight(joint: usize) -> f32 {
    if is_anchor(joint) { 0.0 } else { 1.0 }
}

/// Whether a bone of `frame` is more than `share` longer or shorter than in `bones`.
fn beyond(frame: &[Vec3; Joint::COUNT], bones: &[f32; BONES], share: f32) -> bool {
    skeleton::lengths(frame)
        .iter()
        .zip(bones)
        .any(|(l, b)| (l / b - 1.0).abs() > share)
}

/// Step 3 (module doc): pushes apart every pair of joints of the two hands nearer than
/// [`APART_M`] that is not two anchors; how far it pushed.
// Both hands' joints change inside the loop over their pairs, so it runs over indices.
#[allow(clippy::needless_range_loop)]
fn part(left: &mut [Vec3; Joint::COUNT], right: &mut [Vec3; Joint::COUNT]) -> f32 {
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
            let (wa, wb) = (weight(a), weight(b));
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

/// The nearest any joint of `left` comes to one of `right`, metres.
fn nearest(left: &[Vec3; Joint::COUNT], right: &[Vec3; Joint::COUNT]) -> f32 {
    if box_gap(left, right) >= APART_M {
        return f32::INFINITY;
    }
    left.iter()
        .flat_map(|a| right.iter().map(move |b| a.distance(*b)))
        .fold(f32::INFINITY, f32::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::{Finger, Segment};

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
        let mut left = vec![hand; 5];
        // Frame 1: the index finger's middle joint 8 mm up, stretching both its bones 5 %.
        left[1][index_pip].z += 0.008;
        // Frame 2: the thumb's tip 40 mm further out, beyond its finger's reach.
        left[2][thumb_tip].x -= 0.04;
        // Frame 3: the thumb's tip and the pinky's 0.40 m apart, wider than any wrist reaches.
        left[3][thumb_tip].y -= 0.2;
        left[3][pinky_tip].y += 0.2;
        // The right hand far away, but in frame 4, where it lies 5 mm above the left.
        let mut right = vec![flat(home + Vec3::new(0.0, 0.4, 0.0), Hand::Right); 5];
        right[4] = flat(home + Vec3::new(0.0, 0.0, 0.005), Hand::Right);
        let mut pressing = vec![[false; 5]; 5];
        pressing[3][4] = true;
        let before = (left.clone(), right.clone());
        let rate = FrameRate::new(60000, 1001).unwrap();
        let r = keep(
            [&mut left, &mut right],
            &[bones, bones],
            [&pressing, &pressing],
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
        // Frame 4: the hands pushed apart where the joints are not both anchors; the
        // fingertips and wrists lie 5 mm apart and stay, so the frame is counted as left, and
        // the joints next to them, held by their bones, come out farther apart than 8 mm.
        assert_eq!(frames(&r.hands_parted), [4]);
        assert_eq!(r.hands_left, 1);
        for (a, p) in left[4].iter().enumerate() {
            for (b, q) in right[4].iter().enumerate() {
                if !(is_anchor(a) && is_anchor(b)) {
                    assert!(p.distance(*q) >= 0.008, "joints {a} and {b}");
                }
            }
        }
        for h in 0..2 {
            assert_eq!(r.hands[h].bones_left, 0, "{:?}", r.hands[h]);
        }
        assert_eq!(l.bones_fitted, 4, "frames 1–4: {l:?}");
    }
}
