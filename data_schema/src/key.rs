//! The 88 keys of the piano: index 0..=87 = MIDI pitch − 21, A0 to C8.

use std::fmt;
use std::str::FromStr;

/// One key of the 88-key piano. Holds its index 0..=87, which is its MIDI pitch − 21.
///
/// ```
/// use data_schema::Key;
/// let c4 = Key::from_midi(60).unwrap();
/// assert_eq!((c4.index(), c4.name().as_str(), c4.is_black()), (39, "C4", false));
/// assert_eq!("Bb4".parse::<Key>().unwrap().midi(), 70);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Key(u8);

/// Pitch classes (MIDI pitch mod 12) of the black keys: C#, D#, F#, G#, A#.
const BLACK_PITCH_CLASSES: [u8; 5] = [1, 3, 6, 8, 10];
const SHARP_NAMES: [&str; 12] = [
    "C", "C#", "D", "D#", "E", "F", "F#", "G", "G#", "A", "A#", "B",
];

/// Why a number or a name is not one of the 88 keys.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    /// A key index outside 0..=87.
    #[error("key index {0} is outside 0..=87")]
    Index(i64),
    /// A MIDI pitch outside the piano's 21..=108 (A0..C8).
    #[error("MIDI pitch {0} is outside the piano's range 21..=108 (A0..C8)")]
    Pitch(i64),
    /// A pitch name that does not parse, such as `H4` or `C`.
    #[error("`{0}` is not a pitch name like C4, F#2 or Bb5")]
    Name(String),
}

impl Key {
    /// Number of keys.
    pub const COUNT: usize = 88;
    /// The lowest key, A0 (MIDI 21).
    pub const A0: Key = Key(0);
    /// Middle C, C4 (MIDI 60).
    pub const C4: Key = Key(39);
    /// The highest key, C8 (MIDI 108).
    pub const C8: Key = Key(87);
    /// MIDI pitch of [`Key::A0`].
    pub const LOWEST_MIDI: u8 = 21;
    /// MIDI pitch of [`Key::C8`].
    pub const HIGHEST_MIDI: u8 = 108;

    /// The key with this index (0..=87).
    #[inline]
    pub fn new(index: i64) -> Result<Key, KeyError> {
        u8::try_from(index)
            .ok()
            .filter(|&i| usize::from(i) < Key::COUNT)
            .map(Key)
            .ok_or(KeyError::Index(index))
    }

    /// The key sounding this MIDI pitch (21..=108).
    pub fn from_midi(pitch: i64) -> Result<Key, KeyError> {
        if (i64::from(Key::LOWEST_MIDI)..=i64::from(Key::HIGHEST_MIDI)).contains(&pitch) {
            Ok(Key((pitch - i64::from(Key::LOWEST_MIDI)) as u8))
        } else {
            Err(KeyError::Pitch(pitch))
        }
    }

    /// All 88 keys, low to high.
    pub fn all() -> impl DoubleEndedIterator<Item = Key> + ExactSizeIterator {
        (0..Key::COUNT as u8).map(Key)
    }

    /// Index 0..=87.
    #[inline]
    pub fn index(self) -> usize {
        usize::from(self.0)
    }

    /// MIDI pitch 21..=108.
    #[inline]
    pub fn midi(self) -> u8 {
        self.0 + Key::LOWEST_MIDI
    }

    /// Whether this is a black key (C#, D#, F#, G#, A#).
    #[inline]
    pub fn is_black(self) -> bool {
        BLACK_PITCH_CLASSES.contains(&(self.midi() % 12))
    }

    /// Scientific pitch name with sharps: `A0`, `C#4`, `C8`.
    pub fn name(self) -> String {
        let midi = self.midi();
        format!(
            "{}{}",
            SHARP_NAMES[usize::from(midi % 12)],
            i32::from(midi / 12) - 1
        )
    }

    /// The key one step higher, if any.
    pub fn up(self) -> Option<Key> {
        Key::new(i64::from(self.0) + 1).ok()
    }

    /// The key one step lower, if any.
    pub fn down(self) -> Option<Key> {
        Key::new(i64::from(self.0) - 1).ok()
    }

