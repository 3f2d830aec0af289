//! Whether a motion is a hand's, with nothing to compare it with: the checks a motion must pass
//! whatever produced it (a capture, the simulated truth, the cascade on any MIDI file), frame by
//! frame, each with the moments that break it worst.
//!
//! - **Bones**: each of the 20 bones against the hand's own length — the pianist's, as the
//!   piece's captured motion measures it ([`skeleton::hand_bones`]), else the hand the
//!   networks give a piece without a capture (what a synthesised hand was given; the caller
//!   passes it), else the motion's own (each bone's median over the piece). A frame breaks it
//!   when any bone is more than [`Thresholds::bone_share`] longer or shorter.
//! - **Speed**: a joint moving faster than [`Thresholds::speed_m_s`] from one frame to the next.
//! - **Keys**: a fingertip inside a key: over a key's top and lower than its fully pressed top
//!   by more than [`Thresholds::key_depth_m`] (a pressed key's top goes down by its travel, no
//!   further, so no press explains it).
//! - **Hands through each other**: a joint of one hand closer than
//!   [`Thresholds::hands_apart_m`] to a joint of the other.
//! - **Joint limits**: a finger bent backwards or beyond its range ([`skeleton::broken`]).
//! - **Reach**: two notes the fingering gives one hand, held together, whose keys lie beyond
//!   their fingers' practical span (Parncutt et al. 1997, [`fingering::playability`]): where
//!   the fingering asks a hand for more than it spans, whatever the motion made of it.
//!
//! A hand with fewer than 21 joints (Stages 1–3 write fingertips and wrists) is checked for
//! speed and keys alone.
//!
//! The limits are about hands and keys, not figures read off our corpus ([`Thresholds`] gives
//! each one's reason). `metrics validity` runs these on any motion of a dataset, so the capture
//! and the truth are measured the same way as a synthesis, as the baseline to read it against.

use crate::contact::ContactGeometry;
use crate::frames::ScoredNote;
use crate::scorer::Scorer;
use crate::skeleton::{self, BONES, HAND_LIMITS};
use data_schema::Finger;
use data_schema::tables::motion::Motion;
use data_schema::units::FrameRate;
use data_schema::{Hand, Joint, keyboard};
use fingering::planner::PlanNote;
use glam::Vec3;

/// The limits a frame is held to.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Thresholds {
    /// The share a bone may be longer or shorter than the hand's: 5 %.
    pub bone_share: f32,
    /// The fastest a joint may move, m/s: 5, 83 mm a frame at 59.94 fps. The figure the
    /// project's issue proposed; we found no measured maximum of a pianist's hand speed to
    /// name instead, and the default corpus's truth (a performer that leaps between
    /// positions) stays under it in 99.9 % of its frames.
    pub speed_m_s: f32,
    /// How far below a key's fully pressed top a fingertip may be, metres: 2 mm, for the
    /// pad's give and the capture's noise.
    pub key_depth_m: f32,
    /// How close two joints of different hands may come, metres: 10 mm. Joint centres of
    /// fingers that merely touch are a finger's thickness apart (16–20 mm); closer than 10 mm
    /// the flesh of both would have to overlap by more than half of it.
    pub hands_apart_m: f32,
}

/// The thresholds `metrics validity` uses (see [`Thresholds`]'s fields).
pub const THRESHOLDS: Thresholds = Thresholds {
    bone_share: 0.05,
    speed_m_s: 5.0,
    key_depth_m: 0.002,
    hands_apart_m: 0.010,
};

/// The moments listed per check: the worst ones, at most this many.
pub const WORST: usize = 5;

/// Where a piece's bone lengths were measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BonesFrom {
    /// The pianist's, from the piece's captured motion.
    Capture,
    /// The hand the networks give a piece without a capture (their card's `default_bones_m`).
    Networks,
    /// The motion's own (each bone's median over the piece).
    Motion,
    /// Not checked: the hand has fewer than 21 joints (Stages 1–3 write fingertips and
    /// wrists), so only speed and fingertips inside keys are.
    Unchecked,
}

/// Which check a moment breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    /// A bone beyond its share of the hand's length (the value: how far, % either way).
    Bone,
    /// A joint faster than a hand moves (m/s).
    Speed,
    /// A fingertip inside a key (mm below its fully pressed top).
    Key,
    /// A joint of each hand too close (mm apart).
    Hands,
    /// A finger bent beyond its limits (the value: 1).
    Limits,
    /// Two notes held by one hand beyond their fingers' span (semitones beyond).
    Reach,
}

/// One frame that breaks a check: when, where and by how much.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Moment {
    /// Seconds from the start of the piece.
    pub time_s: f64,
    /// The frame.
    pub frame: usize,
    /// `left` or `right` (for hands through each other, `both`).
    pub hand: &'static str,
    /// The bone (`wrist-index_mcp`), joint, fingertip and key (`index_tip in C4`) or pair.
    pub what: String,
    /// How far: see [`Check`].
    pub value: f64,
}

