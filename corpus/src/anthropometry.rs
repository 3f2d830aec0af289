//! Hands: bone lengths from published anthropometry, and the pianists who own them.
//!
//! Bone lengths are the adult means of Buryanov & Kotiuk (2010), "Proportions of hand segments"
//! (Int. J. Morphol. 28(3)), metacarpals and phalanges in millimetres, rounded; the distal
//! segment adds 4 mm of finger pad beyond the bone, since MANO's tip joint sits at the pad's
//! end. Each pianist scales the whole hand (adult hand lengths span roughly ±10 % around the
//! mean) and varies each finger by a few percent, so no two hands are alike. Each also has a
//! touch of their own ([`Touch`]): how far onto the keys they play, and how much that varies.

use crate::rng::Rng;
use glam::Vec3;

/// Lengths of the three moving segments of a finger, metres: for fingers proximal, middle and
/// distal phalanx (to the pad); for the thumb metacarpal, proximal and distal.
pub type Segments = [f32; 3];

/// Adult mean segment lengths in millimetres, thumb to pinky.
const SEGMENTS_MM: [Segments; 5] = [
    [46.0, 31.6, 27.4 + 4.0],
    [39.8, 22.4, 15.8 + 4.0],
    [44.6, 26.3, 17.4 + 4.0],
    [41.4, 25.7, 17.3 + 4.0],
    [32.7, 18.1, 15.6 + 4.0],
];

/// Base of each finger's moving chain relative to the wrist, in the hand frame (forward towards
/// the fingers, lateral towards the pinky, up out of the back of the hand), millimetres: the
/// thumb's carpometacarpal joint, the other fingers' knuckles (metacarpal length plus carpus).
const BASES_MM: [[f32; 3]; 5] = [
    [25.0, -20.0, -10.0],
    [86.0, -24.0, 0.0],
    [84.0, -4.0, 2.0],
    [78.0, 14.0, 0.0],
    [70.0, 30.0, -4.0],
];

/// One hand's dimensions (both hands of a pianist are mirror images).
#[derive(Clone, Debug, PartialEq)]
pub struct HandModel {
    /// Overall scale against the mean adult hand.
    pub scale: f32,
    /// Moving segments per finger, metres, thumb first.
    pub segments: [Segments; 5],
    /// Chain bases per finger in the hand frame (forward, lateral, up), metres.
    pub bases: [Vec3; 5],
}

impl HandModel {
    /// The mean adult hand.
    pub fn mean() -> HandModel {
        HandModel::scaled(1.0, [1.0; 5])
    }

    fn scaled(scale: f32, finger_factor: [f32; 5]) -> HandModel {
        let mm = 0.001 * scale;
        HandModel {
            scale,
            segments: std::array::from_fn(|f| SEGMENTS_MM[f].map(|l| l * mm * finger_factor[f])),
            bases: BASES_MM.map(|b| Vec3::from(b) * mm),
        }
    }

    /// Wrist to middle fingertip with the fingers straight, metres (the anthropometric
    /// "hand length").
    pub fn length(&self) -> f32 {
        self.bases[2].length() + self.segments[2].iter().sum::<f32>()
    }
}

/// Where a pianist plays on the keys: pianists differ in how far in from the front edge they
/// strike (some play near the edge, some well in, towards the black keys), and each note lands
/// a little differently. Distances in metres from the key's front edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touch {
    /// Usual distance in from a white key's front edge.
    pub white_in: f32,
    /// Usual distance in from a black key's front edge.
    pub black_in: f32,
    /// Standard deviation of that distance from note to note.
    pub spread: f32,
}

impl Touch {
    /// The touch of the pianist of the middle of the range.
    pub const MEAN: Touch = Touch {
        white_in: 0.026,
        black_in: 0.030,
        spread: 0.013,
    };

    /// A pianist's touch: about ±15 mm (white) and ±8 mm (black) around the mean between
    /// pianists, a note-to-note spread of 8–18 mm.
    fn draw(rng: &mut Rng) -> Touch {
        let m = Touch::MEAN;
        Touch {
            white_in: (m.white_in + rng.gauss(0.0, 0.015) as f32).clamp(0.006, 0.052),
            black_in: (m.black_in + rng.gauss(0.0, 0.008) as f32).clamp(0.012, 0.055),
            spread: rng.uniform(0.008, 0.018) as f32,
        }
    }
}

/// A simulated pianist.
#[derive(Clone, Debug, PartialEq)]
pub struct Pianist {
    /// `pianist-01`, …
    pub id: String,
    /// The hand dimensions (left and right mirror each other).
    pub hand: HandModel,
    /// Where on the keys they play.
    pub touch: Touch,
}

/// `count` pianists with hand scales spread evenly over 0.90–1.10 in a seeded order, each
/// finger varied by up to ±3 %, each with a touch of their own.
pub fn pianists(seed: u64, count: usize) -> Vec<Pianist> {
    let mut rng = Rng::stream(seed, 0xA17);
    let mut scales: Vec<f32> = (0..count)
        .map(|i| 0.90 + 0.20 * (i as f32 + 0.5) / count.max(1) as f32)
        .collect();
    // Shuffle (Fisher–Yates) so pianist numbers say nothing about hand size.
    for i in (1..scales.len()).rev() {
        scales.swap(i, rng.int(0, i as i64) as usize);
    }
    scales
        .into_iter()
        .enumerate()
        .map(|(i, scale)| Pianist {
            id: format!("pianist-{:02}", i + 1),
            hand: HandModel::scaled(
                scale,
                std::array::from_fn(|_| rng.uniform(0.97, 1.03) as f32),
            ),
            touch: Touch::draw(&mut rng),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_lengths_are_adult() {
        let mean = HandModel::mean().length();
        assert!((0.17..0.19).contains(&mean), "{mean}");
        let ps = pianists(0, 15);
        assert_eq!(ps.len(), 15);
        let lengths: Vec<f32> = ps.iter().map(|p| p.hand.length()).collect();
        let (min, max) = lengths
            .iter()
            .fold((1.0f32, 0.0f32), |(a, b), &l| (a.min(l), b.max(l)));
        // Adult hand length: about 16 cm (small) to 20.5 cm (large).
        assert!(
            min > 0.155 && max < 0.205 && max - min > 0.025,
            "{min} {max}"
        );
    }
}
