#!/usr/bin/env bash
# Side-by-side benchmark of `tipiano metrics f1` (frame level, key matching, Disklavier
# thresholds) against the vectorised numpy baseline bench/f1_numpy.py on the same dataset.
# Both must print the same TP / FP / FN; the script fails if they do not.
#
#   bench/f1_bench.sh DATASET [RUNS]      (default: 5 runs each; medians reported)
#
# Needs a release build (cargo build --release) and a python with numpy and pyarrow
# ($TIPIANO_PYTHON, else python3). Make the full corpus with:
#   target/release/tipiano corpus generate --out /tmp/sim
set -euo pipefail
dataset=${1:?usage: bench/f1_bench.sh DATASET [RUNS]}
runs=${2:-5}
here=$(cd "$(dirname "$0")" && pwd)
tipiano="$here/../target/release/tipiano"
python=${TIPIANO_PYTHON:-python3}
bench_out=/tmp/tipiano-bench-out.$$
. "$here/lib.sh"
rust_times=() numpy_times=()
for _ in $(seq "$runs"); do
  rust_times+=("$(seconds "$tipiano" metrics f1 --dataset "$dataset" --thresholds disklavier --json)")
  rust_counts=$("$python" -c "import json,sys; t=json.load(open('/tmp/tipiano-bench-out.$$'))['summary']['both']['tally']; print(t['tp_detected'], t['fp'], t['fn_'])")
  numpy_times+=("$(seconds "$python" "$here/f1_numpy.py" "$dataset")")
  numpy_counts=$("$python" -c "import json; d=json.load(open('/tmp/tipiano-bench-out.$$')); print(d['tp'], d['fp'], d['fn'])")
done
rm -f /tmp/tipiano-bench-out.$$
rust=$(printf '%s\n' "${rust_times[@]}" | median)
numpy=$(printf '%s\n' "${numpy_times[@]}" | median)
echo "counts  tipiano: $rust_counts   numpy: $numpy_counts (TP FP FN)"
[ "$rust_counts" = "$numpy_counts" ] || { echo "the counts differ" >&2; exit 1; }
"$python" -c "print(f'median of $runs runs, wall clock: tipiano {$rust:.2f} s, numpy {$numpy:.2f} s, ratio {$numpy / $rust:.1f}x')"
