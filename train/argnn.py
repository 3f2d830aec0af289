"""The published ArGNN fingering networks (Ramoneda et al., ACM MM 2022), exported to ONNX for
Rust (`fingering::argnn`):

    python -m train.argnn --models ../shared/data/argnn/models --out models \\
        --check tests/fixtures/beringer/*.txt [--reference ../shared/data/argnn/reference]

The architecture is written here to load the authors' state files exactly (`strict=False`: the
same parameter names and shapes); `reference/` was read, not imported, to write it:

- a note is its pitch alone, as the reference's PIG loader numbers it (pitch class + 12 x octave
  of the spelled name: MIDI - 12), divided by 127 and embedded by index `int(x * 127)` (64 values);
- the notes of one hand are a graph with four edge types: `onset` (notes struck together, both
  ways), `next` (each note to every note of its hand's next onset), the reverse of `next`, and
  each note to itself;
- three gated graph layers (64 wide) encode the notes; an LSTM (64) decodes them one by one, each
  step given the note's code and the previous finger's embedding (zeros before the first); the
  finger is one of five (thumb first) and the sequence is found by beam search (width 10,
  probabilities renormalised by their maximum at each step, as the reference decodes);
- a left hand's notes are first mirrored into a right hand's (`reverse_hand`: the first note by
  the reference's table, every later one by the mirrored interval), then given to the left
  network.

Two graphs per hand are exported: `argnn_<hand>_encoder` (embedding and graph layers, any number
of notes) and `argnn_<hand>_decoder` (one LSTM step for a batch of beams, the previous finger's
embedding looked up inside: index 5 is "no previous finger"). Each has a model card. The export
checks ONNX Runtime against PyTorch (1e-4) on the notes of the `--check` PIG files, decodes them
with the beam as the reference does and prints the general match rate, and writes the fingering
PyTorch gives a short committed input (`tests/fixtures/argnn/short.txt` →
`tests/fixtures/argnn/expected.json`), against which the Rust tests hold the port. Needs torch,
onnx, onnxruntime, numpy.
"""

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

OPSET = 18
AGREEMENT = 1e-4
BEAM = 10
EDGE_TYPES = ["onset", "next", "self", "next reversed"]
SOURCE = {
    "paper": "Ramoneda, Jeong, Nakamura, Serra, Miron: Automatic piano fingering from partially "
             "annotated scores using autoregressive neural networks (ACM Multimedia 2022)",
    "code": "PRamoneda/Automatic-Piano-Fingering, commit cc7b3cf",
    "licence": ("MIT, the authors' pre-trained weights (their licence: models/ARGNN-LICENSE, "
                "copied from shared/data/argnn/LICENSE)"),
    "fine_tuned_on": "the PIG dataset (Nakamura et al.); reported general match rate on PIG's "
                     "test pieces 66.8 % (ArGNN, soft)",
}

SEMITONE = {"c": 0, "d": 2, "e": 4, "f": 5, "g": 7, "a": 9, "b": 11}


def reference_pitch(spelled):
    """A PIG spelled pitch (`C#4`, `Eb3`, `B-2`) as the reference's loader numbers it."""
    name, octave = spelled[:-1].lower(), int(spelled[-1])
    value = SEMITONE[name[0]]
    for accidental in name[1:]:
        value += 1 if accidental == "#" else -1
    return value + 12 * octave


def read_pig(path):
    """Per hand ('right' channel 0, 'left' channel 1): the notes in file order as
    (onset string, reference pitch, finger 0-4 or None)."""
    hands = {"right": [], "left": []}
    for line in Path(path).read_text().splitlines():
        if line.startswith("//") or not line.strip():
            continue
        f = line.split("\t")
        finger = int(f[7].split("_")[0])
        hands["right" if f[6] == "0" else "left"].append((f[1], reference_pitch(f[3]), abs(finger) - 1))
    return hands


def edges(onsets):
    """The note graph of one hand: a 4 x n x n matrix, edge types as EDGE_TYPES, [t, i, j] = 1
    for an edge from note i to note j."""
    n = len(onsets)
    m = np.zeros((4, n, n), np.float32)
    times = sorted(set(onsets), key=float)
    following = {t: times[k + 1] for k, t in enumerate(times[:-1])}
    for i, t in enumerate(onsets):
        for j, u in enumerate(onsets):
            if i == j:
                continue
            if u == t:
                m[0, i, j] = m[0, j, i] = 1
            if following.get(t) == u:
                m[1, i, j] = 1
                m[3, j, i] = 1
    m[2] = np.eye(n, dtype=np.float32)
    return m