/// One check over one hand's frames: how many break it, the extreme, the worst moments.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Tally {
    /// Frames that break it.
    pub frames: usize,
    /// Its worst moments, worst first.
    pub worst: Vec<Moment>,
}

impl Tally {
    /// Counts a frame's worst breach of the check (`value`: larger is worse).
    pub fn count(&mut self, moment: Moment) {
        self.frames += 1;
        self.keep(moment);
    }

    /// Keeps `moment` among the [`WORST`].
    fn keep(&mut self, moment: Moment) {
        let at = self.worst.partition_point(|m| m.value >= moment.value);
        if at < WORST {
            self.worst.insert(at, moment);
            self.worst.truncate(WORST);
        }
    }
}

/// One hand's checks over one piece.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HandValidity {
    /// Frames with all 21 joints, the frames measured.
    pub frames: usize,
    /// Where the bone lengths were measured against.
    pub bones_from: BonesFrom,
    /// The most any bone is longer than the hand's, % (0 where none is).
    pub stretch_max_pct: f64,
    /// The most any bone is shorter, % (0 where none is).
    pub squeeze_max_pct: f64,
    /// Frames with a bone beyond ±5 % (or the threshold given).
    pub bones: Tally,
    /// The fastest any joint moves, m/s.
    pub fastest_m_s: f64,
    /// Frames with a joint faster than the limit.
    pub speed: Tally,
    /// Frames with a fingertip inside a key.
    pub keys: Tally,
    /// Frames bent beyond the joint limits.
    pub limits: Tally,
    /// Pairs of notes the fingering holds beyond their fingers' span (a pair, not a frame,
    /// each at the later onset; empty where the dataset has no fingering of the hand).
    pub reach: Tally,
}

/// A piece's checks: each hand's, and the two hands against each other.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PieceValidity {
    /// Left, right; `None` for a hand without all 21 joints.
    pub hands: [Option<HandValidity>; 2],
    /// Frames where a joint of each hand is too close to the other's.
    pub hands_through: Tally,
    /// The closest any joints of the two hands come, mm (`None` without both hands).
    pub closest_mm: Option<f64>,
}

/// A hand's own bone lengths ([`skeleton::bones`] order), and where they come from.
pub type HandBones = ([f32; BONES], BonesFrom);

/// Checks `motion` frame by frame: `bones` the hands' own lengths and where they come from
/// (`None`: the motion's own medians), `keys` the piano it plays, `rate` its frame rate.
pub fn check(
    motion: &Motion,
    bones: [Option<HandBones>; 2],
    keys: &ContactGeometry,
    rate: FrameRate,
    limits: &Thresholds,
) -> PieceValidity {
    let frames = whole_frames(motion);
    let hands = Hand::BOTH.map(|hand| {
        let own = &frames[hand.index()];
        if motion.n_frames() == 0 || motion.joints().is_empty() {
            return None;
        }
        if own.len() < motion.n_frames() {
            return Some(check_partial_hand(motion, hand, keys, rate, limits));
        }
        let (reference, bones_from) = match bones[hand.index()] {
            Some(given) => given,
            None => (skeleton::hand_bones(motion, hand)?, BonesFrom::Motion),
        };
        Some(check_hand(
            own, hand, &reference, bones_from, keys, rate, limits,
        ))
    });
    let whole = hands.iter().all(|h| {
        h.as_ref()
            .is_some_and(|h| h.bones_from != BonesFrom::Unchecked)
    });
    let (hands_through, closest_mm) = if whole {
        let (tally, closest) = hands_apart(&frames, rate, limits);
        (tally, Some(f64::from(closest) * 1000.0))
    } else {
        (Tally::default(), None)
    };
    PieceValidity {
        hands,
        hands_through,
        closest_mm,
    }
}

/// What one frame of one hand shows, each check's worst.
#[derive(Clone, Copy, Debug)]
struct FrameFigures {
    /// The bone changed most from the hand's, and by how much, % (+ longer).
    bone: (usize, f64),
    /// The fastest joint since the frame before, m/s (the wrist at 0 in the first frame).
    speed: (Joint, f64),
    /// The deepest fingertip inside a key: the tip, the key, how deep, metres.
    key: Option<(Joint, data_schema::Key, f32)>,
    /// Whether a finger is bent beyond its limits.
    broken: bool,
}

