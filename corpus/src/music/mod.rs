//! Music: pieces of simulated repertoire, written as score notes and then performed with
//! expressive timing and dynamics.

pub mod harmony;
pub mod texture;

use crate::rng::Rng;
use data_schema::tables::metadata::Period;
use data_schema::{Hand, Key};
use harmony::{Tonality, progression};
use texture::{Bar, Demand, ScoreNote, Texture};

/// Rounds to whole milliseconds, as every written note time is.
pub use data_schema::units::round_to_ms as ms;

/// A performed note: what MIDI records, plus the hand that played it.
#[derive(Clone, Debug, PartialEq)]
pub struct PlayedNote {
    /// Key-down time, seconds (whole milliseconds, so MIDI files hold it exactly).
    pub onset_s: f64,
    /// Key-up time, seconds (whole milliseconds).
    pub offset_s: f64,
    /// The key.
    pub key: Key,
    /// Note-on velocity 1..=127.
    pub velocity: u8,
    /// The hand.
    pub hand: Hand,
}

/// What a simulated piece is.
#[derive(Clone, Debug)]
pub struct PieceSpec {
    /// Musical period.
    pub period: Period,
    /// Henle level 2..=9.
    pub difficulty: u8,
    /// Target length, seconds.
    pub duration_s: f64,
    /// Quarter notes per minute.
    pub tempo_bpm: f64,
    /// Beats per bar.
    pub meter: u32,
    /// The key.
    pub tonality: Tonality,
}

impl PieceSpec {
    /// Draws tempo, meter and key for a piece of `period` and `difficulty`: harder pieces are
    /// faster and sit in keys with more black keys.
    pub fn draw(rng: &mut Rng, period: Period, difficulty: u8, duration_s: f64) -> PieceSpec {
        let base = match period {
            Period::Baroque | Period::Classical => 84.0,
            Period::Romantic | Period::Jazz => 76.0,
            Period::Impressionist => 66.0,
            Period::Modern | Period::Contemporary => 80.0,
        };
        let tempo_bpm =
            (base + 7.0 * (difficulty as f64 - 2.0) + rng.gauss(0.0, 8.0)).clamp(48.0, 176.0);
        let meter = if rng.chance(0.3) { 3 } else { 4 };
        let max_accidentals = 1 + (difficulty as usize).saturating_sub(2) * 5 / 7;
        PieceSpec {
            period,
            difficulty,
            duration_s,
            tempo_bpm,
            meter,
            tonality: Tonality::draw(rng, max_accidentals),
        }
    }
}

/// Textures with their weights.
type Menu<const N: usize> = [(Texture, f64); N];

/// Texture weights (right hand, left hand) of a period, for [`Rng::weighted`].
fn texture_menu(period: Period, difficulty: u8) -> (Menu<8>, Menu<7>) {
    use Texture::*;
    let hard = (difficulty as f64 - 2.0) / 7.0; // 0..1
    let (mel, scale, arp, chords, oct, rep, trill, leaps) = match period {
        Period::Baroque => (3.0, 4.0, 1.5, 0.5, 0.2, 0.5, 1.5, 0.3),
        Period::Classical => (4.0, 3.0, 2.0, 1.0, 0.5, 0.7, 1.0, 0.5),
        Period::Romantic => (4.0, 1.5, 3.0, 2.0, 1.5, 0.5, 0.5, 1.0),
        Period::Impressionist => (3.0, 1.0, 4.0, 2.5, 0.5, 0.5, 0.8, 0.8),
        Period::Modern => (2.5, 1.5, 1.5, 2.0, 1.0, 1.5, 0.5, 2.5),
        Period::Contemporary => (2.0, 1.0, 1.5, 2.5, 1.0, 2.5, 0.5, 3.0),
        Period::Jazz => (4.0, 1.0, 1.0, 3.5, 0.8, 1.0, 0.3, 1.0),
    };
    let right = [
        (Melody, mel),
        (Scale, scale),
        (Arpeggio, arp),
        (Chords, chords * (0.5 + hard)),
        (Octaves, oct * hard),
        (Repeated, rep),
        (Trill, trill * (0.3 + hard)),
        (Leaps, leaps * hard),
    ];
    let (alberti, stride, sustained, lscale) = match period {
        Period::Classical => (4.0, 0.5, 1.0, 1.0),
        Period::Baroque => (0.5, 0.2, 1.0, 3.0),
        Period::Jazz => (0.2, 5.0, 0.5, 0.5),
        Period::Romantic => (1.5, 2.5, 1.5, 0.8),
        _ => (1.0, 1.5, 2.0, 1.0),
    };
    let left = [
        (Alberti, alberti),
        (Stride, stride),
        (Sustained, sustained),
        (Scale, lscale),
        (Arpeggio, arp),
        (Chords, chords * 0.6),
        (Crossing, 0.3 * hard),
    ];
    (right, left)
}

