#!/usr/bin/env bash
# The cascade up to STAGE (default 4: all of it) over the test split with each ONNX backend,
# side by side in one run: wall clock, real-time factor (seconds of music per second of
# synthesis), peak memory, and the ratio between the backends. The scoring of the table is
# part of every run, as a user runs it.
#
#   bench/synth_bench.sh DATASET [MODELS [STAGE]]     (default: the shipped models/, 4)
#
# Needs a release build, a dataset with splits and a prior (`tipiano demo` makes one in
# tipiano-demo/), and ONNX Runtime: ORT_DYLIB_PATH, or a python whose onnxruntime wheel has it
# ($TIPIANO_PYTHON, else python3). With BENCH_REPORTS=DIR each backend's `--json` report (the
# table) is kept there as BACKEND.json.
set -euo pipefail
dataset=${1:?usage: bench/synth_bench.sh DATASET [MODELS [STAGE]]}
here=$(cd "$(dirname "$0")" && pwd)
models=${2:-$here/../models}
stage=${3:-4}
tipiano="$here/../target/release/tipiano"
python=${TIPIANO_PYTHON:-python3}
if [ -z "${ORT_DYLIB_PATH:-}" ]; then
  ORT_DYLIB_PATH=$("$python" -c "import glob, os, onnxruntime; print(sorted(glob.glob(os.path.join(os.path.dirname(onnxruntime.__file__), 'capi', 'libonnxruntime.so*')))[-1])")
  export ORT_DYLIB_PATH
fi
music=$("$python" -c "
import csv
test = {r['piece_id'] for r in csv.DictReader(open('$dataset/splits.csv')) if r['split'] == 'test'}
print(sum(float(r['duration_s']) for r in csv.DictReader(open('$dataset/metadata.csv')) if r['piece_id'] in test))")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
declare -A wall
for backend in onnxruntime tract; do
  /usr/bin/time -v "$tipiano" synth --dataset "$dataset" --stage "$stage" --models "$models" \
    --backend "$backend" --out "$work/$backend" --json >"$work/$backend.json" 2>"$work/$backend.time"
  wall[$backend]=$("$python" -c "
import re, sys
t = open('$work/$backend.time').read()
m = re.search(r'Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)', t)
h, mi, s = m.groups()
print(int(h or 0) * 3600 + int(mi) * 60 + float(s))")
  peak=$(grep 'Maximum resident' "$work/$backend.time" | awk '{print $6}')
  if [ -n "${BENCH_REPORTS:-}" ]; then
    mkdir -p "$BENCH_REPORTS" && cp "$work/$backend.json" "$BENCH_REPORTS/$backend.json"
  fi
  "$python" -c "print(f'$backend: {${wall[$backend]}:.1f} s for {$music:.0f} s of music = {$music / ${wall[$backend]}:.1f}x real time, peak RSS {$peak / 1024:.0f} MB')"
done
"$python" -c "print(f'tract / ONNX Runtime wall clock: {${wall[tract]} / ${wall[onnxruntime]}:.2f}')"
"$python" - "$work/tract" "$work/onnxruntime" <<'PY'
import glob, os, sys
import numpy as np, pyarrow.parquet as pq
worst = 0.0
for a in sorted(glob.glob(os.path.join(sys.argv[1], "*.parquet"))):
    b = os.path.join(sys.argv[2], os.path.basename(a))
    ta, tb = pq.read_table(a).to_pandas(), pq.read_table(b).to_pandas()
    cols = [c for c in ta.columns if c not in ("frame", "hand")]
    worst = max(worst, float(np.abs(ta[cols].to_numpy() - tb[cols].to_numpy()).max()))
print(f"largest difference between the backends' motion: {worst * 1000:.4f} mm")
PY
