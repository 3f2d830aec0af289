"""The windows file `tipiano synth windows` writes, as arrays of whole windows."""

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

LEN = 480  # frames per window: synth/src/window.rs writes them so


def names(prefix, count):
    return [f"{prefix}_{i}" for i in range(count)]


def tip_names(prefix):
    return [f"{prefix}_{f}_{a}" for f in range(1, 6) for a in "xyz"]


@dataclass
class Windows:
    """One split's windows: every array is [N, 480, width] float32."""

    stage1: np.ndarray
    mask: np.ndarray
    fingering: np.ndarray
    context: np.ndarray
    offset: np.ndarray
    tips: np.ndarray
    wrist: np.ndarray
    valid: np.ndarray
    pieces: list

    def __len__(self):
        return self.stage1.shape[0]


def load(path):
    """{"train": Windows, "val": Windows} from the Parquet file at `path`."""
    kv = windows_metadata(path)
    if kv.get("tipiano.table") != "windows":
        raise SystemExit(f"{path}: not a windows file of `tipiano synth windows`")
    schema = pq.read_schema(path)
    fing = len([n for n in schema.names if n.startswith("fing_")])
    ctx = len([n for n in schema.names if n.startswith("ctx_")])
    groups = {
        "stage1": tip_names("s1"),
        "mask": [f"mask_{f}" for f in range(1, 6)],
        "fingering": names("fing", fing),
        "context": names("ctx", ctx),
        "offset": [f"offset_{a}" for a in "xyz"],
        "tips": tip_names("tip"),
        "wrist": [f"wrist_{a}" for a in "xyz"],
    }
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
    out = {}
    arrays = {which: {} for which in ranges}
    for group, cols in groups.items():
        for which, rows in ranges.items():
            arrays[which][group] = np.empty((rows.stop - rows.start, len(cols)), dtype=np.float32)
        for i, c in enumerate(cols):
            column = file.read(columns=[c]).column(c).to_numpy()
            for which, rows in ranges.items():
                arrays[which][group][:, i] = column[rows]
    pieces = strings(file, "piece_id")
    valid = file.read(columns=["valid"]).column("valid").to_numpy(zero_copy_only=False)
    for which, rows in ranges.items():
        shaped = {g: a.reshape(-1, LEN, a.shape[-1]) for g, a in arrays[which].items()}
        out[which] = Windows(valid=valid[rows].astype(np.float32).reshape(-1, LEN),
                             pieces=sorted(set(pieces[rows])), **shaped)
    for group in ("stage1", "tips", "wrist", "fingering", "context", "offset"):
        if not np.isfinite(getattr(out["train"], group)).all():
            raise SystemExit(f"{path}: non-finite values in the training {group}")
    # Arrow keeps freed column buffers for reuse; nothing more is read, so give them back.
    pa.default_memory_pool().release_unused()
    return out


def strings(file, name):
    """A string column as a numpy array of its few distinct values, indexed per row: the full
    corpus has 7.2 million rows, and one Python string per row cost a gigabyte of memory."""
    column = file.read(columns=[name]).column(name).combine_chunks().dictionary_encode()
    values = np.array(column.dictionary.to_pylist(), dtype=object)
    return values[column.indices.to_numpy()]


def windows_metadata(path):
    """The file's key-value metadata: table, schema version, target, fingering."""
    raw = pq.ParquetFile(path).metadata.metadata or {}
    return {k.decode(): v.decode() for k, v in raw.items() if k != b"ARROW:schema"}


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def dataset_name(dataset):
    return json.loads((Path(dataset) / "dataset.json").read_text())["name"]
