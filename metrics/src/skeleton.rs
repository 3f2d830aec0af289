//! Whether 21-joint motion is a hand: its bone lengths against the pianist's, and its joint
//! angles against the limits a hand keeps.
//!
//! The limits are those the simulated performer obeys (`corpus/src/performer/ik.rs`): each
//! finger is a planar chain bending at its middle joint (MANO's PIP; the thumb's MCP) by θ
//! from straight to 110° (thumb 90°), the distal joint by ⅔ θ (the tendon coupling: at most
//! 73.3°, thumb 60°), both the same way, never backwards. A frame breaks them when a joint is
//! flexed beyond its range or a finger bends backwards ([`Broken`]). On the default corpus'
//! truth (40 pieces, 1.16 M hand-frames) that is 164 frames, 0.014 % — fully curled fingers
//! the performer turned to reach a key under the knuckle — and none beyond a flexion range.
//!
//! The performer places the knuckles rigidly and points each finger at its target, so it sets
//! no limit on the knuckle itself. MCP abduction is measured as clinicians measure it, from
//! the hand's long axis (wrist to middle knuckle) in the palm's plane, and the share of frames
//! beyond the clinical 20° (gpnotebook, "Clinical examination of the hand: movement") is
//! reported on its own, for the truth as for any motion: the performer's truth goes beyond it
//! in 58 % of its frames (its fingers fan out to the keys), so it is a figure to compare with
//! the truth's, not a limit.

use data_schema::tables::motion::Motion;
use data_schema::{Finger, Hand, Joint, Segment};
use glam::Vec3;

/// Bones per hand.
pub const BONES: usize = 20;

/// The 20 bones, parent joint first: wrist to each knuckle, then along each finger.
pub fn bones() -> [(Joint, Joint); BONES] {
    let mut out = [(Joint::WRIST, Joint::WRIST); BONES];
    for (slot, child) in out.iter_mut().zip(Joint::all().skip(1)) {
        *slot = (child.parent().expect("only the wrist has none"), child);
    }
    out
}

/// Joint limits, degrees.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Limits {
    /// Most flexion at the middle joint, thumb first.
    pub middle_max_deg: [f32; 5],
    /// Most flexion at the distal joint, thumb first.
    pub distal_max_deg: [f32; 5],
    /// Most MCP abduction either way (the four fingers).
    pub mcp_abduction_deg: f32,
    /// Allowance for rounding before an angle counts as beyond a limit (or as bending back).
    pub tolerance_deg: f32,
}

/// The limits the simulated performer obeys, and the clinical MCP abduction (module doc).
pub const HAND_LIMITS: Limits = Limits {
    middle_max_deg: [90.0, 110.0, 110.0, 110.0, 110.0],
    distal_max_deg: [60.0, 73.4, 73.4, 73.4, 73.4],
    mcp_abduction_deg: 20.0,
    tolerance_deg: 1.0,
};

/// The hand's back: the normal of the palm (wrist, index and pinky knuckles), pointing away
/// from the palm for either hand.
fn dorsal(frame: &[Vec3; Joint::COUNT], hand: Hand) -> Vec3 {
    let wrist = frame[Joint::WRIST.index()];
    let index = frame[Joint::of(Finger::Index, Segment::Mcp).index()] - wrist;
    let pinky = frame[Joint::of(Finger::Pinky, Segment::Mcp).index()] - wrist;
    let n = index.cross(pinky).normalize_or_zero();
    match hand {
        Hand::Left => n,
        Hand::Right => -n,
    }
}

/// The axis fingers flex about, along the knuckles: flexing (towards the palm) turns each
/// bone of a finger about it the same way (positively), for either hand.
pub fn flexion_axis(frame: &[Vec3; Joint::COUNT], hand: Hand) -> Vec3 {
    let index = frame[Joint::of(Finger::Index, Segment::Mcp).index()];
    let pinky = frame[Joint::of(Finger::Pinky, Segment::Mcp).index()];
    let across = (pinky - index).normalize_or_zero();
    match hand {
        Hand::Left => across,
        Hand::Right => -across,
    }
}

