//! The 21 hand joints in MANO order: wrist, then thumb, index, middle, ring, pinky, each with
//! MCP, PIP, DIP and tip. Fingertips are joints 4, 8, 12, 16 and 20.

use crate::hand::Finger;
use std::fmt;

/// A joint of one finger, from the knuckle out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Segment {
    /// Metacarpophalangeal joint (the knuckle; for the thumb, MANO's first thumb joint).
    Mcp,
    /// Proximal interphalangeal joint.
    Pip,
    /// Distal interphalangeal joint.
    Dip,
    /// Fingertip.
    Tip,
}

impl Segment {
    /// All four, knuckle first.
    pub const ALL: [Segment; 4] = [Segment::Mcp, Segment::Pip, Segment::Dip, Segment::Tip];

    fn name(self) -> &'static str {
        match self {
            Segment::Mcp => "mcp",
            Segment::Pip => "pip",
            Segment::Dip => "dip",
            Segment::Tip => "tip",
        }
    }
}

/// One of the 21 joints, holding its MANO index 0..=20.
///
/// ```
/// use data_schema::{Finger, Joint, Segment};
/// assert_eq!(Joint::tip(Finger::Index).index(), 8);
/// assert_eq!(Joint::of(Finger::Pinky, Segment::Tip).name(), "pinky_tip");
/// assert_eq!(Joint::WRIST.name(), "wrist");
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Joint(u8);

impl Joint {
    /// Number of joints per hand.
    pub const COUNT: usize = 21;
    /// The wrist, joint 0.
    pub const WRIST: Joint = Joint(0);

    /// The joint with this MANO index (0..=20).
    pub fn new(index: usize) -> Option<Joint> {
        (index < Joint::COUNT).then_some(Joint(index as u8))
    }

    /// The `segment` joint of `finger`.
    pub fn of(finger: Finger, segment: Segment) -> Joint {
        Joint(1 + 4 * (finger.number() - 1) + segment as u8)
    }

    /// The fingertip of `finger`.
    pub fn tip(finger: Finger) -> Joint {
        Joint::of(finger, Segment::Tip)
    }

    /// All 21 joints in MANO order.
    pub fn all() -> impl ExactSizeIterator<Item = Joint> + Clone {
        (0..Joint::COUNT as u8).map(Joint)
    }

    /// The five fingertips, thumb first (joints 4, 8, 12, 16, 20).
    pub fn fingertips() -> [Joint; 5] {
        Finger::ALL.map(Joint::tip)
    }

    /// MANO index 0..=20.
    pub fn index(self) -> usize {
        usize::from(self.0)
    }

    /// The finger and segment, or `None` for the wrist.
    pub fn part(self) -> Option<(Finger, Segment)> {
        let i = self.0.checked_sub(1)?;
        Some((
            Finger::ALL[usize::from(i / 4)],
            Segment::ALL[usize::from(i % 4)],
        ))
    }

    /// The joint this one hangs from in MANO's tree: the previous joint of its finger, the
    /// wrist for a knuckle (MCP), `None` for the wrist.
    pub fn parent(self) -> Option<Joint> {
        match self.part()? {
            (_, Segment::Mcp) => Some(Joint::WRIST),
            _ => Some(Joint(self.0 - 1)),
        }
    }

    /// Whether this is one of the five fingertips.
    pub fn is_tip(self) -> bool {
        matches!(self.part(), Some((_, Segment::Tip)))
    }

    /// Snake-case name used in column names: `wrist`, `thumb_mcp`, …, `pinky_tip`.
    pub fn name(self) -> String {
        match self.part() {
            None => "wrist".to_string(),
            Some((finger, segment)) => format!("{}_{}", finger.name(), segment.name()),
        }
    }
}

impl fmt::Display for Joint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mano_order_puts_fingertips_at_4_8_12_16_20() {
        let tips: Vec<usize> = Joint::fingertips().iter().map(|j| j.index()).collect();
        assert_eq!(tips, [4, 8, 12, 16, 20]);
        assert_eq!(Joint::all().filter(|j| j.is_tip()).count(), 5);
        assert_eq!(Joint::new(1).unwrap().name(), "thumb_mcp");
        assert_eq!(Joint::new(5).unwrap().name(), "index_mcp");
        assert_eq!(Joint::new(19).unwrap().name(), "pinky_dip");
        assert!(Joint::new(21).is_none());
        let names: std::collections::HashSet<String> = Joint::all().map(|j| j.name()).collect();
        assert_eq!(names.len(), 21);
    }
}
