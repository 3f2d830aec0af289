"""What the trainer shares with Rust, read from `contract.json` beside this file.

Rust writes that file from its own constants (`synth::training::contract`: the windows' column
groups, the window length, the clamps of the geometric guarantees, the hand's joints and bones,
the joint limits) and a Rust test holds it equal to them, so nothing here is a copy that can
drift. Only the standard library is needed: `train.data` reads windows without torch.
"""

import json
from pathlib import Path
from typing import Final

_RAW: Final[dict] = json.loads((Path(__file__).parent / "contract.json").read_text())

TABLE: Final[str] = _RAW["table"]
WINDOW: Final[int] = _RAW["window"]
TIP_LIMIT: Final[float] = _RAW["tip_limit_m"]
WRIST_LIMIT: Final[float] = _RAW["wrist_limit_m"]
JOINTS: Final[int] = _RAW["joints"]
TIPS: Final[list[int]] = _RAW["tips"]
BONES: Final[list[tuple[int, int]]] = [(a, b) for a, b in _RAW["bones"]]
POSE_JOINTS: Final[list[int]] = _RAW["pose_joints"]
MIDDLE_MAX_DEG: Final[list[float]] = _RAW["limits"]["middle_max_deg"]
DISTAL_MAX_DEG: Final[list[float]] = _RAW["limits"]["distal_max_deg"]
# Each group of columns the trainer reads, by name; and the groups whose width the file decides.
COLUMNS: Final[dict[str, list[str]]] = _RAW["columns"]
PREFIXED: Final[dict[str, str]] = _RAW["prefixed"]
WIDTHS: Final[dict[str, int]] = _RAW["widths"]  # those groups' widths without embeddings
