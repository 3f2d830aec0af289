"""Trains the learned stages of Tipiano's cascade and exports them as ONNX with model cards.

    tipiano synth windows --dataset D --out windows.parquet
    python -m train --windows windows.parquet --dataset D --out models/

Stage 2.1 (R1), Stage 2.2 (R2, FiLM on the MIDI context) and Stage 3 (the wrist) are trained
in turn, each on the previous one's guaranteed output, against the target motion the windows
file carries (the captured motion unless it says otherwise). Same seed, same machine, same
weights. `--quick` runs the whole path on a few windows in about a minute.
"""

import argparse
import gc
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import torch

from . import data as windows_data
from . import export, fit
from .models import PoseNet, TipRefiner, WristNet

PRESETS = {
    # What the shipped models are trained with on 2 CPU cores (README: "Training").
    "cpu": dict(d=64, layers=3, heads=4, channels=64, blocks=6, batch=16, crop=240,
                r1_epochs=4.0, r2_epochs=3.0, wrist_epochs=2.0, lr=1e-3, val_windows=512,
                pose_widths=(16, 32, 64), pose_blocks=2, pose_batch=8, pose_epochs=3.0,
                refine_epochs=2.0),
    # The size ablation (README: "Training"): the paper's Transformer and CNN widths on the same
    # crops, with as many epochs as the 45-minute budget holds on 2 cores. Never shipped.
    "large": dict(d=128, layers=4, heads=8, channels=128, blocks=6, batch=16, crop=240,
                  r1_epochs=3.0, r2_epochs=2.0, wrist_epochs=2.0, lr=1e-3, val_windows=512,
                  pose_widths=(32, 64, 128), pose_blocks=2, pose_batch=8, pose_epochs=1.0,
                  refine_epochs=1.0),
    # The paper's sizes: for a GPU (--device cuda) or a long CPU run.
    "paper": dict(d=128, layers=4, heads=8, channels=128, blocks=6, batch=16, crop=None,
                  r1_epochs=4.0, r2_epochs=4.0, wrist_epochs=4.0, lr=5e-4, val_windows=2048,
                  pose_widths=(64, 128, 256), pose_blocks=2, pose_batch=8, pose_epochs=4.0,
                  refine_epochs=4.0),
    # The whole path on a few windows: checks, never ships.
    "quick": dict(d=32, layers=1, heads=4, channels=16, blocks=6, batch=8, crop=240,
                  r1_epochs=1.0, r2_epochs=1.0, wrist_epochs=1.0, lr=1e-3, val_windows=64,
                  pose_widths=(8, 16, 32), pose_blocks=1, pose_batch=8, pose_epochs=1.0,
                  refine_epochs=1.0, train_windows=256),
}


def stages(text):
    chosen = text.split(",")
    if not chosen or any(s not in ("2", "3", "4") for s in chosen):
        raise argparse.ArgumentTypeError(f"`{text}`: a comma-separated choice of 2, 3, 4")
    return chosen


def widths(text):
    try:
        chosen = tuple(int(w) for w in text.split(","))
    except ValueError:
        chosen = ()
    if len(chosen) != 3 or any(w < 1 for w in chosen):
        raise argparse.ArgumentTypeError(f"`{text}`: three positive channel counts, e.g. 8,16,32")
    return chosen


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--windows", required=True, type=Path, help="from `tipiano synth windows`")
    p.add_argument("--dataset", required=True, type=Path, help="the dataset the windows came from")
    p.add_argument("--out", required=True, type=Path, help="folder for the ONNX files and cards")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--preset", choices=sorted(PRESETS), default="cpu")
    p.add_argument("--quick", action="store_true", help="same as --preset quick")
    p.add_argument("--r2-conditioning", choices=["film", "concat"], default="film",
                   help="concat: the ablation (context concatenated to R2's input)")
    p.add_argument("--device", default="cpu", help="cpu, or cuda where there is a GPU")
    p.add_argument("--stages", default="2,3,4", type=stages,
                   help="which stages to train, of 2,3,4 (2 and 3 go together): the others' files "
                        "in --out are left as they are")
    p.add_argument("--pose-widths", type=widths,
                   help="Stage 4's UNet channels per level instead of the preset's (the width "
                        "ablation, README: \"Ablations\"); the card records them")
    args = p.parse_args(argv)
    preset_name = "quick" if args.quick else args.preset
    preset = dict(PRESETS[preset_name])
    if args.pose_widths is not None:
        preset["pose_widths"] = args.pose_widths

    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    rng = np.random.default_rng(args.seed)
    device = torch.device(args.device)
    started = time.time()

    args.out.mkdir(parents=True, exist_ok=True)
    log_path = args.out / "training_log.jsonl"
    log = open_log(log_path, args.stages)
    provenance = base_provenance(args, preset_name, preset)
    meta = json.loads((args.dataset / "dataset.json").read_text())
    if meta.get("source") is None:
        raise SystemExit("dataset.json has no source")
    common = dict(lr=preset["lr"], rng=rng, device=device, log=log, crop=preset["crop"])
    if "2" in args.stages or "3" in args.stages:
        if not {"2", "3"} <= set(args.stages):
            raise SystemExit("--stages: Stage 3 is trained on Stage 2's output: give both or neither")
        train_tips_and_wrist(args, preset, rng, device, common, provenance)
        gc.collect()
        pa.default_memory_pool().release_unused()
    if "4" in args.stages:
        train_pose(args, preset, device, common, provenance)
    log.close()
    for name in ("prior.parquet", "prior.json"):
        shutil.copyfile(args.dataset / name, args.out / name)
    print(f"wrote {args.out} in {time.time() - started:.0f} s (log: {log_path})", file=sys.stderr)


