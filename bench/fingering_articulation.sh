#!/usr/bin/env bash
# Whether the fingering methods hold when the development set's studies are played rather than
# written (bench/fingering_dev/articulate.py: staccato, staccatissimo, legato overlaps, a
# seeded performance's timing, exercises joined without their held endings): the general match
# rate of the planner, ArGNN and auto, both hands, on the study files and on the five files of
# exercises one after another, as written and as played. Our own generated studies, not
# expert fingerings of real music.
#
#   bench/fingering_articulation.sh
#
# Needs a release build (or TIPIANO=another build, to set two side by side) and python3
# (standard library only).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tipiano=${TIPIANO:-$here/../target/release/tipiano}
python=${TIPIANO_PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
dev="$here/fingering_dev"
overall() {
  "$tipiano" corpus plan --method planner --method argnn --method auto --pig "$@" --json |
    "$python" -c '
import json, sys
report = json.load(sys.stdin)
rates = [100 * report[m]["overall"]["rate"] for m in ("planner", "argnn", "auto")]
files = len(report["auto"]["files"])
notes = report["auto"]["overall"]["notes"]
print(f"{files}_files,_{notes}_notes", " ".join(f"{r:.1f}" for r in rates))'
}
printf '%-16s %-34s %7s %7s %7s\n' played files planner argnn auto
for kind in as-written staccato staccatissimo legato performed joined; do
  studies=("$dev"/*.txt)
  exercises=("$dev"/in_one_file/*.txt)
  if [ "$kind" != as-written ]; then
    "$python" "$dev/articulate.py" "$kind" "$work/$kind" "${studies[@]}"
    "$python" "$dev/articulate.py" "$kind" "$work/$kind/in_one_file" "${exercises[@]}"
    studies=("$work/$kind"/*.txt)
    exercises=("$work/$kind"/in_one_file/*.txt)
  fi
  # (`joined` is for the files of several exercises: the studies' only long notes are the
  # solid triads' chords, which it would turn into a faster figure.)
  if [ "$kind" != joined ]; then
    read -r n p a u < <(overall "${studies[@]}")
    printf '%-16s %-34s %7s %7s %7s\n' "$kind" "studies (${n//_/ })" "$p" "$a" "$u"
  fi
  read -r n p a u < <(overall "${exercises[@]}")
  printf '%-16s %-34s %7s %7s %7s\n' "$kind" "in one file (${n//_/ })" "$p" "$a" "$u"
done
