//! Position errors (MPJPE, fingertip, wrist) and the acceleration ratio of a predicted motion
//! against a reference motion.

use data_schema::tables::motion::Motion;
use data_schema::{Hand, Joint, PerHand};

/// Joint groups the paper reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// The five fingertips.
    Fingertips,
    /// The wrist.
    Wrist,
    /// All 21 joints (MPJPE).
    Full,
}

impl Group {
    /// The three, in the paper's column order.
    pub const ALL: [Group; 3] = [Group::Fingertips, Group::Wrist, Group::Full];

    /// The joints of the group.
    pub fn joints(self) -> Vec<Joint> {
        match self {
            Group::Fingertips => Joint::fingertips().to_vec(),
            Group::Wrist => vec![Joint::WRIST],
            Group::Full => Joint::all().collect(),
        }
    }

    /// Name used in JSON keys: `tip`, `wrist`, `mpjpe`.
    pub fn key(self) -> &'static str {
        match self {
            Group::Fingertips => "tip",
            Group::Wrist => "wrist",
            Group::Full => "mpjpe",
        }
    }
}

/// One value per joint group.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ByGroup<T> {
    /// The five fingertips.
    pub fingertips: T,
    /// The wrist.
    pub wrist: T,
    /// All 21 joints.
    pub full: T,
}

impl<T> ByGroup<T> {
    /// `value(group)` for each group.
    pub fn from_fn(mut value: impl FnMut(Group) -> T) -> ByGroup<T> {
        ByGroup {
            fingertips: value(Group::Fingertips),
            wrist: value(Group::Wrist),
            full: value(Group::Full),
        }
    }

    /// The value of `group`.
    pub fn get(&self, group: Group) -> &T {
        match group {
            Group::Fingertips => &self.fingertips,
            Group::Wrist => &self.wrist,
            Group::Full => &self.full,
        }
    }
}

/// Sums for one group and hand; they add over pieces.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseSums {
    /// Sum of joint distances, metres.
    pub error_sum: f64,
    /// Joint-frames in `error_sum`.
    pub error_n: u64,
    /// Sum of predicted acceleration magnitudes (second differences, metres per frame²).
    pub accel_pred: f64,
    /// Sum of reference acceleration magnitudes.
    pub accel_ref: f64,
}

impl PoseSums {
    /// Adds `other` into `self`.
    pub fn add(&mut self, other: &PoseSums) {
        self.error_sum += other.error_sum;
        self.error_n += other.error_n;
        self.accel_pred += other.accel_pred;
        self.accel_ref += other.accel_ref;
    }

    /// Each hand's sums and, where both hands have them, both hands' together.
    pub fn per_hand(left: Option<PoseSums>, right: Option<PoseSums>) -> PerHand<Option<PoseSums>> {
        PerHand {
            left,
            right,
            both: left.zip(right).map(|(mut both, right)| {
                both.add(&right);
                both
            }),
        }
    }

    /// Mean joint error in millimetres.
    pub fn error_mm(&self) -> f64 {
        1000.0 * self.error_sum / self.error_n.max(1) as f64
    }

    /// ‖p̈_pred‖ / ‖p̈_ref‖: 1 matches the reference's dynamics, < 1 is sluggish, > 1 jittery.
    pub fn accel_ratio(&self) -> f64 {
        if self.accel_ref > 0.0 {
            self.accel_pred / self.accel_ref
        } else {
            f64::NAN
        }
    }
}

/// Sums per group and hand, or `None` for a group the prediction (or reference) lacks joints of.
pub type PoseTally = ByGroup<PerHand<Option<PoseSums>>>;

/// Compares `pred` with `reference` (same frame count, checked by the caller).
pub fn tally(pred: &Motion, reference: &Motion) -> PoseTally {
    ByGroup::from_fn(|group| {
        let joints = group.joints();
        let slots: Option<Vec<(usize, usize)>> = joints
            .iter()
            .map(|&j| Some((pred.slot(j)?, reference.slot(j)?)))
            .collect();
        let hand = |hand: Hand| {
            slots
                .as_ref()
                .map(|slots| sums(pred, reference, hand, slots))
        };
        PoseSums::per_hand(hand(Hand::Left), hand(Hand::Right))
    })
}

fn sums(pred: &Motion, reference: &Motion, hand: Hand, slots: &[(usize, usize)]) -> PoseSums {
    let n = pred.n_frames().min(reference.n_frames());
    let mut s = PoseSums::default();
    for f in 0..n {
        let (p, r) = (pred.frame(hand, f), reference.frame(hand, f));
        for &(ps, rs) in slots {
            s.error_sum += f64::from(p[ps].distance(r[rs]));
            s.error_n += 1;
        }
        if f >= 1 && f + 1 < n {
            let (p0, p2, r0, r2) = (
                pred.frame(hand, f - 1),
                pred.frame(hand, f + 1),
                reference.frame(hand, f - 1),
                reference.frame(hand, f + 1),
            );
            for &(ps, rs) in slots {
                s.accel_pred += f64::from((p2[ps] - 2.0 * p[ps] + p0[ps]).length());
                s.accel_ref += f64::from((r2[rs] - 2.0 * r[rs] + r0[rs]).length());
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn motion(joints: Vec<Joint>, at: impl Fn(usize, Joint) -> Vec3, n: usize) -> Motion {
        let positions: Vec<Vec3> = (0..n)
            .flat_map(|f| joints.iter().map(|&j| at(f, j)).collect::<Vec<_>>())
            .collect();
        Motion::new(joints, positions.clone(), positions).unwrap()
    }

    #[test]
    fn errors_and_acceleration_of_a_shifted_faster_motion() {
        let all: Vec<Joint> = Joint::all().collect();
        // Reference: every joint moves along X as f² mm (acceleration 2 mm/frame²).
        let reference = motion(
            all.clone(),
            |f, _| Vec3::new((f * f) as f32 * 0.001, 0.0, 0.0),
            10,
        );
        // Prediction: 3 mm higher, moving as 2·f² mm (acceleration 4 mm/frame²).
        let pred = motion(
            all,
            |f, _| Vec3::new((2 * f * f) as f32 * 0.001, 0.0, 0.003),
            10,
        );
        let t = tally(&pred, &reference);
        let wrist = t.wrist.left.unwrap();
        // Error at frame f: sqrt((f²)² + 3²) mm.
        let expected: f64 = (0..10)
            .map(|f| (((f * f) as f64).powi(2) + 9.0).sqrt())
            .sum::<f64>()
            / 10.0;
        assert!(
            (wrist.error_mm() - expected).abs() < 1e-3,
            "{} vs {expected}",
            wrist.error_mm()
        );
        assert!(
            (wrist.accel_ratio() - 2.0).abs() < 1e-4,
            "{}",
            wrist.accel_ratio()
        );
    }

    #[test]
    fn groups_the_prediction_lacks_are_absent_not_zero() {
        let reference = motion(Joint::all().collect(), |_, _| Vec3::ZERO, 5);
        let tips = motion(Joint::fingertips().to_vec(), |_, _| Vec3::ZERO, 5);
        let t = tally(&tips, &reference);
        assert!(
            t.fingertips.left.is_some() && t.fingertips.right.is_some(),
            "fingertips are there"
        );
        assert!(
            t.wrist.left.is_none() && t.full.right.is_none() && t.full.both.is_none(),
            "wrist and full hand are not"
        );
    }
}