/// Each frame's figures of one hand ([`FrameFigures`]).
fn figures(
    frames: &[[Vec3; Joint::COUNT]],
    hand: Hand,
    reference: &[f32; BONES],
    keys: &ContactGeometry,
    rate: FrameRate,
    limits: &Thresholds,
) -> Vec<FrameFigures> {
    let fps = rate.fps();
    let mut last_key = [None; 5];
    frames
        .iter()
        .enumerate()
        .map(|(t, joints)| {
            let bone = skeleton::lengths(joints)
                .iter()
                .zip(reference)
                .map(|(l, r)| f64::from(l / r - 1.0) * 100.0)
                .enumerate()
                .fold(
                    (0usize, 0.0f64),
                    |w, b| if b.1.abs() > w.1.abs() { b } else { w },
                );
            let speed = match t.checked_sub(1) {
                None => (Joint::WRIST, 0.0),
                Some(s) => Joint::all()
                    .map(|j| {
                        let step = joints[j.index()].distance(frames[s][j.index()]);
                        (j, f64::from(step) * fps)
                    })
                    .fold((Joint::WRIST, 0.0), |a, b| if b.1 > a.1 { b } else { a }),
            };
            let mut key: Option<(Joint, data_schema::Key, f32)> = None;
            for (f, tip) in Joint::fingertips().into_iter().enumerate() {
                let p = joints[tip.index()];
                if !p.is_finite() {
                    continue;
                }
                let Some((k, depth)) = inside_key(keys, p, last_key[f]) else {
                    continue;
                };
                last_key[f] = Some(k);
                if depth > limits.key_depth_m && key.is_none_or(|d| depth > d.2) {
                    key = Some((tip, k, depth));
                }
            }
            FrameFigures {
                bone,
                speed,
                key,
                broken: skeleton::broken(joints, hand, &HAND_LIMITS).any(),
            }
        })
        .collect()
}

/// The key under `tip` and how far the tip lies below its fully pressed top, metres (negative
/// above it); `None` over no key. `hint`: the key it was over a frame ago, if any.
pub fn inside_key(
    keys: &ContactGeometry,
    tip: Vec3,
    hint: Option<data_schema::Key>,
) -> Option<(data_schema::Key, f32)> {
    let hit = keys.key_below_near(tip.truncate(), hint)?;
    Some((
        hit.key,
        hit.surface_z - keyboard::standard_travel(hit.key) - tip.z,
    ))
}

fn check_hand(
    frames: &[[Vec3; Joint::COUNT]],
    hand: Hand,
    reference: &[f32; BONES],
    bones_from: BonesFrom,
    keys: &ContactGeometry,
    rate: FrameRate,
    limits: &Thresholds,
) -> HandValidity {
    let names = skeleton::bones().map(|(a, b)| format!("{a}-{b}"));
    let mut out = HandValidity {
        frames: frames.len(),
        bones_from,
        stretch_max_pct: 0.0,
        squeeze_max_pct: 0.0,
        bones: Tally::default(),
        fastest_m_s: 0.0,
        speed: Tally::default(),
        keys: Tally::default(),
        limits: Tally::default(),
        reach: Tally::default(),
    };
    // The largest stretch and squeeze are over every bone, not only each frame's worst.
    for joints in frames {
        for (l, r) in skeleton::lengths(joints).iter().zip(reference) {
            let change = f64::from(l / r - 1.0) * 100.0;
            out.stretch_max_pct = out.stretch_max_pct.max(change);
            out.squeeze_max_pct = out.squeeze_max_pct.max(-change);
        }
    }
    let all = figures(frames, hand, reference, keys, rate, limits);
    for (t, f) in all.into_iter().enumerate() {
        let time_s = rate.time_of(t as u32);
        let moment = |what: String, value: f64| Moment {
            time_s,
            frame: t,
            hand: hand.word(),
            what,
            value,
        };
        let (b, change) = f.bone;
        if change.abs() > f64::from(limits.bone_share) * 100.0 {
            let how = if change > 0.0 {
                "stretched"
            } else {
                "squeezed"
            };
            out.bones
                .count(moment(format!("{} {how}", names[b]), change.abs()));
        }
        let (joint, speed) = f.speed;
        out.fastest_m_s = out.fastest_m_s.max(speed);
        if speed > f64::from(limits.speed_m_s) {
            out.speed.count(moment(joint.to_string(), speed));
        }
        if let Some((tip, key, depth)) = f.key {
            let what = format!("{tip} in {}", key.name());
            out.keys.count(moment(what, f64::from(depth) * 1000.0));
        }
        if f.broken {
            out.limits.count(moment("a finger".into(), 1.0));
        }
    }
    out
}

