"""Reads a MIDI file with mido and a dataset's notes with pyarrow, and checks that the dataset
holds every note the file plays: the same count, pitches, onsets and durations (to 1 ms).

mido's own reading is the independent one: its iteration applies the tempo map and gives each
message's time in seconds. The note rules are the file format's, as every player applies them:
a note-on of velocity 0 is a note-off; a key struck again while it sounds ends at the new
strike; notes still sounding at the end end there.

Usage: python3 notes_with_mido.py FILE.mid DATASET_DIR PIECE   (run by tests/synth_midi_cli.rs)
Prints the number of notes checked.
"""
import sys

import mido
import pyarrow.parquet as pq


def mido_notes(path):
    now = 0.0
    sounding = {}
    notes = []
    for msg in mido.MidiFile(path):
        now += msg.time
        if msg.type not in ("note_on", "note_off"):
            continue
        key = (msg.channel, msg.note)
        if key in sounding:
            notes.append((msg.note, sounding.pop(key), now))
        if msg.type == "note_on" and msg.velocity > 0:
            sounding[key] = now
    notes.extend((pitch, onset, now) for (_, pitch), onset in sounding.items())
    # What a piano keyboard plays: 88 keys, notes that last.
    return sorted((p, on, off) for p, on, off in notes if 21 <= p <= 108 and off > on)


def main(midi, root, piece):
    expected = mido_notes(midi)
    table = pq.read_table(f"{root}/notes.parquet").to_pylist()
    got = sorted(
        (r["pitch"], r["onset_s"], r["offset_s"]) for r in table if r["piece_id"] == piece
    )
    assert len(got) == len(expected), (len(got), len(expected))
    for (p, on, off), (q, on2, off2) in zip(expected, got, strict=False):
        assert p == q, (p, on, q, on2)
        assert abs(on - on2) < 1e-3, (p, on, on2)
        assert abs((off - on) - (off2 - on2)) < 1e-3, (p, on, off - on, off2 - on2)
    print(len(got))


if __name__ == "__main__":
    main(*sys.argv[1:])
