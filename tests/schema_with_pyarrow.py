"""Holds every table file a dataset holds to the contract `tipiano dataset schema --json`
prints, read back with pyarrow (CSV tables by their header): the columns in order, each of the
type the contract gives; a name with `<…>`, `{…}` or `…` stands for a family of columns.

Usage: python3 schema_with_pyarrow.py SCHEMA.json DATASET_DIR WINDOWS.parquet
(run by tests/cli.rs; prints the tables it checked, one a line)
"""

import csv
import glob
import json
import re
import sys

import pyarrow as pa
import pyarrow.parquet as pq

TYPES = {
    "utf8": lambda t: pa.types.is_string(t) or pa.types.is_large_string(t) or pa.types.is_string_view(t),
    "uint8": lambda t: t == pa.uint8(),
    "uint32": lambda t: t == pa.uint32(),
    "float32": lambda t: t == pa.float32(),
    "float64": lambda t: t == pa.float64(),
    "bool": lambda t: t == pa.bool_(),
}


def family(name):
    """A column name of the contract as a regular expression: `<joint>_x, _y, _z`,
    `s1_{f}_{x|y|z}`, `A0 … C8`, `e0 … e{D-1}` stand for their members."""
    if name == "<joint>_x, _y, _z":
        return r"[a-z]+(_[a-z]+)?_[xyz]"
    if name == "<stat>_<axis>":
        return r"(mean|std|p25|p50|p75)_[xyz]"
    if "…" in name:
        return r"[A-Za-z0-9#]+"
    return re.sub(r"\\\{[^}]*\\\}", "[A-Za-z0-9]+", re.escape(name))


def check_columns(where, names, types, specs):
    """`names` (with their `types`, None for CSV) are `specs` in order, a family taking a run."""
    i = 0
    for spec in specs:
        pattern = re.compile(family(spec["name"]) + r"\Z")
        start = i
        while i < len(names) and pattern.match(names[i]):
            if types is not None:
                ok = TYPES.get(spec["data_type"])
                assert ok is not None, f"{where}: the contract's type {spec['data_type']} is not Arrow's"
                assert ok(types[i]), f"{where}: {names[i]} is {types[i]}, the contract says {spec['data_type']}"
            i += 1
            if pattern.pattern == re.escape(spec["name"]) + r"\Z":
                break  # a single column
        assert i > start, f"{where}: no column {spec['name']} at column {start} ({names[start:start + 3]})"
    assert i == len(names), f"{where}: columns the contract does not name: {names[i:]}"


def main(schema_path, root, windows):
    schema = json.load(open(schema_path))
    checked = []
    for table, specs in schema.items():
        if table.startswith("embeddings"):
            continue  # a user's file, which Tipiano only reads
        if table.startswith("windows.parquet"):
            files = [windows]
        else:
            files = sorted(glob.glob(f"{root}/{table.replace('<piece>', '*')}"))[:2]
        for path in files:
            if path.endswith(".csv"):
                with open(path, newline="") as f:
                    names = next(csv.reader(f))
                check_columns(path, names, None, specs)
            else:
                s = pq.read_schema(path)
                check_columns(path, s.names, [f.type for f in s], specs)
        if files:
            checked.append(table)
    print("\n".join(checked))


if __name__ == "__main__":
    main(*sys.argv[1:4])
