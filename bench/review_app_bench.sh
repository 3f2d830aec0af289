#!/usr/bin/env bash
# How long `tipiano annot serve`'s page takes to open on one piece (the issue's target: ≤ 2 s on
# a 10-minute piece), six opens in Debian's Chromium, and how large the piece's 3-D page is.
#
#   bench/review_app_bench.sh DATASET PIECE
#
# Marks the piece's doubtful notes `queued` in DATASET (as `annot queue` does); records no
# decision. Needs a release build, Chromium and `npm ci` in scene/js.
set -euo pipefail
dataset=${1:?usage: bench/review_app_bench.sh DATASET PIECE}
piece=${2:?usage: bench/review_app_bench.sh DATASET PIECE}
here=$(cd "$(dirname "$0")" && pwd)
tipiano="$here/../target/release/tipiano"
out=$(mktemp)
"$tipiano" annot serve --dataset "$dataset" --reviewer bench --port 0 --max 20 --pieces "$piece" >"$out" &
server=$!
trap 'kill $server 2>/dev/null; rm -f "$out"' EXIT
until grep -q 'http://' "$out"; do sleep 0.2; done
url=$(grep -o 'http://[^ ]*' "$out")
curl -s -o /dev/null -w "3-D page of $piece: %{size_download} bytes, built and sent in %{time_total} s\n" "${url}view/0"
echo "page open (ms, six opens): $(node "$here/../scene/js/review_open.mjs" "$url" "$(command -v chromium)")"
