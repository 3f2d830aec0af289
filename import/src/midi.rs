//! Standard MIDI Files as notes and sustain-pedal events.
//!
//! Times come from the whole tempo map (every `set_tempo` of every track, in tick order), or
//! from SMPTE timing where the file uses it. A note-on with velocity 0 is a note-off; a note-off
//! without a sounding note is ignored, and notes still sounding at the end of the file end
//! there. A piano key cannot sound twice, whatever channel or track a note is on: a key struck
//! within [`DOUBLED_S`] of the note it still sounds is a *doubled* note (notation software
//! doubles a chord on a second channel; two tracks share a note) and is merged into it — one
//! note, the longer length, the louder velocity, counted in [`Skipped::doubled`]; a key struck
//! again later while it sounds releases the earlier note at the new strike. Hands come from
//! track names ([`hand_named`]: `Right Hand`, `RH`, `Links`, `MD`, …), else from two unnamed
//! tracks that separate by register ([`crate::register`]), else they are unknown
//! ([`HandsFrom`] says which).
//! Bytes after the last track (padding) are read past and counted. midly's `strict` mode
//! refuses truncated and malformed files.
//!
//! A file that cannot be one performance is an error, not music: no tracks, format 2
//! (independent sequences, which laid over each other would sound at once), a time base of 0
//! ticks per quarter note or 0 SMPTE subframes, a tempo of 0, or a performance longer than
//! [`MAX_DURATION_S`] (a stray event hours after the others would otherwise become hours of
//! motion). Notes the keyboard cannot play are counted, never dropped without a word: pitches
//! outside the 88 keys, notes of zero length, and notes never released (ended at the file's
//! end).

use crate::register::{self, TrackNote, TwoTracks};
use data_schema::PieceId;
use data_schema::tables::notes::Note;
use data_schema::tables::pedal::PedalEvent;
use data_schema::{DataError, ErrorKind, Hand, Key};
use midly::{Format, MetaMessage, MidiMessage, Smf, Timing, TrackEventKind};
use std::path::Path;

/// The longest performance read, seconds: four hours, twice the longest concert piece and
/// twenty-four times FürElise's longest capture.
pub const MAX_DURATION_S: f64 = 4.0 * 3600.0;

/// The largest MIDI file read: 64 MiB. A four-hour piano performance at a dense 20 notes a
/// second is under 5 MiB; anything larger is not one performance.
pub const CAP: data_schema::input::Cap = data_schema::input::Cap::mib(64, "a MIDI file");

/// Strikes of one key closer than this are one note doubled, not two: 30 ms, the planner's
/// chord window, under the quickest repetition of one key a pianist plays (about 60 ms).
pub const DOUBLED_S: f64 = 0.03;

/// A note read from a MIDI file.
#[derive(Clone, Debug, PartialEq)]
pub struct MidiNote {
    /// Key-down, seconds.
    pub onset_s: f64,
    /// Key-up, seconds.
    pub offset_s: f64,
    /// The key.
    pub key: Key,
    /// Note-on velocity 1..=127.
    pub velocity: u8,
    /// The hand: from its track's name, or its track's register ([`HandsFrom`]).
    pub hand: Option<Hand>,
    /// Its track, by index in the file.
    pub track: usize,
}

/// What a MIDI file holds for Tipiano.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MidiPerformance {
    /// Notes in onset order (then key).
    pub notes: Vec<MidiNote>,
    /// Sustain pedal: (seconds, controller value), in time order.
    pub pedal: Vec<(f64, u8)>,
    /// What was not read as a note, or read with a guess.
    pub skipped: Skipped,
    /// Where the notes' hands came from.
    pub hands_from: HandsFrom,
}

/// Where a MIDI file's hands come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "from")]
pub enum HandsFrom {
    /// Tracks named for the hands ([`hand_named`]); notes on other tracks have none.
    TrackNames,
    /// Two unnamed tracks that separate by register ([`crate::register`]): the lower one is
    /// the left hand.
    Register(TwoTracks),
    /// Not from the file: no track is named for a hand, and the notes are not on two tracks.
    #[default]
    Unknown,
    /// Not from the file either: the notes lie on two unnamed tracks that do not separate by
    /// register (voices, or sections one after the other).
    TwoTracksCrossing(TwoTracks),
}

