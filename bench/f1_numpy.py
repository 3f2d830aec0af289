"""Frame-level key-contact counts, the plain vectorised numpy way: the baseline that
`tipiano metrics f1` (key matching, frame level) is measured against, and must agree with
exactly on TP / FP / FN.

Same rules as the Rust code: the key under a fingertip is the key whose upward-facing mesh
triangle contains its XY position (edges included) at the greatest height; a tip presses it when
its z is strictly below the key colour's threshold; key k sounds in frame i when a note of k has
onset <= t_i < offset (t_i = i * den / num, with the same rounding of times to frames). All
geometry in float32, as in Rust.

Usage: python3 f1_numpy.py DATASET [--split test] [--thresholds WHITE_MM,BLACK_MM]
Prints one JSON line: {"tp": …, "fp": …, "fn": …, "pieces": …, "seconds": …}.
"""
import argparse
import csv
import json
import os
import time

import numpy as np
import pyarrow.parquet as pq

TIPS = ["thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip"]
BLACK_CLASSES = {1, 3, 6, 8, 10}
SLACK = np.float32(1e-9)
# The band of each key's Y range the triangle test still looks at, as Rust's BVH boxes are
# padded (BOX_PAD, metrics/src/contact.rs): a point on a key's side edge but one float32 step
# beyond it lies inside by the edge test's SLACK, and a prefilter on the exact range would
# drop it (sim-128 of the default corpus, frame 21694: y one step past C1's side).
PAD = np.float32(1e-5)


