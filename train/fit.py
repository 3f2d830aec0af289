"""The training loop: seeded batches of whole windows, AdamW, losses per epoch in a log."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, fields, replace
from typing import TextIO

import numpy as np
import torch

from . import guarantees, skeleton
from .data import Windows

LAMBDA_POS = 1.0
LAMBDA_VEL = 2.0  # the paper's lambda_vel: velocity errors are a few times smaller than position errors
LAMBDA_BONE = 1.0  # mm of bone-length error weigh as mm of position error
LAMBDA_BIO = 100.0  # a limit exceeded by 0.01 in cosine (about 3 degrees at 110) weighs as 1 mm


def subset(w, index):
    """The windows `index` of `w`, with the predictions already made for them."""
    out = replace(w, **{f.name: getattr(w, f.name)[index] for f in fields(w)
                        if f.name != "pieces" and getattr(w, f.name) is not None})
    for extra in ("r1", "r2"):
        if hasattr(w, extra):
            setattr(out, extra, getattr(w, extra)[index])
    return out


def tensor(a, device):
    return torch.from_numpy(np.ascontiguousarray(a)).to(device)


def position_loss(pred, target, valid, points):
    """lambda_pos * mean |dp| + lambda_vel * mean |d(dp)/dt| over valid frames, millimetres."""
    b, t, _ = pred.shape
    diff = (pred - target).reshape(b, t, points, 3)
    err = diff.norm(dim=-1)
    pos = (err * valid.unsqueeze(-1)).sum() / (valid.sum() * points).clamp(min=1)
    vel_valid = valid[:, 1:] * valid[:, :-1]
    verr = (diff[:, 1:] - diff[:, :-1]).norm(dim=-1)
    vel = (verr * vel_valid.unsqueeze(-1)).sum() / (vel_valid.sum() * points).clamp(min=1)
    return 1000.0 * (LAMBDA_POS * pos + LAMBDA_VEL * vel), 1000.0 * pos


def window_slice(w, name, index, frames, device):
    return tensor(getattr(w, name)[index][:, frames], device)


class TipTask:
    """A refiner over `prior_tips` (the Stage-1 tips for R1, R1's guaranteed output for R2)."""

    def __init__(self, prior_tips):
        self.prior_tips = prior_tips

    def loss(self, model, w, index, device, offset=0, length=None):
        frames = slice(offset, None if length is None else offset + length)
        get = lambda name: window_slice(w, name, index, frames, device)  # noqa: E731
        given = get(self.prior_tips)
        proposed = given + model(given, get("fingering"), get("context"), offset=offset)
        pred = guarantees.refine(get("stage1"), proposed, get("mask"))
        return position_loss(pred, get("tips"), get("valid"), 5)


class WristTask:
    """The wrist over its base, from R2's guaranteed tips."""

    def loss(self, model, w, index, device, offset=0, length=None):
        frames = slice(offset, None if length is None else offset + length)
        get = lambda name: window_slice(w, name, index, frames, device)  # noqa: E731
        tips = get("r2")
        base = guarantees.base_of(tips, get("offset"))
        residual = model(tips, get("fingering"), get("context"), base, offset=offset)
        pred = guarantees.wrist(base, residual)
        return position_loss(pred, get("wrist"), get("valid"), 1)


class PoseTask:
    """Stage 4: the 15 joints between the target's own wrist and fingertips (the anchors Stage
    3 gives at synthesis time); for Stage 4.1 from the line between them, for 4.2 from the
    joints 4.1 (`first`) gives on the same frames, as Rust runs both on the same window.

    4.1's joints are made batch by batch, not kept for every window: for the full corpus they
    were a gigabyte, which put training over its 4 GiB."""

    def __init__(self, first=None):
        self.first = first

    def loss(self, model, w, index, device, offset=0, length=None):
        frames = slice(offset, None if length is None else offset + length)
        get = lambda name: window_slice(w, name, index, frames, device)  # noqa: E731
        wrist, tips, valid = get("wrist"), get("tips"), get("valid")
        b, t = valid.shape
        bones = tensor(w.bones[index], device).expand(b, t, -1)
        hand = tensor(w.hand[index], device).expand(b, t, -1)
        anchors = torch.cat([wrist, tips], dim=-1)
        fingering = get("fingering")
        if self.first is not None:
            given = first_joints(self.first, anchors, bones, hand, fingering)
            pose = model(anchors, bones, hand, fingering, get("context"), given)
        else:
            pose = model(anchors, bones, hand, fingering)
        loss, pos = position_loss(pose, get("joints"), valid, 15)
        joints = skeleton.assemble(wrist, tips, pose)
        frames_valid = valid.sum().clamp(min=1)
        bone = ((skeleton.lengths(joints) - bones).abs().mean(-1) * valid).sum() / frames_valid
        bio = (skeleton.limit_penalty(joints, hand) * valid).sum() / frames_valid
        return loss + 1000.0 * LAMBDA_BONE * bone + LAMBDA_BIO * bio, pos


def first_joints(first, anchors, bones, hand, fingering):
    """Stage 4.1's joints, without gradient (4.1 is trained before 4.2 and stays as it is)."""
    was_training = first.training
    first.eval()
    with torch.no_grad():
        out = first(anchors, bones, hand, fingering)
    first.train(was_training)
    return out


def predict_pose(model, w, device, batch=32):
    """Stage 4.1's joints on every window of `w`, [N, 480, 45] (for the export's sample)."""
    out = np.empty(w.joints.shape, dtype=np.float32)
    for start in range(0, len(w), batch):
        index = np.arange(start, min(start + batch, len(w)))
        get = lambda name: tensor(getattr(w, name)[index], device)  # noqa: E731, B023 (used at once)
        t = w.valid.shape[1]
        anchors = torch.cat([get("wrist"), get("tips")], dim=-1)
        out[index] = first_joints(model, anchors, get("bones").expand(-1, t, -1),
                                  get("hand").expand(-1, t, -1), get("fingering")).cpu().numpy()
    return out


def evaluate(model, task, w, device, batch=64):
    model.eval()
    total, pos_total, n = 0.0, 0.0, 0
    with torch.no_grad():
        for start in range(0, len(w), batch):
            index = np.arange(start, min(start + batch, len(w)))
            loss, pos = task.loss(model, w, index, device)
            total += loss.item() * len(index)
            pos_total += pos.item() * len(index)
            n += len(index)
    model.train()
    return total / max(n, 1), pos_total / max(n, 1)


@dataclass(frozen=True)
class FitOptions:
    """How one network is trained ([`train`])."""

    epochs: float  # passes over the training windows (a fraction is a part of one)
    batch: int  # windows a step
    lr: float  # the one-cycle schedule's peak learning rate
    rng: np.random.Generator  # draws the order and the crops: the run's seeded generator
    device: torch.device
    log: TextIO  # one JSON line per epoch
    crop: int | None = None  # frames of each batch's random stretch; None: whole windows


def train(name: str, model: torch.nn.Module, task, train_w: Windows, val_w: Windows,
          options: FitOptions) -> dict:
    """Trains `model` for `options.epochs` passes over shuffled windows, each batch on one
    random `crop`-frame stretch of its windows (the whole window when None): attention over 240
    frames costs a seventh of 480 here. Validation runs on whole windows. Returns what the
    model card records of the fit."""
    epochs, batch, lr, rng = options.epochs, options.batch, options.lr, options.rng
    device, log, crop = options.device, options.log, options.crop
    model.to(device).train()
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=1e-4)
    steps_per_epoch = max(1, len(train_w) // batch)
    total_steps = max(1, int(round(epochs * steps_per_epoch)))
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=total_steps, pct_start=0.1)
    started = time.time()
    history = []
    step, epoch = 0, 0
    while step < total_steps:
        order = rng.permutation(len(train_w))
        running, count = 0.0, 0
        for b in range(steps_per_epoch):
            if step >= total_steps:
                break
            index = np.sort(order[b * batch:(b + 1) * batch])
            if crop is None:
                loss, _ = task.loss(model, train_w, index, device)
            else:
                offset = int(rng.integers(0, train_w.valid.shape[1] - crop + 1))
                loss, _ = task.loss(model, train_w, index, device, offset, crop)
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            sched.step()
            running += loss.item()
            count += 1
            step += 1
            if step % 10 == 0 or step == total_steps:
                done = step / total_steps
                bar = "#" * int(30 * done)
                eta = (time.time() - started) / done * (1 - done)
                print(f"\r{name:<6} [{bar:<30}] {step}/{total_steps} loss {running / count:7.3f}"
                      f"  eta {eta:5.0f} s", end="", file=sys.stderr, flush=True)
        epoch += 1
        val_loss, val_pos = evaluate(model, task, val_w, device, batch)
        row = {"network": name, "epoch": epoch, "steps": step, "train_loss": running / max(count, 1),
               "val_loss": val_loss, "val_position_mm": val_pos,
               "seconds": round(time.time() - started, 1)}
        history.append(row)
        log.write(json.dumps(row) + "\n")
        log.flush()
    print(f"\r{name:<6} done in {time.time() - started:.0f} s: train {history[-1]['train_loss']:.3f}, "
          f"val {history[-1]['val_loss']:.3f} (val position {history[-1]['val_position_mm']:.2f} mm)"
          + " " * 10, file=sys.stderr)
    model.eval()
    return {"epochs": epochs, "steps": step, "batch": batch, "lr": lr, "crop": crop, "history": history,
            "final_train_loss": history[-1]["train_loss"], "final_val_loss": history[-1]["val_loss"],
            "seconds": round(time.time() - started, 1)}


def predict_tips(model, w, prior_tips, device, batch=64):
    """The guaranteed output of a trained refiner on every window of `w`."""
    model.eval()
    out = np.empty_like(w.stage1)
    with torch.no_grad():
        for start in range(0, len(w), batch):
            index = np.arange(start, min(start + batch, len(w)))
            s1 = tensor(w.stage1[index], device)
            given = tensor(getattr(w, prior_tips)[index], device)
            proposed = given + model(given, tensor(w.fingering[index], device),
                                     tensor(w.context[index], device))
            out[index] = guarantees.refine(s1, proposed, tensor(w.mask[index], device)).cpu().numpy()
    return out