/// Notes of a MIDI file the keyboard could not take as they were, counted so that a summary
/// can say so.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Skipped {
    /// Notes of pitches outside the 88 keys, left out.
    pub outside_keyboard: usize,
    /// Notes of zero length, left out.
    pub zero_length: usize,
    /// Notes without a note-off, ended where the file ends (kept where that gives them a
    /// length, else also counted in `zero_length`).
    pub unreleased: usize,
    /// Doubled notes (the same key struck again within [`DOUBLED_S`] while it sounds, on
    /// another channel or track), merged into the note they double.
    pub doubled: usize,
    /// Bytes after the file's last track (padding some programs add), ignored.
    pub trailing_bytes: usize,
}

impl Skipped {
    /// Adds another file's counts.
    pub fn add(&mut self, other: Skipped) {
        self.outside_keyboard += other.outside_keyboard;
        self.zero_length += other.zero_length;
        self.unreleased += other.unreleased;
        self.doubled += other.doubled;
        self.trailing_bytes += other.trailing_bytes;
    }

    /// Notes left out.
    pub fn left_out(&self) -> usize {
        self.outside_keyboard + self.zero_length
    }
}

/// How many notes got their hand which way: a summary's line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct HandCounts {
    /// From their tracks' names.
    pub track_names: usize,
    /// From two unnamed tracks that separate by register.
    pub register: usize,
    /// Not from the file.
    pub none: usize,
}

impl HandCounts {
    /// Adds another file's counts.
    pub fn add(&mut self, other: HandCounts) {
        self.track_names += other.track_names;
        self.register += other.register;
        self.none += other.none;
    }
}

impl MidiPerformance {
    /// How many of the notes got their hand which way.
    pub fn hand_counts(&self) -> HandCounts {
        let with = self.notes.iter().filter(|n| n.hand.is_some()).count();
        let none = self.notes.len() - with;
        match self.hands_from {
            HandsFrom::Register(_) => HandCounts {
                register: with,
                none,
                ..HandCounts::default()
            },
            _ => HandCounts {
                track_names: with,
                none,
                ..HandCounts::default()
            },
        }
    }

    /// The notes as rows of `notes.parquet` for `piece`, numbered in onset order.
    pub fn note_rows(&self, piece: &PieceId) -> Vec<Note> {
        self.notes
            .iter()
            .enumerate()
            .map(|(i, n)| Note {
                piece_id: piece.clone(),
                note_id: i as u32,
                onset_s: n.onset_s,
                offset_s: n.offset_s,
                key: n.key,
                velocity: n.velocity,
                hand: n.hand,
            })
            .collect()
    }

    /// The sustain pedal as rows of `pedal.parquet` for `piece`.
    pub fn pedal_rows(&self, piece: &PieceId) -> Vec<PedalEvent> {
        self.pedal
            .iter()
            .map(|&(time_s, value)| PedalEvent {
                piece_id: piece.clone(),
                time_s,
                value,
            })
            .collect()
    }
}

/// Reads the MIDI file at `path`.
pub fn read(path: &Path) -> Result<MidiPerformance, DataError> {
    let bytes = data_schema::input::read(path, CAP)?;
    decode(&bytes, path)
}

/// Seconds per tick from each tempo change on: (tick, seconds at that tick, seconds per tick).
struct TempoMap {
    segments: Vec<(u64, f64, f64)>,
}

impl TempoMap {
    fn seconds(&self, tick: u64) -> f64 {
        let i = self
            .segments
            .partition_point(|s| s.0 <= tick)
            .saturating_sub(1);
        let (start, at, per_tick) = self.segments[i];
        at + (tick - start) as f64 * per_tick
    }
}

