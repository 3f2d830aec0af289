#!/usr/bin/env bash
# Memory and time of `tipiano import furelise` at the release's sizes (not a test):
#   1. one ten-minute capture, 36 000 frames, 778 MANO vertices per hand per frame: a 700 MB
#      motion.pkl (the issue's bound: peak memory <= 1.5 GB, the vertices never read);
#   2. a 153-piece release of four-minute captures (the real one's ten hours), without
#      vertices: pieces are read and written one at a time, so peak memory must not grow
#      with the number of pieces.
#
#   bench/furelise_bench.sh [WORKDIR]     (default: a temporary folder; needs ~1.5 GB of disk)
#
# Needs a release build and Python with numpy ($TIPIANO_PYTHON, else python3).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tipiano="$here/../target/release/tipiano"
python=${TIPIANO_PYTHON:-python3}
work=${1:-$(mktemp -d)}
mkdir -p "$work"
"$tipiano" piano mesh --out "$work/meshes" >/dev/null
measure() { # LABEL SRC: import SRC, print wall clock and peak RSS
  rm -rf "$work/out"
  /usr/bin/time -v "$tipiano" import furelise "$2" --out "$work/out" --period Classical --difficulty 5 \
    >"$work/import.txt" 2>"$work/time.txt"
  local wall rss
  wall=$(grep 'Elapsed (wall clock)' "$work/time.txt" | awk '{print $NF}')
  rss=$(grep 'Maximum resident set size' "$work/time.txt" | awk '{print $NF}')
  printf '%-48s wall %8s   peak RSS %6.0f MB   %s\n' "$1" "$wall" "$((rss / 1024))" \
    "$(head -1 "$work/import.txt")"
}
"$python" "$here/make_release.py" "$work/long" 1 36000 778 "$work/meshes"
size=$(du -m "$work/long/dataset/000/motion.pkl" | cut -f1)
measure "1 piece, 36 000 frames, ${size} MB motion.pkl" "$work/long"
"$python" "$here/make_release.py" "$work/release" 153 14000 0 "$work/meshes"
measure "153 pieces x 14 000 frames (9.9 h), no vertices" "$work/release"
"$tipiano" metrics f1 --dataset "$work/out" | sed -n 3p