def mirrored(pitches):
    """A left hand's reference pitches as a right hand's (the reference's `reverse_hand`)."""
    left_to_right = {0: 16, 1: 14, 2: 12, 3: 10, 4: 8, 5: 6, 6: 4, 7: 2, 8: 0, 9: -2, 10: -4, 11: -6}
    out = []
    for k, p in enumerate(pitches):
        if k == 0:
            octave = (p - 60) // 12
            out.append(p + left_to_right[p % 12] - 2 * octave * 12 - 24)
        else:
            out.append(out[-1] - (p - pitches[k - 1]))
    return out


def embedding_index(pitch):
    """The reference embeds a note by `int(x * 127)` of `x = pitch / 127`, which is the pitch
    itself for every pitch 0..127 in float64; clamped to the table (127 rows), which a mirrored
    note far outside the keyboard could leave."""
    return min(max(pitch, 0), 126)


def build(torch):
    nn = torch.nn

    class Embedding(nn.Module):
        def __init__(self):
            super().__init__()
            self.emb = nn.Embedding(127, 64)

    class GatedGraph(nn.Module):
        """One gated graph layer over the four edge types (64 wide)."""

        def __init__(self, size=64, types=4):
            super().__init__()
            self.ba = nn.Parameter(torch.zeros(types, size))
            self.bw = nn.Parameter(torch.zeros(size * 3))
            self.wz_wr_wh = nn.Parameter(torch.zeros(types, size, size * 3))
            self.uz_ur = nn.Parameter(torch.zeros(size, size * 2))
            self.uh = nn.Parameter(torch.zeros(size, size))
            self.size = size

        def forward(self, x, m):
            # x: batch x notes x 64; m: batch x types x notes x notes, [i, j] an edge i -> j.
            messages = torch.matmul(m.transpose(2, 3), x.unsqueeze(1)) + self.ba[None, :, None, :]
            gates = (torch.matmul(messages, self.wz_wr_wh.unsqueeze(0)) + self.bw).sum(1)
            z_in, r_in, h_in = torch.split(gates, self.size, dim=-1)
            uz, ur = torch.split(torch.matmul(x, self.uz_ur), self.size, dim=-1)
            z = torch.sigmoid(z_in + uz)
            r = torch.sigmoid(r_in + ur)
            h = torch.tanh(h_in + torch.matmul(r * x, self.uh))
            return (1 - z) * x + z * h

    class Encoder(nn.Module):
        def __init__(self):
            super().__init__()
            self.gnn1, self.gnn2, self.gnn3 = GatedGraph(), GatedGraph(), GatedGraph()

    class Decoder(nn.Module):
        def __init__(self):
            super().__init__()
            self.ar_lstm = nn.LSTM(input_size=128, hidden_size=64, num_layers=1, batch_first=True)
            self.FC = nn.Linear(64, 5)
            self.class_embedding = nn.Embedding(5, 64)

    class ArGNN(nn.Module):
        def __init__(self):
            super().__init__()
            self.embedding = Embedding()
            self.encoder = Encoder()
            self.decoder = Decoder()

        def encode(self, index, m):
            x = self.embedding.emb(index)
            for layer in (self.encoder.gnn1, self.encoder.gnn2, self.encoder.gnn3):
                x = layer(x, m)
            return x

        def previous(self, finger):
            """The previous finger's embedding; index 5 (before the first note) is zeros."""
            table = torch.cat([self.decoder.class_embedding.weight, torch.zeros(1, 64)], dim=0)
            return table[finger]

        def step(self, encoded, finger, h, c):
            """One LSTM step for a batch: the note's code, the previous finger; (probabilities,
            h, c), the LSTM's gates written out (input, forget, cell, output, as PyTorch orders
            them) so that the graph holds only matrix products and pointwise functions."""
            lstm = self.decoder.ar_lstm
            x = torch.cat([encoded, self.previous(finger)], dim=1)
            gates = x @ lstm.weight_ih_l0.T + lstm.bias_ih_l0 + h @ lstm.weight_hh_l0.T + lstm.bias_hh_l0
            i, f, g, o = torch.split(gates, 64, dim=1)
            c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
            h = torch.sigmoid(o) * torch.tanh(c)
            return torch.softmax(self.decoder.FC(h), dim=1), h, c

    class EncoderGraph(nn.Module):
        def __init__(self, model):
            super().__init__()
            self.model = model

        def forward(self, pitch, edges):
            return self.model.encode(pitch, edges)

    class DecoderGraph(nn.Module):
        def __init__(self, model):
            super().__init__()
            self.model = model

        def forward(self, encoded, previous, h, c):
            return self.model.step(encoded, previous, h, c)

    return ArGNN, EncoderGraph, DecoderGraph


