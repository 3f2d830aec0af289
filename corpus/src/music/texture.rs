//! Textures: what one hand plays during one bar, in beats, over the bar's chord.
//!
//! Each texture is a small generator of the figures real repertoire is made of. The piece
//! assembler picks them by period and difficulty; difficulty enters through [`Demand`].

use super::harmony::{Tonality, chord_pitches, nearest_chord_tone};
use crate::rng::Rng;
use data_schema::Hand;

/// A note in score time.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreNote {
    /// Onset, beats from the start of the piece.
    pub beat: f64,
    /// Written length, beats.
    pub beats: f64,
    /// MIDI pitch.
    pub pitch: i32,
    /// The hand the score gives it to.
    pub hand: Hand,
    /// Part of the melody (voiced louder, played slightly early).
    pub melody: bool,
}

/// What difficulty asks of the hands.
#[derive(Clone, Copy, Debug)]
pub struct Demand {
    /// Notes per beat in running figures (1, 2, 3, 4 or 6).
    pub subdivision: u32,
    /// Largest chord, notes per hand.
    pub chord_size: usize,
    /// Widest leap, semitones.
    pub leap: i32,
    /// Chance of a chromatic note in a line.
    pub chromatic: f64,
}

impl Demand {
    /// The demand of Henle level `difficulty` (2..=9).
    pub fn of(difficulty: u8) -> Demand {
        let d = difficulty.clamp(2, 9);
        Demand {
            subdivision: [1, 2, 2, 3, 4, 4, 4, 6][(d - 2) as usize],
            chord_size: (2 + (d as usize - 2) / 2).min(5),
            leap: 7 + (d as i32 - 2) * 2,
            chromatic: 0.02 * (d as f64 - 2.0),
        }
    }
}

/// The figures a hand can play.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Texture {
    /// A singing line, mostly steps, some leaps.
    Melody,
    /// Scale runs up and down (thumb-under, finger-over).
    Scale,
    /// Broken chords across the register.
    Arpeggio,
    /// Block chords.
    Chords,
    /// A line in octaves.
    Octaves,
    /// One key struck again and again.
    Repeated,
    /// Two neighbouring keys alternating fast.
    Trill,
    /// Wide leaps between registers.
    Leaps,
    /// Low–high–middle–high broken triads (left hand).
    Alberti,
    /// Bass note then chord (waltz and stride left hands).
    Stride,
    /// A held bass note.
    Sustained,
    /// The left hand crosses over the right to play high notes.
    Crossing,
    /// The hand rests (it lifts off the keys).
    Rest,
}

/// Everything a texture needs to write one bar.
pub struct Bar<'a> {
    /// First beat of the bar.
    pub start: f64,
    /// Beats in the bar.
    pub beats: u32,
    /// Pitch classes of the bar's chord.
    pub chord: &'a [u8],
    /// The key.
    pub tonality: Tonality,
    /// The hand.
    pub hand: Hand,
    /// Centre of the hand's register, MIDI pitch.
    pub centre: i32,
    /// What difficulty asks.
    pub demand: Demand,
}

impl Bar<'_> {
    fn note(&self, beat: f64, beats: f64, pitch: i32, melody: bool) -> ScoreNote {
        ScoreNote {
            beat: self.start + beat,
            beats,
            pitch: pitch.clamp(21, 108),
            hand: self.hand,
            melody,
        }
    }

    fn chord_span(&self, below: i32, above: i32) -> Vec<i32> {
        chord_pitches(self.chord, self.centre - below, self.centre + above)
    }

    /// A line note that sometimes slips to a chromatic neighbour.
    fn colour(&self, rng: &mut Rng, pitch: i32) -> i32 {
        if rng.chance(self.demand.chromatic) {
            pitch + if rng.chance(0.5) { 1 } else { -1 }
        } else {
            pitch
        }
    }
}

