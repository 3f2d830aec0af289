"""ONNX export of the trained networks, checked against PyTorch in ONNX Runtime, with a model
card (JSON) beside each file that Rust reads before it runs the model."""

import json

import numpy as np
import onnxruntime
import torch

from . import data as windows_data
from . import fit
from .contract import TIP_LIMIT, WIDTHS, WRIST_LIMIT
from .fit import tensor
from .models import POSITION_SCALE, RESIDUAL_SCALE

OPSET = 18
AGREEMENT = 1e-4  # metres: ONNX Runtime against PyTorch on a batch of validation windows

POSITIONS = (f"positions in metres, piano frame (X front-back, Y along the keyboard, Z up); "
             f"centred on the window's mean fingertip and divided by {POSITION_SCALE} m inside the graph")


def spec(name, width, unit, meaning):
    return {"name": name, "shape": ["batch", windows_data.LEN, width], "dtype": "float32",
            "unit": unit, "meaning": meaning}


POSE_POSITIONS = (f"positions in metres, piano frame (X front-back, Y along the keyboard, Z up); "
                  f"taken relative to the wrist frame by frame, a left hand mirrored in Y, and divided "
                  f"by {POSITION_SCALE} m inside the graph")
POSE_JOINT_NAMES = [f"{finger}_{joint}" for finger in ("thumb", "index", "middle", "ring", "pinky")
                    for joint in ("mcp", "pip", "dip")]


def io_of(name, fing, ctx):
    tips = spec("tips", 15, "metres", "fingertips thumb first (x, y, z each); " + POSITIONS)
    fingering = spec("fingering", fing, "mixed", "synth::features::fingering (names in `fingering_names`)")
    notes = WIDTHS["context"]  # the notes-built values; external embeddings follow them
    context = spec("context", ctx, "mixed", "synth::features::context (names in `context_names`)"
                   + (f", then {ctx - notes} values of external embeddings" if ctx > notes else ""))
    if name in ("pose", "pose_refine"):
        anchors = spec("anchors", 18, "metres", "the wrist, then the fingertips thumb first (x, y, z each), "
                       "Stage 3's, kept by Rust exactly; " + POSE_POSITIONS)
        bones = spec("bones", 20, "metres", "the pianist's bone lengths, the same in every frame "
                     "(metrics::skeleton::bones order: wrist to each MCP, then along each finger)")
        hand = spec("hand", 1, "sign", "-1 for the left hand, +1 for the right, every frame")
        joints = spec("joints", 45, "metres", "MCP, PIP and DIP of each finger, thumb first (x, y, z each), "
                      "in the piano frame: " + ", ".join(POSE_JOINT_NAMES))
        if name == "pose":
            return [anchors, bones, hand, fingering], [joints]
        given = dict(joints, name="given", meaning="Stage 4.1's joints, as it outputs them")
        return [anchors, bones, hand, fingering, context, given], [joints]
    if name == "wrist":
        base = spec("base", 3, "metres", "the wrist's base: centroid of the tips plus the prior's region offset")
        out = spec("residual", 3, "metres",
                   f"wrist residual over the base (last layer x {RESIDUAL_SCALE} m); Rust clamps it to "
                   f"+-{WRIST_LIMIT * 1000:.0f} mm")
        return [tips, fingering, context, base], [out]
    out = spec("residual", 15, "metres",
               f"fingertip residual over `tips` (last layer x {RESIDUAL_SCALE} m); Rust masks Y/Z while "
               f"pressing and clamps to +-{TIP_LIMIT * 1000:.0f} mm from Stage 1")
    if name == "r1":
        return [tips, fingering], [out]
    return [tips, fingering, context], [out]


def sample_inputs(name, model, sample):
    if name in ("pose", "pose_refine"):
        t = sample.valid.shape[1]
        anchors = np.concatenate([sample.wrist, sample.tips], axis=-1)
        common = [anchors, np.repeat(sample.bones, t, axis=1), np.repeat(sample.hand, t, axis=1),
                  sample.fingering]
        return common if name == "pose" else common + [sample.context, sample.pose41]
    if name == "wrist":
        tips = sample.r2
        base = tips.reshape(len(tips), -1, 5, 3).mean(axis=2) + sample.offset
        return [tips, sample.fingering, sample.context, base.astype(np.float32)]
    if name == "r1":
        return [sample.stage1, sample.fingering]
    return [sample.r1, sample.fingering, sample.context]


class Exported2(torch.nn.Module):
    """Exactly the card's inputs, in order, as named arguments: exporting the network itself
    turns its training-only argument (the crop offset) into a graph input, and `*args` would
    hide the count from the tracer."""

    def __init__(self, model):
        super().__init__()
        self.model = model

    def forward(self, tips, fingering):
        return self.model(tips, fingering)


