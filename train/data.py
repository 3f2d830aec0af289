"""The windows file `tipiano synth windows` writes, as arrays of whole windows. Needs numpy and
pyarrow only (not torch): CI reads a file Rust wrote with it."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from . import contract

LEN = contract.WINDOW  # frames per window
POSE_JOINTS = contract.POSE_JOINTS  # the 15 joints between the wrist and the fingertips
# What each stage's training reads: the file holds them all, memory holds only these.
STAGES_2_3 = ("stage1", "mask", "fingering", "context", "offset", "tips", "wrist")
STAGE_4 = ("fingering", "context", "tips", "wrist", "joints", "bones", "hand")
# Constant over a piece and hand, so kept once a window ([N, 1, width]).
PER_WINDOW = ("bones", "hand")


@dataclass
class Windows:
    """One split's windows: each array read is [N, 480, width] float32 ([N, 1, width] for
    PER_WINDOW), the others None."""

    valid: np.ndarray
    pieces: list[str]
    stage1: np.ndarray | None = None
    mask: np.ndarray | None = None
    fingering: np.ndarray | None = None
    context: np.ndarray | None = None
    offset: np.ndarray | None = None
    tips: np.ndarray | None = None
    wrist: np.ndarray | None = None
    joints: np.ndarray | None = None
    bones: np.ndarray | None = None
    hand: np.ndarray | None = None

    def __len__(self) -> int:
        return self.valid.shape[0]


Choose = Callable[[dict[str, int]], dict[str, np.ndarray | None]]


def load(path: Path | str, wanted: tuple[str, ...] = STAGES_2_3,
         choose: Choose | None = None) -> dict[str, Windows]:
    """{"train": Windows, "val": Windows} from the Parquet file at `path`, with the groups
    `wanted`. `choose`, given each split's number of windows, may return the (sorted) windows
    to keep of each, None for all: only those are held, so that a sample of the validation
    split costs no more memory than itself."""
    kv = windows_metadata(path)
    if kv.get("tipiano.table") != contract.TABLE:
        raise SystemExit(f"{path}: not a windows file of `tipiano synth windows`")
    schema = pq.read_schema(path)
    every = dict(contract.COLUMNS)
    for group, prefix in contract.PREFIXED.items():
        width = len([n for n in schema.names if n.startswith(prefix)])
        every[group] = [f"{prefix}{i}" for i in range(width)]
    groups = {g: every[g] for g in wanted}
    missing = [c for cols in groups.values() for c in cols if c not in schema.names]
    if missing:
        raise SystemExit(f"{path}: no column {missing[0]} (written by an older `tipiano synth "
                         "windows`? write it again)")
    file = pq.ParquetFile(path)
    split = strings(file, "split")
    if len(split) % LEN:
        raise SystemExit(f"{path}: {len(split)} rows are not whole windows of {LEN}")
    # Rust writes the training pieces first, then the validation pieces: two runs of rows.
    ranges = {}
    for which in ("train", "val"):
        rows = np.flatnonzero(split == which)
        if len(rows) % LEN or (len(rows) and rows[-1] - rows[0] + 1 != len(rows)):
            raise SystemExit(f"{path}: the {which} rows are not whole, consecutive windows")
        ranges[which] = slice(rows[0], rows[-1] + 1) if len(rows) else slice(0, 0)
    del split
    counts = {which: (rows.stop - rows.start) // LEN for which, rows in ranges.items()}
    chosen = (choose or (lambda _: {}))(counts)
    keep = {which: chosen.get(which) if chosen.get(which) is not None else np.arange(n)
            for which, n in counts.items()}

    def windows_of(column, which):
        """The kept windows' rows of `column`, [windows, 480]."""
        return column[ranges[which]].reshape(-1, LEN)[keep[which]]

    out = {}
    arrays = {which: {} for which in ranges}
    for group, cols in groups.items():
        for which in ranges:
            rows = len(keep[which]) * (1 if group in PER_WINDOW else LEN)
            arrays[which][group] = np.empty((rows, len(cols)), dtype=np.float32)
        for i, c in enumerate(cols):
            column = file.read(columns=[c]).column(c).to_numpy()
            if c == "hand":  # 0 left, 1 right -> the mirror sign the pose network takes
                column = np.where(column == 0, -1.0, 1.0).astype(np.float32)
            for which in ranges:
                # A per-window group keeps each window's first row.
                kept = windows_of(column, which)
                arrays[which][group][:, i] = (kept[:, 0] if group in PER_WINDOW else kept).reshape(-1)
    pieces = strings(file, "piece_id")
    valid = file.read(columns=["valid"]).column("valid").to_numpy(zero_copy_only=False)
    for which, rows in ranges.items():
        shaped = {g: a.reshape(-1, 1 if g in PER_WINDOW else LEN, a.shape[-1])
                  for g, a in arrays[which].items()}
        # The split's pieces, all of them: what the networks were shown or validated against.
        out[which] = Windows(valid=windows_of(valid, which).astype(np.float32),
                             pieces=sorted(set(pieces[rows])), **shaped)
    for group in groups:
        if not np.isfinite(getattr(out["train"], group)).all():
            raise SystemExit(f"{path}: non-finite values in the training {group}")
    # Arrow keeps freed column buffers for reuse; nothing more is read, so give them back.
    pa.default_memory_pool().release_unused()
    return out


def strings(file: pq.ParquetFile, name: str) -> np.ndarray:
    """A string column as a numpy array of its few distinct values, indexed per row: the full
    corpus has 7.2 million rows, and one Python string per row cost a gigabyte of memory."""
    column = file.read(columns=[name]).column(name).combine_chunks().dictionary_encode()
    values = np.array(column.dictionary.to_pylist(), dtype=object)
    return values[column.indices.to_numpy()]


def windows_metadata(path: Path | str) -> dict[str, str]:
    """The file's key-value metadata: table, schema version, target, fingering."""
    raw = pq.ParquetFile(path).metadata.metadata or {}
    return {k.decode(): v.decode() for k, v in raw.items() if k != b"ARROW:schema"}


def sha256(path: Path | str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def dataset_name(dataset: Path | str) -> str:
    return json.loads((Path(dataset) / "dataset.json").read_text())["name"]