/// Decodes MIDI `bytes` (`path` names the file in errors).
pub fn decode(bytes: &[u8], path: &Path) -> Result<MidiPerformance, DataError> {
    // midly negates an SMPTE header's frame rate without a check, which overflows for -128
    // (found by fuzzing): refuse every rate but the four SMPTE has before it reads the header.
    if let [b'M', b'T', b'h', b'd', _, _, _, _, _, _, _, _, high, ..] = bytes
        && high & 0x80 != 0
        && ![0xE8u8, 0xE7, 0xE3, 0xE2].contains(high)
    {
        return Err(DataError::file(
            path,
            ErrorKind::Format(format!(
                "not a readable MIDI file: an SMPTE time base of {} frames a second (SMPTE has 24, 25, 29.97 and 30)",
                -i16::from(*high as i8)
            )),
        )
        .in_field("division"));
    }
    // Padding after the last track (some exporters add it; mido reads such files) is no
    // chunk: midly would refuse it as one unless it happened to be a multiple of 8 bytes.
    let end = tracks_end(bytes).unwrap_or(bytes.len());
    let (bytes, trailing) = (&bytes[..end], bytes.len() - end);
    let smf = Smf::parse(bytes).map_err(|e| {
        DataError::file(
            path,
            ErrorKind::Format(format!("not a readable MIDI file: {e}")),
        )
    })?;
    let refuse = |field: &str, message: String| DataError::invalid(path, message).in_field(field);
    if smf.tracks.is_empty() {
        return Err(refuse(
            "tracks",
            "the file has no tracks: no notes to read".into(),
        ));
    }
    if smf.header.format == Format::Sequential {
        return Err(refuse(
            "format",
            "format 2 holds independent sequences, not one performance: save it as format 0 or 1"
                .into(),
        ));
    }
    // Every event with its absolute tick and track, in tick order (stable: file order on ties).
    let mut events = Vec::new();
    for (track, list) in smf.tracks.iter().enumerate() {
        let mut tick = 0u64;
        for e in list {
            tick += u64::from(e.delta.as_int());
            events.push((tick, track, e.kind));
        }
    }
    events.sort_by_key(|e| (e.0, e.1));
    let map = match smf.header.timing {
        Timing::Metrical(tpq) => {
            if tpq.as_int() == 0 {
                return Err(refuse(
                    "division",
                    "0 ticks per quarter note: the file has no time base".into(),
                ));
            }
            let tpq = f64::from(tpq.as_int());
            let mut segments = vec![(0u64, 0.0, 0.5 / tpq)]; // 120 quarters a minute until told otherwise
            for &(tick, _, kind) in &events {
                if let TrackEventKind::Meta(MetaMessage::Tempo(us)) = kind {
                    if us.as_int() == 0 {
                        return Err(refuse(
                            "set_tempo",
                            format!("a tempo of 0 µs per quarter note at tick {tick}"),
                        ));
                    }
                    let last = *segments.last().expect("starts with one");
                    let at = last.1 + (tick - last.0) as f64 * last.2;
                    let per_tick = f64::from(us.as_int()) * 1e-6 / tpq;
                    if last.0 == tick {
                        segments.pop();
                    }
                    segments.push((tick, at, per_tick));
                }
            }
            TempoMap { segments }
        }
        Timing::Timecode(_, 0) => {
            return Err(refuse(
                "division",
                "0 SMPTE subframes per frame: the file has no time base".into(),
            ));
        }
        Timing::Timecode(fps, subframes) => TempoMap {
            segments: vec![(
                0,
                0.0,
                1.0 / (f64::from(fps.as_f32()) * f64::from(subframes)),
            )],
        },
    };
    let hands: Vec<Option<Hand>> = smf
        .tracks
        .iter()
        .map(|list| {
            list.iter().find_map(|e| match e.kind {
                TrackEventKind::Meta(MetaMessage::TrackName(name)) => {
                    hand_named(&String::from_utf8_lossy(name))
                }
                _ => None,
            })
        })
        .collect();
    let mut out = MidiPerformance::default();
    // Sounding notes per (channel, pitch): (onset tick, velocity, track).
    let mut sounding: Vec<Option<(u64, u8, usize)>> = vec![None; 16 * 128];
    let finish = |out: &mut MidiPerformance, pitch: u8, start: (u64, u8, usize), end: u64| {
        let (onset_s, offset_s) = (map.seconds(start.0), map.seconds(end));
        if offset_s <= onset_s {
            out.skipped.zero_length += 1;
            return;
        }
        match Key::from_midi(i64::from(pitch)) {
            Ok(key) => out.notes.push(MidiNote {
                onset_s,
                offset_s,
                key,
                velocity: start.1,
                hand: hands[start.2],
                track: start.2,
            }),
            Err(_) => out.skipped.outside_keyboard += 1,
        }
    };
    let last_tick = events.last().map_or(0, |e| e.0);
    let end_s = map.seconds(last_tick);
    if end_s > MAX_DURATION_S {
        let (_, track, _) = events.last().expect("a last tick");
        return Err(refuse(
            "delta",
            format!(
                "the last event (track {track}, tick {last_tick}) is {:.1} hours in: longer than \
                 the {:.0} hours of performance Tipiano reads (a stray event long after the music?)",
                end_s / 3600.0,
                MAX_DURATION_S / 3600.0
            ),
        ));
    }
    for &(tick, track, kind) in &events {
        let TrackEventKind::Midi { channel, message } = kind else {
            continue;
        };
        let slot = |key: u8| usize::from(channel.as_int()) * 128 + usize::from(key);
        match message {
            MidiMessage::NoteOn { key, vel } if vel.as_int() > 0 => {
                if let Some(start) = sounding[slot(key.as_int())].take() {
                    finish(&mut out, key.as_int(), start, tick); // struck again before its release
                }
                sounding[slot(key.as_int())] = Some((tick, vel.as_int(), track));
            }
            MidiMessage::NoteOn { key, .. } | MidiMessage::NoteOff { key, .. } => {
                if let Some(start) = sounding[slot(key.as_int())].take() {
                    finish(&mut out, key.as_int(), start, tick);
                }
            }
            MidiMessage::Controller { controller, value } if controller.as_int() == 64 => {
                out.pedal.push((map.seconds(tick), value.as_int()));
            }
            _ => {}
        }
    }
    for (s, start) in sounding.iter_mut().enumerate() {
        if let Some(start) = start.take() {
            out.skipped.unreleased += 1;
            finish(&mut out, (s % 128) as u8, start, last_tick);
        }
    }
    out.skipped.doubled = one_note_per_key(&mut out.notes);
    out.skipped.trailing_bytes = trailing;
    out.hands_from = hands_from(&mut out.notes);
    out.notes
        .sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
    Ok(out)
}

