//! Hands, fingers and the fingering code that names both in one small number.

use std::fmt;

/// Which hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Hand {
    /// The left hand (fingering codes 1–5, tables store `L`).
    Left,
    /// The right hand (fingering codes 6–10, tables store `R`).
    Right,
}

impl Hand {
    /// Both hands, left first (the order rows are stored in).
    pub const BOTH: [Hand; 2] = [Hand::Left, Hand::Right];

    /// The letter stored in tables and review files: `L` or `R`.
    pub fn letter(self) -> &'static str {
        match self {
            Hand::Left => "L",
            Hand::Right => "R",
        }
    }

    /// Parses exactly `L` or `R`, as tables store them.
    pub fn from_letter(text: &str) -> Option<Hand> {
        match text {
            "L" => Some(Hand::Left),
            "R" => Some(Hand::Right),
            _ => None,
        }
    }

    /// Parses `L` / `R` as a person may type them (any case, spaces; also `left` / `right`).
    pub fn parse(text: &str) -> Option<Hand> {
        match text.trim().to_ascii_lowercase().as_str() {
            "l" | "left" => Some(Hand::Left),
            "r" | "right" => Some(Hand::Right),
            _ => None,
        }
    }

    /// `left` or `right`, as reports and messages name it.
    pub fn word(self) -> &'static str {
        match self {
            Hand::Left => "left",
            Hand::Right => "right",
        }
    }

    /// 0 for the left hand, 1 for the right: an index into per-hand arrays.
    pub fn index(self) -> usize {
        match self {
            Hand::Left => 0,
            Hand::Right => 1,
        }
    }
}

impl fmt::Display for Hand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.word())
    }
}

/// A finger, numbered as pianists number them: thumb = 1 … pinky = 5 on either hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Finger {
    /// 1
    Thumb,
    /// 2
    Index,
    /// 3
    Middle,
    /// 4
    Ring,
    /// 5
    Pinky,
}

impl Finger {
    /// All five, thumb first.
    pub const ALL: [Finger; 5] = [
        Finger::Thumb,
        Finger::Index,
        Finger::Middle,
        Finger::Ring,
        Finger::Pinky,
    ];

    /// The finger with this pianist's number (1..=5).
    pub fn from_number(number: i64) -> Option<Finger> {
        usize::try_from(number)
            .ok()
            .and_then(|n| n.checked_sub(1))
            .and_then(|i| Finger::ALL.get(i).copied())
    }

    /// The pianist's number, 1..=5.
    pub fn number(self) -> u8 {
        self as u8 + 1
    }

    /// Lower-case English name, as used in column names: `thumb` … `pinky`.
    pub fn name(self) -> &'static str {
        match self {
            Finger::Thumb => "thumb",
            Finger::Index => "index",
            Finger::Middle => "middle",
            Finger::Ring => "ring",
            Finger::Pinky => "pinky",
        }
    }
}

/// The per-note (and per-frame) fingering code of the dataset: 0 = no finger, 1–5 = left
/// thumb..pinky, 6–10 = right thumb..pinky. Cannot hold any other value.
///
/// ```
/// use data_schema::{Finger, FingeringCode, Hand};
/// let code = FingeringCode::of(Hand::Right, Finger::Thumb);
/// assert_eq!(code.get(), 6);
/// assert_eq!(FingeringCode::new(3).unwrap().assignment(), Some((Hand::Left, Finger::Middle)));
/// assert!(FingeringCode::new(11).is_none());
/// ```
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(try_from = "i64", into = "u8")]
pub struct FingeringCode(u8);

impl TryFrom<i64> for FingeringCode {
    type Error = String;
    fn try_from(value: i64) -> Result<FingeringCode, String> {
        FingeringCode::new(value).ok_or_else(|| format!("{value} is not a fingering code 0..=10"))
    }
}

impl From<FingeringCode> for u8 {
    fn from(code: FingeringCode) -> u8 {
        code.0
    }
}

impl FingeringCode {
    /// No finger (0).
    pub const NONE: FingeringCode = FingeringCode(0);
    /// The largest code, right pinky (10).
    pub const MAX: u8 = 10;

    /// The code with this value, if it is 0..=10.
    pub fn new(value: i64) -> Option<FingeringCode> {
        u8::try_from(value)
            .ok()
            .filter(|&v| v <= Self::MAX)
            .map(FingeringCode)
    }

    /// The code of `finger` of `hand`.
    pub fn of(hand: Hand, finger: Finger) -> FingeringCode {
        FingeringCode(finger.number() + 5 * hand.index() as u8)
    }

    /// The code of fingertip `tip` when the ten tips are counted 0..10 in code order (left
    /// thumb … left pinky, right thumb … right pinky), as arrays over the tips are indexed.
    ///
    /// # Panics
    /// If `tip` is 10 or more.
    pub fn of_tip(tip: usize) -> FingeringCode {
        assert!(tip < 10, "fingertip index {tip} is not 0..10");
        FingeringCode(tip as u8 + 1)
    }

    /// The inverse of [`FingeringCode::of_tip`]; `None` for code 0.
    pub fn tip(self) -> Option<usize> {
        (self.0 > 0).then(|| usize::from(self.0) - 1)
    }

    /// The stored value, 0..=10.
    pub fn get(self) -> u8 {
        self.0
    }

    /// Which hand and finger, or `None` for code 0.
    pub fn assignment(self) -> Option<(Hand, Finger)> {
        match self.0 {
            0 => None,
            v @ 1..=5 => Finger::from_number(i64::from(v)).map(|f| (Hand::Left, f)),
            v => Finger::from_number(i64::from(v - 5)).map(|f| (Hand::Right, f)),
        }
    }

    /// The hand, or `None` for code 0.
    pub fn hand(self) -> Option<Hand> {
        self.assignment().map(|(h, _)| h)
    }

    /// The finger, or `None` for code 0.
    pub fn finger(self) -> Option<Finger> {
        self.assignment().map(|(_, f)| f)
    }
}

/// `R1` for right thumb, `L5` for left pinky, `-` for none: how review files show a code.
impl fmt::Display for FingeringCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.assignment() {
            Some((hand, finger)) => write!(f, "{}{}", hand.letter(), finger.number()),
            None => f.write_str("-"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_cover_both_hands_thumb_first() {
        let all: Vec<String> = (0..=10)
            .map(|v| FingeringCode::new(v).unwrap().to_string())
            .collect();
        assert_eq!(
            all,
            [
                "-", "L1", "L2", "L3", "L4", "L5", "R1", "R2", "R3", "R4", "R5"
            ]
        );
        for hand in Hand::BOTH {
            for finger in Finger::ALL {
                assert_eq!(
                    FingeringCode::of(hand, finger).assignment(),
                    Some((hand, finger))
                );
            }
        }
        assert_eq!(FingeringCode::of(Hand::Left, Finger::Pinky).get(), 5);
        assert_eq!(FingeringCode::of(Hand::Right, Finger::Pinky).get(), 10);
    }

    #[test]
    fn invalid_values_are_refused() {
        assert!(FingeringCode::new(11).is_none());
        assert!(FingeringCode::new(-1).is_none());
        assert!(Finger::from_number(0).is_none());
        assert!(Finger::from_number(6).is_none());
        assert_eq!(Finger::from_number(5), Some(Finger::Pinky));
        assert_eq!(Hand::parse(" r "), Some(Hand::Right));
        assert_eq!(Hand::parse("X"), None);
    }
}