/// One hand of a motion without all 21 joints (Stages 1–3: fingertips and wrists): the checks
/// its joints allow, speed and fingertips inside keys (the joints it lacks count as absent);
/// bones and joint limits need a whole hand and are left empty, marked
/// [`BonesFrom::Unchecked`].
fn check_partial_hand(
    motion: &Motion,
    hand: Hand,
    keys: &ContactGeometry,
    rate: FrameRate,
    limits: &Thresholds,
) -> HandValidity {
    let all: Vec<Joint> = Joint::all().collect();
    let frames: Vec<[Vec3; Joint::COUNT]> = (0..motion.n_frames())
        .map(|t| std::array::from_fn(|j| motion.position(hand, t, all[j]).unwrap_or(Vec3::NAN)))
        .collect();
    let unit = [1.0; BONES];
    let mut out = check_hand(
        &frames,
        hand,
        &unit,
        BonesFrom::Unchecked,
        keys,
        rate,
        limits,
    );
    out.stretch_max_pct = 0.0;
    out.squeeze_max_pct = 0.0;
    out.bones = Tally::default();
    out.limits = Tally::default();
    out
}

/// One hand's checks frame by frame, for a picture ([`crate::validity_svg`]).
#[derive(Clone, Debug, Default)]
pub struct HandSeries {
    /// The bone changed most, % either way.
    pub bone_pct: Vec<f32>,
    /// The fastest joint, m/s.
    pub speed_m_s: Vec<f32>,
    /// The deepest fingertip inside a key, mm (0 where none is).
    pub key_mm: Vec<f32>,
    /// Whether a finger is bent beyond its limits.
    pub broken: Vec<bool>,
}

/// A piece's checks frame by frame: each hand's, and how far apart the hands are.
#[derive(Clone, Debug, Default)]
pub struct PieceSeries {
    /// Left, right; `None` for a hand without all 21 joints.
    pub hands: [Option<HandSeries>; 2],
    /// The closest joints of the two hands, mm, where nearer than [`SERIES_APART_MM`]; that
    /// figure where they are farther (or either hand is missing).
    pub apart_mm: Vec<f32>,
}

/// How far apart the hands' series follows the two hands exactly, mm; beyond it, the hands
/// are well apart and the figure is this.
pub const SERIES_APART_MM: f32 = 50.0;

/// [`check`]'s figures of `motion` frame by frame, instead of tallied.
pub fn series(
    motion: &Motion,
    bones: [Option<[f32; BONES]>; 2],
    keys: &ContactGeometry,
    rate: FrameRate,
    limits: &Thresholds,
) -> PieceSeries {
    let frames = whole_frames(motion);
    let hands = Hand::BOTH.map(|hand| {
        let own = &frames[hand.index()];
        if own.is_empty() || own.len() < motion.n_frames() {
            return None;
        }
        let reference = match bones[hand.index()] {
            Some(given) => given,
            None => skeleton::hand_bones(motion, hand)?,
        };
        let all = figures(own, hand, &reference, keys, rate, limits);
        Some(HandSeries {
            bone_pct: all.iter().map(|f| f.bone.1.abs() as f32).collect(),
            speed_m_s: all.iter().map(|f| f.speed.1 as f32).collect(),
            key_mm: all
                .iter()
                .map(|f| f.key.map_or(0.0, |k| k.2 * 1000.0))
                .collect(),
            broken: all.iter().map(|f| f.broken).collect(),
        })
    });
    let far = SERIES_APART_MM / 1000.0;
    let apart_mm = (0..motion.n_frames())
        .map(|t| match (frames[0].get(t), frames[1].get(t)) {
            (Some(l), Some(r)) if box_gap(l, r) < far => nearest_joints(l, r).0.min(far) * 1000.0,
            _ => SERIES_APART_MM,
        })
        .collect();
    PieceSeries { hands, apart_mm }
}

/// Each hand's frames with all 21 joints, from the first, up to the first that lacks one (all of
/// them for a motion of whole hands, none for fingertips and wrists).
fn whole_frames(motion: &Motion) -> [Vec<[Vec3; Joint::COUNT]>; 2] {
    Hand::BOTH.map(|hand| {
        (0..motion.n_frames())
            .map_while(|t| skeleton::full_frame(motion, hand, t))
            .collect()
    })
}

/// The two nearest joints of two hands: how far apart (m), the left hand's joint, the right
/// hand's (indices in MANO order). Every pair is measured; [`box_gap`] first tells where that
/// is not needed.
pub fn nearest_joints(
    left: &[Vec3; Joint::COUNT],
    right: &[Vec3; Joint::COUNT],
) -> (f32, usize, usize) {
    let mut best = (f32::INFINITY, 0, 0);
    for (a, p) in left.iter().enumerate() {
        for (b, q) in right.iter().enumerate() {
            let d = p.distance(*q);
            if d < best.0 {
                best = (d, a, b);
            }
        }
    }
    best
}