NETWORKS = {"2": ("r1", "r2"), "3": ("wrist",), "4": ("pose", "refine")}


def open_log(path, stages):
    """The log, keeping the rows of the networks this run does not train (`--stages`), so that
    the folder's log stays the record of every network in it."""
    retrained = {n for s in stages for n in NETWORKS[s]}
    kept = []
    if path.exists():
        kept = [line for line in path.read_text().splitlines()
                if line and json.loads(line)["network"] not in retrained]
    log = open(path, "w")
    for line in kept:
        log.write(line + "\n")
    return log


def read_windows(args, preset, rng, wanted):
    """The training windows (all, or the preset's sample) and the preset's sample of the
    validation windows, with the groups `wanted`, drawn with `rng`."""
    print(f"reading {args.windows}", file=sys.stderr)

    def choose(counts):
        keep = {}
        if "train_windows" in preset:
            keep["train"] = np.sort(rng.permutation(counts["train"])[: preset["train_windows"]])
        keep["val"] = np.sort(rng.permutation(counts["val"])[: preset["val_windows"]])
        return keep

    splits = windows_data.load(args.windows, wanted, choose)
    train, val = splits["train"], splits["val"]
    print(f"{len(train)} training windows, {len(val)} validation windows", file=sys.stderr)
    return train, val


def train_tips_and_wrist(args, preset, rng, device, common, provenance):
    """Stages 2.1, 2.2 and 3, each on the previous one's guaranteed output."""
    train, val = read_windows(args, preset, rng, windows_data.STAGES_2_3)
    fing, ctx = train.fingering.shape[-1], train.context.shape[-1]
    common = dict(common, batch=preset["batch"])
    r1 = TipRefiner(fing, ctx, preset["d"], preset["layers"], preset["heads"], None)
    r1_fit = fit.train("r1", r1, fit.TipTask(prior_tips="stage1"), train, val,
                       epochs=preset["r1_epochs"], **common)
    for w in (train, val):
        w.r1 = fit.predict_tips(r1, w, "stage1", device)

    r2 = TipRefiner(fing, ctx, preset["d"], preset["layers"], preset["heads"], args.r2_conditioning)
    r2_fit = fit.train("r2", r2, fit.TipTask(prior_tips="r1"), train, val,
                       epochs=preset["r2_epochs"], **common)
    for w in (train, val):
        w.r2 = fit.predict_tips(r2, w, "r1", device)
    train.r1 = None  # R2's input is done with (the export checks R2 on validation windows)

    wrist = WristNet(fing, ctx, preset["channels"], preset["blocks"])
    wrist_fit = fit.train("wrist", wrist, fit.WristTask(), train, val,
                          epochs=preset["wrist_epochs"], **common)
    provenance = dict(provenance, train_pieces=train.pieces, val_pieces=val.pieces)
    sample = fit.subset(val, np.arange(min(4, len(val))))
    export.export_all(args.out, provenance, sample, [
        ("r1", r1, r1_fit), ("r2", r2, r2_fit), ("wrist", wrist, wrist_fit)])


def train_pose(args, preset, device, common, provenance):
    """Stage 4.1 (the joints between the anchors, FiLM on the fingering) and Stage 4.2 (the
    MIDI-conditioned refinement of 4.1's joints)."""
    # Seeded on its own, so that `--stages 4` trains what the whole command trains.
    torch.manual_seed(args.seed)
    rng = np.random.default_rng([args.seed, 4])
    common = dict(common, rng=rng)
    train, val = read_windows(args, preset, rng, windows_data.STAGE_4)
    fing, ctx = train.fingering.shape[-1], train.context.shape[-1]
    common = dict(common, batch=preset["pose_batch"])
    size = dict(widths=preset["pose_widths"], blocks=preset["pose_blocks"])
    pose = PoseNet(fing, ctx, conditioning="fingering", **size)
    pose_fit = fit.train("pose", pose, fit.PoseTask(), train, val,
                         epochs=preset["pose_epochs"], **common)
    refine = PoseNet(fing, ctx, conditioning="context", **size)
    refine_fit = fit.train("refine", refine, fit.PoseTask(first=pose), train, val,
                           epochs=preset["refine_epochs"], **common)
    provenance = dict(provenance, train_pieces=train.pieces, val_pieces=val.pieces)
    # The hand Stage 4 is given when there is no captured motion (MIDI alone): the median
    # pianist of the training windows.
    default_bones = [round(float(b), 5) for b in np.median(train.bones[:, 0], axis=0)]
    sample = fit.subset(val, np.arange(min(4, len(val))))
    sample.pose41 = fit.predict_pose(pose, sample, device)
    export.export_all(args.out, provenance, sample, [
        ("pose", pose, pose_fit), ("pose_refine", refine, refine_fit)],
        extra={"default_bones_m": default_bones})


def base_provenance(args, preset_name, preset):
    kv = windows_data.windows_metadata(args.windows)
    return {
        "dataset": windows_data.dataset_name(args.dataset),
        "splits_csv_sha256": windows_data.sha256(args.dataset / "splits.csv"),
        "windows_sha256": windows_data.sha256(args.windows),
        "target": kv.get("tipiano.target", "unknown"),
        "fingering": kv.get("tipiano.fingering", "unknown"),
        # The context's values past the 12 notes-built ones (`synth windows --embeddings`).
        "embeddings": kv.get("tipiano.embeddings", "none"),
        "seed": args.seed,
        "preset": preset_name,
        "preset_values": {k: v for k, v in preset.items()},
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "device": args.device,
    }

if __name__ == "__main__":
    main()