def beam_search(torch, model, encoded, beam=BEAM):
    """The reference's `decode_with_beam_search`: the best finger sequence (0-4) for one hand."""
    h = torch.zeros(1, 64)
    c = torch.zeros(1, 64)
    previous = torch.tensor([5])
    score = torch.ones(1)
    candidates = [[]]
    for t in range(encoded.shape[0]):
        x = encoded[t:t + 1].repeat(len(candidates), 1)
        probs, h, c = model.step(x, previous, h, c)
        flat = (score.unsqueeze(1) * probs).reshape(-1)
        order = torch.sort(flat, descending=True, stable=True).indices[:beam]
        score = flat[order]
        parents = torch.div(order, 5, rounding_mode="floor")
        fingers = order % 5
        candidates = [candidates[p] + [int(f)] for p, f in zip(parents.tolist(), fingers.tolist(), strict=False)]
        h, c = h[parents], c[parents]
        previous = fingers
        score = score / score.max()
    return candidates[0]


def finger_hand(torch, model, hand, notes):
    """Fingers 0-4 of one hand's notes (onset string, reference pitch, ...), as the reference."""
    if not notes:
        return []
    pitches = [n[1] for n in notes]
    if hand == "left":
        pitches = mirrored(pitches)
    index = torch.tensor([[embedding_index(p) for p in pitches]])
    m = torch.from_numpy(edges([n[0] for n in notes])).unsqueeze(0)
    with torch.no_grad():
        encoded = model.encode(index, m)[0]
        return beam_search(torch, model, encoded)


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def export(torch, onnxruntime, model, hand, out, check_sets, weights):
    ArGNN, EncoderGraph, DecoderGraph = build(torch)
    encoder_path = out / f"argnn_{hand}_encoder.onnx"
    decoder_path = out / f"argnn_{hand}_decoder.onnx"
    n = 7
    index = torch.zeros(1, n, dtype=torch.int64)
    m = torch.from_numpy(edges(["0"] * n)).unsqueeze(0)
    torch.onnx.export(EncoderGraph(model), (index, m), str(encoder_path),
                      input_names=["pitch", "edges"], output_names=["encoded"],
                      dynamic_axes={"pitch": {1: "notes"}, "edges": {2: "notes", 3: "notes"},
                                    "encoded": {1: "notes"}},
                      opset_version=OPSET, dynamo=False, external_data=False)
    b = 3
    step_inputs = (torch.zeros(b, 64), torch.tensor([5, 0, 4]), torch.zeros(b, 64), torch.zeros(b, 64))
    torch.onnx.export(DecoderGraph(model), step_inputs, str(decoder_path),
                      input_names=["encoded", "previous", "h", "c"], output_names=["probs", "h_out", "c_out"],
                      dynamic_axes={k: {0: "beams"}
                                    for k in ["encoded", "previous", "h", "c", "probs", "h_out", "c_out"]},
                      opset_version=OPSET, dynamo=False, external_data=False)
    encoder_session = onnxruntime.InferenceSession(str(encoder_path), providers=["CPUExecutionProvider"])
    decoder_session = onnxruntime.InferenceSession(str(decoder_path), providers=["CPUExecutionProvider"])
    worst, checked = 0.0, 0
    for notes in check_sets:
        if not notes:
            continue
        pitches = [p[1] for p in notes]
        if hand == "left":
            pitches = mirrored(pitches)
        index = np.array([[embedding_index(p) for p in pitches]], np.int64)
        m = edges([p[0] for p in notes])[None]
        with torch.no_grad():
            expected = model.encode(torch.from_numpy(index), torch.from_numpy(m)).numpy()
        got = encoder_session.run(None, {"pitch": index, "edges": m})[0]
        worst = max(worst, float(np.abs(got - expected).max()))
        # The decoder along the greedy path: every step checked.
        h = np.zeros((1, 64), np.float32)
        c = np.zeros((1, 64), np.float32)
        previous = np.array([5], np.int64)
        for t in range(len(notes)):
            with torch.no_grad():
                probs, h_t, c_t = model.step(torch.from_numpy(expected[0, t:t + 1]), torch.from_numpy(previous),
                                             torch.from_numpy(h), torch.from_numpy(c))
            p, h_o, c_o = decoder_session.run(None, {"encoded": expected[0, t:t + 1], "previous": previous,
                                                     "h": h, "c": c})
            worst = max(worst, float(np.abs(p - probs.numpy()).max()), float(np.abs(h_o - h_t.numpy()).max()),
                        float(np.abs(c_o - c_t.numpy()).max()))
            h, c = h_t.numpy(), c_t.numpy()
            previous = np.array([int(probs.argmax())], np.int64)
        checked += 1
    if not worst <= AGREEMENT:
        raise SystemExit(f"argnn {hand}: ONNX Runtime and PyTorch differ by {worst:g} (> {AGREEMENT:g})")
    representation = {
        "pitch": "int64 [1, notes]: embedding index of each note of the hand, in order: int(x * 127) "
                 "of x = p / 127 in float64, p = MIDI pitch - 12 (the reference's numbering of a "
                 "spelled PIG pitch); a left hand's pitches mirrored first (reverse_hand); 0..126",
        "edges": "float32 [1, 4, notes, notes]: [t, i, j] = 1 for an edge of type t from note i to "
                 "note j; types " + ", ".join(EDGE_TYPES),
        "note order": "onset, then as given (Rust: ascending pitch within a chord)",
    }
    cards = {
        encoder_path: {
            "inputs": [{"name": "pitch", "shape": [1, "notes"], "dtype": "int64"},
                       {"name": "edges", "shape": [1, 4, "notes", "notes"], "dtype": "float32"}],
            "outputs": [{"name": "encoded", "shape": [1, "notes", 64], "dtype": "float32",
                         "meaning": "each note's code after three gated graph layers"}],
        },
        decoder_path: {
            "inputs": [{"name": "encoded", "shape": ["beams", 64], "dtype": "float32"},
                       {"name": "previous", "shape": ["beams"], "dtype": "int64",
                        "meaning": "the previous finger 0..4 (thumb first), 5 before the first note"},
                       {"name": "h", "shape": ["beams", 64], "dtype": "float32"},
                       {"name": "c", "shape": ["beams", 64], "dtype": "float32"}],
            "outputs": [{"name": "probs", "shape": ["beams", 5], "dtype": "float32",
                         "meaning": "probability of each finger, thumb first"},
                        {"name": "h_out", "shape": ["beams", 64], "dtype": "float32"},
                        {"name": "c_out", "shape": ["beams", 64], "dtype": "float32"}],
        },
    }
    for path, io in cards.items():
        card = {
            "model": path.stem,
            "stage": "fingering",
            "file": path.name,
            "sha256": sha256(path),
            "opset": OPSET,
            **io,
            "representation": representation,
            "decoding": f"beam search, width {BEAM}, scores renormalised by their maximum each step "
                       "(the reference's decode_with_beam_search); the first note's previous finger is none",
            "source": SOURCE,
            "weights_sha256": sha256(weights),
            "architecture": {"class": "ArGNN", "parameters": sum(p.numel() for p in model.parameters())},
            "training": {"dataset": "the authors' (ThumbSet, then PIG)", "train_pieces": [], "val_pieces": [],
                         "seed": 0},
            "onnx_check": {"max_abs_difference": worst, "tolerance": AGREEMENT, "pieces": checked,
                           "onnxruntime": onnxruntime.__version__},
            "regenerate": "python -m train.argnn --models ../shared/data/argnn/models --out models "
                          "--check tests/fixtures/beringer/*.txt",
        }
        path.with_suffix(".json").write_text(json.dumps(card, indent=2, sort_keys=True) + "\n")
    print(f"exported {encoder_path.name}, {decoder_path.name}: ONNX Runtime within {worst:.1e} of PyTorch "
          f"on {checked} pieces")


