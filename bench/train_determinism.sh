#!/usr/bin/env bash
# Same seed, same machine, same weights: trains the `--quick` preset twice from the same
# windows and compares the ONNX files byte for byte (the cards differ only in their timings).
#
#   bench/train_determinism.sh WINDOWS.parquet DATASET [SEED]
#
# Needs the trainer's environment (train/requirements.txt) as $TIPIANO_TRAIN_PYTHON, else
# python3. About a minute on 2 cores (4 minutes beside a full training run).
set -euo pipefail
windows=${1:?usage: bench/train_determinism.sh WINDOWS.parquet DATASET [SEED]}
dataset=${2:?usage: bench/train_determinism.sh WINDOWS.parquet DATASET [SEED]}
seed=${3:-0}
here=$(cd "$(dirname "$0")" && pwd)
python=${TIPIANO_TRAIN_PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for run in a b; do
  (cd "$here/.." && "$python" -m train --quick --seed "$seed" --windows "$windows" \
    --dataset "$dataset" --out "$work/$run" >"$work/$run.log" 2>&1) ||
    { cat "$work/$run.log"; exit 1; }
  grep '^wrote' "$work/$run.log"
done
status=0
for name in r1 r2 wrist pose pose_refine; do
  a=$(sha256sum "$work/a/$name.onnx" | cut -d' ' -f1)
  b=$(sha256sum "$work/b/$name.onnx" | cut -d' ' -f1)
  if [ "$a" = "$b" ]; then
    echo "$name.onnx: identical ($a)"
  else
    echo "$name.onnx: DIFFERENT ($a vs $b)"
    status=1
  fi
done
exit $status
