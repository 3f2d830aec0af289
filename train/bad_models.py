"""Deliberately bad networks for the Rust tests of the guarantees (tests/fixtures/models/):

    python -m train.bad_models tests/fixtures/models

- `huge/`: every network proposes a residual of +0.5 m on every axis, far beyond the clamps,
  with Y and Z moves for pressing fingers that the masking must take away; Stage 4's two put
  every joint at (0.5, 0.5, 0.5) m, where no hand reaches: the anchors and bones must hold;
- `nan/`: R2 returns NaN (R1 and the wrist are the huge ones);
- `renamed/`: R1's graph calls its first input `positions` while its card says `tips`;
- `embedded/`: networks for a context of 12 + 4 values (external embeddings): R1 proposes
  nothing, R2 and the wrist propose 0.01 m times the mean of the 4 embedding values on every
  axis, so that a test can see the embeddings reach the networks, frame by frame.

Built with the onnx package alone (no torch), so CI's venv could rebuild them.
"""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper

from .contract import WIDTHS as GROUPS
from .contract import WINDOW as LEN

WIDTHS = {"tips": 15, "fingering": GROUPS["fingering"], "context": GROUPS["context"], "base": 3}
INPUTS = {"r1": ["tips", "fingering"], "r2": ["tips", "fingering", "context"],
          "wrist": ["tips", "fingering", "context", "base"]}
OUTPUT = {"r1": 15, "r2": 15, "wrist": 3}


def model_of(nodes, graph_name, inputs, output):
    """The checked opset-18 model of one graph, as every fixture here is made."""
    g = helper.make_graph(nodes, graph_name, inputs, [output])
    model = helper.make_model(g, opset_imports=[helper.make_opsetid("", 18)], producer_name="tipiano bad_models")
    model.ir_version = 9
    onnx.checker.check_model(model)
    return model


def graph(name, value, first_input="tips"):
    """residual = value everywhere, shaped [batch, 480, width] after the first input."""
    names = [first_input] + INPUTS[name][1:]
    inputs = [helper.make_tensor_value_info(n, TensorProto.FLOAT, ["batch", LEN, WIDTHS[k]])
              for n, k in zip(names, INPUTS[name], strict=False)]
    width = OUTPUT[name]
    output = helper.make_tensor_value_info("residual", TensorProto.FLOAT, ["batch", LEN, width])
    # Take the first `width` columns of the first input (tips: 15; base: wrist has tips first),
    # times zero, plus the constant: a [batch, 480, width] tensor whatever the batch.
    nodes = [
        helper.make_node("Constant", [], ["starts"], value=helper.make_tensor("s", TensorProto.INT64, [1], [0])),
        helper.make_node("Constant", [], ["ends"], value=helper.make_tensor("e", TensorProto.INT64, [1], [width])),
        helper.make_node("Constant", [], ["axes"], value=helper.make_tensor("a", TensorProto.INT64, [1], [2])),
        helper.make_node("Slice", [names[0], "starts", "ends", "axes"], ["picked"]),
        helper.make_node("Constant", [], ["zero"], value=helper.make_tensor("z", TensorProto.FLOAT, [], [0.0])),
        helper.make_node("Constant", [], ["value"], value=helper.make_tensor("v", TensorProto.FLOAT, [], [value])),
        helper.make_node("Mul", ["picked", "zero"], ["zeros"]),
        helper.make_node("Add", ["zeros", "value"], ["residual"]),
    ]
    return model_of(nodes, f"bad_{name}", inputs, output)


EMBEDDING = 4  # the embedded/ fixture's embedding width


def embedded_graph(name):
    """residual = 0.01 x the mean of context[..., 12:] on every output column (R1: zero)."""
    if name == "r1":
        return graph("r1", 0.0)
    widths = dict(WIDTHS, context=WIDTHS["context"] + EMBEDDING)
    inputs = [helper.make_tensor_value_info(k, TensorProto.FLOAT, ["batch", LEN, widths[k]])
              for k in INPUTS[name]]
    width = OUTPUT[name]
    output = helper.make_tensor_value_info("residual", TensorProto.FLOAT, ["batch", LEN, width])
    weights = np.full((EMBEDDING, width), 0.01 / EMBEDDING, dtype=np.float32)
    ints = lambda n, v: helper.make_node(  # noqa: E731
        "Constant", [], [n], value=helper.make_tensor(n, TensorProto.INT64, [1], [v]))
    nodes = [
        ints("starts", WIDTHS["context"]), ints("ends", WIDTHS["context"] + EMBEDDING), ints("axes", 2),
        helper.make_node("Slice", ["context", "starts", "ends", "axes"], ["embedding"]),
        helper.make_node("Constant", [], ["weights"], value=helper.make_tensor(
            "w", TensorProto.FLOAT, list(weights.shape), weights.flatten().tolist())),
        helper.make_node("MatMul", ["embedding", "weights"], ["residual"]),
    ]
    return model_of(nodes, f"embedded_{name}", inputs, output)


