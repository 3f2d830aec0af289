//! Keys, scales and chords: the pitch material the textures draw from.

use crate::rng::Rng;

/// A key: tonic pitch class (0 = C) and mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tonality {
    /// Pitch class of the tonic, 0..12.
    pub tonic: u8,
    /// Harmonic minor instead of major.
    pub minor: bool,
}

const MAJOR: [u8; 7] = [0, 2, 4, 5, 7, 9, 11];
const HARMONIC_MINOR: [u8; 7] = [0, 2, 3, 5, 7, 8, 11];

/// Major tonics by number of accidentals in the signature, sharps and flats alike:
/// C; G F; D B♭; A E♭; E A♭; B D♭; F♯.
const TONICS_BY_ACCIDENTALS: [&[u8]; 7] =
    [&[0], &[7, 5], &[2, 10], &[9, 3], &[4, 8], &[11, 1], &[6]];

impl Tonality {
    /// A key with up to `max_accidentals` sharps or flats: harder pieces sit in keys with more
    /// black keys, which is what raises their black-key share.
    pub fn draw(rng: &mut Rng, max_accidentals: usize) -> Tonality {
        let accidentals = rng.int(0, max_accidentals.min(6) as i64) as usize;
        let major_tonic = *rng.pick(TONICS_BY_ACCIDENTALS[accidentals]);
        let minor = rng.chance(0.4);
        // The relative minor shares the signature.
        let tonic = if minor {
            (major_tonic + 9) % 12
        } else {
            major_tonic
        };
        Tonality { tonic, minor }
    }

    fn degrees(&self) -> &'static [u8; 7] {
        if self.minor { &HARMONIC_MINOR } else { &MAJOR }
    }

    /// Whether `pitch` belongs to the scale.
    pub fn contains(&self, pitch: i32) -> bool {
        let pc = (pitch - self.tonic as i32).rem_euclid(12) as u8;
        self.degrees().contains(&pc)
    }

    /// The scale note nearest to `pitch` (ties go down).
    pub fn snap(&self, pitch: i32) -> i32 {
        (0..7)
            .flat_map(|d| [pitch - d, pitch + d])
            .find(|&p| self.contains(p))
            .unwrap_or(pitch)
    }

    /// `steps` scale steps from `pitch` (which is snapped to the scale first).
    pub fn step(&self, pitch: i32, steps: i32) -> i32 {
        let mut p = self.snap(pitch);
        let dir = steps.signum();
        for _ in 0..steps.abs() {
            p += dir;
            while !self.contains(p) {
                p += dir;
            }
        }
        p
    }

    /// Pitch classes of the chord on scale degree `degree` (0-based), with `sevenths`.
    pub fn chord(&self, degree: usize, seventh: bool) -> Vec<u8> {
        let d = self.degrees();
        let tones = if seventh { 4 } else { 3 };
        (0..tones)
            .map(|i| (self.tonic + d[(degree + 2 * i) % 7]) % 12)
            .collect()
    }
}

/// `D major`, `F♯ minor`: the key's name (flats for the flat keys).
pub fn key_name(t: Tonality) -> String {
    const SHARPS: [&str; 12] = [
        "C", "C♯", "D", "E♭", "E", "F", "F♯", "G", "A♭", "A", "B♭", "B",
    ];
    format!(
        "{} {}",
        SHARPS[t.tonic as usize],
        if t.minor { "minor" } else { "major" }
    )
}

/// Chord tones of `chord` (pitch classes) between `low` and `high`, ascending.
pub fn chord_pitches(chord: &[u8], low: i32, high: i32) -> Vec<i32> {
    (low..=high)
        .filter(|p| chord.contains(&((p.rem_euclid(12)) as u8)))
        .collect()
}

/// The chord tone nearest `pitch`.
pub fn nearest_chord_tone(chord: &[u8], pitch: i32) -> i32 {
    (0..12)
        .flat_map(|d| [pitch - d, pitch + d])
        .find(|p| chord.contains(&(p.rem_euclid(12) as u8)))
        .unwrap_or(pitch)
}

/// A bar-by-bar progression of scale degrees, the common cadential patterns.
pub fn progression(rng: &mut Rng, bars: usize) -> Vec<usize> {
    const PATTERNS: [[usize; 4]; 6] = [
        [0, 3, 4, 0],
        [0, 5, 3, 4],
        [0, 4, 5, 3],
        [0, 1, 4, 0],
        [5, 3, 0, 4],
        [0, 3, 1, 4],
    ];
    let mut out = Vec::with_capacity(bars);
    while out.len() < bars {
        let pattern: &[usize; 4] = rng.pick(&PATTERNS);
        out.extend_from_slice(pattern);
    }
    out.truncate(bars);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_steps_and_chords() {
        let c = Tonality {
            tonic: 0,
            minor: false,
        };
        assert!(c.contains(60) && !c.contains(61));
        assert_eq!(c.step(60, 2), 64);
        assert_eq!(c.step(60, -1), 59);
        assert_eq!(c.chord(4, true), vec![7, 11, 2, 5]); // G7
        let a_minor = Tonality {
            tonic: 9,
            minor: true,
        };
        assert!(a_minor.contains(68)); // G# leading tone
        assert_eq!(chord_pitches(&c.chord(0, false), 60, 67), vec![60, 64, 67]);
    }
}
