"""The training run `python -m train` starts once its arguments are checked: every stage asked
for, trained in turn, exported with its card, and the prior copied beside them. Imports torch;
`train/__main__.py` does not, so that `--help` needs nothing but the standard library."""

from __future__ import annotations

import argparse
import gc
import json
import shutil
import sys
import time
from dataclasses import replace

import numpy as np
import pyarrow as pa
import torch

from . import data as windows_data
from . import export, fit
from .models import PoseNet, TipRefiner, WristNet


def run(args: argparse.Namespace, preset_name: str, preset: dict) -> None:
    """Trains what `args` asks for into `args.out` with `preset`'s sizes."""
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
    common = fit.FitOptions(epochs=0.0, batch=preset["batch"], lr=preset["lr"], rng=rng,
                            device=device, log=log, crop=preset["crop"])
    if "2" in args.stages or "3" in args.stages:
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
    common = replace(common, batch=preset["batch"])
    r1 = TipRefiner(fing, ctx, preset["d"], preset["layers"], preset["heads"], None)
    r1_fit = fit.train("r1", r1, fit.TipTask(prior_tips="stage1"), train, val,
                       replace(common, epochs=preset["r1_epochs"]))
    for w in (train, val):
        w.r1 = fit.predict_tips(r1, w, "stage1", device)

    r2 = TipRefiner(fing, ctx, preset["d"], preset["layers"], preset["heads"], args.r2_conditioning)
    r2_fit = fit.train("r2", r2, fit.TipTask(prior_tips="r1"), train, val,
                       replace(common, epochs=preset["r2_epochs"]))
    for w in (train, val):
        w.r2 = fit.predict_tips(r2, w, "r1", device)
    train.r1 = None  # R2's input is done with (the export checks R2 on validation windows)

    wrist = WristNet(fing, ctx, preset["channels"], preset["blocks"])
    wrist_fit = fit.train("wrist", wrist, fit.WristTask(), train, val,
                          replace(common, epochs=preset["wrist_epochs"]))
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
    common = replace(common, rng=rng)
    train, val = read_windows(args, preset, rng, windows_data.STAGE_4)
    fing, ctx = train.fingering.shape[-1], train.context.shape[-1]
    common = replace(common, batch=preset["pose_batch"])
    size = dict(widths=preset["pose_widths"], blocks=preset["pose_blocks"])
    pose = PoseNet(fing, ctx, conditioning="fingering", **size)
    pose_fit = fit.train("pose", pose, fit.PoseTask(), train, val,
                         replace(common, epochs=preset["pose_epochs"]))
    refine = PoseNet(fing, ctx, conditioning="context", **size)
    refine_fit = fit.train("refine", refine, fit.PoseTask(first=pose), train, val,
                           replace(common, epochs=preset["refine_epochs"]))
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