POSE_WIDTHS = {"anchors": 18, "bones": 20, "hand": 1, "fingering": 20, "context": 12, "given": 45}
POSE_INPUTS = {"pose": ["anchors", "bones", "hand", "fingering"],
               "pose_refine": ["anchors", "bones", "hand", "fingering", "context", "given"]}
# A hand of the adult means (corpus/src/anthropometry.rs), metres: what the cards of trained
# networks carry as their default hand.
DEFAULT_BONES = [0.028, 0.046, 0.0316, 0.0314, 0.087, 0.0398, 0.0224, 0.0198, 0.084, 0.0446, 0.0263, 0.0214,
                 0.08, 0.0414, 0.0257, 0.0213, 0.076, 0.0327, 0.0181, 0.0196]


def pose_graph(name, value):
    """joints = value everywhere: [batch, 480, 45] from the first column of `anchors`."""
    inputs = [helper.make_tensor_value_info(k, TensorProto.FLOAT, ["batch", LEN, POSE_WIDTHS[k]])
              for k in POSE_INPUTS[name]]
    output = helper.make_tensor_value_info("joints", TensorProto.FLOAT, ["batch", LEN, 45])
    ints = lambda n, v: helper.make_node(  # noqa: E731
        "Constant", [], [n], value=helper.make_tensor(n, TensorProto.INT64, [1], [v]))
    nodes = [
        ints("starts", 0), ints("ends", 1), ints("axes", 2),
        helper.make_node("Slice", ["anchors", "starts", "ends", "axes"], ["picked"]),
        helper.make_node("Constant", [], ["zero"], value=helper.make_tensor("z", TensorProto.FLOAT, [], [0.0])),
        helper.make_node("Constant", [], ["value"], value=helper.make_tensor(
            "v", TensorProto.FLOAT, [45], [value] * 45)),
        helper.make_node("Mul", ["picked", "zero"], ["zeros"]),
        helper.make_node("Add", ["zeros", "value"], ["joints"]),
    ]
    return model_of(nodes, f"bad_{name}", inputs, output)


# The cascade stage each network is, as its card records it (synth checks it on loading).
STAGES = {"r1": "2.1", "r2": "2.2", "wrist": "3", "pose": "4.1", "pose_refine": "4.2"}


def save(folder, name, model, card_fields):
    """The ONNX file and its card, which records the file's SHA-256 as synth checks it."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.onnx"
    onnx.save(model, path)
    sha256 = hashlib.sha256(path.read_bytes()).hexdigest()
    card_fields = dict(card_fields, sha256=sha256, stage=STAGES[name])
    (folder / f"{name}.json").write_text(json.dumps(card_fields, indent=2) + "\n")


def pose_card(name, why):
    return {
        "model": name,
        "file": f"{name}.onnx",
        "inputs": [{"name": k, "shape": ["batch", LEN, POSE_WIDTHS[k]], "dtype": "float32"}
                   for k in POSE_INPUTS[name]],
        "outputs": [{"name": "joints", "shape": ["batch", LEN, 45], "dtype": "float32"}],
        "training": {"dataset": "none: a test fixture", "train_pieces": [], "val_pieces": [], "seed": 0},
        "default_bones_m": DEFAULT_BONES,
        "note": why,
    }


def card(name, why, widths=WIDTHS):
    return {
        "model": name,
        "file": f"{name}.onnx",
        "inputs": [{"name": k, "shape": ["batch", LEN, widths[k]], "dtype": "float32"} for k in INPUTS[name]],
        "outputs": [{"name": "residual", "shape": ["batch", LEN, OUTPUT[name]], "dtype": "float32"}],
        "training": {"dataset": "none: a test fixture", "train_pieces": [], "val_pieces": [], "seed": 0},
        "note": why,
    }


def write(folder, name, model, why, widths=WIDTHS):
    save(folder, name, model, card(name, why, widths))


def main(out):
    out = Path(out)
    huge = "proposes +0.5 m on every axis: the clamps and the masking must hold"
    for name in INPUTS:
        write(out / "huge", name, graph(name, 0.5), huge)
    for name in POSE_INPUTS:
        why = "puts every joint at (0.5, 0.5, 0.5) m: the anchors and the bones must hold"
        save(out / "huge", name, pose_graph(name, 0.5), pose_card(name, why))
    write(out / "nan", "r1", graph("r1", 0.5), huge)
    write(out / "nan", "r2", graph("r2", float(np.nan)), "returns NaN: synth must refuse it, naming the file")
    write(out / "nan", "wrist", graph("wrist", 0.5), huge)
    write(out / "renamed", "r1", graph("r1", 0.0, first_input="positions"),
          "the graph's first input is `positions`, the card says `tips`")
    write(out / "renamed", "r2", graph("r2", 0.0), "fine")
    write(out / "renamed", "wrist", graph("wrist", 0.0), "fine")
    embedded = dict(WIDTHS, context=WIDTHS["context"] + EMBEDDING)
    for name in INPUTS:
        write(out / "embedded", name, embedded_graph(name),
              "0.01 m x the mean of the 4 embedding values (R1: nothing)", embedded)


if __name__ == "__main__":
    main(sys.argv[1])
