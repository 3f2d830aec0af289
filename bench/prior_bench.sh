#!/usr/bin/env bash
# Side-by-side benchmark of `tipiano prior build` against the pandas group-by baseline
# bench/prior_pandas.py on the same dataset (which needs splits.csv and a fingering). Both must
# give the same measured entries (n equal, statistics within float32 rounding); the script
# fails if they do not.
#
#   bench/prior_bench.sh DATASET [RUNS]      (default: 5 runs each; medians reported)
#
# Needs a release build and a python with pandas, numpy and pyarrow ($TIPIANO_PYTHON, else
# python3). Prepare the full corpus with:
#   target/release/tipiano corpus generate --out /tmp/sim
#   target/release/tipiano annot extract --dataset /tmp/sim && target/release/tipiano split --dataset /tmp/sim
set -euo pipefail
dataset=${1:?usage: bench/prior_bench.sh DATASET [RUNS]}
runs=${2:-5}
here=$(cd "$(dirname "$0")" && pwd)
tipiano="$here/../target/release/tipiano"
python=${TIPIANO_PYTHON:-python3}
bench_out=/tmp/tipiano-bench-out.$$
. "$here/lib.sh"
rust_times=() pandas_times=()
for _ in $(seq "$runs"); do
  rust_times+=("$(seconds "$tipiano" prior build --dataset "$dataset" --json)")
  pandas_times+=("$(seconds "$python" "$here/prior_pandas.py" "$dataset")")
done
"$python" "$here/prior_compare.py" "$dataset/prior.parquet" /tmp/tipiano-bench-out.$$
rm -f /tmp/tipiano-bench-out.$$
rust=$(printf '%s\n' "${rust_times[@]}" | median)
pandas=$(printf '%s\n' "${pandas_times[@]}" | median)
"$python" -c "print(f'median of $runs runs, wall clock: tipiano {$rust:.2f} s, pandas {$pandas:.2f} s, ratio {$pandas / $rust:.1f}x')"
