#!/usr/bin/env bash
# The fingering methods on the three real performances, hands from their tracks (Für Elise and
# Mozart K.265 by their names, the Bach score by its two unnamed tracks): no expert fingering
# exists for them, so this reports and does not score — how often each two methods give a note
# the same finger, and what each method's fingering needed to be playable (pairs of notes the
# hand could not play as the method fingered them, notes re-fingered, pairs left).
#
#   bench/fingering_performances.sh
#
# Needs a release build and a python with pyarrow ($TIPIANO_PYTHON, else python3).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tipiano="$here/../target/release/tipiano"
python=${TIPIANO_PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for file in fuer_elise_hands mozart_k265_var1_hands bach_midi_score; do
  for method in auto planner argnn; do
    "$tipiano" synth --midi "$here/../tests/fixtures/performances/$file.mid" --stage 1 \
      --fingering "$method" --out "$work/$file.$method" --json >"$work/$file.$method.json"
  done
done
"$python" - "$work" <<'PY'
import json, sys
from pathlib import Path
import pyarrow.parquet as pq
work = Path(sys.argv[1])
methods = ["auto", "planner", "argnn"]
print(f"{'performance':<24} {'notes':>5}  {'auto=planner':>12} {'auto=argnn':>10} {'planner=argnn':>13}"
      "   found / re-fingered / left (auto, planner, argnn)")
for file in ["fuer_elise_hands", "mozart_k265_var1_hands", "bach_midi_score"]:
    codes, repairs = {}, {}
    for m in methods:
        t = pq.read_table(work / f"{file}.{m}" / "fingering.parquet").to_pydict()
        codes[m] = dict(zip(t["note_id"], t["code"]))
        r = json.loads((work / f"{file}.{m}.json").read_text())["repair"]
        problems = lambda p: p["finger_on_two_keys"] + p["beyond_reach"]
        repairs[m] = f"{problems(r['found'])}/{r['changed']}/{problems(r['left'])}"
    n = len(codes["auto"])
    same = lambda a, b: 100 * sum(codes[a][k] == codes[b][k] for k in codes[a]) / n
    print(f"{file:<24} {n:>5}  {same('auto', 'planner'):>11.1f}% {same('auto', 'argnn'):>9.1f}% "
          f"{same('planner', 'argnn'):>12.1f}%   " + ", ".join(repairs[m] for m in methods))
PY