/// Frames where a joint of each hand come closer than the limit, and the closest they come.
fn hands_apart(
    frames: &[Vec<[Vec3; Joint::COUNT]>; 2],
    rate: FrameRate,
    limits: &Thresholds,
) -> (Tally, f32) {
    let mut tally = Tally::default();
    let mut closest = f32::INFINITY;
    for (t, (left, right)) in frames[0].iter().zip(&frames[1]).enumerate() {
        // Most frames the hands are a hand's width apart: their boxes say so at once.
        let gap = box_gap(left, right);
        if gap >= closest && gap >= limits.hands_apart_m {
            continue;
        }
        let (d, a, b) = nearest_joints(left, right);
        closest = closest.min(d);
        if d < limits.hands_apart_m {
            let name = |j: usize| Joint::all().nth(j).expect("a joint index");
            tally.count(Moment {
                time_s: rate.time_of(t as u32),
                frame: t,
                hand: "both",
                what: format!("left {} and right {}", name(a), name(b)),
                // Closer is worse: the moments are kept largest first.
                value: -f64::from(d) * 1000.0,
            });
        }
    }
    for m in &mut tally.worst {
        m.value = -m.value;
    }
    (tally, closest)
}

/// The pairs of `notes` that `hand` holds together beyond their fingers' span, as the notes'
/// fingering asks ([`fingering::playability::stretches`]); each at the later onset's frame.
pub fn reach(notes: &[ScoredNote], hand: Hand, rate: FrameRate) -> Tally {
    let (played, fingers): (Vec<PlanNote>, Vec<Finger>) = notes
        .iter()
        .filter_map(|n| match n.code?.assignment() {
            Some((h, finger)) if h == hand => Some((
                PlanNote {
                    key: n.key,
                    onset_s: n.onset_s,
                    offset_s: n.offset_s,
                },
                finger,
            )),
            _ => None,
        })
        .unzip();
    let mut tally = Tally::default();
    for s in fingering::playability::stretches(hand, &played, &fingers) {
        let [a, b] = s.notes;
        let what = format!(
            "{} ({}) and {} ({})",
            played[a].key.name(),
            fingers[a].number(),
            played[b].key.name(),
            fingers[b].number()
        );
        tally.count(Moment {
            time_s: s.onset_s,
            frame: rate.frame_at_or_after(s.onset_s) as usize,
            hand: hand.word(),
            what,
            value: f64::from(s.semitones_beyond),
        });
    }
    tally
}

/// The gap between the boxes around two hands' joints (0 where they overlap): no two joints
/// of them are nearer.
pub fn box_gap(left: &[Vec3; Joint::COUNT], right: &[Vec3; Joint::COUNT]) -> f32 {
    let bounds = |j: &[Vec3; Joint::COUNT]| {
        j.iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            })
    };
    let ((lo_l, hi_l), (lo_r, hi_r)) = (bounds(left), bounds(right));
    (lo_l - hi_r).max(lo_r - hi_l).max(Vec3::ZERO).length()
}

impl PieceValidity {
    /// Every moment listed, with its check: each hand's worst of each check, then the hands
    /// through each other.
    pub fn moments(&self) -> Vec<(Check, &Moment)> {
        let mut out = Vec::new();
        for h in self.hands.iter().flatten() {
            for (check, tally) in [
                (Check::Bone, &h.bones),
                (Check::Speed, &h.speed),
                (Check::Key, &h.keys),
                (Check::Limits, &h.limits),
                (Check::Reach, &h.reach),
            ] {
                out.extend(tally.worst.iter().map(|m| (check, m)));
            }
        }
        out.extend(self.hands_through.worst.iter().map(|m| (Check::Hands, m)));
        out
    }
}

impl Check {
    /// What a moment of this check is, and its value's unit.
    pub fn words(self) -> (&'static str, &'static str) {
        match self {
            Check::Bone => ("bones", "%"),
            Check::Speed => ("speed", "m/s"),
            Check::Key => ("fingertips inside keys", "mm"),
            Check::Hands => ("hands through each other", "mm apart"),
            Check::Limits => ("joint limits", ""),
            Check::Reach => ("notes held beyond their fingers' span", "semitones beyond"),
        }
    }
}

/// One piece's checks, named.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NamedPiece {
    /// The piece.
    pub piece_id: String,
    /// Its checks.
    #[serde(flatten)]
    pub validity: PieceValidity,
}

/// One hand's checks pooled over pieces.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Pooled {
    /// Frames measured.
    pub frames: usize,
    /// Of those, frames of whole hands (21 joints), where bones and joint limits are checked.
    pub whole_frames: usize,
    /// Pieces whose hand has fewer than 21 joints (speed and keys checked alone).
    pub partial_pieces: usize,
    /// Pieces whose bones came from a capture.
    pub bones_from_capture: usize,
    /// Pieces judged against the networks' hand (the rest: against the motion's own).
    pub bones_from_networks: usize,
    /// The most any bone is longer than the hand's, %.
    pub stretch_max_pct: f64,
    /// The most any bone is shorter, %.
    pub squeeze_max_pct: f64,
    /// Frames with a bone beyond the threshold.
    pub bone_frames: usize,
    /// The fastest any joint moves, m/s.
    pub fastest_m_s: f64,
    /// Frames with a joint faster than the limit.
    pub speed_frames: usize,
    /// Frames with a fingertip inside a key.
    pub key_frames: usize,
    /// Frames beyond the joint limits.
    pub limit_frames: usize,
    /// Pairs of notes held beyond their fingers' span.
    pub reach_pairs: usize,
}