class Exported3(Exported2):
    def forward(self, tips, fingering, context):
        return self.model(tips, fingering, context)


class Exported4(Exported2):
    def forward(self, tips, fingering, context, base):
        return self.model(tips, fingering, context, base)


class Exported6(Exported2):
    def forward(self, anchors, bones, hand, fingering, context, joints):
        return self.model(anchors, bones, hand, fingering, context, joints)


POSE_CENTRE = ("the wrist, frame by frame (a left hand mirrored in Y); each joint starts on the "
               "line from the wrist to its fingertip at its share of the finger's bone lengths"
               + " (Stage 4.2: at Stage 4.1's joint)")
POSE_LOSSES = (f"1000 * (lambda_pos * mean |dp| + lambda_vel * mean |dv|) over the 15 joints + "
               f"1000 * lambda_bone * mean |bone length - the pianist's| over the 20 bones + "
               f"lambda_bio * the limits' penalty (train/skeleton.py: flexion beyond the performer's "
               f"range in cosine, zig-zags, dorsal bends); lambda_pos 1, lambda_vel 2, lambda_bone "
               f"{fit.LAMBDA_BONE:g}, lambda_bio {fit.LAMBDA_BIO:g}; millimetres, valid frames only")


def export_one(out_dir, name, model, fitted, provenance, sample, extra=None):
    extra = extra or {}
    model = model.cpu().eval()

    fing, ctx = sample.fingering.shape[-1], sample.context.shape[-1]
    inputs_spec, outputs_spec = io_of(name, fing, ctx)
    arrays = [np.ascontiguousarray(a, dtype=np.float32) for a in sample_inputs(name, model, sample)]
    path = out_dir / f"{name}.onnx"
    torch.backends.mha.set_fastpath_enabled(False)
    exported = {2: Exported2, 3: Exported3, 4: Exported4, 6: Exported6}[len(inputs_spec)](model)
    torch.onnx.export(
        exported, tuple(tensor(a, "cpu") for a in arrays), str(path),
        input_names=[s["name"] for s in inputs_spec], output_names=[s["name"] for s in outputs_spec],
        dynamic_axes={s["name"]: {0: "batch"} for s in inputs_spec + outputs_spec},
        opset_version=OPSET, dynamo=False, external_data=False)
    with torch.no_grad():
        expected = model(*(tensor(a, "cpu") for a in arrays)).numpy()
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = session.run(None, {s["name"]: a for s, a in zip(inputs_spec, arrays, strict=False)})[0]
    difference = float(np.abs(got - expected).max())
    if not difference <= AGREEMENT:
        raise SystemExit(f"{path}: ONNX Runtime and PyTorch differ by {difference:g} (> {AGREEMENT:g})")
    card = {
        "model": name,
        "stage": {"r1": "2.1", "r2": "2.2", "wrist": "3", "pose": "4.1", "pose_refine": "4.2"}[name],
        "file": path.name,
        "sha256": windows_data.sha256(path),
        "opset": OPSET,
        "inputs": inputs_spec,
        "outputs": outputs_spec,
        "normalisation": {"position_scale_m": POSITION_SCALE, "residual_scale_m": RESIDUAL_SCALE,
                          "centre": POSE_CENTRE if name.startswith("pose")
                          else "mean over the window's frames and five fingertips of `tips`"},
        "architecture": {"class": type(model).__name__, "parameters": sum(p.numel() for p in model.parameters()),
                         **({"conditioning": model.conditioning} if hasattr(model, "conditioning") else {})},
        "losses": POSE_LOSSES if name.startswith("pose") else
                  "1000 * (lambda_pos * mean |dp| + lambda_vel * mean |dv|), lambda_pos 1, lambda_vel 2, "
                  "millimetres, valid frames only, after the guarantees",
        **extra,
        "training": {**provenance, **{k: v for k, v in fitted.items() if k != "history"},
                     "history": fitted["history"]},
        "onnx_check": {"max_abs_difference": difference, "tolerance": AGREEMENT, "windows": len(arrays[0]),
                       "onnxruntime": onnxruntime.__version__},
    }
    (out_dir / f"{name}.json").write_text(json.dumps(card, indent=2, sort_keys=True) + "\n")
    print(f"exported {path} ({card['architecture']['parameters']} parameters; ONNX Runtime within "
          f"{difference:.1e} of PyTorch)")


def export_all(out_dir, provenance, sample, trained, extra=None):
    for name, model, fitted in trained:
        export_one(out_dir, name, model, fitted, provenance, sample, extra)