def reference_fingers(torch, reference, state, hand, notes):
    """The same notes fingered by the reference's own modules (nns.seq2seq_model), as its
    evaluation runs them: only to confirm the port."""
    sys.path.insert(0, str(reference))
    from nns import GGCN, common, seq2seq_model
    model = seq2seq_model.seq2seq(embedding=common.emb_pitch(), encoder=seq2seq_model.gnn_encoder(input_size=64),
                                  decoder=seq2seq_model.AR_decoder(in_size=64))
    model.load_state_dict(state)
    model.eval()
    if not notes:
        return []
    pitches = [n[1] for n in notes]
    if hand == "left":
        pitches = mirrored(pitches)
    # The reference's edge list, then its matrix.
    onsets = [n[0] for n in notes]
    times = sorted(set(onsets), key=float)
    following = {t: times[k + 1] for k, t in enumerate(times[:-1])}
    edge_list = []
    for i, t in enumerate(onsets):
        edge_list += [(i, j, "next") for j, u in enumerate(onsets) if following.get(t) == u and i != j]
        edge_list += [(i, j, "onset") for j, u in enumerate(onsets) if u == t and i != j]
    if edge_list:
        m = GGCN.edges_to_matrix(edge_list, len(notes)).unsqueeze(0)
    else:
        m = torch.zeros(1, 4, len(notes), len(notes))
        m[0, 2] = torch.eye(len(notes))
    x = torch.tensor(np.array(pitches, np.float64) / 127.0).reshape(1, -1, 1)
    with torch.no_grad():
        return model.decode_with_beam(x, None, None, torch.tensor([len(notes)]), m, beam_k=BEAM)[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", required=True, help="the folder of right_ArGNN.pth and left_ArGNN.pth")
    parser.add_argument("--out", required=True, type=Path, help="where the ONNX files and cards go")
    parser.add_argument("--check", nargs="+", required=True, help="PIG files: the export's check and match rate")
    parser.add_argument("--reference", type=Path, help="the reference code (nns/): finger the same files with it too")
    parser.add_argument("--short", type=Path, default=Path("tests/fixtures/argnn/short.txt"),
                        help="a short PIG file to finger with PyTorch for the Rust tests")
    parser.add_argument("--expected", type=Path, default=Path("tests/fixtures/argnn/expected.json"),
                        help="where its fingers go")
    args = parser.parse_args()
    import onnxruntime
    import torch

    torch.manual_seed(0)
    ArGNN, _, _ = build(torch)
    args.out.mkdir(parents=True, exist_ok=True)
    pieces = {path: read_pig(path) for path in args.check}
    totals = {}
    states = {}
    for hand in ("right", "left"):
        checkpoint = torch.load(Path(args.models) / f"{hand}_ArGNN.pth", map_location="cpu", weights_only=False)
        states[hand] = checkpoint["model_state_dict"]
        model = ArGNN()
        model.load_state_dict(states[hand], strict=False)
        model.eval()
        export(torch, onnxruntime, model, hand, args.out, [p[hand] for p in pieces.values()],
               Path(args.models) / f"{hand}_ArGNN.pth")
        matched = notes = 0
        for path, piece in pieces.items():
            fingers = finger_hand(torch, model, hand, piece[hand])
            truth = [n[2] for n in piece[hand]]
            matched += sum(a == b for a, b in zip(fingers, truth, strict=False))
            notes += len(truth)
            if args.reference:
                theirs = reference_fingers(torch, args.reference, states[hand], hand, piece[hand])
                if theirs != fingers:
                    raise SystemExit(f"{path} ({hand}): the port fingers {fingers}, the reference {theirs}")
        totals[hand] = (matched, notes)
        print(f"{hand} hand: {matched} of {notes} notes as the files ({100 * matched / notes:.1f} %)")
    matched = sum(t[0] for t in totals.values())
    notes = sum(t[1] for t in totals.values())
    print(f"both hands: {matched} of {notes} ({100 * matched / notes:.1f} %)"
          + (" — the reference's own modules finger every file the same" if args.reference else ""))
    # A short committed input (chords in each hand, black keys) and the fingers PyTorch gives
    # it: what the Rust tests hold the port to.
    short = read_pig(args.short)
    expected = {"file": args.short.name, "beam": BEAM, "hands": {}}
    for hand in ("right", "left"):
        model = ArGNN()
        model.load_state_dict(states[hand], strict=False)
        model.eval()
        expected["hands"][hand] = {
            "onsets": [float(n[0]) for n in short[hand]],
            "midi": [n[1] + 12 for n in short[hand]],
            "fingers": [f + 1 for f in finger_hand(torch, model, hand, short[hand])],
        }
    args.expected.parent.mkdir(parents=True, exist_ok=True)
    args.expected.write_text(json.dumps(expected, indent=2) + "\n")


if __name__ == "__main__":
    main()