impl Pooled {
    fn add(&mut self, h: &HandValidity) {
        self.frames += h.frames;
        if h.bones_from == BonesFrom::Unchecked {
            self.partial_pieces += 1;
        } else {
            self.whole_frames += h.frames;
        }
        self.bones_from_capture += usize::from(h.bones_from == BonesFrom::Capture);
        self.bones_from_networks += usize::from(h.bones_from == BonesFrom::Networks);
        self.stretch_max_pct = self.stretch_max_pct.max(h.stretch_max_pct);
        self.squeeze_max_pct = self.squeeze_max_pct.max(h.squeeze_max_pct);
        self.bone_frames += h.bones.frames;
        self.fastest_m_s = self.fastest_m_s.max(h.fastest_m_s);
        self.speed_frames += h.speed.frames;
        self.key_frames += h.keys.frames;
        self.limit_frames += h.limits.frames;
        self.reach_pairs += h.reach.frames;
    }
}

/// `metrics validity`: every piece's checks, and each hand's pooled.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ValidityReport {
    /// The motion checked.
    pub motion: String,
    /// The limits it was held to.
    pub thresholds: Thresholds,
    /// Left, right, pooled over the pieces (bones and limits over those with whole hands).
    pub hands: [Pooled; 2],
    /// Frames with the hands through each other, over all pieces.
    pub hands_through_frames: usize,
    /// The closest the two hands' joints come in any piece, mm.
    pub closest_mm: Option<f64>,
    /// Pieces with a hand of no joints or no frames (not checked).
    pub incomplete: Vec<String>,
    /// Piece by piece.
    pub pieces: Vec<NamedPiece>,
}

/// Checks `source`'s motion of `pieces` (see [`piece_check`]).
pub fn report(
    scorer: &Scorer,
    pieces: &[data_schema::tables::metadata::PieceMeta],
    source: &data_schema::dataset::MotionSource,
    networks: Option<[f32; BONES]>,
    limits: &Thresholds,
) -> Result<ValidityReport, data_schema::DataError> {
    let dataset = scorer.dataset();
    let all: Vec<Joint> = Joint::all().collect();
    let checked = data_schema::parallel::map_pieces(pieces, |piece| {
        let motion = dataset.read_motion(source, piece, &all)?;
        let captured = dataset.captured_beside(piece, &[(source, &motion)])?;
        Ok(piece_check(
            scorer,
            piece,
            &motion,
            captured.as_deref(),
            networks,
            limits,
        ))
    })?;
    Ok(ValidityReport::pooled(source.label(), *limits, checked))
}

/// Checks `motion`, a motion of `piece` (see [`check`]), against the pianist's bones as
/// `captured` (the piece's captured motion, which may be `motion` itself) measures them, else
/// against `networks` (the hand the networks give a piece without one), else against the
/// motion's own; with the reach of the notes' fingering.
pub fn piece_check(
    scorer: &Scorer,
    piece: &data_schema::tables::metadata::PieceMeta,
    motion: &Motion,
    captured: Option<&Motion>,
    networks: Option<[f32; BONES]>,
    limits: &Thresholds,
) -> NamedPiece {
    let rate = scorer.dataset().info().fps;
    let bones = bones_of(captured, networks);
    let mut validity = check(motion, bones, scorer.geometry(), rate, limits);
    for (h, hand) in validity.hands.iter_mut().zip(Hand::BOTH) {
        if let Some(h) = h {
            h.reach = reach(scorer.notes(piece), hand, rate);
        }
    }
    NamedPiece {
        piece_id: piece.piece_id.to_string(),
        validity,
    }
}

impl ValidityReport {
    /// The report of `checked`, the pieces of motion `motion`, pooled in their order.
    pub fn pooled(motion: String, thresholds: Thresholds, checked: Vec<NamedPiece>) -> Self {
        let mut hands = [Pooled::default(), Pooled::default()];
        let mut hands_through_frames = 0;
        let mut closest_mm: Option<f64> = None;
        let mut incomplete = Vec::new();
        for p in &checked {
            for (pooled, h) in hands.iter_mut().zip(&p.validity.hands) {
                match h {
                    Some(h) => pooled.add(h),
                    None => incomplete.push(p.piece_id.clone()),
                }
            }
            hands_through_frames += p.validity.hands_through.frames;
            if let Some(c) = p.validity.closest_mm {
                closest_mm = Some(closest_mm.map_or(c, |x: f64| x.min(c)));
            }
        }
        incomplete.dedup();
        ValidityReport {
            motion,
            thresholds,
            hands,
            hands_through_frames,
            closest_mm,
            incomplete,
            pieces: checked,
        }
    }
}

