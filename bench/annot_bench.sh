#!/usr/bin/env bash
# Wall clock of `tipiano annot extract` on a dataset (the issue's target: ≤ 3 s on the full
# simulated corpus, 303 936 notes), as the command itself measures it.
#
#   bench/annot_bench.sh DATASET [RUNS]      (default: 5 runs; medians reported)
#
# Rewrites DATASET's fingering.parquet (rule rows; human rows are kept). Needs a release build.
set -euo pipefail
dataset=${1:?usage: bench/annot_bench.sh DATASET [RUNS]}
runs=${2:-5}
here=$(cd "$(dirname "$0")" && pwd)
tipiano="$here/../target/release/tipiano"
. "$here/lib.sh"
times=()
for _ in $(seq "$runs"); do
  times+=("$("$tipiano" annot extract --dataset "$dataset" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["seconds"])')")
done
echo "annot extract: median of $runs runs $(printf '%s\n' "${times[@]}" | median) s (extraction and the fingering.parquet write; accuracy scoring not included)"
