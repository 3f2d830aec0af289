"""Reads a Tipiano dataset with pyarrow alone and checks that every table arrives with
plain Arrow types, the schema metadata, and the values the Rust writer put there.

Usage: python3 read_with_pyarrow.py DATASET_DIR   (run by tests/pyarrow_interop.rs)
"""
import sys

import pyarrow as pa
import pyarrow.parquet as pq


def is_string(t):
    return pa.types.is_string(t) or pa.types.is_large_string(t) or pa.types.is_string_view(t)


def check_meta(path, name):
    """The file-level key-value metadata (not the Arrow schema's) carries table and version."""
    meta = pq.read_metadata(path).metadata or {}
    assert meta.get(b"tipiano.table") == name.encode(), meta
    assert meta.get(b"tipiano.schema_version") == b"1", meta


def main(root):
    notes = pq.read_table(f"{root}/notes.parquet")
    check_meta(f"{root}/notes.parquet", "notes")
    types = {f.name: f.type for f in notes.schema}
    assert types["note_id"] == pa.uint32(), types
    assert types["pitch"] == pa.uint8(), types
    assert types["onset_s"] == pa.float64(), types
    assert is_string(types["piece_id"]) and is_string(types["hand"]), types
    rows = notes.to_pylist()
    assert len(rows) == 8, len(rows)
    assert rows[1] == {"piece_id": "p1", "note_id": 1, "onset_s": 0.0, "offset_s": 0.45,
                       "pitch": 60, "velocity": 70, "hand": "R"}, rows[1]

    fingering = pq.read_table(f"{root}/fingering.parquet")
    check_meta(f"{root}/fingering.parquet", "fingering")
    assert fingering.schema.field("code").type == pa.uint8()
    assert fingering.column("code").to_pylist()[:4] == [5, 6, 7, 8]
    assert fingering.column("reviewer").null_count == 8

    motion = pq.read_table(f"{root}/motion/p1.parquet")
    check_meta(f"{root}/motion/p1.parquet", "motion")
    names = motion.schema.names
    assert names[:5] == ["frame", "hand", "wrist_x", "wrist_y", "wrist_z"], names[:5]
    assert names[-1] == "pinky_tip_z" and len(names) == 2 + 63, names
    assert all(motion.schema.field(n).type == pa.float32() for n in names[2:])
    assert motion.schema.field("frame").type == pa.uint32()
    assert motion.num_rows == 2 * 120
    assert motion.column("hand").to_pylist()[119:121] == ["L", "R"]
    tip = motion.column("index_tip_y").to_pylist()
    assert abs(tip[0] - (0.3 + 8 * 0.002)) < 1e-6 and abs(tip[120] - (0.55 + 8 * 0.002)) < 1e-6, tip[:2]
    print(f"pyarrow {pa.__version__}: notes, fingering and motion read with plain Arrow types")


if __name__ == "__main__":
    main(sys.argv[1])
