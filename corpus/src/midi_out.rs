//! Writing performances as Standard MIDI Files.
//!
//! Format 1, 500 ticks per quarter at 120 quarters per minute, so one tick is exactly one
//! millisecond and the simulated notes (whole milliseconds) survive the round trip exactly.
//! One track per hand, named `Right Hand` and `Left Hand` as real hand-split files name them.

use crate::music::PlayedNote;
use data_schema::{DataError, Hand};
use midly::num::{u4, u7, u15, u24, u28};
use midly::{Format, Header, MetaMessage, MidiMessage, Smf, Timing, TrackEvent, TrackEventKind};
use std::path::Path;

const TICKS_PER_QUARTER: u16 = 500;
const MICROSECONDS_PER_QUARTER: u32 = 500_000;

/// The track name a hand's notes go in.
pub fn track_name(hand: Hand) -> &'static str {
    match hand {
        Hand::Right => "Right Hand",
        Hand::Left => "Left Hand",
    }
}

/// The bytes of a MIDI file holding `notes`.
pub fn encode(notes: &[PlayedNote]) -> Vec<u8> {
    let tick = |s: f64| (s * 1000.0).round() as u32;
    let mut tracks = vec![vec![
        TrackEvent {
            delta: u28::new(0),
            kind: TrackEventKind::Meta(MetaMessage::Tempo(u24::new(MICROSECONDS_PER_QUARTER))),
        },
        TrackEvent {
            delta: u28::new(0),
            kind: TrackEventKind::Meta(MetaMessage::EndOfTrack),
        },
    ]];
    for hand in [Hand::Right, Hand::Left] {
        // (tick, is_on, key): offs sort before ons at the same tick, so a re-struck key is
        // released before it sounds again.
        let mut events: Vec<(u32, bool, u8, u8)> = notes
            .iter()
            .filter(|n| n.hand == hand)
            .flat_map(|n| {
                [
                    (tick(n.onset_s), true, n.key.midi(), n.velocity),
                    (tick(n.offset_s), false, n.key.midi(), 0),
                ]
            })
            .collect();
        events.sort();
        let mut track = vec![TrackEvent {
            delta: u28::new(0),
            kind: TrackEventKind::Meta(MetaMessage::TrackName(track_name(hand).as_bytes())),
        }];
        let mut now = 0;
        for (t, on, key, velocity) in events {
            let message = if on {
                MidiMessage::NoteOn {
                    key: u7::new(key),
                    vel: u7::new(velocity),
                }
            } else {
                MidiMessage::NoteOff {
                    key: u7::new(key),
                    vel: u7::new(64),
                }
            };
            track.push(TrackEvent {
                delta: u28::new(t - now),
                kind: TrackEventKind::Midi {
                    channel: u4::new(hand.index() as u8),
                    message,
                },
            });
            now = t;
        }
        track.push(TrackEvent {
            delta: u28::new(0),
            kind: TrackEventKind::Meta(MetaMessage::EndOfTrack),
        });
        tracks.push(track);
    }
    let smf = Smf {
        header: Header::new(
            Format::Parallel,
            Timing::Metrical(u15::new(TICKS_PER_QUARTER)),
        ),
        tracks,
    };
    let mut bytes = Vec::new();
    smf.write_std(&mut bytes)
        .expect("writing to memory cannot fail");
    bytes
}

/// Writes `notes` to `path` atomically.
pub fn write(path: &Path, notes: &[PlayedNote]) -> Result<(), DataError> {
    data_schema::durable::atomic::write_bytes_atomic(path, &encode(notes))
}