/// Writes one bar of `texture`; `state` carries the line's last pitch from bar to bar.
pub fn write(texture: Texture, bar: &Bar, rng: &mut Rng, state: &mut i32) -> Vec<ScoreNote> {
    let n = bar.beats as usize;
    let sub = bar.demand.subdivision.max(1) as usize;
    let step = 1.0 / sub as f64;
    let mut out = Vec::new();
    match texture {
        Texture::Rest => {}
        Texture::Melody => {
            let mut beat = 0.0;
            while beat < n as f64 - 1e-9 {
                let len: f64 = *rng.pick(&[0.5, 1.0, 1.0, 1.5, 2.0]);
                let len = len.min(n as f64 - beat);
                let leap = rng.chance(0.15);
                let delta = if leap {
                    rng.int(-bar.demand.leap as i64 / 2, bar.demand.leap as i64 / 2) as i32
                } else {
                    rng.int(-2, 2) as i32
                };
                *state = pull_back(
                    bar.tonality
                        .step(*state, delta.signum() * delta.abs().min(4))
                        + if leap { delta } else { 0 },
                    bar.centre,
                    9,
                );
                *state = bar.tonality.snap(*state);
                out.push(bar.note(beat, len, bar.colour(rng, *state), true));
                beat += len;
            }
        }
        Texture::Scale => {
            let mut dir = if *state > bar.centre { -1 } else { 1 };
            for i in 0..n * sub {
                // Turn back towards the centre at the edge of the register, or now and then.
                if (*state - bar.centre).abs() > 10 || rng.chance(0.06) {
                    dir = if *state > bar.centre { -1 } else { 1 };
                }
                *state = bar.tonality.step(*state, dir);
                out.push(bar.note(i as f64 * step, step, *state, true));
            }
        }
        Texture::Arpeggio => {
            let tones = bar.chord_span(12, 12 + bar.demand.leap / 2);
            let mut idx = tones.iter().position(|&p| p >= *state).unwrap_or(0);
            let mut dir: i64 = 1;
            for i in 0..n * sub {
                out.push(bar.note(i as f64 * step, step, tones[idx], i % sub == 0));
                if idx + 1 >= tones.len() {
                    dir = -1;
                } else if idx == 0 {
                    dir = 1;
                }
                idx = (idx as i64 + dir) as usize;
            }
            *state = tones[idx];
        }
        Texture::Chords => {
            let per_bar = if bar.demand.subdivision >= 4 {
                n * 2
            } else {
                n
            };
            let len = n as f64 / per_bar as f64;
            for i in 0..per_bar {
                let size = rng.int(2, bar.demand.chord_size.max(2) as i64) as usize;
                let top = nearest_chord_tone(bar.chord, bar.centre + rng.int(-3, 5) as i32);
                for (k, p) in voicing(bar.chord, top, size).into_iter().enumerate() {
                    out.push(bar.note(i as f64 * len, len, p, k == 0 && bar.hand == Hand::Right));
                }
            }
            *state = bar.centre;
        }
        Texture::Octaves => {
            let len = if sub >= 4 { 0.5 } else { 1.0 };
            let count = (n as f64 / len) as usize;
            for i in 0..count {
                *state = pull_back(
                    bar.tonality.step(*state, rng.int(-2, 2) as i32),
                    bar.centre,
                    7,
                );
                let (low, high) = if bar.hand == Hand::Right {
                    (*state - 12, *state)
                } else {
                    (*state, *state + 12)
                };
                out.push(bar.note(i as f64 * len, len, high, bar.hand == Hand::Right));
                out.push(bar.note(i as f64 * len, len, low, bar.hand == Hand::Left));
            }
        }
        Texture::Repeated => {
            let pitch = nearest_chord_tone(bar.chord, *state);
            for i in 0..n * sub.min(4) {
                let s = 1.0 / sub.min(4) as f64;
                out.push(bar.note(i as f64 * s, s, pitch, i == 0));
            }
            *state = pitch;
        }
        Texture::Trill => {
            let lower = bar.tonality.snap(*state);
            let upper = bar.tonality.step(lower, 1);
            let fast = (sub * 2).min(8);
            let s = 1.0 / fast as f64;
            for i in 0..n * fast {
                out.push(bar.note(
                    i as f64 * s,
                    s,
                    if i % 2 == 0 { upper } else { lower },
                    true,
                ));
            }
            *state = lower;
        }
        Texture::Leaps => {
            for i in 0..n * 2 {
                let far = if i % 2 == 0 { -1 } else { 1 }
                    * rng.int(bar.demand.leap as i64 / 2, bar.demand.leap as i64) as i32
                    / 2;
                let p = nearest_chord_tone(bar.chord, bar.centre + far);
                out.push(bar.note(i as f64 * 0.5, 0.5, bar.colour(rng, p), true));
            }
            *state = bar.centre;
        }
        Texture::Alberti => {
            let tones = voicing(bar.chord, nearest_chord_tone(bar.chord, bar.centre + 5), 3);
            let (low, mid, high) = (tones[2], tones[1], tones[0]);
            let s = if sub >= 4 { 0.25 } else { 0.5 };
            for i in 0..(n as f64 / s) as usize {
                let p = [low, high, mid, high][i % 4];
                out.push(bar.note(i as f64 * s, s, p, false));
            }
        }
        Texture::Stride => {
            let bass = nearest_chord_tone(&bar.chord[..1], bar.centre - 7);
            let tones = voicing(
                bar.chord,
                nearest_chord_tone(bar.chord, bar.centre + 7),
                bar.demand.chord_size.clamp(2, 3),
            );
            for beat in 0..n {
                if beat % 2 == 0 || bar.beats == 3 && beat == 0 {
                    let p = if beat % 4 == 2 {
                        bar.tonality.snap(bass + 7)
                    } else {
                        bass
                    };
                    out.push(bar.note(beat as f64, 1.0, p, false));
                } else {
                    for &p in &tones {
                        out.push(bar.note(beat as f64, 0.8, p, false));
                    }
                }
            }
        }
        Texture::Sustained => {
            let root = nearest_chord_tone(&bar.chord[..1], bar.centre - 5);
            out.push(bar.note(0.0, n as f64, root, false));
            if bar.demand.chord_size >= 3 {
                out.push(bar.note(0.0, n as f64, root + 12, false));
            }
        }
        Texture::Crossing => {
            // Bass on the downbeat, then the hand crosses over to answer an octave and more up.
            let root = nearest_chord_tone(&bar.chord[..1], bar.centre - 5);
            out.push(bar.note(0.0, 1.0, root, false));
            for beat in 1..n {
                let high = nearest_chord_tone(bar.chord, bar.centre + 24 + rng.int(0, 5) as i32);
                out.push(bar.note(beat as f64, 0.5, high, true));
            }
        }
    }
    out
}

