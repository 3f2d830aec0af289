"""Reads a windows file `tipiano synth windows` wrote with the trainer's own reader
(`train.data.load`), without torch, and checks what the trainer would be handed: every group of
the contract, shaped [windows, 480, width], the counts Rust reported, the column names Rust
wrote and nothing else.

    python tests/train_reads_windows.py WINDOWS.parquet TRAIN_WINDOWS VAL_WINDOWS CONTEXT_WIDTH
"""

import sys
from pathlib import Path

import pyarrow.parquet as pq

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from train import contract, data  # noqa: E402 (the repository root is on the path only now)


def main() -> None:
    path, train_windows, val_windows, context_width = sys.argv[1], *map(int, sys.argv[2:5])
    wanted = tuple(dict.fromkeys(data.STAGES_2_3 + data.STAGE_4))
    splits = data.load(path, wanted)
    assert "torch" not in sys.modules, "reading windows imported torch"
    widths = {group: len(names) for group, names in contract.COLUMNS.items()}
    widths["fingering"] = contract.WIDTHS["fingering"]
    widths["context"] = context_width
    for which, expected in (("train", train_windows), ("val", val_windows)):
        w = splits[which]
        assert len(w) == expected, f"{which}: {len(w)} windows, Rust wrote {expected}"
        assert w.valid.shape == (expected, contract.WINDOW), w.valid.shape
        for group in wanted:
            frames = 1 if group in data.PER_WINDOW else contract.WINDOW
            shape = getattr(w, group).shape
            assert shape == (expected, frames, widths[group]), f"{which} {group}: {shape}"
        assert w.pieces, f"{which}: no pieces"
    # The file's columns are the six identifying ones and the contract's groups, no others.
    names = pq.read_schema(path).names
    known = {"piece_id", "split", "hand", "window", "t", "valid"}
    for group, columns in contract.COLUMNS.items():
        missing = [c for c in columns if c not in names]
        assert not missing, f"{group}: the file has no {missing}"
        known.update(columns)
    for prefix in contract.PREFIXED.values():
        known.update(n for n in names if n.startswith(prefix))
    unknown = [n for n in names if n not in known]
    assert not unknown, f"columns no group of the contract names: {unknown}"
    print(f"train.data read {train_windows} training and {val_windows} validation windows, "
          f"{len(names)} columns, without torch")


if __name__ == "__main__":
    main()