/// The hand a track's name gives, in the words and abbreviations scores and notation programs
/// use: `Right Hand`, `RH`, `R.H.`, `Piano right`, German `Rechts`/`Links`, French `MD`/`MG`
/// (main droite, main gauche), Italian `MD`/`MS`, Spanish `derecha`/`izquierda`. `None` for a
/// name that says neither, or both.
pub fn hand_named(name: &str) -> Option<Hand> {
    const RIGHT: [&str; 10] = [
        "right", "rechts", "rechte", "droite", "destra", "derecha", "rh", "md", "dx", "r",
    ];
    const LEFT: [&str; 10] = [
        "left",
        "links",
        "linke",
        "gauche",
        "sinistra",
        "izquierda",
        "lh",
        "mg",
        "ms",
        "l",
    ];
    let lower = name.to_lowercase().replace('.', "");
    let words: Vec<&str> = lower
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .collect();
    // A lone `R` or `L` counts only beside `hand` (`R Hand`): alone it may be anything.
    let says = |list: &[&str], long: &str| {
        words.iter().any(|w| {
            (list.contains(w) && (w.len() > 1 || words.contains(&"hand"))) || w.starts_with(long)
        })
    };
    match (says(&RIGHT, "right"), says(&LEFT, "left")) {
        (true, false) => Some(Hand::Right),
        (false, true) => Some(Hand::Left),
        _ => None,
    }
}

/// Where the file's last track ends, as its header counts them (`None` where the chunks do
/// not walk that far: midly then says what is wrong).
fn tracks_end(bytes: &[u8]) -> Option<usize> {
    let word = |at: usize| -> Option<usize> {
        Some(u32::from_be_bytes(bytes.get(at..at + 4)?.try_into().ok()?) as usize)
    };
    if bytes.get(..4)? != b"MThd" {
        return None;
    }
    let tracks = usize::from(u16::from_be_bytes(bytes.get(10..12)?.try_into().ok()?));
    let mut at = 8usize.checked_add(word(4)?)?;
    let mut seen = 0;
    while seen < tracks {
        let kind = bytes.get(at..at + 4)?;
        let end = at.checked_add(8)?.checked_add(word(at + 4)?)?;
        if end > bytes.len() {
            return None;
        }
        if kind == b"MTrk" {
            seen += 1;
        }
        at = end;
    }
    (at <= bytes.len()).then_some(at)
}

