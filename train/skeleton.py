"""The skeleton terms of Stage 4's loss: bone lengths against the pianist's, and the joint
limits of metrics/src/skeleton.rs (those the simulated performer obeys,
corpus/src/performer/ik.rs) as smooth penalties that are zero within them."""

import math

import torch

from .contract import BONES, DISTAL_MAX_DEG, JOINTS, MIDDLE_MAX_DEG

# The knuckles, each the child of the wrist's bone to its finger (thumb first).
INDEX_MCP, MIDDLE_MCP, PINKY_MCP = (BONES[4 * f][1] for f in (1, 2, 4))


def lengths(joints):
    """joints [B, T, 21, 3] -> bone lengths [B, T, 20]."""
    parent = joints[:, :, [a for a, _ in BONES]]
    child = joints[:, :, [b for _, b in BONES]]
    return (child - parent).norm(dim=-1)


def _cos(a, b):
    return (a * b).sum(-1) / (a.norm(dim=-1) * b.norm(dim=-1)).clamp(min=1e-9)


def limit_penalty(joints, hand):
    """Per frame [B, T], the sum over fingers of how far each limit is exceeded: flexion beyond
    the range (in cosine), the two joints bending opposite ways (a zig-zag), and a middle joint
    bent towards the back of the hand while the finger points forwards — the three things
    metrics::skeleton::broken counts. `hand` [B, T, 1]: -1 left, +1 right."""
    middle_max = torch.tensor([math.cos(math.radians(d)) for d in MIDDLE_MAX_DEG])
    distal_max = torch.tensor([math.cos(math.radians(d)) for d in DISTAL_MAX_DEG])
    across = joints[:, :, PINKY_MCP] - joints[:, :, INDEX_MCP]
    across = across / across.norm(dim=-1, keepdim=True).clamp(min=1e-9)
    axis = -hand * across  # metrics::skeleton::flexion_axis: left +across, right -across
    long_axis = joints[:, :, MIDDLE_MCP] - joints[:, :, 0]
    total = torch.zeros(joints.shape[:2], dtype=joints.dtype, device=joints.device)
    for f in range(5):
        mcp, pip, dip, tip = (joints[:, :, 4 * f + s + 1] for s in range(4))
        proximal, middle, distal = pip - mcp, dip - pip, tip - dip
        total = total + torch.relu(middle_max[f] - _cos(proximal, middle))
        total = total + torch.relu(distal_max[f] - _cos(middle, distal))
        n1, n2 = torch.cross(proximal, middle, dim=-1), torch.cross(middle, distal, dim=-1)
        scale = proximal.norm(dim=-1) * middle.norm(dim=-1) ** 2 * distal.norm(dim=-1)
        total = total + torch.relu(-(n1 * n2).sum(-1) / scale.clamp(min=1e-12))
        forwards = (_cos(proximal, long_axis) > 0.5).to(joints.dtype).detach()
        bend = (n1 * axis).sum(-1) / (proximal.norm(dim=-1) * middle.norm(dim=-1)).clamp(min=1e-9)
        total = total + forwards * torch.relu(-bend)
    return total


def assemble(wrist, tips, pose):
    """[B, T, 21, 3] in MANO order from the wrist [B, T, 3], the tips [B, T, 15] and the 15
    joints between [B, T, 45]."""
    b, t, _ = wrist.shape
    tips = tips.reshape(b, t, 5, 3)
    pose = pose.reshape(b, t, 5, 3, 3)
    fingers = torch.cat([pose, tips.unsqueeze(3)], dim=3).reshape(b, t, 20, 3)
    out = torch.cat([wrist.unsqueeze(2), fingers], dim=2)
    assert out.shape[2] == JOINTS
    return out
