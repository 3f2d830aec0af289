"""The networks of Stages 2 and 3, as the paper describes them in kind, sized for a CPU budget.

Every network takes positions in metres as Tipiano writes them and returns residuals in metres:
the normalisation lives inside the graph, so the exported ONNX file needs nothing but the raw
window from Rust. Positions are centred on the window's mean fingertip and divided by
POSITION_SCALE; residuals come out of the last layer multiplied by RESIDUAL_SCALE.

The geometric guarantees (hard Y/Z masking during presses, the +-80 mm and +-50 mm clamps) are
not part of any graph: Rust applies them after every network, whatever the weights. Training
applies the same rules (guarantees.py) so that the network learns what is left to it.
"""

import math

import torch
from torch import nn

from .contract import BONES, JOINTS, POSE_JOINTS, TIPS, WINDOW

POSITION_SCALE = 0.05  # metres: a hand spans a few of these
RESIDUAL_SCALE = 0.01  # metres: the last layer speaks in centimetres


def centre_of(tips):
    """The window's mean fingertip position, [B, 1, 3], from tips [B, T, 15]."""
    b, t, _ = tips.shape
    return tips.reshape(b, t, 5, 3).mean(dim=(1, 2)).unsqueeze(1)


def relative(tips, centre):
    b, t, _ = tips.shape
    return ((tips.reshape(b, t, 5, 3) - centre.unsqueeze(2)) / POSITION_SCALE).reshape(b, t, 15)


def sinusoids(t, d):
    """Fixed sinusoidal positions [1, T, d]; nothing learned depends on the window length."""
    position = torch.arange(t, dtype=torch.float32).unsqueeze(1)
    freq = torch.exp(torch.arange(0, d, 2, dtype=torch.float32) * (-math.log(10000.0) / d))
    pe = torch.zeros(t, d)
    pe[:, 0::2] = torch.sin(position * freq)
    pe[:, 1::2] = torch.cos(position * freq)
    return pe.unsqueeze(0)


class Film(nn.Module):
    """gamma, beta per frame from the MIDI context through a 2-layer MLP (the paper's FiLM)."""

    def __init__(self, context, d, hidden=64):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(context, hidden), nn.GELU(), nn.Linear(hidden, 2 * d))
        nn.init.zeros_(self.mlp[2].weight)
        nn.init.zeros_(self.mlp[2].bias)

    def forward(self, h, context):
        gamma, beta = self.mlp(context).chunk(2, dim=-1)
        return h * (1.0 + gamma) + beta


class Attention(nn.Module):
    """Plain matmul-softmax self-attention: nn.MultiheadAttention exports with the window length
    baked in, and tract runs this form (BUILD-NOTES.md)."""

    def __init__(self, d, heads):
        super().__init__()
        self.heads, self.dk = heads, d // heads
        self.qkv = nn.Linear(d, 3 * d)
        self.out = nn.Linear(d, d)

    def forward(self, x):
        b, t, d = x.shape
        q, k, v = self.qkv(x).reshape(b, t, 3, self.heads, self.dk).permute(2, 0, 3, 1, 4)
        w = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(self.dk), dim=-1)
        return self.out((w @ v).transpose(1, 2).reshape(b, t, d))


class EncoderLayer(nn.Module):
    def __init__(self, d, heads):
        super().__init__()
        self.norm1, self.norm2 = nn.LayerNorm(d), nn.LayerNorm(d)
        self.attention = Attention(d, heads)
        self.ff = nn.Sequential(nn.Linear(d, 2 * d), nn.GELU(), nn.Linear(2 * d, d))

    def forward(self, x):
        x = x + self.attention(self.norm1(x))
        return x + self.ff(self.norm2(x))


