//! Two unnamed tracks as the two hands, where their notes separate by register.
//!
//! Notation programs export a piano score as one track per staff, often unnamed: the upper
//! staff is the right hand's, the lower the left's. A file whose notes lie on exactly two
//! tracks, neither named for a hand, is read that way when the tracks keep to their registers
//! *while they sound together*: of every pair of notes, one from each track, that sound at the
//! same moment, at most [`MAX_CROSSED`] may have the lower track's note above the upper's. The
//! lower track is the one of lower median pitch. Two tracks that never sound together (two
//! sections, one after the other) say nothing about hands, and two that cross often are
//! voices, not hands: both are left to the note-level assignment (`fingering::hands`).
//!
//! Measured on the three real performances (`../shared/data/performances/`): the score export
//! `bach_midi_score.mid` has 548 pairs sounding together and none crossed; the staff-split
//! tracks of `fuer_elise_hands.mid` cross in 3 of 566 (0.5 %: a left-hand arpeggio's top
//! under a right-hand note), those of `mozart_k265_var1_hands.mid` in 0 of 116.

/// Of the pairs of notes sounding together, one from each track, the largest share in which
/// the lower track's note may lie above the upper's for the tracks still to be the hands: 5 %,
/// ten times what the staff-split Für Elise shows, far under what two voices sharing a
/// register show (about half).
pub const MAX_CROSSED: f64 = 0.05;

/// How two tracks of notes lie against each other.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct TwoTracks {
    /// The track of lower median pitch (its index in the file): the left hand's, if they
    /// separate.
    pub lower_track: usize,
    /// The other.
    pub upper_track: usize,
    /// Pairs of notes, one of each track, that sound at the same moment.
    pub together: usize,
    /// Of those, the pairs whose lower track's note lies above the upper track's.
    pub crossed: usize,
}

impl TwoTracks {
    /// Whether the tracks are the hands: they sound together, and cross in at most
    /// [`MAX_CROSSED`] of it.
    pub fn separate(&self) -> bool {
        self.together > 0 && self.crossed as f64 <= MAX_CROSSED * self.together as f64
    }
}

/// One note as the judgement needs it.
#[derive(Clone, Copy, Debug)]
pub struct TrackNote {
    /// Its track's index in the file.
    pub track: usize,
    /// Key-down, seconds.
    pub onset_s: f64,
    /// Key-up, seconds.
    pub offset_s: f64,
    /// MIDI pitch.
    pub pitch: u8,
}

/// How the two tracks of `notes` lie, where exactly two tracks carry them (`None` otherwise).
pub fn judge(notes: &[TrackNote]) -> Option<TwoTracks> {
    let mut tracks: Vec<usize> = notes.iter().map(|n| n.track).collect();
    tracks.sort_unstable();
    tracks.dedup();
    let [a, b] = tracks[..] else {
        return None;
    };
    let median = |track: usize| {
        let mut pitches: Vec<u8> = notes
            .iter()
            .filter(|n| n.track == track)
            .map(|n| n.pitch)
            .collect();
        pitches.sort_unstable();
        pitches[pitches.len() / 2]
    };
    let (lower_track, upper_track) = if median(b) < median(a) {
        (b, a)
    } else {
        (a, b)
    };
    let mut order: Vec<&TrackNote> = notes.iter().collect();
    order.sort_by(|x, y| x.onset_s.total_cmp(&y.onset_s));
    // A sweep in onset order: the notes still sounding when each note starts.
    let mut sounding: Vec<&TrackNote> = Vec::new();
    let (mut together, mut crossed) = (0, 0);
    for n in order {
        sounding.retain(|s| s.offset_s > n.onset_s);
        for s in sounding.iter().filter(|s| s.track != n.track) {
            together += 1;
            let (low, high) = if n.track == lower_track {
                (n, *s)
            } else {
                (*s, n)
            };
            crossed += usize::from(low.pitch > high.pitch);
        }
        sounding.push(n);
    }
    Some(TwoTracks {
        lower_track,
        upper_track,
        together,
        crossed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn note(track: usize, onset_s: f64, pitch: u8) -> TrackNote {
        TrackNote {
            track,
            onset_s,
            offset_s: onset_s + 0.5,
            pitch,
        }
    }

    #[test]
    fn a_melody_over_a_bass_separates_and_the_bass_is_the_lower_track() {
        // Track 0 the melody (as score exports put the upper staff first), track 1 the bass.
        let notes: Vec<TrackNote> = (0..8)
            .flat_map(|i| {
                let t = i as f64 * 0.5;
                [note(0, t, 72 + i as u8), note(1, t, 48)]
            })
            .collect();
        let judged = judge(&notes).unwrap();
        assert_eq!((judged.lower_track, judged.upper_track), (1, 0));
        assert_eq!((judged.together, judged.crossed), (8, 0));
        assert!(judged.separate());
    }

    #[test]
    fn two_voices_in_one_register_do_not() {
        // Two lines weaving around each other: each above the other half the time.
        let notes: Vec<TrackNote> = (0..8)
            .flat_map(|i| {
                let t = i as f64 * 0.5;
                let up = if i % 2 == 0 { 3 } else { 0 };
                [note(0, t, 64 + up), note(1, t, 67 - up)]
            })
            .collect();
        let judged = judge(&notes).unwrap();
        assert_eq!(judged.together, 8);
        assert!(judged.crossed >= 4, "{judged:?}");
        assert!(!judged.separate());
    }

    #[test]
    fn tracks_that_never_sound_together_say_nothing() {
        // A first section on one track, the second on another: no evidence of hands.
        let notes = [note(0, 0.0, 72), note(0, 0.5, 74), note(1, 2.0, 48)];
        let judged = judge(&notes).unwrap();
        assert_eq!(judged.together, 0);
        assert!(!judged.separate());
        // One track, or three, is not two.
        assert_eq!(judge(&notes[..2]), None);
        assert_eq!(
            judge(&[note(0, 0.0, 60), note(1, 0.0, 40), note(2, 0.0, 80)]),
            None
        );
        assert_eq!(judge(&[]), None);
    }
}
