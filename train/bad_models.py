"""Deliberately bad networks for the Rust tests of the guarantees (tests/fixtures/models/):

    python -m train.bad_models tests/fixtures/models

- `huge/`: every network proposes a residual of +0.5 m on every axis, far beyond the clamps,
  with Y and Z moves for pressing fingers that the masking must take away;
- `nan/`: R2 returns NaN (R1 and the wrist are the huge ones);
- `renamed/`: R1's graph calls its first input `positions` while its card says `tips`.

Built with the onnx package alone (no torch), so CI's venv could rebuild them.
"""

import json
import sys
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper

LEN = 480
WIDTHS = {"tips": 15, "fingering": 20, "context": 12, "base": 3}
INPUTS = {"r1": ["tips", "fingering"], "r2": ["tips", "fingering", "context"],
          "wrist": ["tips", "fingering", "context", "base"]}
OUTPUT = {"r1": 15, "r2": 15, "wrist": 3}


def graph(name, value, first_input="tips"):
    """residual = value everywhere, shaped [batch, 480, width] after the first input."""
    names = [first_input] + INPUTS[name][1:]
    inputs = [helper.make_tensor_value_info(n, TensorProto.FLOAT, ["batch", LEN, WIDTHS[k]])
              for n, k in zip(names, INPUTS[name])]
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
    g = helper.make_graph(nodes, f"bad_{name}", inputs, [output])
    model = helper.make_model(g, opset_imports=[helper.make_opsetid("", 18)], producer_name="tipiano bad_models")
    model.ir_version = 9
    onnx.checker.check_model(model)
    return model


def card(name, why):
    return {
        "model": name,
        "file": f"{name}.onnx",
        "inputs": [{"name": k, "shape": ["batch", LEN, WIDTHS[k]], "dtype": "float32"} for k in INPUTS[name]],
        "outputs": [{"name": "residual", "shape": ["batch", LEN, OUTPUT[name]], "dtype": "float32"}],
        "training": {"dataset": "none: a test fixture", "train_pieces": [], "val_pieces": [], "seed": 0},
        "note": why,
    }


def write(folder, name, model, why):
    folder.mkdir(parents=True, exist_ok=True)
    onnx.save(model, folder / f"{name}.onnx")
    (folder / f"{name}.json").write_text(json.dumps(card(name, why), indent=2) + "\n")


def main(out):
    out = Path(out)
    huge = "proposes +0.5 m on every axis: the clamps and the masking must hold"
    for name in INPUTS:
        write(out / "huge", name, graph(name, 0.5), huge)
    write(out / "nan", "r1", graph("r1", 0.5), huge)
    write(out / "nan", "r2", graph("r2", float(np.nan)), "returns NaN: synth must refuse it, naming the file")
    write(out / "nan", "wrist", graph("wrist", 0.5), huge)
    write(out / "renamed", "r1", graph("r1", 0.0, first_input="positions"),
          "the graph's first input is `positions`, the card says `tips`")
    write(out / "renamed", "r2", graph("r2", 0.0), "fine")
    write(out / "renamed", "wrist", graph("wrist", 0.0), "fine")


if __name__ == "__main__":
    main(sys.argv[1])
