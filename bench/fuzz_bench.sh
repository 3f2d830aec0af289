#!/usr/bin/env bash
# The long fuzzing runs (CI runs 10 000 inputs per reader, fuzz/tests/burst.rs): every reader of
# untrusted bytes for INPUTS seeded mutations of the fixtures (default 1 000 000), with the
# peak memory of the whole run. Any input that panics or takes over a second is written to
# fuzz-crash-TARGET-K.bin in the current folder and the script exits 1.
#
#   bench/fuzz_bench.sh [INPUTS] [SEED]
#
# Built with the dev profile on purpose: its overflow checks make an arithmetic overflow a
# finding (a release build would wrap it into a silently wrong value); the libraries still run
# at opt-level 1 (Cargo.toml). A release build finds what this one cannot: polars checks a
# decoded frame's column lengths only under debug assertions (README, fuzzing row), so run a
# burst of `cargo build --release -p fuzz; target/release/fuzz --inputs 10000` as well.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
inputs=${1:-1000000}
seed=${2:-0}
cargo build -p fuzz --quiet --manifest-path "$here/../Cargo.toml"
/usr/bin/time -v "$here/../target/debug/fuzz" --inputs "$inputs" --seed "$seed" 2>"${TMPDIR:-/tmp}/fuzz-time.txt"
grep -E 'Maximum resident set size|Elapsed' "${TMPDIR:-/tmp}/fuzz-time.txt"
