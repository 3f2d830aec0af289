"""External embeddings as a user with pyarrow would write them, and the windows Tipiano writes
from them checked frame by frame (run by tests/synth_cli.rs).

    python3 embeddings_with_pyarrow.py write DATASET OUT.parquet ramp|CONSTANT
    python3 embeddings_with_pyarrow.py check DATASET WINDOWS.parquet

`ramp`: e_j at frame f is f / 1000 + j; a number: every value is it. Four values a frame,
each piece's rows written last frame first (the order must not matter).
"""
import csv
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

WIDTH = 4
LEN, STRIDE = 480, 240  # synth/src/window.rs


def frames(dataset):
    with open(f"{dataset}/metadata.csv", newline="") as f:
        return {row["piece_id"]: int(row["n_frames"]) for row in csv.DictReader(f)}


def values(mode, frame):
    if mode == "ramp":
        return [frame / 1000 + j for j in range(WIDTH)]
    return [float(mode)] * WIDTH


def write(dataset, out, mode):
    ids, index, cols = [], [], [[] for _ in range(WIDTH)]
    for piece, n in frames(dataset).items():
        for f in reversed(range(n)):
            ids.append(piece)
            index.append(f)
            for j, v in enumerate(values(mode, f)):
                cols[j].append(v)
    table = pa.table({"piece_id": ids, "frame": pa.array(index, pa.int32()),
                      **{f"e{j}": pa.array(c, pa.float32()) for j, c in enumerate(cols)}})
    pq.write_table(table, out)


def starts(n):
    if n <= LEN:
        return [0]
    out = list(range(0, n - LEN + 1, STRIDE))
    if out[-1] != n - LEN:
        out.append(n - LEN)
    return out


def check(dataset, windows):
    n_frames = frames(dataset)
    table = pq.read_table(windows)
    meta = pq.read_metadata(windows).metadata
    assert b"(4 values a frame)" in meta[b"tipiano.embeddings"], meta
    ctx = [n for n in table.schema.names if n.startswith("ctx_")]
    assert len(ctx) == 12 + WIDTH, ctx
    piece = table.column("piece_id").to_pylist()
    window = table.column("window").to_numpy()
    t = table.column("t").to_numpy()
    got = np.stack([table.column(f"ctx_{12 + j}").to_numpy() for j in range(WIDTH)], axis=1)
    checked = 0
    for row in range(table.num_rows):
        n = n_frames[piece[row]]
        frame = min(starts(n)[window[row]] + t[row], n - 1)  # padding repeats the last frame
        want = np.array(values("ramp", frame), dtype=np.float32)
        assert np.array_equal(got[row], want), (piece[row], window[row], t[row], got[row], want)
        checked += 1
    print(f"{checked} window rows carry the embeddings of their frame")


if __name__ == "__main__":
    if sys.argv[1] == "write":
        write(*sys.argv[2:5])
    else:
        check(*sys.argv[2:4])
