//! Standard MIDI Files as notes and sustain-pedal events.
//!
//! Times come from the whole tempo map (every `set_tempo` of every track, in tick order), or
//! from SMPTE timing where the file uses it. A note-on with velocity 0 is a note-off; a key
//! struck again while it still sounds is released at the new strike (a piano key cannot sound
//! twice); a note-off without a sounding note is ignored, and notes still sounding at the end
//! of the file end there. Hands come from track names containing `right` / `left` (as in
//! `Right Hand` / `Left Hand`), else they are unknown. midly's `strict` mode refuses truncated
//! and malformed files.

use data_schema::dataset::PieceId;
use data_schema::tables::notes::Note;
use data_schema::tables::pedal::PedalEvent;
use data_schema::{DataError, ErrorKind, Hand, Key};
use midly::{MetaMessage, MidiMessage, Smf, Timing, TrackEventKind};
use std::path::Path;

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
    /// The hand, from the track name.
    pub hand: Option<Hand>,
}

/// What a MIDI file holds for Tipiano.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MidiPerformance {
    /// Notes in onset order (then key).
    pub notes: Vec<MidiNote>,
    /// Sustain pedal: (seconds, controller value), in time order.
    pub pedal: Vec<(f64, u8)>,
    /// Notes of pitches outside the 88 keys, skipped.
    pub outside_keyboard: usize,
    /// Notes of zero length, skipped.
    pub zero_length: usize,
}

impl MidiPerformance {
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
    let bytes = std::fs::read(path).map_err(|e| DataError::file(path, e))?;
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
    let smf = Smf::parse(bytes).map_err(|e| {
        DataError::file(
            path,
            ErrorKind::Format(format!("not a readable MIDI file: {e}")),
        )
    })?;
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
            let tpq = f64::from(tpq.as_int().max(1));
            let mut segments = vec![(0u64, 0.0, 0.5 / tpq)]; // 120 quarters a minute until told otherwise
            for &(tick, _, kind) in &events {
                if let TrackEventKind::Meta(MetaMessage::Tempo(us)) = kind {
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
        Timing::Timecode(fps, subframes) => TempoMap {
            segments: vec![(
                0,
                0.0,
                1.0 / (f64::from(fps.as_f32()) * f64::from(subframes.max(1))),
            )],
        },
    };
    let hands: Vec<Option<Hand>> = smf
        .tracks
        .iter()
        .map(|list| {
            list.iter().find_map(|e| match e.kind {
                TrackEventKind::Meta(MetaMessage::TrackName(name)) => {
                    let name = String::from_utf8_lossy(name).to_lowercase();
                    if name.contains("right") {
                        Some(Hand::Right)
                    } else if name.contains("left") {
                        Some(Hand::Left)
                    } else {
                        None
                    }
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
            out.zero_length += 1;
            return;
        }
        match Key::from_midi(i64::from(pitch)) {
            Ok(key) => out.notes.push(MidiNote {
                onset_s,
                offset_s,
                key,
                velocity: start.1,
                hand: hands[start.2],
            }),
            Err(_) => out.outside_keyboard += 1,
        }
    };
    let mut last_tick = 0;
    for &(tick, track, kind) in &events {
        last_tick = tick;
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
            finish(&mut out, (s % 128) as u8, start, last_tick);
        }
    }
    out.notes
        .sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s).then(a.key.cmp(&b.key)));
    Ok(out)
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
