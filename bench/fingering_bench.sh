#!/usr/bin/env bash
# Fingering from the notes alone, each method side by side in one run: notes a second of the
# planner, ArGNN (tract and ONNX Runtime) and auto, on Beringer's 34 studies (3 276 notes) and
# on Für Elise as Carlos Cancino-Chacón played it (1 040 notes, hands from its tracks). Each
# figure is the median of 3 runs of `tipiano corpus plan`, less the median time of the same
# command on a one-note file (the process, reading the networks and preparing them), which is
# printed apart.
#
#   bench/fingering_bench.sh
#
# Needs a release build and ONNX Runtime: ORT_DYLIB_PATH, or a python whose onnxruntime wheel
# has it ($TIPIANO_PYTHON, else python3; mido for reading Für Elise).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"
tipiano="$here/../target/release/tipiano"
python=${TIPIANO_PYTHON:-python3}
if [ -z "${ORT_DYLIB_PATH:-}" ]; then
  ORT_DYLIB_PATH=$("$python" -c "import glob, os, onnxruntime; print(sorted(glob.glob(os.path.join(os.path.dirname(onnxruntime.__file__), 'capi', 'libonnxruntime.so*')))[-1])")
  export ORT_DYLIB_PATH
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
bench_out=/dev/null
# Für Elise as a PIG file: its notes, hands from its tracks, a placeholder finger (the match
# rate on it means nothing; the time does).
"$python" - "$here/../tests/fixtures/performances/fuer_elise_hands.mid" "$work/elise.txt" <<'PY'
import sys, mido
midi = mido.MidiFile(sys.argv[1])
# One set_tempo at tick 0 (tests/fixtures/NOTICE.md).
tempo = next(e.tempo for track in midi.tracks for e in track if e.type == "set_tempo")
notes = []
for track in midi.tracks:
    hand = {"Right Hand": 0, "Left Hand": 1}.get(track.name)
    t, on = 0.0, {}
    for e in track:
        t += mido.tick2second(e.time, midi.ticks_per_beat, tempo)
        if e.type == "note_on" and e.velocity > 0:
            on[e.note] = t
        elif e.type in ("note_on", "note_off") and e.note in on and hand is not None:
            notes.append((on.pop(e.note), t, e.note, hand))
names = ["C", "C#", "D", "D#", "E", "F", "F#", "G", "G#", "A", "A#", "B"]
with open(sys.argv[2], "w") as f:
    f.write("//Version: PianoFingering_v170101\n")
    for i, (a, b, p, h) in enumerate(sorted(notes)):
        f.write(f"{i}\t{a:.4f}\t{b:.4f}\t{names[p % 12]}{p // 12 - 1}\t64\t80\t{h}\t{-1 if h else 1}\n")
print(f"Für Elise: {len(notes)} notes", file=sys.stderr)
PY
printf '//Version: PianoFingering_v170101\n0\t0.0\t0.5\tC4\t64\t80\t0\t1\n' >"$work/one.txt"
beringer=("$here"/../tests/fixtures/beringer/*.txt)
runs() { for _ in 1 2 3 4 5; do seconds "$tipiano" corpus plan --json "$@"; done | median; }
printf '%-22s %10s %16s %16s\n' "method" "start (s)" "Beringer (n/s)" "Für Elise (n/s)"
for case in "planner -" "argnn tract" "argnn onnxruntime" "auto tract" "auto onnxruntime"; do
  set -- $case
  # The planner runs no network: no backend to name.
  backend=(); label=$1
  if [ "$2" != - ]; then backend=(--backend "$2"); label="$1 ($2)"; fi
  start=$(runs --method "$1" "${backend[@]}" --pig "$work/one.txt")
  b=$(runs --method "$1" "${backend[@]}" --pig "${beringer[@]}")
  e=$(runs --method "$1" "${backend[@]}" --pig "$work/elise.txt")
  "$python" -c "
s, b, e = $start, $b, $e
rate = lambda n, t: f'{n / max(t - s, 1e-3):,.0f}'
print(f'{\"$label\":<22} {s:10.3f} {rate(3276, b):>16} {rate(1040, e):>16}')"
done
