//! How well each fingertip explains one note: the geometric evidence the extractor weighs.
//!
//! For a note on key `k`, every fingertip of both hands is looked at over a window around the
//! onset (capture runs early or late by tens of milliseconds). At each frame a tip gets a cost
//! from how far it is outside `k`'s outline, how high above `k`'s top, and how far off `k`'s
//! centre line; the tip's cost for the note is its lowest over the window, less a bonus for
//! moving down into the key. Costs read as negative log-likelihoods (a squared distance in
//! units of its typical spread), so [`Evidence::probabilities`] turns them into a distribution.

use data_schema::keyboard::Keyboard;
use data_schema::tables::motion::Motion;
use data_schema::units::FrameRate;
use data_schema::{Finger, FingeringCode, Joint, Key};
use metrics::contact::ContactGeometry;

/// The window looked at around an onset, seconds: capture is often early by a few frames and
/// late by more (the paper's tool misses both).
pub const WINDOW_BEFORE_S: f64 = 0.050;
/// See [`WINDOW_BEFORE_S`].
pub const WINDOW_AFTER_S: f64 = 0.120;

/// Spread of a pressing tip outside its key's outline (capture noise), metres.
const OUTSIDE_SD: f32 = 0.003;
/// Spread of a pressing tip's height above the key top, metres.
const HEIGHT_SD: f32 = 0.004;
/// Spread of a pressing tip about the key's centre line, metres: small weight, it only
/// separates two tips that are both over the key.
const CENTRE_SD: f32 = 0.008;
/// A downward move of this much over the window, metres, earns the full bonus.
const DROP_FULL: f32 = 0.008;
/// The bonus for moving down into the key, in cost units.
const DROP_BONUS: f32 = 1.0;
/// Tips further than this outside the key's bounding box, or above its top, are not looked at
/// (cost [`FAR_COST`]): no capture error puts a pressing tip there.
const FAR: f32 = 0.030;
/// Cost of a tip nowhere near the key.
pub const FAR_COST: f32 = 60.0;

/// One tip's evidence for one note.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipEvidence {
    /// Cost; lower is better.
    pub cost: f32,
    /// Horizontal distance outside the key outline at the best frame, metres (0 inside).
    pub outside: f32,
    /// Height above the key top at the best frame, metres.
    pub height: f32,
    /// The frame at which the tip best fits the note.
    pub frame: usize,
}

/// The evidence of all ten tips for one note, by fingering code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evidence {
    /// Indexed by `code − 1`.
    pub tips: [TipEvidence; 10],
}

impl Evidence {
    /// The tips as a probability distribution (indexed by `code − 1`).
    pub fn probabilities(&self) -> [f64; 10] {
        let best = self
            .tips
            .iter()
            .map(|t| t.cost)
            .fold(f32::INFINITY, f32::min);
        let mut p = self.tips.map(|t| (-f64::from(t.cost - best) / 2.0).exp());
        let sum: f64 = p.iter().sum();
        for v in &mut p {
            *v /= sum;
        }
        p
    }
}

/// Scores fingertips against keys for one piece's motion.
pub struct Scorer<'a> {
    keyboard: &'a Keyboard,
    geometry: &'a ContactGeometry,
    motion: &'a Motion,
    fps: FrameRate,
    slots: [usize; 5],
}

