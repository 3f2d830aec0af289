//! Inverse kinematics of one finger: a planar three-segment chain from its base (knuckle, or the
//! thumb's carpometacarpal joint) to a fingertip target.
//!
//! The distal joint flexes two thirds as much as the middle one (the tendon coupling every
//! finger has), so one angle, the middle joint's flexion θ, fixes the chain's shape and its
//! reach. Reach falls monotonically as θ grows from straight to the natural limit, so θ comes
//! from a precomputed table by bisection; the chain is then turned about the base to point at
//! the target with the knuckles up. Targets out of reach get the nearest reachable pose along
//! the same line: bone lengths never change.

use crate::anthropometry::Segments;
use glam::{Vec2, Vec3};

/// The distal joint's flexion per unit of the middle joint's.
const COUPLING: f32 = 2.0 / 3.0;
/// Table resolution: linear interpolation over 2048 samples is within micrometres.
const SAMPLES: usize = 2048;

/// A finger's reach table.
#[derive(Clone, Debug)]
pub struct FingerChain {
    segments: Segments,
    /// Reach at θ = k·max/(SAMPLES−1), descending.
    reach: Vec<f32>,
    max_flexion: f32,
}

impl FingerChain {
    /// The chain of `segments`, flexing at most `max_flexion_deg` at the middle joint.
    pub fn new(segments: Segments, max_flexion_deg: f32) -> FingerChain {
        let max_flexion = max_flexion_deg.to_radians();
        let reach = (0..SAMPLES)
            .map(|k| shape(&segments, max_flexion * k as f32 / (SAMPLES - 1) as f32)[3].length())
            .collect();
        FingerChain {
            segments,
            reach,
            max_flexion,
        }
    }

    /// Longest and shortest base-to-tip distance.
    pub fn reach_range(&self) -> (f32, f32) {
        (self.reach[SAMPLES - 1], self.reach[0])
    }

    /// The flexion that puts the tip `distance` from the base (clamped to the reachable range).
    fn flexion_for(&self, distance: f32) -> f32 {
        let (min, max) = self.reach_range();
        let d = distance.clamp(min, max);
        // Largest k with reach[k] >= d, then interpolate to the next sample.
        let k = self
            .reach
            .partition_point(|&r| r >= d)
            .saturating_sub(1)
            .min(SAMPLES - 2);
        let (r0, r1) = (self.reach[k], self.reach[k + 1]);
        let frac = if r0 > r1 {
            ((r0 - d) / (r0 - r1)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.max_flexion * (k as f32 + frac) / (SAMPLES - 1) as f32
    }

    /// Joint positions (middle, distal, tip) for a chain from `base` towards `target`, bending
    /// with its knuckles towards `up`.
    pub fn solve(&self, base: Vec3, target: Vec3, up: Vec3) -> [Vec3; 3] {
        let to = target - base;
        let u = to.normalize_or(Vec3::NEG_X);
        let mut v = up - up.dot(u) * u;
        if v.length_squared() < 1e-8 {
            v = Vec3::X - Vec3::X.dot(u) * u;
        }
        let v = v.normalize();
        let local = shape(&self.segments, self.flexion_for(to.length()));
        // Turn the planar shape so that its tip lies on u.
        let tip = local[3];
        let (c, s) = (tip.x / tip.length(), tip.y / tip.length());
        let place = |p: Vec2| {
            let x = p.x * c + p.y * s;
            let y = -p.x * s + p.y * c;
            base + u * x + v * y
        };
        [place(local[1]), place(local[2]), place(local[3])]
    }
}

/// The planar chain at middle-joint flexion `theta`: base, middle, distal joint and tip, with
/// the first segment along +x and flexion bending towards −y (the palm side).
fn shape(segments: &Segments, theta: f32) -> [Vec2; 4] {
    let [l1, l2, l3] = *segments;
    let p1 = Vec2::new(l1, 0.0);
    let p2 = p1 + l2 * Vec2::new(theta.cos(), -theta.sin());
    let distal = theta * (1.0 + COUPLING);
    let p3 = p2 + l3 * Vec2::new(distal.cos(), -distal.sin());
    [Vec2::ZERO, p1, p2, p3]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reachable_targets_are_hit_with_constant_bones_and_knuckles_up() {
        let chain = FingerChain::new([0.045, 0.026, 0.021], 110.0);
        assert!(
            chain.reach.windows(2).all(|w| w[0] > w[1]),
            "reach must fall with flexion"
        );
        let base = Vec3::new(0.2, 0.5, 0.06);
        let up = Vec3::Z;
        for target in [
            Vec3::new(0.14, 0.5, 0.0),
            Vec3::new(0.15, 0.52, 0.01),
            Vec3::new(0.17, 0.49, 0.02),
        ] {
            let [pip, dip, tip] = chain.solve(base, target, up);
            assert!(tip.distance(target) < 1e-4, "{target}: tip at {tip}");
            assert!((pip.distance(base) - 0.045).abs() < 1e-5);
            assert!((dip.distance(pip) - 0.026).abs() < 1e-5);
            assert!((tip.distance(dip) - 0.021).abs() < 1e-5);
            // The middle joint sits above the straight line from base to tip.
            let mid = base.lerp(tip, 0.4);
            assert!(pip.z > mid.z, "knuckles up: {pip} vs {mid}");
        }
        // Too far: the straight finger points at the target, short of it.
        let far = Vec3::new(0.0, 0.5, 0.0);
        let tip = chain.solve(base, far, up)[2];
        assert!((tip.distance(base) - chain.reach_range().1).abs() < 1e-5);
    }
}
