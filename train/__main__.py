"""Trains the learned stages of Tipiano's cascade and exports them as ONNX with model cards.

    tipiano synth windows --dataset D --out windows.parquet
    python -m train --windows windows.parquet --dataset D --out trained/

Stage 2.1 (R1), Stage 2.2 (R2, FiLM on the MIDI context) and Stage 3 (the wrist) are trained
in turn, each on the previous one's guaranteed output, against the target motion the windows
file carries (the captured motion unless it says otherwise); then Stage 4.1 and 4.2. Same seed,
same machine, same weights. `--quick` runs the whole path on a few windows in about a minute.

--out is a new (or empty) folder: the shipped models/ are replaced only by a separate step
(train/README.md, "Replacing the shipped models"). --update retrains some --stages into a
folder that holds the others.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

PRESETS = {
    # What the shipped models are trained with on 2 CPU cores (README: "Training").
    "cpu": dict(d=64, layers=3, heads=4, channels=64, blocks=6, batch=16, crop=240,
                r1_epochs=4.0, r2_epochs=3.0, wrist_epochs=2.0, lr=1e-3, val_windows=512,
                # Stage 4 at half the width of (16, 32, 64): chosen on the validation split's
                # joint limits (train/README.md, "Ablations"), 0.03 mm behind there at the joints.
                pose_widths=(8, 16, 32), pose_blocks=2, pose_batch=8, pose_epochs=3.0,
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


# What deterministic cuBLAS needs (torch.use_deterministic_algorithms on CUDA): a fixed
# workspace, set before CUDA starts.
CUBLAS_DETERMINISTIC = (":4096:8", ":16:8")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--windows", required=True, type=Path, help="from `tipiano synth windows`")
    p.add_argument("--dataset", required=True, type=Path, help="the dataset the windows came from")
    p.add_argument("--out", required=True, type=Path,
                   help="a new (or empty) folder for the ONNX files and cards")
    p.add_argument("--update", action="store_true",
                   help="write into an --out that holds trained networks already (retraining "
                        "some --stages, the others kept)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--preset", choices=sorted(PRESETS), default="cpu",
                   help="cpu: the shipped models; large: the size ablation (peak RSS 4.77 GiB on "
                        "the default corpus, beyond the 4 GiB a command may take); paper: the "
                        "paper's sizes, for a GPU; quick: the whole path on a few windows")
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
    return p


def check_out(out: Path, update: bool) -> None:
    """--out: new or empty, unless --update asks to write into a folder of trained networks."""
    if not out.exists() or not any(out.iterdir()):
        return
    if not update:
        raise SystemExit(f"{out} exists and holds files: give a new folder (replacing the shipped "
                         "models/ is a step of its own, train/README.md), or --update to retrain "
                         "some --stages into it")
    if not (out / "training_log.jsonl").is_file():
        raise SystemExit(f"{out} holds no training_log.jsonl: --update writes only into a folder "
                         "this trainer wrote")


def deterministic_cuda(device: str) -> None:
    """Sets what deterministic cuBLAS needs before torch starts CUDA, or says why it cannot."""
    if not device.startswith("cuda"):
        return
    given = os.environ.get("CUBLAS_WORKSPACE_CONFIG")
    if given is None:
        os.environ["CUBLAS_WORKSPACE_CONFIG"] = CUBLAS_DETERMINISTIC[0]
    elif given not in CUBLAS_DETERMINISTIC:
        raise SystemExit(f"CUBLAS_WORKSPACE_CONFIG={given}: deterministic training on CUDA needs "
                         f"{' or '.join(CUBLAS_DETERMINISTIC)} (or leave it unset)")


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    if "2" in args.stages or "3" in args.stages:
        if not {"2", "3"} <= set(args.stages):
            raise SystemExit("--stages: Stage 3 is trained on Stage 2's output: give both or neither")
    check_out(args.out, args.update)
    deterministic_cuda(args.device)
    preset_name = "quick" if args.quick else args.preset
    preset = dict(PRESETS[preset_name])
    if args.pose_widths is not None:
        preset["pose_widths"] = args.pose_widths
    # torch (5 GB) only once the arguments are known: --help and a bad argument answer at once.
    from . import pipeline

    pipeline.run(args, preset_name, preset)


if __name__ == "__main__":
    main()
