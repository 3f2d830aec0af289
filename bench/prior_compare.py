"""Compares prior.parquet's measured entries with bench/prior_pandas.py's JSON output: the same
entries, the same n, every statistic within float32 rounding. Exit 1 naming the first
difference.

Usage: python3 prior_compare.py PRIOR.parquet PANDAS.json
"""
import json
import sys

import pyarrow.parquet as pq

STATS = [f"{s}_{a}" for s in ("mean", "std", "p25", "p50", "p75") for a in "xyz"]


def main(parquet, pandas_json):
    ours = {(r["hand"], r["finger"], r["key"]): r
            for r in pq.read_table(parquet).to_pylist() if r["basis"] == "measured"}
    theirs = {(r["hand"], r["finger"], r["key"]): r for r in json.load(open(pandas_json))["entries"]}
    if ours.keys() != theirs.keys():
        sys.exit(f"entries differ: {sorted(ours.keys() ^ theirs.keys())[:5]}")
    for k, r in ours.items():
        p = theirs[k]
        if r["n"] != p["n"]:
            sys.exit(f"{k}: n {r['n']} vs pandas {p['n']}")
        for s in STATS:
            if abs(r[s] - p[s]) > 1e-6:
                sys.exit(f"{k} {s}: {r[s]} vs pandas {p[s]}")
    print(f"agree: {len(ours)} measured entries, n and {len(STATS)} statistics each")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
