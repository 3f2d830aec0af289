//! Results reported for each hand and for both together.

use crate::Hand;
use serde::Serialize;

/// One value for the left hand, one for the right and one for both: every per-hand figure
/// (key contact, pose errors, boundaries) is one of these, so that no caller has to remember
/// the order of a positional array.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PerHand<T> {
    /// The left hand.
    pub left: T,
    /// The right hand.
    pub right: T,
    /// Both hands together.
    pub both: T,
}

impl<T> PerHand<T> {
    /// `value(Some(hand))` for each hand and `value(None)` for both.
    pub fn from_fn(mut value: impl FnMut(Option<Hand>) -> T) -> PerHand<T> {
        PerHand {
            left: value(Some(Hand::Left)),
            right: value(Some(Hand::Right)),
            both: value(None),
        }
    }

    /// The value of `hand`.
    pub fn hand(&self, hand: Hand) -> &T {
        match hand {
            Hand::Left => &self.left,
            Hand::Right => &self.right,
        }
    }

    /// Each value turned by `f`.
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> PerHand<U> {
        PerHand {
            left: f(self.left),
            right: f(self.right),
            both: f(self.both),
        }
    }
}