    /// Position among the 52 white keys (A0 = 0, C8 = 51); `None` for a black key.
    pub fn white_index(self) -> Option<usize> {
        (!self.is_black()).then(|| {
            Key::all()
                .take(self.index())
                .filter(|k| !k.is_black())
                .count()
        })
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// Parses a spelled pitch: a letter A–G, any number of `#` or `b` (also `♯`, `♭`, `x` for a
/// double sharp), then an octave number: `C4`, `F#2`, `Bb5`, `B#3` (= C4), `Cb4` (= B3).
impl FromStr for Key {
    type Err = KeyError;

    fn from_str(text: &str) -> Result<Key, KeyError> {
        let bad = || KeyError::Name(text.to_string());
        let mut chars = text.trim().chars().peekable();
        let letter = chars.next().ok_or_else(bad)?;
        let base: i64 = match letter.to_ascii_uppercase() {
            'C' => 0,
            'D' => 2,
            'E' => 4,
            'F' => 5,
            'G' => 7,
            'A' => 9,
            'B' => 11,
            _ => return Err(bad()),
        };
        let mut shift = 0i64;
        while let Some(&c) = chars.peek() {
            match c {
                '#' | '♯' => shift += 1,
                'x' => shift += 2,
                'b' | '♭' => shift -= 1,
                _ => break,
            }
            chars.next();
        }
        let octave: String = chars.collect();
        if octave.is_empty()
            || !octave
                .trim_start_matches('-')
                .chars()
                .all(|c| c.is_ascii_digit())
        {
            return Err(bad());
        }
        let octave: i64 = octave.parse().map_err(|_| bad())?;
        Key::from_midi((octave + 1) * 12 + base + shift)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_numbers_of_the_landmark_keys() {
        assert_eq!(Key::A0.name(), "A0");
        assert_eq!(Key::A0.midi(), 21);
        assert_eq!(Key::C4.midi(), 60);
        assert_eq!(Key::C4.name(), "C4");
        assert_eq!(Key::C8.name(), "C8");
        assert_eq!(Key::C8.index(), 87);
        assert_eq!(Key::from_midi(61).unwrap().name(), "C#4");
    }

    #[test]
    fn there_are_52_white_and_36_black_keys() {
        assert_eq!(Key::all().filter(|k| k.is_black()).count(), 36);
        assert_eq!(Key::all().filter(|k| !k.is_black()).count(), 52);
        assert_eq!(Key::C8.white_index(), Some(51));
        assert_eq!(Key::C4.white_index(), Some(23));
        assert_eq!(Key::from_midi(22).unwrap().white_index(), None);
    }

    #[test]
    fn every_octave_has_the_black_key_pattern_of_a_piano() {
        // From C1 (key 3): C C# D D# E F F# G G# A A# B.
        let pattern: Vec<bool> = (3..15).map(|i| Key::new(i).unwrap().is_black()).collect();
        let expected = [
            false, true, false, true, false, false, true, false, true, false, true, false,
        ];
        assert_eq!(pattern, expected);
    }

    #[test]
    fn out_of_range_numbers_are_refused() {
        assert_eq!(Key::new(88), Err(KeyError::Index(88)));
        assert_eq!(Key::new(-1), Err(KeyError::Index(-1)));
        assert_eq!(Key::from_midi(20), Err(KeyError::Pitch(20)));
        assert_eq!(Key::from_midi(109), Err(KeyError::Pitch(109)));
    }

    #[test]
    fn spelled_pitches_parse_with_enharmonics() {
        let midi = |s: &str| s.parse::<Key>().map(Key::midi);
        assert_eq!(midi("C4"), Ok(60));
        assert_eq!(midi("C#5"), Ok(73));
        assert_eq!(midi("Bb4"), Ok(70));
        assert_eq!(midi("B#3"), Ok(60));
        assert_eq!(midi("Cb4"), Ok(59));
        assert_eq!(midi("A0"), Ok(21));
        assert_eq!(midi("Fx4"), Ok(67));
        assert!(matches!(midi("H4"), Err(KeyError::Name(_))));
        assert!(matches!(midi("C"), Err(KeyError::Name(_))));
        assert!(matches!(midi("C4x"), Err(KeyError::Name(_))));
        assert_eq!(midi("G#0"), Err(KeyError::Pitch(20)));
        for key in Key::all() {
            assert_eq!(key.name().parse::<Key>(), Ok(key));
        }
    }
}
