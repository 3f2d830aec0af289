"""The position prior's statistics with pandas: the side-by-side baseline of
`tipiano prior build`.

Same inputs as the Rust build (notes, the `best` fingering, the training split's captured
fingertips) and the same rules: a note holds its key over the frames sampled at or after its
onset and before its offset; per (hand, finger, key) the mean, sample std and linear-interpolated
quartiles of the pressing tip's x, y, z. Prints JSON: one row per measured entry (n >= 10),
and the seconds spent.

Usage: python3 prior_pandas.py DATASET [--truth]   (pandas, numpy, pyarrow)
"""
import json
import math
import sys
import time

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

FINGERS = ["thumb", "index", "middle", "ring", "pinky"]


def frame_at_or_after(t, fps):
    exact = t * fps
    rounded = np.round(exact)
    return np.where(np.abs(exact - rounded) < 1e-6, rounded, np.ceil(exact)).astype(np.int64)


def main(root, truth_only):
    started = time.perf_counter()
    info = json.load(open(f"{root}/dataset.json"))
    fps = info["fps"]["num"] / info["fps"]["den"]
    notes = pq.read_table(f"{root}/notes.parquet").to_pandas()
    if truth_only:
        fingering = pq.read_table(f"{root}/truth_fingering.parquet").to_pandas()
    else:
        # `best` as the Rust side reads it: human where reviewed, else the rule proposal,
        # else the truth.
        parts = []
        try:
            f = pq.read_table(f"{root}/fingering.parquet").to_pandas()
            rank = np.where((f.source == "human") & (f.review == "reviewed"), 0,
                            np.where(f.source.isin(["rule", "model"]), 1,
                                     np.where(f.source == "truth", 2, 9)))
            parts.append(f.assign(rank=rank)[rank < 9])
        except FileNotFoundError:
            pass
        try:
            t = pq.read_table(f"{root}/truth_fingering.parquet").to_pandas()
            parts.append(t.assign(rank=3))
        except FileNotFoundError:
            pass
        fingering = (pd.concat(parts).sort_values("rank")
                     .drop_duplicates(["piece_id", "note_id"], keep="first"))
    splits = pd.read_csv(f"{root}/splits.csv")
    train = splits[splits.split == "train"].piece_id.tolist()
    notes = notes.merge(fingering[["piece_id", "note_id", "code"]], on=["piece_id", "note_id"])
    notes = notes[(notes.code > 0) & notes.piece_id.isin(train)]
    meta = pd.read_csv(f"{root}/metadata.csv").set_index("piece_id")
    columns = ["frame", "hand"] + [f"{f}_tip_{a}" for f in FINGERS for a in "xyz"]
    samples = []
    for piece, group in notes.groupby("piece_id", sort=False):
        n_frames = int(meta.loc[piece, "n_frames"])
        motion = pq.read_table(f"{root}/motion/{piece}.parquet", columns=columns).to_pandas()
        tips = {}
        for hand in "LR":
            m = motion[motion.hand == hand].sort_values("frame")
            tips[hand] = m[columns[2:]].to_numpy(np.float32).reshape(-1, 5, 3)
        start = np.minimum(frame_at_or_after(group.onset_s.to_numpy(), fps), n_frames)
        end = np.minimum(frame_at_or_after(group.offset_s.to_numpy(), fps), n_frames)
        lengths = np.maximum(end - start, 0)
        frames = np.repeat(start, lengths) + (np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths))
        codes = np.repeat(group.code.to_numpy(), lengths)
        keys = np.repeat(group.pitch.to_numpy() - 21, lengths)
        hand = np.where(codes <= 5, "L", "R")
        finger = (codes - 1) % 5
        for h in "LR":
            sel = hand == h
            p = tips[h][frames[sel], finger[sel]]
            samples.append(pd.DataFrame({"hand": h, "finger": finger[sel] + 1, "key": keys[sel],
                                         "x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}))
    data = pd.concat(samples)
    grouped = data.groupby(["hand", "finger", "key"])
    stats = pd.concat({
        "n": grouped.size(),
        **{f"mean_{a}": grouped[a].mean() for a in "xyz"},
        **{f"std_{a}": grouped[a].std() for a in "xyz"},
        **{f"p{int(q * 100)}_{a}": grouped[a].quantile(q) for q in (0.25, 0.5, 0.75) for a in "xyz"},
    }, axis=1)
    stats = stats[stats.n >= 10].reset_index()
    seconds = time.perf_counter() - started
    rows = stats.to_dict(orient="records")
    for r in rows:
        for k, v in r.items():
            if isinstance(v, float) and math.isnan(v):
                r[k] = None
    print(json.dumps({"seconds": seconds, "entries": rows}))


if __name__ == "__main__":
    main(sys.argv[1], "--truth" in sys.argv[2:])