impl<'a> Scorer<'a> {
    /// A scorer over `motion`, which must hold the five fingertips; `None` when it does not.
    pub fn new(
        keyboard: &'a Keyboard,
        geometry: &'a ContactGeometry,
        motion: &'a Motion,
        fps: FrameRate,
    ) -> Option<Scorer<'a>> {
        let mut slots = [0; 5];
        for (slot, finger) in slots.iter_mut().zip(Finger::ALL) {
            *slot = motion.slot(Joint::tip(finger))?;
        }
        Some(Scorer {
            keyboard,
            geometry,
            motion,
            fps,
            slots,
        })
    }

    /// The frames of the window around `onset_s`.
    pub fn window(&self, onset_s: f64) -> std::ops::Range<usize> {
        let n = self.motion.n_frames();
        let at = |t: f64| (self.fps.frame_at_or_after(t) as usize).min(n);
        let start = at(onset_s - WINDOW_BEFORE_S);
        let end = at(onset_s + WINDOW_AFTER_S).max((start + 1).min(n));
        start..end
    }

    /// The position of the tip of `code` at `frame`.
    pub fn tip(&self, code: FingeringCode, frame: usize) -> glam::Vec3 {
        let (hand, finger) = code.assignment().expect("a tip code");
        self.motion.frame(hand, frame)[self.slots[usize::from(finger.number()) - 1]]
    }

    /// The evidence for a note of `key` with onset `onset_s`.
    pub fn evidence(&self, key: Key, onset_s: f64) -> Evidence {
        let shape = self.keyboard.key(key);
        let (min, max) = shape.outline.bounds();
        let centre_y = shape.centre_y();
        let window = self.window(onset_s);
        let tips = std::array::from_fn(|tip| {
            let code = FingeringCode::of_tip(tip);
            let mut best = TipEvidence {
                cost: FAR_COST,
                outside: f32::INFINITY,
                height: f32::INFINITY,
                frame: window.start,
            };
            let mut first_z = None;
            let mut lowest_z = f32::INFINITY;
            for frame in window.clone() {
                let p = self.tip(code, frame);
                let xy = p.truncate();
                let first = *first_z.get_or_insert(p.z);
                lowest_z = lowest_z.min(p.z);
                let box_gap = (min - xy).max(xy - max).max(glam::Vec2::ZERO).length();
                if box_gap > FAR || p.z - shape.top_z > FAR {
                    continue;
                }
                let inside = self.geometry.key_at(xy) == Some(key);
                let outside = if inside {
                    0.0
                } else {
                    shape.outline.distance(xy).max(1e-4)
                };
                let height = p.z - shape.top_z;
                let cost = (outside / OUTSIDE_SD).powi(2)
                    + (height.max(0.0) / HEIGHT_SD).powi(2)
                    + ((p.y - centre_y) / CENTRE_SD).powi(2);
                let drop = (first - lowest_z).clamp(0.0, DROP_FULL) / DROP_FULL;
                let cost = (cost - DROP_BONUS * drop).min(FAR_COST);
                if cost < best.cost {
                    best = TipEvidence {
                        cost,
                        outside,
                        height,
                        frame,
                    };
                }
            }
            best
        });
        Evidence { tips }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use data_schema::mesh::PianoMesh;
    use glam::Vec3;

    /// 30 frames; every tip of both hands hovers 14 mm up, a key apart, the right hand over
    /// C4..G4 and the left over C3..G3; from frame 12 the right index goes down into D4.
    fn motion(keyboard: &Keyboard) -> Motion {
        let white = |k: i64| keyboard.key(Key::new(k).unwrap()).centre_y();
        let frames = |base: [i64; 5], press: Option<usize>| -> Vec<Vec3> {
            (0..30)
                .flat_map(|t| {
                    (0..5).map(move |f| {
                        let down = press == Some(f) && t >= 12;
                        Vec3::new(0.12, white(base[f]), if down { -0.007 } else { 0.014 })
                    })
                })
                .collect()
        };
        Motion::new(
            Finger::ALL.map(Joint::tip).to_vec(),
            frames([34, 32, 30, 29, 27], None),
            frames([39, 41, 43, 44, 46], Some(1)),
        )
        .unwrap()
    }

    #[test]
    fn the_tip_that_goes_down_into_the_key_explains_the_note() {
        let keyboard = Keyboard::standard();
        let geometry = ContactGeometry::new(&PianoMesh::standard());
        let motion = motion(&keyboard);
        let scorer = Scorer::new(&keyboard, &geometry, &motion, FrameRate::FURELISE).unwrap();
        // D4 (key 41) sounds from frame 13: the window reaches back to frame 11, before the
        // index went down, so it also earns the bonus for moving down.
        let onset = FrameRate::FURELISE.time_of(13);
        let e = scorer.evidence(Key::new(41).unwrap(), onset);
        let p = e.probabilities();
        assert!(p[6] > 0.99, "right index: {p:?}");
        let index = e.tips[6];
        assert_eq!(index.outside, 0.0);
        assert!(index.height < 0.0 && index.cost < 0.0, "{index:?}");
        // Its neighbours are a key away, outside D4's outline by the 1 mm gap and more.
        assert!(
            e.tips[5].outside > 0.01 && e.tips[7].outside > 0.01,
            "{:?}",
            e.tips
        );
        // The left hand is nowhere near.
        assert!(e.tips[..5].iter().all(|t| t.cost == FAR_COST));
        // A key nobody comes near: every tip far, no tip preferred.
        let far = scorer.evidence(Key::new(80).unwrap(), onset);
        assert!(far.tips.iter().all(|t| t.cost == FAR_COST));
        assert!((far.probabilities()[0] - 0.1).abs() < 1e-9);
    }
}