/// Where `notes`' hands come from, with the hands of two tracks that separate by register
/// set on their notes.
fn hands_from(notes: &mut [MidiNote]) -> HandsFrom {
    if notes.iter().any(|n| n.hand.is_some()) {
        return HandsFrom::TrackNames;
    }
    let tracked: Vec<TrackNote> = notes
        .iter()
        .map(|n| TrackNote {
            track: n.track,
            onset_s: n.onset_s,
            offset_s: n.offset_s,
            pitch: n.key.midi(),
        })
        .collect();
    match register::judge(&tracked) {
        Some(two) if two.separate() => {
            for n in notes {
                n.hand = Some(if n.track == two.lower_track {
                    Hand::Left
                } else {
                    Hand::Right
                });
            }
            HandsFrom::Register(two)
        }
        Some(two) => HandsFrom::TwoTracksCrossing(two),
        None => HandsFrom::Unknown,
    }
}

/// Makes every key sound one note at a time, whatever channel or track its notes came from
/// (see the module's doc): a note struck within [`DOUBLED_S`] of the one its key still sounds
/// is merged into it, a later one releases it. Returns how many were merged.
fn one_note_per_key(notes: &mut Vec<MidiNote>) -> usize {
    notes.sort_by(|a, b| a.key.cmp(&b.key).then(a.onset_s.total_cmp(&b.onset_s)));
    let mut kept: Vec<MidiNote> = Vec::with_capacity(notes.len());
    let mut doubled = 0;
    for note in notes.drain(..) {
        match kept.last_mut() {
            Some(last) if last.key == note.key && note.onset_s < last.offset_s => {
                if note.onset_s - last.onset_s <= DOUBLED_S {
                    last.offset_s = last.offset_s.max(note.offset_s);
                    last.velocity = last.velocity.max(note.velocity);
                    last.hand = last.hand.or(note.hand);
                    doubled += 1;
                } else {
                    last.offset_s = note.onset_s;
                    kept.push(note);
                }
            }
            _ => kept.push(note),
        }
    }
    *notes = kept;
    doubled
}

#[cfg(test)]
mod tests {
    use super::*;
    use midly::num::{u4, u7, u15, u24, u28};
    use midly::{Format, Header, TrackEvent};

    fn ev(delta: u32, kind: TrackEventKind<'static>) -> TrackEvent<'static> {
        TrackEvent {
            delta: u28::new(delta),
            kind,
        }
    }
    fn on(key: u8, vel: u8) -> TrackEventKind<'static> {
        TrackEventKind::Midi {
            channel: u4::new(0),
            message: MidiMessage::NoteOn {
                key: u7::new(key),
                vel: u7::new(vel),
            },
        }
    }

    /// 480 ticks a quarter; 120 bpm (0.5 s a quarter) for one quarter, then 60 bpm (1 s).
    fn file() -> Vec<u8> {
        let tempo = |us: u32| TrackEventKind::Meta(MetaMessage::Tempo(u24::new(us)));
        let end = TrackEventKind::Meta(MetaMessage::EndOfTrack);
        let conductor = vec![ev(0, tempo(500_000)), ev(480, tempo(1_000_000)), ev(0, end)];
        let name = TrackEventKind::Meta(MetaMessage::TrackName(b"Left Hand"));
        let pedal = TrackEventKind::Midi {
            channel: u4::new(0),
            message: MidiMessage::Controller {
                controller: u7::new(64),
                value: u7::new(127),
            },
        };
        let notes = vec![
            ev(0, name),
            ev(0, on(60, 80)),   // C4 at 0 s
            ev(240, pedal),      // pedal at 0.25 s
            ev(240, on(60, 0)),  // C4 off at 0.5 s (velocity-0 note-on)
            ev(0, on(62, 70)),   // D4 at 0.5 s …
            ev(480, on(62, 90)), // … struck again at 1.5 s before any release
            ev(240, on(62, 0)),  // released at 2.0 s
            ev(0, on(64, 50)),   // E4 never released: ends with the file
            ev(480, end),
        ];
        let smf = Smf {
            header: Header::new(Format::Parallel, Timing::Metrical(u15::new(480))),
            tracks: vec![conductor, notes],
        };
        let mut bytes = Vec::new();
        smf.write_std(&mut bytes).unwrap();
        bytes
    }

