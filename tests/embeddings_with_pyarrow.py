"""External embeddings as a user with pyarrow would write them, and the windows Tipiano writes
from them checked frame by frame (run by tests/synth_cli.rs); and the windows' Stage-4 columns
checked against the captured motion: every joint of its frame, and the pianist's bones (each
bone's median length over the piece, computed here with numpy).

    python3 embeddings_with_pyarrow.py write DATASET OUT.parquet ramp|CONSTANT
    python3 embeddings_with_pyarrow.py check DATASET WINDOWS.parquet
    python3 embeddings_with_pyarrow.py pose DATASET WINDOWS.parquet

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


FINGERS = ["thumb", "index", "middle", "ring", "pinky"]
SEGMENTS = ["mcp", "pip", "dip", "tip"]
JOINTS = ["wrist"] + [f"{f}_{s}" for f in FINGERS for s in SEGMENTS]  # MANO order
BETWEEN = [4 * f + s + 1 for f in range(5) for s in range(3)]  # each finger's MCP, PIP, DIP
BONES = [(0 if s == 0 else 4 * f + s, 4 * f + s + 1) for f in range(5) for s in range(4)]


def check_pose(dataset, windows):
    n_frames = frames(dataset)
    table = pq.read_table(windows)
    piece = table.column("piece_id").to_pylist()
    hand = table.column("hand").to_numpy()
    window = table.column("window").to_numpy()
    t = table.column("t").to_numpy()
    joints = np.stack([table.column(f"j{j}_{a}").to_numpy() for j in BETWEEN for a in "xyz"], axis=1)
    bones = np.stack([table.column(f"bone_{b}").to_numpy() for b in range(20)], axis=1)
    captured = {}
    for p in n_frames:
        m = pq.read_table(f"{dataset}/motion/{p}.parquet")
        hands = np.array(m.column("hand").to_pylist())
        order = np.argsort(m.column("frame").to_numpy(), kind="stable")
        for h, name in enumerate(["L", "R"]):
            rows = order[hands[order] == name]
            xyz = np.stack([np.stack([m.column(f"{j}_{a}").to_numpy()[rows] for a in "xyz"], axis=1)
                            for j in JOINTS], axis=1)
            lengths = np.stack([np.linalg.norm(xyz[:, c] - xyz[:, a], axis=1) for a, c in BONES], axis=1)
            # The median as metrics::skeleton::hand_bones takes it: the upper middle value.
            captured[p, h] = (xyz.astype(np.float32), np.sort(lengths, axis=0)[len(lengths) // 2])
    for row in range(table.num_rows):
        xyz, pianist = captured[piece[row], hand[row]]
        n = n_frames[piece[row]]
        frame = min(starts(n)[window[row]] + t[row], n - 1)
        assert np.array_equal(joints[row], xyz[frame, BETWEEN].reshape(-1)), (piece[row], frame)
        assert np.abs(bones[row] - pianist).max() < 1e-6, (piece[row], bones[row], pianist)
    print(f"{table.num_rows} window rows carry their frame's joints and the pianist's bones")


if __name__ == "__main__":
    if sys.argv[1] == "write":
        write(*sys.argv[2:5])
    elif sys.argv[1] == "pose":
        check_pose(*sys.argv[2:4])
    else:
        check(*sys.argv[2:4])
