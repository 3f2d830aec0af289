"""Writes the development set's studies as a pianist might play them rather than as written, to
see whether a method's fingering depends on articulation (bench/fingering_articulation.sh):

    python bench/fingering_dev/articulate.py KIND OUT_DIR FILE...

KIND is one of
- `staccato`: every note half as long (the rest between two notes as long as the note);
- `staccatissimo`: every note a quarter as long;
- `legato`: every key held 30 ms into the next (a performance's legato overlap);
- `performed`: onsets drifting with a slow rubato (±50 ms over seconds) and each note ±8 ms
  off it, each release 20 ms early to 40 ms late (seeded, so the same files every time);
- `joined`: every note longer than 0.3 s (an exercise's held last note) as short as the
  others (0.125 s), and everything after it that much earlier: exercises one after another
  with no pause between them (for the files of several exercises).

Notes, hands and fingers are the files' own; only onsets and offsets change. Standard library
only; MIT OR Apache-2.0.
"""
import math
import random
import sys
from pathlib import Path


def read(path):
    """The rows of a PIG file, onset and offset as floats."""
    rows = []
    for line in Path(path).read_text().splitlines():
        if line.startswith("//") or not line.strip():
            continue
        fields = line.split("\t")
        rows.append([fields[0], float(fields[1]), float(fields[2])] + fields[3:])
    return rows


def write(path, rows):
    """`rows` in onset order, numbered afresh."""
    lines = ["//Version: PianoFingering_v170101"]
    rows = sorted(rows, key=lambda r: (r[1], int(r[0])))
    for i, r in enumerate(rows):
        lines.append("\t".join([str(i), f"{r[1]:.6f}", f"{r[2]:.6f}"] + r[3:]))
    Path(path).write_text("\n".join(lines) + "\n")


def joined(rows):
    """`rows` with every held note cut to a sixteenth and the rest moved up behind it."""
    held = sorted({r[1] for r in rows if r[2] - r[1] > 0.3})

    def earlier(t):
        return t - 0.375 * sum(1 for h in held if t > h + 1e-9)

    return [[r[0], earlier(r[1]), earlier(r[1]) + min(r[2] - r[1], 0.125)] + r[3:] for r in rows]


def played(rows, kind, rng):
    if kind == "joined":
        return joined(rows)
    out = []
    for r in rows:
        on, off = r[1], r[2]
        if kind == "staccato":
            off = on + 0.5 * (off - on)
        elif kind == "staccatissimo":
            off = on + 0.25 * (off - on)
        elif kind == "legato":
            off += 0.03
        elif kind == "performed":
            def drift(t):
                return t + 0.05 * math.sin(t / 1.3)

            late = rng.gauss(0, 0.008)
            # 50 ms later throughout, so that no onset falls before 0.
            on2 = drift(on) + late + 0.05
            off2 = drift(off) + late + 0.05 + rng.uniform(-0.02, 0.04)
            on, off = on2, max(off2, on2 + 0.03)
        else:
            sys.exit(f"articulate.py: unknown kind {kind!r}")
        out.append([r[0], on, off] + r[3:])
    return out


def main():
    kind, out = sys.argv[1], Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    rng = random.Random(7)
    for path in sys.argv[3:]:
        write(out / Path(path).name, played(read(path), kind, rng))


if __name__ == "__main__":
    main()