/// The cosine of the angle between `a` and `b` (1 where either has no length: straight).
fn cos_between(a: Vec3, b: Vec3) -> f32 {
    let lengths = (a.length_squared() * b.length_squared()).sqrt();
    if lengths > 0.0 {
        a.dot(b) / lengths
    } else {
        1.0
    }
}

/// Flattened onto the palm's plane (`dorsal` its unit normal).
fn flat(v: Vec3, dorsal: Vec3) -> Vec3 {
    v - v.dot(dorsal) * dorsal
}

/// [`Limits`] as the cosines the per-frame test compares with: an angle is beyond `deg` when
/// its cosine is below `cos(deg)`, so no frame needs an arc cosine.
struct Cosines {
    middle_max: [f32; 5],
    distal_max: [f32; 5],
    abduction: f32,
    tolerance: f32,
}

impl Cosines {
    fn of(limits: &Limits) -> Cosines {
        let c = |deg: f32| (deg + limits.tolerance_deg).to_radians().cos();
        Cosines {
            middle_max: limits.middle_max_deg.map(c),
            distal_max: limits.distal_max_deg.map(c),
            abduction: c(limits.mcp_abduction_deg),
            tolerance: limits.tolerance_deg.to_radians().cos(),
        }
    }
}

/// Which limits one frame of one hand breaks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Broken {
    /// A finger bending backwards: its distal joint against its middle joint, or its middle
    /// joint towards the back of the hand while the finger points forwards.
    pub backwards: bool,
    /// A middle or distal joint flexed beyond its range.
    pub overflexed: bool,
    /// A knuckle abducted beyond the clinical range (not one of the performer's limits: see
    /// the module's doc).
    pub abducted: bool,
}

impl Broken {
    /// Whether a limit the performer obeys is broken (backwards or beyond its flexion range).
    pub fn any(self) -> bool {
        self.backwards || self.overflexed
    }

    /// What either breaks.
    fn or(self, other: Broken) -> Broken {
        Broken {
            backwards: self.backwards || other.backwards,
            overflexed: self.overflexed || other.overflexed,
            abducted: self.abducted || other.abducted,
        }
    }
}

/// The limits `frame` (all 21 joints of `hand`) breaks.
pub fn broken(frame: &[Vec3; Joint::COUNT], hand: Hand, limits: &Limits) -> Broken {
    broken_by(frame, hand, &Cosines::of(limits))
}

/// The limits each finger of `frame` (all 21 joints of `hand`) breaks, thumb first: what
/// [`broken`] finds in the hand, finger by finger, so a repair can mend the fingers that
/// need it and leave the others.
pub fn broken_fingers(frame: &[Vec3; Joint::COUNT], hand: Hand, limits: &Limits) -> [Broken; 5] {
    fingers_broken_by(frame, hand, &Cosines::of(limits))
}

/// The limits `finger` of `frame` (all 21 joints of `hand`) breaks: one entry of
/// [`broken_fingers`], for a repair that has changed that finger alone.
pub fn broken_finger(
    frame: &[Vec3; Joint::COUNT],
    hand: Hand,
    finger: Finger,
    limits: &Limits,
) -> Broken {
    finger_broken(
        frame,
        finger,
        &HandAxes::of(frame, hand),
        &Cosines::of(limits),
    )
}

fn broken_by(frame: &[Vec3; Joint::COUNT], hand: Hand, limits: &Cosines) -> Broken {
    fingers_broken_by(frame, hand, limits)
        .into_iter()
        .fold(Broken::default(), Broken::or)
}

fn fingers_broken_by(frame: &[Vec3; Joint::COUNT], hand: Hand, limits: &Cosines) -> [Broken; 5] {
    let hand_axes = HandAxes::of(frame, hand);
    Finger::ALL.map(|finger| finger_broken(frame, finger, &hand_axes, limits))
}