def read_mesh(folder):
    """Upward-facing triangles of the 88 key meshes (Y-up OBJ) in the piano frame."""
    tris, keys, white_tops = [], [], []
    for key in range(88):
        verts, faces = [], []
        with open(os.path.join(folder, f"{key}.obj")) as f:
            for line in f:
                w = line.split()
                if not w:
                    continue
                if w[0] == "v":
                    x, y, z = (float(c) for c in w[1:4])
                    verts.append((x, -z, y))
                elif w[0] == "f":
                    idx = [int(c.split("/")[0]) for c in w[1:]]
                    idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                    faces.extend((idx[0], idx[j], idx[j + 1]) for j in range(1, len(idx) - 1))
        v = np.array(verts, dtype=np.float32)
        t = v[np.array(faces)]
        n_z = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
        up = t[n_z > 0]
        tris.append(up)
        keys.extend([key] * len(up))
        if (key + 21) % 12 not in BLACK_CLASSES:
            white_tops.append(float(v[:, 2].max()))
    tris = np.concatenate(tris)
    # White key tops at z = 0, as the Rust reader normalises them (median of the white tops).
    white_tops.sort()
    tris[:, :, 2] += np.float32(-white_tops[len(white_tops) // 2])
    return tris, np.array(keys)


def keys_under(points, tris, tri_keys):
    """For each XY point, the key of the highest containing triangle, or -1."""
    best_key = np.full(len(points), -1, dtype=np.int64)
    best_z = np.full(len(points), -np.inf, dtype=np.float32)
    order = np.argsort(points[:, 1], kind="stable")
    ys = points[order, 1]
    for key in range(88):
        kt = tris[tri_keys == key]
        lo = np.searchsorted(ys, kt[:, :, 1].min() - PAD)
        hi = np.searchsorted(ys, kt[:, :, 1].max() + PAD, side="right")
        idx = order[lo:hi]
        if len(idx) == 0:
            continue
        p = points[idx]
        for a, b, c in kt:
            def edge(f, t):
                return (t[0] - f[0]) * (p[:, 1] - f[1]) - (t[1] - f[1]) * (p[:, 0] - f[0])
            wa, wb, wc = edge(b, c), edge(c, a), edge(a, b)
            inside = (wa >= -SLACK) & (wb >= -SLACK) & (wc >= -SLACK) & ((wa + wb + wc) > 0)
            z = (wa * a[2] + wb * b[2] + wc * c[2]) / (wa + wb + wc)
            better = inside & (z > best_z[idx])
            best_z[idx[better]] = z[better]
            best_key[idx[better]] = key
    return best_key


def frame_at_or_after(t, fps):
    exact = t * fps
    r = np.round(exact)
    return np.clip(np.where(np.abs(exact - r) < 1e-6, r, np.ceil(exact)), 0, None).astype(np.int64)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dataset")
    ap.add_argument("--split")
    ap.add_argument("--thresholds", default="-1.19,10.38")
    ap.add_argument("--per-piece", action="store_true", help="also print each piece's counts")
    args = ap.parse_args()
    start = time.perf_counter()
    root = args.dataset
    info = json.load(open(os.path.join(root, "dataset.json")))
    fps = info["fps"]["num"] / info["fps"]["den"]
    white_mm, black_mm = (float(x) for x in args.thresholds.split(","))
    thr_white, thr_black = np.float32(white_mm) / np.float32(1000), np.float32(black_mm) / np.float32(1000)
    highest = max(thr_white, thr_black)
    pieces = {r["piece_id"]: int(r["n_frames"]) for r in csv.DictReader(open(os.path.join(root, "metadata.csv")))}
    if args.split:
        chosen = {r["piece_id"] for r in csv.DictReader(open(os.path.join(root, "splits.csv"))) if r["split"] == args.split}
        pieces = {p: n for p, n in pieces.items() if p in chosen}
    mesh_dir = os.path.join(root, "piano")
    tris, tri_keys = read_mesh(mesh_dir)
    is_black = np.array([(k + 21) % 12 in BLACK_CLASSES for k in range(88)])
    notes = pq.read_table(os.path.join(root, "notes.parquet"), columns=["piece_id", "onset_s", "offset_s", "pitch"])
    note_piece = np.array(notes.column("piece_id").to_pylist())
    onset = notes.column("onset_s").to_numpy()
    offset = notes.column("offset_s").to_numpy()
    key = notes.column("pitch").to_numpy().astype(np.int64) - 21
    tp = fp = fn = 0
    for piece, n in pieces.items():
        columns = ["frame"] + [f"{t}_{a}" for t in TIPS for a in "xyz"]
        table = pq.read_table(os.path.join(root, "motion", f"{piece}.parquet"), columns=columns)
        xyz = np.stack([np.stack([table.column(f"{t}_{a}").to_numpy() for a in "xyz"], axis=1) for t in TIPS], axis=1)  # rows × 5 × 3
        frame = table.column("frame").to_numpy().astype(np.int64)
        pts = xyz.reshape(-1, 3).astype(np.float32)
        pts_frame = np.repeat(frame, 5)
        low = pts[:, 2] < highest
        k = np.full(len(pts), -1, dtype=np.int64)
        k[low] = keys_under(pts[low, :2], tris, tri_keys)
        hit = k >= 0
        thr = np.where(is_black[np.clip(k, 0, 87)], thr_black, thr_white)
        pressed = hit & (pts[:, 2] < thr)
        detected = np.zeros((n, 88), dtype=bool)
        detected[pts_frame[pressed], k[pressed]] = True
        sounding = np.zeros((n, 88), dtype=bool)
        mine = note_piece == piece
        a = np.minimum(frame_at_or_after(onset[mine], fps), n)
        b = np.minimum(frame_at_or_after(offset[mine], fps), n)
        for s, e, kk in zip(a, b, key[mine]):
            sounding[s:e, kk] = True
        counts = [int((detected & sounding).sum()), int((detected & ~sounding).sum()), int((~detected & sounding).sum())]
        if args.per_piece:
            print(json.dumps({"piece": piece, "tp": counts[0], "fp": counts[1], "fn": counts[2]}))
        tp, fp, fn = tp + counts[0], fp + counts[1], fn + counts[2]
    print(json.dumps({"tp": tp, "fp": fp, "fn": fn, "pieces": len(pieces), "seconds": time.perf_counter() - start}))


if __name__ == "__main__":
    main()
