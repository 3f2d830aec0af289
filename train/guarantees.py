"""The rules Rust enforces after every network (synth/src/guarantees.rs), mirrored so that
training optimises what inference will output. Rust never trusts these: it applies its own.
The clamps are Rust's own, read from the contract."""

import torch

from .contract import TIP_LIMIT, WRIST_LIMIT  # metres, per axis, from Stage 1 / the base


def refine(stage1, proposed, mask):
    """proposed tips [B, T, 15] -> kept within +-80 mm of Stage 1 per axis, Y and Z exactly
    Stage 1's while a finger presses (mask [B, T, 5])."""
    b, t, _ = stage1.shape
    delta = (proposed - stage1).clamp(-TIP_LIMIT, TIP_LIMIT).reshape(b, t, 5, 3)
    keep = torch.ones_like(delta)
    keep[..., 1:] = (1.0 - mask).unsqueeze(-1)
    return stage1 + (delta * keep).reshape(b, t, 15)


def wrist(base, residual):
    return base + residual.clamp(-WRIST_LIMIT, WRIST_LIMIT)


def base_of(tips, offset):
    """The wrist's base: centroid of the fingertips plus the prior's region offset."""
    b, t, _ = tips.shape
    return tips.reshape(b, t, 5, 3).mean(dim=2) + offset