/// Writes a whole piece in score time: sections of 4 bars, each with a texture per hand, the
/// hands sometimes resting (so that they lift off the keys), registers drifting between
/// sections, until `spec.duration_s` is filled at the written tempo.
pub fn compose(rng: &mut Rng, spec: &PieceSpec) -> Vec<ScoreNote> {
    let demand = Demand::of(spec.difficulty);
    let (right_menu, left_menu) = texture_menu(spec.period, spec.difficulty);
    let beats_total = spec.duration_s * spec.tempo_bpm / 60.0;
    let bars = (beats_total / spec.meter as f64).floor().max(2.0) as usize;
    let chords = progression(rng, bars);
    let spread = spec.difficulty as i64;
    let mut notes = Vec::new();
    let (mut right_state, mut left_state) = (72, 48);
    let mut bar = 0;
    while bar < bars {
        let section = 4.min(bars - bar);
        let (right_centre, left_centre) = registers(rng, spread);
        let last_section = bar + section >= bars;
        let rest = |rng: &mut Rng| !last_section && rng.chance(0.12);
        let right = if rest(rng) {
            Texture::Rest
        } else {
            right_menu[rng.weighted(&right_menu.map(|t| t.1))].0
        };
        let left = if rest(rng) {
            Texture::Rest
        } else {
            left_menu[rng.weighted(&left_menu.map(|t| t.1))].0
        };
        for (b, &degree) in chords.iter().enumerate().skip(bar).take(section) {
            let chord = spec
                .tonality
                .chord(degree, spec.period == Period::Jazz || rng.chance(0.15));
            let start = (b as u32 * spec.meter) as f64;
            for (hand, texture, centre, state) in [
                (Hand::Right, right, right_centre, &mut right_state),
                (Hand::Left, left, left_centre, &mut left_state),
            ] {
                let bar = Bar {
                    start,
                    beats: spec.meter,
                    chord: &chord,
                    tonality: spec.tonality,
                    hand,
                    centre,
                    demand,
                };
                notes.extend(texture::write(texture, &bar, rng, state));
            }
        }
        bar += section;
    }
    notes
}

/// The centres of the two hands' registers for one section, MIDI pitches: around C5 (right)
/// and C3 (left), wandering further with difficulty, and now and then an octave or two away
/// (a passage high in the treble, the left hand up in the middle, the right down in the
/// bass), as real pieces range over the whole keyboard; the left stays below the right.
fn registers(rng: &mut Rng, spread: i64) -> (i32, i32) {
    let octaves = [-2, -1, 0, 1, 2];
    let weights = [0.08, 0.2, 0.44, 0.2, 0.08];
    let mut right = 72 + rng.int(-spread, spread) as i32 + 12 * octaves[rng.weighted(&weights)];
    let mut left = 48 + rng.int(-spread, spread / 2) as i32 + 12 * octaves[rng.weighted(&weights)];
    right = right.clamp(38, 100);
    left = left.clamp(28, 90);
    if left > right - 12 {
        left -= 12;
    }
    (right, left)
}

/// Plays `score` like a person: a tempo that breathes with the phrase and slows at its end,
/// onsets off the grid, the melody a little early, legato or detached articulation, dynamics
/// shaped by phrase with the melody on top. Times are rounded to whole milliseconds.
pub fn perform(rng: &mut Rng, spec: &PieceSpec, score: &[ScoreNote]) -> Vec<PlayedNote> {
    let phrase_beats = 4.0 * spec.meter as f64;
    let beat_s = 60.0 / spec.tempo_bpm;
    // Time of a beat: integrate a tempo that slows by up to 12 % towards each phrase end.
    let time_of = |beat: f64| -> f64 {
        let phrases = (beat / phrase_beats).floor();
        let within = beat - phrases * phrase_beats;
        // ∫ (1 + 0.12 u²) du over the phrase, u = position in it: rallentando grows quadratically.
        let stretched = |b: f64| b + 0.12 * b.powi(3) / (3.0 * phrase_beats * phrase_beats);
        (phrases * stretched(phrase_beats) + stretched(within)) * beat_s
    };
    let dynamics: Vec<f64> = (0
        ..=(score.iter().map(|n| n.beat).fold(0.0, f64::max) / phrase_beats) as usize + 1)
        .map(|_| rng.uniform(48.0, 92.0))
        .collect();
    let legato = rng.uniform(0.85, 1.0);
    let timing_sd = 0.006 + 0.0015 * (9.0 - spec.difficulty as f64).max(0.0);
    let mut played: Vec<PlayedNote> = score
        .iter()
        .map(|n| {
            let lead = if n.melody { 0.012 } else { 0.0 };
            let onset = time_of(n.beat) - lead + rng.gauss(0.0, timing_sd);
            let written = time_of(n.beat + n.beats) - time_of(n.beat);
            let length = (written * legato * rng.uniform(0.9, 1.05)).max(0.04);
            let phrase = (n.beat / phrase_beats) as usize;
            let accent = if (n.beat % spec.meter as f64) < 1e-6 {
                6.0
            } else {
                0.0
            };
            let voice = if n.melody { 10.0 } else { 0.0 };
            let velocity = (dynamics[phrase] + accent + voice + rng.gauss(0.0, 5.0))
                .round()
                .clamp(1.0, 127.0) as u8;
            let key =
                Key::from_midi(n.pitch as i64).expect("textures clamp pitches to the keyboard");
            PlayedNote {
                onset_s: ms(onset.max(0.0)),
                offset_s: ms(onset.max(0.0) + length),
                key,
                velocity,
                hand: n.hand,
            }
        })
        .collect();
    played.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
    untangle(&mut played);
    played
}