/// The bones a piece's motion is judged against, and where they come from: the pianist's as
/// the piece's `captured` motion measures them, else `networks`, else (`None`) the motion's
/// own.
fn bones_of(captured: Option<&Motion>, networks: Option<[f32; BONES]>) -> [Option<HandBones>; 2] {
    match captured {
        Some(c) => {
            Hand::BOTH.map(|hand| skeleton::hand_bones(c, hand).map(|b| (b, BonesFrom::Capture)))
        }
        None => [networks.map(|b| (b, BonesFrom::Networks)); 2],
    }
}

/// One piece's checks frame by frame ([`series`]), its bones chosen as [`report`] chooses
/// them.
pub fn piece_series(
    dataset: &data_schema::dataset::Dataset,
    piece: &data_schema::tables::metadata::PieceMeta,
    source: &data_schema::dataset::MotionSource,
    networks: Option<[f32; BONES]>,
    limits: &Thresholds,
) -> Result<PieceSeries, data_schema::DataError> {
    let keys = ContactGeometry::new(&dataset.piano()?);
    let all: Vec<Joint> = Joint::all().collect();
    let motion = dataset.read_motion(source, piece, &all)?;
    let captured = dataset.captured_beside(piece, &[(source, &motion)])?;
    let bones = bones_of(captured.as_deref(), networks).map(|b| b.map(|b| b.0));
    Ok(series(&motion, bones, &keys, dataset.info().fps, limits))
}