    #[test]
    fn tempo_changes_restrikes_and_velocity_zero_offs() {
        let perf = decode(&file(), Path::new("t.mid")).unwrap();
        let got: Vec<(f64, f64, u8, u8)> = perf
            .notes
            .iter()
            .map(|n| (n.onset_s, n.offset_s, n.key.midi(), n.velocity))
            .collect();
        assert_eq!(
            got,
            vec![
                (0.0, 0.5, 60, 80),
                (0.5, 1.5, 62, 70),
                (1.5, 2.0, 62, 90),
                (2.0, 3.0, 64, 50)
            ]
        );
        assert!(perf.notes.iter().all(|n| n.hand == Some(Hand::Left)));
        assert_eq!(perf.pedal, vec![(0.25, 127)]);
    }

    /// `tracks` under `format` and `timing`, as bytes.
    fn smf(format: Format, timing: Timing, tracks: Vec<Vec<TrackEvent<'static>>>) -> Vec<u8> {
        let smf = Smf {
            header: Header::new(format, timing),
            tracks,
        };
        let mut bytes = Vec::new();
        smf.write_std(&mut bytes).unwrap();
        bytes
    }

    #[test]
    fn two_unnamed_tracks_are_the_hands_where_they_keep_to_their_registers() {
        let end = || ev(0, TrackEventKind::Meta(MetaMessage::EndOfTrack));
        // Quarter notes on one pitch per track, struck together four times.
        let line = |pitch: u8| {
            let mut track: Vec<TrackEvent<'static>> = Vec::new();
            for _ in 0..4 {
                track.push(ev(0, on(pitch, 80)));
                track.push(ev(480, on(pitch, 0)));
            }
            track.push(end());
            track
        };
        let two = |upper: u8, lower: u8| {
            let timing = Timing::Metrical(u15::new(480));
            decode(
                &smf(Format::Parallel, timing, vec![line(upper), line(lower)]),
                Path::new("t.mid"),
            )
            .unwrap()
        };
        // A melody over a bass, the upper staff first as notation programs write it.
        let score = two(72, 48);
        let HandsFrom::Register(judged) = score.hands_from else {
            panic!("{:?}", score.hands_from);
        };
        assert_eq!((judged.lower_track, judged.upper_track), (1, 0));
        assert_eq!((judged.together, judged.crossed), (4, 0));
        for n in &score.notes {
            let hand = if n.key.midi() == 48 {
                Hand::Left
            } else {
                Hand::Right
            };
            assert_eq!(n.hand, Some(hand));
        }
        assert_eq!(
            score.hand_counts(),
            HandCounts {
                register: 8,
                ..HandCounts::default()
            }
        );
        // Two tracks with one thing each said about hands: a track name wins.
        let mut named = line(72);
        named.insert(
            0,
            ev(0, TrackEventKind::Meta(MetaMessage::TrackName(b"RH"))),
        );
        let timing = Timing::Metrical(u15::new(480));
        let bytes = smf(Format::Parallel, timing, vec![named, line(48)]);
        let perf = decode(&bytes, Path::new("t.mid")).unwrap();
        assert_eq!(perf.hands_from, HandsFrom::TrackNames);
        assert_eq!(perf.hand_counts().none, 4);
    }