/// One key can sound once at a time: a note struck again before its release (by either hand)
/// is released 10 ms before the new strike, as a piano's action forces; exact duplicates go.
pub fn untangle(notes: &mut Vec<PlayedNote>) {
    let mut last_of_key: [Option<usize>; Key::COUNT] = [None; Key::COUNT];
    let mut keep = vec![true; notes.len()];
    for i in 0..notes.len() {
        let k = notes[i].key.index();
        if let Some(j) = last_of_key[k] {
            let onset = notes[i].onset_s;
            if onset - notes[j].onset_s < 0.03 {
                keep[i] = false;
                continue;
            }
            if notes[j].offset_s > onset - 0.01 {
                notes[j].offset_s = ms(onset - 0.01);
            }
        }
        last_of_key[k] = Some(i);
    }
    let mut i = 0;
    notes.retain(|_| {
        i += 1;
        keep[i - 1]
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_fill_their_duration_with_human_timing() {
        for (seed, period, difficulty) in [
            (1, Period::Classical, 3),
            (2, Period::Romantic, 8),
            (3, Period::Jazz, 6),
        ] {
            let mut rng = Rng::new(seed);
            let spec = PieceSpec::draw(&mut rng, period, difficulty, 90.0);
            let score = compose(&mut rng, &spec);
            let notes = perform(&mut rng, &spec, &score);
            let end = notes.iter().map(|n| n.offset_s).fold(0.0, f64::max);
            assert!((75.0..110.0).contains(&end), "{period:?}: ends at {end}");
            assert!(
                notes.iter().any(|n| n.hand == Hand::Left)
                    && notes.iter().any(|n| n.hand == Hand::Right)
            );
            // Never grid-exact: inter-onset intervals of one hand's line vary.
            let right: Vec<f64> = notes
                .iter()
                .filter(|n| n.hand == Hand::Right)
                .map(|n| n.onset_s)
                .collect();
            let iois: Vec<f64> = right
                .windows(2)
                .map(|w| w[1] - w[0])
                .filter(|d| *d > 0.03)
                .collect();
            let mean = iois.iter().sum::<f64>() / iois.len() as f64;
            let sd =
                (iois.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / iois.len() as f64).sqrt();
            assert!(sd > 0.005, "{period:?}: inter-onset sd {sd}");
            // One sounding note per key at a time.
            for k in Key::all() {
                let on: Vec<&PlayedNote> = notes.iter().filter(|n| n.key == k).collect();
                assert!(
                    on.windows(2).all(|w| w[0].offset_s <= w[1].onset_s),
                    "{k:?} overlaps itself"
                );
            }
            assert!(notes.iter().all(|n| n.offset_s > n.onset_s));
        }
    }

    #[test]
    fn harder_pieces_are_denser_and_use_more_black_keys() {
        let stats = |difficulty: u8| {
            let (mut rate, mut black) = (0.0, 0.0);
            for seed in 0..12 {
                let mut rng = Rng::new(seed);
                let spec = PieceSpec::draw(&mut rng, Period::Romantic, difficulty, 60.0);
                let score = compose(&mut rng, &spec);
                let notes = perform(&mut rng, &spec, &score);
                rate += notes.len() as f64 / 60.0;
                black +=
                    notes.iter().filter(|n| n.key.is_black()).count() as f64 / notes.len() as f64;
            }
            (rate / 12.0, black / 12.0)
        };
        let (easy, hard) = (stats(2), stats(9));
        assert!(
            hard.0 > 2.0 * easy.0,
            "notes per second {easy:?} vs {hard:?}"
        );
        assert!(hard.1 > easy.1, "black-key share {easy:?} vs {hard:?}");
    }
}