class TipRefiner(nn.Module):
    """Stage 2: fingertip residuals over the tips it is given (Stage 1's for R1, R1's for R2),
    a Transformer encoder conditioned on the fingering group. conditioning: None (R1), "film"
    (R2: the MIDI context through FiLM after every layer) or "concat" (the ablation: the context
    concatenated to the input)."""

    def __init__(self, fingering, context, d=64, layers=3, heads=4, conditioning=None):
        super().__init__()
        self.conditioning = conditioning
        width = 15 + fingering + (context if conditioning == "concat" else 0)
        self.stem = nn.Conv1d(width, d, kernel_size=5, padding=2)
        self.layers = nn.ModuleList(EncoderLayer(d, heads) for _ in range(layers))
        self.films = (
            nn.ModuleList(Film(context, d) for _ in range(layers)) if conditioning == "film" else None
        )
        self.register_buffer("positions", sinusoids(WINDOW, d), persistent=False)
        self.norm = nn.LayerNorm(d)
        self.head = nn.Linear(d, 15)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    def forward(self, tips, fingering, context=None, offset=0):
        """`offset`: where a training crop starts in its window, so that its frames get the
        positions they have in the whole window (inference: 0, the whole window)."""
        centre = centre_of(tips)
        parts = [relative(tips, centre), fingering]
        if self.conditioning == "concat":
            parts.append(context)
        x = torch.cat(parts, dim=-1)
        h = self.stem(x.transpose(1, 2)).transpose(1, 2)
        h = h + self.positions[:, offset:offset + h.shape[1]]
        for i, layer in enumerate(self.layers):
            h = layer(h)
            if self.films is not None:
                h = self.films[i](h, context)
        return self.head(self.norm(h)) * RESIDUAL_SCALE