/// `size` chord tones downwards from `top`, within an octave of it.
fn voicing(chord: &[u8], top: i32, size: usize) -> Vec<i32> {
    let mut tones: Vec<i32> = chord_pitches(chord, top - 12, top)
        .into_iter()
        .rev()
        .collect();
    if tones.len() > size {
        // Keep the top and the bottom (the octave), thin the middle evenly.
        let keep: Vec<usize> = (0..size)
            .map(|i| i * (tones.len() - 1) / (size - 1).max(1))
            .collect();
        tones = keep.into_iter().map(|i| tones[i]).collect();
    }
    tones.dedup();
    tones
}

/// `pitch`, reflected back towards `centre` when it wanders further than `range`.
fn pull_back(pitch: i32, centre: i32, range: i32) -> i32 {
    if pitch > centre + range {
        pitch - 12
    } else if pitch < centre - range {
        pitch + 12
    } else {
        pitch
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_texture_writes_playable_notes_inside_its_bar() {
        let tonality = Tonality {
            tonic: 2,
            minor: false,
        };
        let chord = tonality.chord(0, false);
        for difficulty in 2..=9 {
            let demand = Demand::of(difficulty);
            for texture in [
                Texture::Melody,
                Texture::Scale,
                Texture::Arpeggio,
                Texture::Chords,
                Texture::Octaves,
                Texture::Repeated,
                Texture::Trill,
                Texture::Leaps,
                Texture::Alberti,
                Texture::Stride,
                Texture::Sustained,
                Texture::Crossing,
            ] {
                let bar = Bar {
                    start: 8.0,
                    beats: 4,
                    chord: &chord,
                    tonality,
                    hand: Hand::Left,
                    centre: 50,
                    demand,
                };
                let mut state = 50;
                let notes = write(texture, &bar, &mut Rng::new(difficulty as u64), &mut state);
                assert!(!notes.is_empty(), "{texture:?}");
                for n in &notes {
                    assert!(
                        n.beat >= 8.0 && n.beat < 12.0 && n.beats > 0.0,
                        "{texture:?} {n:?}"
                    );
                    assert!((21..=108).contains(&n.pitch));
                }
                let mut onsets: Vec<f64> = notes.iter().map(|n| n.beat).collect();
                onsets.dedup();
                for onset in onsets {
                    let chord_size = notes.iter().filter(|n| n.beat == onset).count();
                    assert!(chord_size <= 5, "{texture:?}: {chord_size} notes at once");
                }
            }
        }
    }
}