    #[test]
    fn files_that_cannot_be_one_performance_are_refused() {
        let end = || ev(0, TrackEventKind::Meta(MetaMessage::EndOfTrack));
        let tune = || vec![ev(0, on(60, 80)), ev(480, on(60, 0)), end()];
        let metrical = |tpq: u16| Timing::Metrical(u15::new(tpq));
        let refused = |bytes: Vec<u8>, field: &str, words: &str| {
            let err = decode(&bytes, Path::new("bad.mid")).unwrap_err();
            assert_eq!(err.field.as_deref(), Some(field), "{err}");
            assert!(err.to_string().contains(words), "{err}");
        };
        refused(
            smf(Format::Parallel, metrical(480), vec![]),
            "tracks",
            "no tracks",
        );
        refused(
            smf(Format::Sequential, metrical(480), vec![tune(), tune()]),
            "format",
            "independent sequences",
        );
        refused(
            smf(Format::SingleTrack, metrical(0), vec![tune()]),
            "division",
            "0 ticks",
        );
        refused(
            smf(
                Format::SingleTrack,
                Timing::Timecode(midly::Fps::Fps25, 0),
                vec![tune()],
            ),
            "division",
            "0 SMPTE subframes",
        );
        let tempo = TrackEventKind::Meta(MetaMessage::Tempo(u24::new(0)));
        let mut stopped = vec![ev(0, tempo)];
        stopped.extend(tune());
        refused(
            smf(Format::SingleTrack, metrical(480), vec![stopped]),
            "set_tempo",
            "a tempo of 0",
        );
        // One note 77 hours after the others: at 120 bpm and 480 ticks a quarter, 77 h is
        // 554 400 quarters.
        let mut stray = tune();
        stray.insert(2, ev(554_400 * 480, on(62, 80)));
        refused(
            smf(Format::SingleTrack, metrical(480), vec![stray]),
            "delta",
            "77.0 hours in",
        );
    }

    #[test]
    fn an_smpte_rate_smpte_does_not_have_is_refused_not_negated() {
        // Found by fuzzing: the division 0x8040 (-128 frames a second) made midly overflow.
        let mut bytes = smf(
            Format::SingleTrack,
            Timing::Timecode(midly::Fps::Fps25, 40),
            vec![vec![ev(0, TrackEventKind::Meta(MetaMessage::EndOfTrack))]],
        );
        assert_eq!(
            &bytes[12..14],
            &[0xE7, 40],
            "25 frames a second, 40 subframes"
        );
        assert!(decode(&bytes, Path::new("ok.mid")).is_ok());
        bytes[12] = 0x80;
        let err = decode(&bytes, Path::new("bad.mid")).unwrap_err();
        assert!(err.to_string().contains("128 frames a second"), "{err}");
        assert_eq!(err.field.as_deref(), Some("division"));
    }

    #[test]
    fn notes_the_keyboard_cannot_take_are_counted() {
        // A0 - 1 (MIDI 20, below the keyboard), a zero-length C4, and an E4 never released.
        let events = vec![
            ev(0, on(20, 80)),
            ev(100, on(20, 0)),
            ev(0, on(60, 80)),
            ev(0, on(60, 0)),
            ev(0, on(64, 80)),
            ev(480, on(67, 80)),
            ev(480, on(67, 0)),
            ev(0, TrackEventKind::Meta(MetaMessage::EndOfTrack)),
        ];
        let bytes = smf(
            Format::SingleTrack,
            Timing::Metrical(u15::new(480)),
            vec![events],
        );
        let perf = decode(&bytes, Path::new("t.mid")).unwrap();
        assert_eq!(
            perf.skipped,
            Skipped {
                outside_keyboard: 1,
                zero_length: 1,
                unreleased: 1,
                ..Skipped::default()
            }
        );
        let keys: Vec<u8> = perf.notes.iter().map(|n| n.key.midi()).collect();
        assert_eq!(keys, vec![64, 67], "the unreleased E4 ends with the file");
    }