impl ValidityReport {
    /// The worst moments of `check` over every piece and hand, worst first, with their piece.
    pub fn worst(&self, check: Check) -> Vec<(&str, &Moment)> {
        let mut all: Vec<(&str, &Moment)> = Vec::new();
        for p in &self.pieces {
            let v = &p.validity;
            let tallies: Vec<&Tally> = match check {
                Check::Hands => vec![&v.hands_through],
                _ => v
                    .hands
                    .iter()
                    .flatten()
                    .map(|h| match check {
                        Check::Bone => &h.bones,
                        Check::Speed => &h.speed,
                        Check::Key => &h.keys,
                        Check::Reach => &h.reach,
                        Check::Limits | Check::Hands => &h.limits,
                    })
                    .collect(),
            };
            for t in tallies {
                all.extend(t.worst.iter().map(|m| (p.piece_id.as_str(), m)));
            }
        }
        // Closer is worse for the hands; larger for the rest.
        match check {
            Check::Hands => all.sort_by(|a, b| a.1.value.total_cmp(&b.1.value)),
            _ => all.sort_by(|a, b| b.1.value.total_cmp(&a.1.value)),
        }
        all.truncate(WORST);
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::keyboard::Keyboard;
    use data_schema::mesh::PianoMesh;
    use data_schema::{Finger, Key, Segment};

    /// A flat hand, fingers straight along −x (away from the pianist) with their tips at
    /// `tips` (x, the middle finger's y, z), knuckles 20 mm apart, the thumb towards the bass
    /// for the right hand and towards the treble for the left.
    fn flat(hand: Hand, tips: Vec3) -> [Vec3; Joint::COUNT] {
        let mut frame = [Vec3::ZERO; Joint::COUNT];
        let side = if hand == Hand::Right { 1.0 } else { -1.0 };
        frame[0] = tips + Vec3::new(0.155, 0.0, 0.0);
        for (f, finger) in Finger::ALL.into_iter().enumerate() {
            let y = side * (-0.04 + 0.02 * f as f32);
            for (s, segment) in Segment::ALL.into_iter().enumerate() {
                frame[Joint::of(finger, segment).index()] =
                    tips + Vec3::new(0.075 - 0.025 * s as f32, y, 0.0);
            }
        }
        frame
    }

    #[test]
    fn each_breach_is_reported_at_its_frame_and_nowhere_else() {
        let c3 = Keyboard::standard()
            .key(Key::from_midi(48).unwrap())
            .clone();
        let (lo, hi) = c3.outline.bounds();
        // The left hand's tips 20 mm over the keys at C3; the right hand 0.20 m higher up.
        let home = Vec3::new((lo.x + hi.x) / 2.0, c3.centre_y(), 0.02);
        let mut left = Vec::new();
        let mut right = Vec::new();
        // The right hand's distance along the keyboard, frame by frame: a jump of 0.10 m at
        // frame 5 (6 m/s), then 65 mm a frame (3.9 m/s) until it lies over the left at frame 9.
        let offsets = [0.2, 0.2, 0.2, 0.2, 0.2, 0.3, 0.235, 0.17, 0.105, 0.04];
        for (t, offset) in offsets.into_iter().enumerate() {
            let mut l = flat(Hand::Left, home);
            if t == 3 {
                // The index finger's last bone 30 % longer.
                let dip = l[Joint::of(Finger::Index, Segment::Dip).index()];
                let tip = &mut l[Joint::of(Finger::Index, Segment::Tip).index()];
                *tip = dip + (*tip - dip) * 1.3;
            }
            if t == 7 {
                // The whole hand 35 mm lower: its tips at −15 mm, inside the keys.
                for p in &mut l {
                    p.z -= 0.035;
                }
            }
            left.extend(l);
            right.extend(flat(Hand::Right, home + Vec3::new(0.0, offset, 0.0)));
        }
        let motion = Motion::new(Joint::all().collect(), left, right).unwrap();
        let keys = ContactGeometry::new(&PianoMesh::standard());
        let rate = FrameRate::new(60000, 1001).unwrap();
        let v = check(&motion, [None, None], &keys, rate, &THRESHOLDS);
        let frames = |t: &Tally| t.worst.iter().map(|m| m.frame).collect::<Vec<_>>();
        let [l, r] = [v.hands[0].as_ref().unwrap(), v.hands[1].as_ref().unwrap()];
        assert_eq!((l.bones.frames, frames(&l.bones)), (1, vec![3]));
        assert_eq!(l.bones.worst[0].what, "index_dip-index_tip stretched");
        assert!(
            (l.bones.worst[0].value - 30.0).abs() < 0.01,
            "{:?}",
            l.bones
        );
        assert!((l.stretch_max_pct - 30.0).abs() < 0.01);
        assert_eq!((r.speed.frames, frames(&r.speed)), (1, vec![5]));
        assert!(
            (r.fastest_m_s - 0.1 * rate.fps()).abs() < 0.01,
            "{}",
            r.fastest_m_s
        );
        assert_eq!((l.keys.frames, frames(&l.keys)), (1, vec![7]));
        // The deepest tip is the thumb's, over D♯3: a black key's pressed top is 10 − 8 =
        // 2 mm high, the tip at −15 mm (a white key's pressed top is at −10 mm).
        assert_eq!(l.keys.worst[0].what, "thumb_tip in D#3");
        assert!((l.keys.worst[0].value - 17.0).abs() < 0.01, "{:?}", l.keys);
        assert_eq!(
            (v.hands_through.frames, frames(&v.hands_through)),
            (1, vec![9])
        );
        assert!(v.closest_mm.unwrap() < 0.01);
        // Nothing else anywhere.
        for t in [&l.speed, &l.limits, &r.bones, &r.keys, &r.limits] {
            assert_eq!(t.frames, 0, "{t:?}");
        }
        assert_eq!(r.bones_from, BonesFrom::Motion);
    }

    #[test]
    fn fingertips_and_wrists_alone_are_checked_for_speed_and_keys_only() {
        // Stage 3's joints of the flat hands of the test above: the left hand's tips inside
        // the keys at frame 2, the right hand jumping 0.1 m at frame 3.
        let c3 = Keyboard::standard()
            .key(Key::from_midi(48).unwrap())
            .clone();
        let (lo, hi) = c3.outline.bounds();
        let home = Vec3::new((lo.x + hi.x) / 2.0, c3.centre_y(), 0.02);
        let joints: Vec<Joint> = std::iter::once(Joint::WRIST)
            .chain(Joint::fingertips())
            .collect();
        let pick = |frame: [Vec3; Joint::COUNT]| joints.iter().map(move |j| frame[j.index()]);
        let (mut left, mut right) = (Vec::new(), Vec::new());
        for t in 0..5 {
            let depth = if t == 2 { -0.035 } else { 0.0 };
            left.extend(pick(flat(Hand::Left, home + Vec3::Z * depth)));
            let along = if t >= 3 { 0.3 } else { 0.2 };
            right.extend(pick(flat(Hand::Right, home + Vec3::Y * along)));
        }
        let motion = Motion::new(joints.clone(), left, right).unwrap();
        let keys = ContactGeometry::new(&PianoMesh::standard());
        let rate = FrameRate::new(60000, 1001).unwrap();
        let v = check(&motion, [None, None], &keys, rate, &THRESHOLDS);
        let [l, r] = [v.hands[0].as_ref().unwrap(), v.hands[1].as_ref().unwrap()];
        let frames = |t: &Tally| t.worst.iter().map(|m| m.frame).collect::<Vec<_>>();
        assert_eq!(frames(&l.keys), [2]);
        // The tips go in at frame 2 and out at frame 3, at 35 mm a frame (2.1 m/s): within
        // the limit; the right hand's 0.1 m is not.
        assert_eq!(frames(&r.speed), [3]);
        assert_eq!(l.speed.frames, 0);
        for h in [l, r] {
            assert_eq!(h.bones_from, BonesFrom::Unchecked);
            assert_eq!((h.bones.frames, h.limits.frames), (0, 0));
        }
        assert_eq!((v.hands_through.frames, v.closest_mm), (0, None));
    }
}