class ResidualBlock(nn.Module):
    def __init__(self, channels, context, kernel=9):
        super().__init__()
        self.conv1 = nn.Conv1d(channels, channels, kernel, padding=kernel // 2)
        self.conv2 = nn.Conv1d(channels, channels, kernel, padding=kernel // 2)
        self.norm = nn.GroupNorm(1, channels)
        self.film = Film(context, channels)

    def forward(self, h, context):
        y = torch.relu(self.norm(self.conv1(h)))
        y = self.conv2(y).transpose(1, 2)
        y = self.film(y, context).transpose(1, 2)
        return torch.relu(h + y)


class WristNet(nn.Module):
    """Stage 3: the wrist's residual over its base (centroid of the refined fingertips plus the
    prior's region offset), a temporal CNN of residual blocks with FiLM on the MIDI context."""

    def __init__(self, fingering, context, channels=64, blocks=6, kernel=9):
        super().__init__()
        self.stem = nn.Conv1d(15 + fingering + 3, channels, kernel, padding=kernel // 2)
        self.blocks = nn.ModuleList(ResidualBlock(channels, context, kernel) for _ in range(blocks))
        self.head = nn.Conv1d(channels, 3, 1)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    def forward(self, tips, fingering, context, base, offset=0):
        centre = centre_of(tips)
        x = torch.cat([relative(tips, centre), fingering, (base - centre) / POSITION_SCALE], dim=-1)
        h = self.stem(x.transpose(1, 2))
        for block in self.blocks:
            h = block(h, context)
        return self.head(h).transpose(1, 2) * RESIDUAL_SCALE


# Stage 4: the hand between its anchors ------------------------------------------------------

# JOINTS, BONES (parent first, metrics::skeleton::bones order: wrist to each finger's MCP,
# then MCP-PIP, PIP-DIP, DIP-tip) and TIPS come from the contract.
# Neighbouring knuckles, thumb to pinky: the palm holds them together (the paper's extra edges).
KNUCKLE_EDGES = [(1, 5), (5, 9), (9, 13), (13, 17)]


def partitions():
    """ST-GCN's spatial configuration partitioning over neighbours at hop distance <= 1, the
    wrist as the centre: [3, 21, 21] for the root (itself and neighbours as far from the wrist),
    the centripetal and the centrifugal neighbours, normalised by each joint's degree so that
    a joint's update is a mean over its neighbourhood (Yan et al. 2018, section 3.3)."""
    edges = BONES + KNUCKLE_EDGES
    adjacency = torch.eye(JOINTS)
    for a, b in edges:
        adjacency[a, b] = adjacency[b, a] = 1.0
    # Hop distance from the wrist along the bones.
    hops = [0] * JOINTS
    for parent, child in BONES:
        hops[child] = hops[parent] + 1
    degree = adjacency.sum(dim=0)
    parts = torch.zeros(3, JOINTS, JOINTS)
    for i in range(JOINTS):  # the joint updated
        for j in range(JOINTS):  # its neighbour
            if adjacency[j, i] == 0:
                continue
            k = 0 if hops[j] == hops[i] else (1 if hops[j] < hops[i] else 2)
            parts[k, j, i] = 1.0 / degree[i]
    return parts


class GraphConv(nn.Module):
    """x [B, C, T, V] -> sum over partitions k of (W_k x) A_k."""

    def __init__(self, c_in, c_out):
        super().__init__()
        self.register_buffer("parts", partitions(), persistent=False)
        self.conv = nn.Conv2d(c_in, 3 * c_out, 1)
        self.c_out = c_out

    def forward(self, x):
        b, _, t, v = x.shape
        y = self.conv(x).reshape(b, 3, self.c_out, t, v)
        return y[:, 0] @ self.parts[0] + y[:, 1] @ self.parts[1] + y[:, 2] @ self.parts[2]


class GraphFilm(nn.Module):
    """FiLM over [B, C, T, V] from a per-frame condition [B, T', width] pooled to T frames."""

    def __init__(self, width, channels, hidden=32):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(width, hidden), nn.GELU(), nn.Linear(hidden, 2 * channels))
        nn.init.zeros_(self.mlp[2].weight)
        nn.init.zeros_(self.mlp[2].bias)

    def forward(self, h, condition):
        gamma, beta = self.mlp(condition).transpose(1, 2).unsqueeze(-1).chunk(2, dim=1)
        return h * (1.0 + gamma) + beta


class StBlock(nn.Module):
    """A spatial graph convolution, then a temporal convolution (kernel 9) per joint, FiLM on
    the condition, and a residual connection (ST-GCN's unit, with FiLM added)."""

    def __init__(self, channels, condition, kernel=9):
        super().__init__()
        self.graph = GraphConv(channels, channels)
        self.norm1 = nn.GroupNorm(1, channels)
        self.temporal = nn.Conv2d(channels, channels, (kernel, 1), padding=(kernel // 2, 0))
        self.norm2 = nn.GroupNorm(1, channels)
        self.film = GraphFilm(condition, channels)

    def forward(self, h, condition):
        y = torch.relu(self.norm1(self.graph(h)))
        y = self.film(self.norm2(self.temporal(y)), condition)
        return torch.relu(h + y)


def pooled(condition, factor):
    """[B, T, W] averaged over `factor` frames: the condition at a coarser level's rate."""
    if factor == 1:
        return condition
    return nn.functional.avg_pool1d(condition.transpose(1, 2), factor).transpose(1, 2)


class PoseNet(nn.Module):
    """Stage 4: the 15 joints between the wrist and the fingertips (the anchors), a UNet of
    spatio-temporal graph convolutions over the 21 joints with FiLM at every level.

    Each joint starts on the straight line from the wrist to its fingertip at its share of the
    finger's bone lengths (the pianist's, an input); the network moves it from there. Positions
    are taken relative to the wrist, frame by frame, with a left hand mirrored across the
    keyboard (Y) so that both hands are one problem, and divided by POSITION_SCALE.

    conditioning: "fingering" (Stage 4.1, FiLM on the fingering group) or "context" (Stage 4.2,
    the MIDI-conditioned refinement: FiLM on the fingering and the MIDI context, applied to 4.1's
    joints, which it takes as its starting point instead of the line). widths and blocks: the
    preset's (`__main__.PRESETS`), channels per level and units a level on the way down."""

    FEATURES = 6  # start (3), anchor (1), parent bone (1), height above the keys (1)

    def __init__(self, fingering, context, widths, blocks, conditioning="fingering"):
        super().__init__()
        self.conditioning = conditioning
        condition = fingering + (context if conditioning == "context" else 0)
        self.widths = list(widths)
        self.stem = nn.Conv2d(self.FEATURES, widths[0], 1)
        self.down = nn.ModuleList(
            nn.ModuleList(StBlock(c, condition) for _ in range(blocks)) for c in widths)
        self.pool = nn.ModuleList(
            nn.Conv2d(a, b, (3, 1), stride=(2, 1), padding=(1, 0)) for a, b in zip(widths, widths[1:], strict=False))
        self.unpool = nn.ModuleList(
            nn.ConvTranspose2d(b, a, (2, 1), stride=(2, 1)) for a, b in zip(widths, widths[1:], strict=False))
        self.up = nn.ModuleList(StBlock(c, condition) for c in widths[:-1])
        self.head = nn.Conv2d(widths[0], 3, 1)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)
        anchor = torch.zeros(JOINTS)
        anchor[[0] + TIPS] = 1.0
        self.register_buffer("anchor", anchor, persistent=False)
        # Per joint of a finger: the bones from the wrist up to it (a tip: all four).
        fractions = torch.zeros(JOINTS, len(BONES))
        for f in range(5):
            for s in range(4):
                fractions[4 * f + s + 1, 4 * f: 4 * f + s + 1] = 1.0
        self.register_buffer("upto", fractions, persistent=False)
        finger_bones = torch.zeros(JOINTS, len(BONES))
        for f in range(5):
            finger_bones[[4 * f + s + 1 for s in range(4)], 4 * f: 4 * f + 4] = 1.0
        self.register_buffer("finger_bones", finger_bones, persistent=False)
        parent_bone = torch.zeros(JOINTS, len(BONES))
        for b, (_, child) in enumerate(BONES):
            parent_bone[child, b] = 1.0
        self.register_buffer("parent_bone", parent_bone, persistent=False)
        tip_of = torch.zeros(JOINTS, 5)
        for j in range(1, JOINTS):
            tip_of[j, (j - 1) // 4] = 1.0
        self.register_buffer("tip_of", tip_of, persistent=False)
        # Matrix products instead of indexed writes, which export as scatters.
        placing = torch.zeros(JOINTS, 15)
        for i, j in enumerate(POSE_JOINTS):
            placing[j, i] = 1.0
        self.register_buffer("placing", placing, persistent=False)

    def line_start(self, wrist, tips, bones):
        """Every joint on its finger's wrist-tip line at its share of the bone lengths, wrist
        and tips where they are: [B, T, 21, 3] in metres, relative to the wrist."""
        b, t, _ = tips.shape
        relative_tips = tips.reshape(b, t, 5, 3) - wrist.unsqueeze(2)
        along = self.tip_of @ relative_tips  # [B, T, 21, 3]: each joint's fingertip (wrist: 0)
        share = (bones @ self.upto.T) / (bones @ self.finger_bones.T).clamp(min=1e-6)  # [B, T, 21]
        return along * share.unsqueeze(-1)

    def forward(self, anchors, bones, hand, fingering, context=None, joints=None):
        """anchors [B, T, 18] (wrist, then the tips thumb first, metres), bones [B, T, 20]
        (metres), hand [B, T, 1] (-1 left, +1 right), fingering [B, T, F], context [B, T, C]
        (Stage 4.2), joints [B, T, 45] (Stage 4.2: 4.1's). Returns the 15 joints [B, T, 45]."""
        wrist, tips = anchors[..., :3], anchors[..., 3:]
        mirror = torch.cat([torch.ones_like(hand), hand, torch.ones_like(hand)], dim=-1).unsqueeze(2)
        start = self.line_start(wrist, tips, bones)
        if joints is not None:
            b, t, _ = joints.shape
            free = (self.placing.sum(dim=1)).view(1, 1, JOINTS, 1)
            given = self.placing @ (joints.reshape(b, t, 15, 3) - wrist.unsqueeze(2))
            start = start * (1.0 - free) + given
        start = start * mirror
        height = (start[..., 2] + wrist[..., 2:3]) / POSITION_SCALE
        features = torch.cat([
            start / POSITION_SCALE,
            # A product, not an expand: tract's optimiser fails on a broadcast constant here.
            torch.ones_like(height).unsqueeze(-1) * self.anchor.view(1, 1, JOINTS, 1),
            (bones @ self.parent_bone.T).unsqueeze(-1) / POSITION_SCALE,
            height.unsqueeze(-1),
        ], dim=-1)  # [B, T, V, F]
        condition = fingering if self.conditioning == "fingering" else torch.cat([fingering, context], -1)
        h = self.stem(features.permute(0, 3, 1, 2))
        skips = []
        for level, blocks in enumerate(self.down):
            c = pooled(condition, 2 ** level)
            for block in blocks:
                h = block(h, c)
            if level < len(self.pool):
                skips.append(h)
                h = self.pool[level](h)
        for level in reversed(range(len(self.up))):
            h = self.unpool[level](h) + skips[level]
            h = self.up[level](h, pooled(condition, 2 ** level))
        residual = self.head(h).permute(0, 2, 3, 1) * RESIDUAL_SCALE  # [B, T, V, 3]
        placed = (start + residual) * mirror + wrist.unsqueeze(2)
        b, t = anchors.shape[:2]
        return (self.placing.T @ placed).reshape(b, t, 45)
