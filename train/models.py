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

POSITION_SCALE = 0.05  # metres: a hand spans a few of these
RESIDUAL_SCALE = 0.01  # metres: the last layer speaks in centimetres
WINDOW = 480  # frames: synth/src/window.rs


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