/// The directions of one frame of a hand that every finger's test needs.
struct HandAxes {
    /// The back of the hand ([`dorsal`]).
    back: Vec3,
    /// The axis fingers flex about ([`flexion_axis`]).
    flexion: Vec3,
    /// The clinical neutral axis of abduction: the hand's long axis, wrist to middle knuckle.
    long: Vec3,
}

impl HandAxes {
    fn of(frame: &[Vec3; Joint::COUNT], hand: Hand) -> HandAxes {
        let middle_mcp = frame[Joint::of(Finger::Middle, Segment::Mcp).index()];
        HandAxes {
            back: dorsal(frame, hand),
            flexion: flexion_axis(frame, hand),
            long: middle_mcp - frame[Joint::WRIST.index()],
        }
    }
}

/// The limits `finger` of `frame` breaks (the module's doc says what each test means).
fn finger_broken(
    frame: &[Vec3; Joint::COUNT],
    finger: Finger,
    hand: &HandAxes,
    limits: &Cosines,
) -> Broken {
    let f = usize::from(finger.number() - 1);
    let [mcp, pip, dip, tip] = Segment::ALL.map(|s| frame[Joint::of(finger, s).index()]);
    let (proximal, middle_bone, distal_bone) = (pip - mcp, dip - pip, tip - dip);
    let middle = cos_between(proximal, middle_bone);
    let distal = cos_between(middle_bone, distal_bone);
    let overflexed = middle < limits.middle_max[f] || distal < limits.distal_max[f];
    let bent = |cos: f32| cos < limits.tolerance;
    // A zig-zag: the two joints bend about opposite sides of the finger's plane.
    let zigzag = bent(middle)
        && bent(distal)
        && proximal
            .cross(middle_bone)
            .dot(middle_bone.cross(distal_bone))
            < 0.0;
    // Bent towards the back of the hand: told by the knuckle line, which says which way is
    // palmar only while the finger points forwards, within 60° of the hand's long axis (a
    // curled finger that the performer turns to reach a key under its knuckle points anywhere,
    // even straight up).
    let forwards = cos_between(proximal, hand.long) > 0.5;
    let dorsal_bend =
        forwards && bent(middle) && proximal.cross(middle_bone).dot(hand.flexion) < 0.0;
    let abducted = finger != Finger::Thumb
        && cos_between(flat(hand.long, hand.back), flat(proximal, hand.back)) < limits.abduction;
    Broken {
        backwards: zigzag || dorsal_bend,
        overflexed,
        abducted,
    }
}

/// A hand's bone lengths in one frame, in [`bones`] order.
pub fn lengths(frame: &[Vec3; Joint::COUNT]) -> [f32; BONES] {
    bones().map(|(a, b)| frame[a.index()].distance(frame[b.index()]))
}

/// The 21 joints of `hand` in `frame` of `motion`, or `None` when it lacks one.
pub(crate) fn full_frame(
    motion: &Motion,
    hand: Hand,
    frame: usize,
) -> Option<[Vec3; Joint::COUNT]> {
    // A motion with every joint holds them in MANO order.
    let in_order = motion.joints().iter().copied().eq(Joint::all());
    if in_order {
        return motion.frame(hand, frame).try_into().ok();
    }
    let mut out = [Vec3::ZERO; Joint::COUNT];
    for joint in Joint::all() {
        out[joint.index()] = motion.position(hand, frame, joint)?;
    }
    Some(out)
}

/// The hand's bone lengths as `motion` measures them: each bone's median over the frames
/// (`None` without all 21 joints). From the captured motion, the pianist's hand.
pub fn hand_bones(motion: &Motion, hand: Hand) -> Option<[f32; BONES]> {
    let mut per_bone: Vec<Vec<f32>> = (0..BONES)
        .map(|_| Vec::with_capacity(motion.n_frames()))
        .collect();
    for frame in 0..motion.n_frames() {
        for (b, l) in lengths(&full_frame(motion, hand, frame)?)
            .into_iter()
            .enumerate()
        {
            per_bone[b].push(l);
        }
    }
    let mut out = [0.0; BONES];
    for (b, values) in per_bone.iter_mut().enumerate() {
        if values.is_empty() {
            return None;
        }
        let middle = values.len() / 2;
        out[b] = *values.select_nth_unstable_by(middle, f32::total_cmp).1;
    }
    Some(out)
}