    #[test]
    fn doubled_notes_are_merged_and_a_later_strike_releases_the_key() {
        // A C major triad doubled on channel 1 (as notation software exports a chord written
        // in two voices), then E4 struck on channel 1 while channel 0's still sounds, 0.5 s in.
        let on_channel = |channel: u8, key: u8, vel: u8| TrackEventKind::Midi {
            channel: u4::new(channel),
            message: MidiMessage::NoteOn {
                key: u7::new(key),
                vel: u7::new(vel),
            },
        };
        let mut events = Vec::new();
        for key in [60u8, 64, 67] {
            events.push(ev(0, on_channel(0, key, 70)));
        }
        for (i, key) in [60u8, 64, 67].into_iter().enumerate() {
            events.push(ev(if i == 0 { 5 } else { 0 }, on_channel(1, key, 90)));
        }
        events.push(ev(475, on_channel(1, 64, 80))); // E4 again at 0.5 s
        events.push(ev(480, on_channel(0, 60, 0)));
        for key in [60u8, 64, 67] {
            events.push(ev(0, on_channel(0, key, 0)));
            events.push(ev(0, on_channel(1, key, 0)));
        }
        events.push(ev(0, TrackEventKind::Meta(MetaMessage::EndOfTrack)));
        let bytes = smf(
            Format::SingleTrack,
            Timing::Metrical(u15::new(480)),
            vec![events],
        );
        let perf = decode(&bytes, Path::new("doubled.mid")).unwrap();
        assert_eq!(perf.skipped.doubled, 3);
        let got: Vec<(u8, f64, f64, u8)> = perf
            .notes
            .iter()
            .map(|n| (n.key.midi(), n.onset_s, n.offset_s, n.velocity))
            .collect();
        assert_eq!(
            got,
            vec![
                (60, 0.0, 1.0, 90),
                (64, 0.0, 0.5, 90),
                (67, 0.0, 1.0, 90),
                (64, 0.5, 1.0, 80)
            ]
        );
    }

    #[test]
    fn track_names_in_many_languages_and_abbreviations_name_the_hands() {
        for name in [
            "Right Hand",
            "RH",
            "R.H.",
            "Piano right",
            "Rechts",
            "rechte Hand",
            "MD",
            "main droite",
            "Mano destra",
            "righthand",
            "R Hand",
        ] {
            assert_eq!(hand_named(name), Some(Hand::Right), "{name}");
        }
        for name in [
            "Left Hand",
            "LH",
            "l.h.",
            "Piano left",
            "Links",
            "MG",
            "main gauche",
            "MS",
            "mano izquierda",
        ] {
            assert_eq!(hand_named(name), Some(Hand::Left), "{name}");
        }
        for name in [
            "Piano",
            "Track 1",
            "R",
            "Melody",
            "both hands: right and left",
            "Bright",
        ] {
            assert_eq!(hand_named(name), None, "{name}");
        }
    }

    #[test]
    fn padding_after_the_last_track_is_read_past_and_counted() {
        let whole = file();
        for pad in [1usize, 3, 7, 8, 13] {
            let mut padded = whole.clone();
            padded.extend(std::iter::repeat_n(0u8, pad));
            let perf = decode(&padded, Path::new("padded.mid")).unwrap();
            assert_eq!(perf.skipped.trailing_bytes, pad);
            assert_eq!(
                perf.notes,
                decode(&whole, Path::new("t.mid")).unwrap().notes
            );
        }
    }

    #[test]
    fn running_status_is_read() {
        // Format 0, 96 ticks a quarter (default 120 bpm: 1 tick = 1/192 s). Bytes written by
        // hand: after the first note-on (0x90) the status byte is left out.
        let track: &[u8] = &[
            0x00, 0x90, 60, 80, // C4 on at 0
            0x60, 64, 90, // E4 on at tick 96 (running status)
            0x60, 60, 0, // C4 "on" with velocity 0 = off at tick 192
            0x00, 64, 0, // E4 off at tick 192
            0x00, 0xFF, 0x2F, 0x00,
        ];
        let mut bytes = b"MThd\x00\x00\x00\x06\x00\x00\x00\x01\x00\x60MTrk".to_vec();
        bytes.extend_from_slice(&(track.len() as u32).to_be_bytes());
        bytes.extend_from_slice(track);
        let perf = decode(&bytes, Path::new("rs.mid")).unwrap();
        let got: Vec<(f64, f64, u8)> = perf
            .notes
            .iter()
            .map(|n| (n.onset_s, n.offset_s, n.key.midi()))
            .collect();
        assert_eq!(got, vec![(0.0, 1.0, 60), (0.5, 1.0, 64)]);
    }

    #[test]
    fn truncated_files_are_refused() {
        let bytes = file();
        let e = decode(&bytes[..bytes.len() - 7], Path::new("cut.mid"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cut.mid") && e.contains("MIDI"), "{e}");
        assert!(decode(b"MThd", Path::new("x.mid")).is_err());
    }
}