/// Sums of one hand's skeleton figures over frames, to pool over pieces.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SkeletonSums {
    /// Frames measured.
    pub frames: u64,
    /// Σ over frames and bones of |length − the pianist's|, metres.
    pub bone_error_m: f64,
    /// Frames breaking any limit.
    pub breaking: u64,
    /// Frames with a joint bending backwards.
    pub backwards: u64,
    /// Frames with a joint flexed beyond its range.
    pub overflexed: u64,
    /// Frames with a knuckle abducted beyond its range.
    pub abducted: u64,
}

impl SkeletonSums {
    /// Adds `other`'s frames.
    pub fn add(&mut self, other: &SkeletonSums) {
        self.frames += other.frames;
        self.bone_error_m += other.bone_error_m;
        self.breaking += other.breaking;
        self.backwards += other.backwards;
        self.overflexed += other.overflexed;
        self.abducted += other.abducted;
    }

    /// Mean bone-length error, mm.
    pub fn bone_error_mm(&self) -> f64 {
        1000.0 * self.bone_error_m / (self.frames.max(1) * BONES as u64) as f64
    }

    /// Share of frames breaking a limit.
    pub fn breaking_share(&self) -> f64 {
        self.breaking as f64 / self.frames.max(1) as f64
    }
}

/// The skeleton figures of `hand` in `motion` against the pianist's `bones` ([`hand_bones`]);
/// `None` without all 21 joints.
pub fn tally(
    motion: &Motion,
    hand: Hand,
    bones: &[f32; BONES],
    limits: &Limits,
) -> Option<SkeletonSums> {
    let cosines = Cosines::of(limits);
    let mut sums = SkeletonSums::default();
    for frame in 0..motion.n_frames() {
        let joints = full_frame(motion, hand, frame)?;
        sums.frames += 1;
        sums.bone_error_m += lengths(&joints)
            .iter()
            .zip(bones)
            .map(|(l, r)| f64::from((l - r).abs()))
            .sum::<f64>();
        let b = broken_by(&joints, hand, &cosines);
        sums.breaking += u64::from(b.any());
        sums.backwards += u64::from(b.backwards);
        sums.overflexed += u64::from(b.overflexed);
        sums.abducted += u64::from(b.abducted);
    }
    Some(sums)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A right hand lying flat, palm down (−z), fingers straight along −x (away from the
    /// pianist), knuckles 20 mm apart.
    fn flat_right_hand() -> [Vec3; Joint::COUNT] {
        let mut frame = [Vec3::ZERO; Joint::COUNT];
        frame[0] = Vec3::new(0.08, 0.0, 0.05);
        for (f, finger) in Finger::ALL.into_iter().enumerate() {
            // Right hand: thumb at low y (towards the bass), pinky at high y.
            let y = -0.04 + 0.02 * f as f32;
            for (s, segment) in Segment::ALL.into_iter().enumerate() {
                frame[Joint::of(finger, segment).index()] = Vec3::new(-0.025 * s as f32, y, 0.05);
            }
        }
        frame
    }

    /// Bends `finger` at its middle joint by `deg` towards −z (the palm side), the distal
    /// joint following by `distal` × `deg`.
    fn bend(frame: &mut [Vec3; Joint::COUNT], finger: Finger, deg: f32, distal: f32) {
        let at = |s| Joint::of(finger, s).index();
        let pip = frame[at(Segment::Pip)];
        let turn = |v: Vec3, a: f32| {
            let (s, c) = a.to_radians().sin_cos();
            // Forward is −x; bending down rotates −x towards −z.
            Vec3::new(v.x * c - v.z * s, v.y, v.x * s + v.z * c)
        };
        let d1 = turn(frame[at(Segment::Dip)] - pip, deg);
        let dip = pip + d1;
        let d2 = turn(
            frame[at(Segment::Tip)] - frame[at(Segment::Dip)],
            deg * (1.0 + distal),
        );
        frame[at(Segment::Dip)] = dip;
        frame[at(Segment::Tip)] = dip + d2;
    }

    #[test]
    fn a_flat_hand_breaks_nothing_and_each_limit_is_seen() {
        let hand = flat_right_hand();
        assert_eq!(broken(&hand, Hand::Right, &HAND_LIMITS), Broken::default());
        let mut curled = hand;
        bend(&mut curled, Finger::Index, 100.0, 2.0 / 3.0);
        assert_eq!(
            broken(&curled, Hand::Right, &HAND_LIMITS),
            Broken::default()
        );
        let mut over = hand;
        bend(&mut over, Finger::Index, 120.0, 2.0 / 3.0);
        assert!(broken(&over, Hand::Right, &HAND_LIMITS).overflexed);
        let mut back = hand;
        bend(&mut back, Finger::Ring, -15.0, 2.0 / 3.0);
        let b = broken(&back, Hand::Right, &HAND_LIMITS);
        assert!(b.backwards && !b.overflexed, "{b:?}");
        // A zig-zag: the distal joint bends against the middle one.
        let mut zigzag = hand;
        bend(&mut zigzag, Finger::Middle, 40.0, -2.0);
        assert!(broken(&zigzag, Hand::Right, &HAND_LIMITS).backwards);
        // The pinky's proximal phalanx turned 30° outwards in the palm's plane.
        let mut spread = hand;
        let mcp = spread[Joint::of(Finger::Pinky, Segment::Mcp).index()];
        for s in [Segment::Pip, Segment::Dip, Segment::Tip] {
            let j = Joint::of(Finger::Pinky, s).index();
            let v = spread[j] - mcp;
            let (sin, cos) = 30f32.to_radians().sin_cos();
            spread[j] = mcp + Vec3::new(v.x * cos - v.y * sin, v.x * sin + v.y * cos, v.z);
        }
        let b = broken(&spread, Hand::Right, &HAND_LIMITS);
        assert!(b.abducted && !b.backwards && !b.overflexed, "{b:?}");
    }

    #[test]
    fn each_finger_is_judged_on_its_own() {
        let mut hand = flat_right_hand();
        bend(&mut hand, Finger::Index, 120.0, 2.0 / 3.0);
        bend(&mut hand, Finger::Ring, -15.0, 2.0 / 3.0);
        let fingers = broken_fingers(&hand, Hand::Right, &HAND_LIMITS);
        let overflexed = Broken {
            overflexed: true,
            ..Broken::default()
        };
        let backwards = Broken {
            backwards: true,
            ..Broken::default()
        };
        let ok = Broken::default();
        assert_eq!(fingers, [ok, overflexed, ok, backwards, ok]);
        for (finger, expected) in Finger::ALL.into_iter().zip(fingers) {
            assert_eq!(
                broken_finger(&hand, Hand::Right, finger, &HAND_LIMITS),
                expected
            );
        }
        // The hand breaks what its fingers break.
        assert_eq!(
            broken(&hand, Hand::Right, &HAND_LIMITS),
            Broken {
                backwards: true,
                overflexed: true,
                abducted: false,
            }
        );
    }

    #[test]
    fn the_left_hand_is_the_mirror_image() {
        let mirror = |frame: [Vec3; Joint::COUNT]| frame.map(|v| Vec3::new(v.x, -v.y, v.z));
        let mut curled = flat_right_hand();
        bend(&mut curled, Finger::Middle, 60.0, 2.0 / 3.0);
        assert!(!broken(&mirror(curled), Hand::Left, &HAND_LIMITS).any());
        let mut back = flat_right_hand();
        bend(&mut back, Finger::Middle, -15.0, 2.0 / 3.0);
        assert!(broken(&mirror(back), Hand::Left, &HAND_LIMITS).backwards);
    }
}
