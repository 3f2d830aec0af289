"""Writes a development set of expert fingerings of our own, in PIG's text format, for choosing
how `auto` combines ArGNN with the planner (fingering/src/method.rs) without looking at the
test fixtures (Beringer's scales and broken chords, tests/fixtures/beringer/):

    python bench/fingering_dev/make_studies.py

Each study is a figure of another kind than the fixtures', both hands in parallel two octaves
apart, sixteenths at 120 quarters a minute (0.125 s a note), with the fingering every piano
method teaches for it (the Royal Conservatory's and ABRSM's technique books agree on these):

- arpeggios of root-position triads over two octaves, up and down, on the white-key roots
  C, G, F, D, A, E major and A, D, E, C, F, G minor: right hand 1 2 3 1 2 3 5 up, 3 2 1 3 2 1
  down; left hand 5 4 2 1 4 2 1 up, 2 4 1 2 4 5 down; on the black-key roots E♭, A♭, D♭ major,
  the thumb on the white keys: right hand 2 1 2 4 1 2 4 up, 2 1 4 2 1 2 down; left hand
  2 1 4 2 1 4 2 up, 4 1 2 4 1 2 down;
- four-note arpeggios of dominant sevenths (G7, C7, D7, F7), root position, two octaves up and
  down: right hand 1 2 3 4 1 2 3 4 5 up, 4 3 2 1 4 3 2 1 down; left hand 5 4 3 2 1 4 3 2 1 up,
  2 3 4 1 2 3 4 5 down;
- Hanon's first exercise over two octaves, up (the eight-note cell from each degree of C major):
  right hand 1 2 3 4 5 4 3 2, left hand 5 4 3 2 1 2 3 4; the last note 5 (right) and 1 (left);
- `more_arpeggios`, `chromatic_scales`, `hand_in_place` and `minor_scales`, the second to fifth
  parts, say their own rules.

Written by hand from those rules, not measured against any method; MIT OR Apache-2.0.
"""
from pathlib import Path

NAMES = ["C", "C#", "D", "Eb", "E", "F", "F#", "G", "Ab", "A", "Bb", "B"]
STEP = 0.125


def name(midi):
    return f"{NAMES[midi % 12]}{midi // 12 - 1}"


def write(path, right, left):
    """right, left: [(midi, finger 1-5)] played one after another, hands together."""
    lines = ["//Version: PianoFingering_v170101"]
    k = 0
    for i, ((rp, rf), (lp, lf)) in enumerate(zip(right, left)):
        on, off = i * STEP, (i + 1) * STEP
        lines.append(f"{k}\t{on:.6f}\t{off:.6f}\t{name(rp)}\t64\t80\t0\t{rf}")
        lines.append(f"{k + 1}\t{on:.6f}\t{off:.6f}\t{name(lp)}\t64\t80\t1\t-{lf}")
        k += 2
    Path(path).write_text("\n".join(lines) + "\n")


def arpeggio(root, chord, up_right, down_right, up_left, down_left, octaves=2):
    """`octaves` of `chord` (semitones above the root, an octave's worth) up and down. The
    fingers are given for two octaves: up, the first octave's, the second's (repeated for every
    octave more) and the top note's; down, the first octave's (repeated) and the last's."""
    n = len(chord)
    up = [root + 12 * o + c for o in range(octaves) for c in chord] + [root + 12 * octaves]
    down = up[-2::-1]

    def longer_up(fingers):
        return fingers[:n] + fingers[n:2 * n] * (octaves - 1) + fingers[2 * n:]

    def longer_down(fingers):
        return fingers[:n] * (octaves - 1) + fingers[n:]

    return (up + down, longer_up(up_right) + longer_down(down_right),
            longer_up(up_left) + longer_down(down_left))


def main():
    out = Path(__file__).parent
    first_arpeggios(out, 2)
    scale = [0, 2, 4, 5, 7, 9, 11]
    degree = lambda d: 60 + 12 * (d // 7) + scale[d % 7]  # noqa: E731
    right, left = [], []
    for start in range(14):
        cell = [degree(start + k) for k in (0, 2, 3, 4, 5, 4, 3, 2)]
        right += list(zip(cell, [1, 2, 3, 4, 5, 4, 3, 2]))
        left += list(zip([n - 24 for n in cell], [5, 4, 3, 2, 1, 2, 3, 4]))
    right.append((degree(14), 5))
    left.append((degree(14) - 24, 1))
    write(out / "hanon_1.txt", right, left)
    more_arpeggios(out)
    chromatic_scales(out)
    hand_in_place(out)
    minor_scales(out)
    # Not part of the set: the first two parts' arpeggios over four octaves, a check that
    # `auto` keeps its fingering over runs longer than the set's (fingering/README.md, the
    # seventh and eighth rounds). The set's `*.txt` does not include the folder.
    longer = out / "four_octaves"
    longer.mkdir(exist_ok=True)
    first_arpeggios(longer, 4)
    more_arpeggios(longer, 4)
    # Not part of the set either: some of its arpeggios several to a file, as study files put
    # their exercises (fingering/README.md, the tenth round).
    in_one_file(out, out / "in_one_file")
    # Nor this: melodic minor scales, written after the twelfth round's rule was chosen, to see
    # whether it holds on scales it was not chosen on (fingering/README.md, the twelfth round).
    melodic = out / "melodic_minor"
    melodic.mkdir(exist_ok=True)
    melodic_minor_scales(melodic)


def in_one_file(src, out):
    """The set's arpeggio files in five groups, each group's one after another in one file as
    Beringer's studies put their exercises: each exercise's last note held four beats (0.5 s),
    the next starting as it ends; the notes and fingers are the files'."""
    groups = {
        "c_major_and_inversions": ["c_major", "c_major_inversion_1", "c_major_inversion_2"],
        "a_minor_and_inversions": ["a_minor", "a_minor_inversion_1", "a_minor_inversion_2"],
        "dominant_sevenths": ["g7", "c7", "d7", "f7"],
        "black_key_majors": ["eb_major", "ab_major", "db_major"],
        "diminished_sevenths": ["c_dim7", "d_dim7", "e_dim7"],
    }
    out.mkdir(exist_ok=True)
    for group, keys in groups.items():
        lines, k, start = ["//Version: PianoFingering_v170101"], 0, 0.0
        for key in keys:
            rows = [line.split("\t") for line in (src / f"arpeggio_{key}.txt").read_text().splitlines()
                    if not line.startswith("//")]
            last = max(float(r[1]) for r in rows)
            for _, on, off, *rest in rows:
                on = float(on)
                off = on + 4 * STEP if on == last else float(off)
                lines.append("\t".join([str(k), f"{start + on:.6f}", f"{start + off:.6f}", *rest]))
                k += 1
            start += last + 4 * STEP
        (out / f"{group}.txt").write_text("\n".join(lines) + "\n")


def first_arpeggios(out, octaves):
    """The first part's arpeggios (the module's docstring), over `octaves`."""
    major, minor = [0, 4, 7], [0, 3, 7]
    triads = {"c_major": (60, major), "g_major": (55, major), "f_major": (53, major),
              "d_major": (50, major), "a_major": (57, major), "e_major": (52, major),
              "a_minor": (57, minor), "d_minor": (50, minor), "e_minor": (52, minor),
              "c_minor": (60, minor), "f_minor": (53, minor), "g_minor": (55, minor)}
    for key, (root, chord) in triads.items():
        notes, right, left = arpeggio(root, chord, [1, 2, 3, 1, 2, 3, 5], [3, 2, 1, 3, 2, 1],
                                      [5, 4, 2, 1, 4, 2, 1], [2, 4, 1, 2, 4, 5], octaves)
        write(out / f"arpeggio_{key}.txt", list(zip(notes, right)), list(zip([n - 24 for n in notes], left)))
    # Rooted on a black key, the thumb keeps to the white one: right 2 1 2 4, left 2 1 4 2.
    for key, root in {"eb_major": 51, "ab_major": 56, "db_major": 49}.items():
        notes, right, left = arpeggio(root, major, [2, 1, 2, 4, 1, 2, 4], [2, 1, 4, 2, 1, 2],
                                      [2, 1, 4, 2, 1, 4, 2], [4, 1, 2, 4, 1, 2], octaves)
        write(out / f"arpeggio_{key}.txt", list(zip(notes, right)), list(zip([n - 24 for n in notes], left)))
    sevenths = {"g7": 55, "c7": 60, "d7": 50, "f7": 53}
    for key, root in sevenths.items():
        notes, right, left = arpeggio(root, [0, 4, 7, 10], [1, 2, 3, 4, 1, 2, 3, 4, 5], [4, 3, 2, 1, 4, 3, 2, 1],
                                      [5, 4, 3, 2, 1, 4, 3, 2, 1], [2, 3, 4, 1, 2, 3, 4, 5], octaves)
        write(out / f"arpeggio_{key}.txt", list(zip(notes, right)), list(zip([n - 24 for n in notes], left)))


def both_ways(up_right, up_left):
    """The fingers of an arpeggio up and down from the fingers up: the way down is the way up
    reversed, its top note not played twice."""
    return up_right, up_right[-2::-1], up_left, up_left[-2::-1]


def more_arpeggios(out, octaves=2):
    """The second part of the set (each arpeggio over `octaves`, an octave lower where its top
    note would lie above the piano's C8), written for `auto`'s second round (more figures of four
    notes, inversions, every kind of key). Each rule is a piano method's:

    - inversions of the all-white triads (C, F, G major; A, D, E minor): the hand
      shape is 1 2 3 5 or 1 2 4 5 and the choice between 3 and 4 is the width of the gaps. The
      thumb passes under the third finger by a fourth and under the fourth by a third, so the
      right hand is 1 2 4 1 2 4 5 in both inversions (the thumb follows a third); the left hand,
      whose crossing finger goes over the thumb to the next note, 5 4 2 1 4 2 1 in the first
      (the thumb's next note a third away) and 5 3 2 1 3 2 1 in the second (a fourth away);
    - root-position triads of the other keys: B and F♯ major, B and E♭ minor take the white
      keys' fingering (right 1 2 3 1 2 3 5, left 5 4 2 1 4 2 1); C♯, F♯ and G♯ minor, whose only
      white key is not the root, put the thumb on that white key (right 2 1 2 4 1 2 4, left
      2 1 4 2 1 4 2), as E♭, A♭ and D♭ major above;
    - dominant sevenths on A, E and B and diminished sevenths on C, D and E, root position (four
      notes an octave, the thumb on the white root): right 1 2 3 4 1 2 3 4 5, left
      5 4 3 2 1 4 3 2 1, as the sevenths above.
    """
    def put(name, notes, right, left):
        low = 12 if max(notes) > 108 else 0
        notes = [p - low for p in notes]
        write(out / f"arpeggio_{name}.txt", list(zip(notes, right)), list(zip([p - 24 for p in notes], left)))

    major, minor = [0, 4, 7], [0, 3, 7]
    inversion = {1: lambda c: [c[1] - c[0], c[2] - c[0], 12], 2: lambda c: [c[2] - c[0], 12, 12 + c[1] - c[0]]}
    for key, (root, chord) in {"c_major": (60, major), "f_major": (53, major), "g_major": (55, major),
                               "a_minor": (57, minor), "d_minor": (50, minor), "e_minor": (52, minor)}.items():
        for n, left_up in [(1, [5, 4, 2, 1, 4, 2, 1]), (2, [5, 3, 2, 1, 3, 2, 1])]:
            shape = inversion[n](chord)
            start = root + shape[0]
            put(f"{key}_inversion_{n}", *arpeggio(start, [s - shape[0] for s in shape],
                                                   *both_ways([1, 2, 4, 1, 2, 4, 5], left_up), octaves))
    white_fingering = both_ways([1, 2, 3, 1, 2, 3, 5], [5, 4, 2, 1, 4, 2, 1])
    thumb_on_the_white = both_ways([2, 1, 2, 4, 1, 2, 4], [2, 1, 4, 2, 1, 4, 2])
    for key, (root, chord, fingers) in {
            "b_major": (59, major, white_fingering), "fsharp_major": (54, major, white_fingering),
            "b_minor": (59, minor, white_fingering), "eflat_minor": (51, minor, white_fingering),
            "csharp_minor": (61, minor, thumb_on_the_white), "fsharp_minor": (54, minor, thumb_on_the_white),
            "gsharp_minor": (56, minor, thumb_on_the_white)}.items():
        put(key, *arpeggio(root, chord, *fingers, octaves))
    four = both_ways([1, 2, 3, 4, 1, 2, 3, 4, 5], [5, 4, 3, 2, 1, 4, 3, 2, 1])
    for key, (root, chord) in {"a7": (57, [0, 4, 7, 10]), "e7": (52, [0, 4, 7, 10]), "b7": (59, [0, 4, 7, 10]),
                               "c_dim7": (60, [0, 3, 6, 9]), "d_dim7": (50, [0, 3, 6, 9]),
                               "e_dim7": (52, [0, 3, 6, 9])}.items():
        put(key, *arpeggio(root, chord, *four, octaves))


def chromatic_scales(out):
    """The third part, written for `auto`'s third round: chromatic scales over two octaves, up
    and down, from C, D, E and F♯, hands two octaves apart. The fingering every method teaches
    first (the one for every key; a faster one of groups 1 2 3 4 exists): the third finger on
    every black key, the thumb on the white keys, and where two white keys are neighbours (E F,
    B C) the second finger on one of them — the upper in the right hand (1 3 1 3 1 2 3 1 3 1 3 1
    2 up from C), the lower in the left (1 3 1 3 2 1 3 1 3 1 3 2 1 up from C). Each key keeps
    its finger whichever way the scale goes.
    """
    right = {0: 1, 1: 3, 2: 1, 3: 3, 4: 1, 5: 2, 6: 3, 7: 1, 8: 3, 9: 1, 10: 3, 11: 1}
    left = {0: 1, 1: 3, 2: 1, 3: 3, 4: 2, 5: 1, 6: 3, 7: 1, 8: 3, 9: 1, 10: 3, 11: 2}
    for key, root in {"c": 60, "d": 62, "e": 64, "fsharp": 66}.items():
        up = list(range(root, root + 25))
        notes = up + up[-2::-1]

        def right_finger(k, p):
            # C after or before B is the octave's 2 (… 3 1 2); the C the scale starts or ends
            # on has no B beside it and takes the thumb.
            beside_b = any(notes[j] == p - 1 for j in (k - 1, k + 1) if 0 <= j < len(notes))
            return 2 if p % 12 == 0 and beside_b else right[p % 12]

        write(out / f"chromatic_{key}.txt", [(p, right_finger(k, p)) for k, p in enumerate(notes)],
              [(p - 24, left[(p - 24) % 12]) for p in notes])


def write_events(path, events):
    """events: [(onset s, duration s, midi, finger 1-5, hand 0 right / 1 left)], any order; a
    chord's notes share an onset and are written low to high, the right hand's first."""
    lines = ["//Version: PianoFingering_v170101"]
    for k, (on, length, pitch, finger, hand) in enumerate(sorted(events, key=lambda e: (e[0], e[4], e[2]))):
        code = f"-{finger}" if hand else f"{finger}"
        lines.append(f"{k}\t{on:.6f}\t{on + length:.6f}\t{name(pitch)}\t64\t80\t{hand}\t{code}")
    Path(path).write_text("\n".join(lines) + "\n")


def hand_in_place(out):
    """The fourth part, written for `auto`'s fifth round: figures a hand plays without moving,
    where neither crossings nor a scale's pattern decide, in every key (one file for each kind,
    the keys one after another from C up by semitones, a half-second rest between them, hands
    two octaves apart). Each rule is the first one piano methods (the Royal Conservatory's
    technique book among them) teach:

    - five-finger positions, major and minor: the first five notes of the scale up and down
      twice, the thumb on the tonic whatever its colour — right hand 1 2 3 4 5 4 3 2 1 2 3 4 5
      4 3 2 1, left hand 5 4 3 2 1 2 3 4 5 …, eighths (0.25 s);
    - solid triads through their inversions, root position, first, second, root an octave up,
      and back down (quarters, 0.5 s): right hand 1 3 5, 1 2 5, 1 3 5; left hand 5 3 1, 5 3 1,
      5 2 1 — the wider gap, a fourth, goes between the fingers that span it best (3 or 2 to
      5 in the right hand, 3 or 2 to 1 in the left);
    - the same triads broken, each played low, middle, high, middle (sixteenths), with the solid
      triad's fingers, ending on the first triad's lowest note;
    - Alberti bass on I IV I V I in root position (sixteenths, each figure twice): low, high,
      middle, high — left hand 5 1 3 1, right hand 1 5 3 5.
    """
    major, minor = [0, 2, 4, 5, 7], [0, 2, 3, 5, 7]
    for kind, steps in {"major": major, "minor": minor}.items():
        events, t = [], 0.0
        for tonic in range(60, 72):
            run = [0, 1, 2, 3, 4, 3, 2, 1] * 2 + [0]
            for degree in run:
                events.append((t, 0.25, tonic + steps[degree], degree + 1, 0))
                events.append((t, 0.25, tonic - 24 + steps[degree], 5 - degree, 1))
                t += 0.25
            t += 0.5
        write_events(out / f"five_finger_{kind}.txt", events)
    positions = [[0, 4, 7], [4, 7, 12], [7, 12, 16], [12, 16, 19]]
    right = [[1, 3, 5], [1, 2, 5], [1, 3, 5], [1, 3, 5]]
    left = [[5, 3, 1], [5, 3, 1], [5, 2, 1], [5, 3, 1]]
    order = [0, 1, 2, 3, 2, 1, 0]
    solid, broken, t_solid, t_broken = [], [], 0.0, 0.0
    for tonic in range(60, 72):
        for k in order:
            for note, rf, lf in zip(positions[k], right[k], left[k]):
                solid.append((t_solid, 0.5, tonic + note, rf, 0))
                solid.append((t_solid, 0.5, tonic - 24 + note, lf, 1))
            t_solid += 0.5
            for i in (0, 1, 2, 1):
                broken.append((t_broken, 0.125, tonic + positions[k][i], right[k][i], 0))
                broken.append((t_broken, 0.125, tonic - 24 + positions[k][i], left[k][i], 1))
                t_broken += 0.125
        broken.append((t_broken, 0.125, tonic, 1, 0))
        broken.append((t_broken, 0.125, tonic - 24, 5, 1))
        t_solid += 0.5
        t_broken += 0.625
    write_events(out / "solid_triads.txt", solid)
    write_events(out / "broken_triads.txt", broken)
    alberti, t = [], 0.0
    for tonic in range(60, 72):
        for root in (0, 5, 0, 7, 0):
            chord = [root, root + 4, root + 7]
            for _ in range(2):
                for i, rf, lf in ((0, 1, 5), (2, 5, 1), (1, 3, 3), (2, 5, 1)):
                    alberti.append((t, 0.125, tonic + chord[i], rf, 0))
                    alberti.append((t, 0.125, tonic - 24 + chord[i], lf, 1))
                    t += 0.125
        t += 0.5
    write_events(out / "alberti_bass.txt", alberti)



def minor_scales(out):
    """The fifth part, written for `auto`'s twelfth round: harmonic minor scales over two octaves,
    up and down, on all twelve tonics (C4 to F♯4, G4 to B4 an octave lower), hands in parallel two
    octaves apart, with the fingering the scale books give (ABRSM's among them). Each key takes
    the same finger both ways; the fingers from the tonic up, an octave's seven notes, the second
    octave's where it differs, and the top note's:

    - right hand: C, D, E, G, A and B minor 1 2 3 1 2 3 4, top 5; F minor 1 2 3 4 1 2 3, top 4;
      C♯, F♯ and G♯ minor 3 4 1 2 3 1 2, top 3; E♭ minor 3 1 2 3 4 1 2, top 3; B♭ minor
      2 1 2 3 1 2 3, then 4 1 2 3 1 2 3, top 4 — the thumb on white keys only, on the one after
      the black keys it starts on;
    - left hand: C, D, E, F, G and A minor 5 4 3 2 1 3 2, then 1 4 3 2 1 3 2, top 1; B minor
      4 3 2 1 4 3 2, then 1 3 2 1 4 3 2, top 1; F♯ minor 4 3 2 1 3 2 1, top 4; C♯ minor
      3 2 1 4 3 2 1, top 3; G♯ minor 3 2 1 3 2 1 4, top 3; B♭ minor 2 1 3 2 1 4 3, top 2; E♭ minor
      2 1 4 3 2 1 3, top 2.
    """
    harmonic = [0, 2, 3, 5, 7, 8, 11]
    write_minor_scales(out, "harmonic", harmonic, harmonic[::-1], MINOR_SCALES)


def _same(octave, top):
    """Fingers of a scale whose second octave is fingered as its first."""
    return octave, octave, top


_WHITE_RIGHT = ([1, 2, 3, 1, 2, 3, 4], [1, 2, 3, 1, 2, 3, 4], 5)
_WHITE_LEFT = ([5, 4, 3, 2, 1, 3, 2], [1, 4, 3, 2, 1, 3, 2], 1)
# Per minor key, its tonic (the right hand's) and each hand's fingers from the tonic up: the
# first octave's, the second's and the top note's (`minor_scales`' docstring).
MINOR_SCALES = {
    "c": (60, _WHITE_RIGHT, _WHITE_LEFT), "d": (62, _WHITE_RIGHT, _WHITE_LEFT),
    "e": (64, _WHITE_RIGHT, _WHITE_LEFT), "g": (55, _WHITE_RIGHT, _WHITE_LEFT),
    "a": (57, _WHITE_RIGHT, _WHITE_LEFT),
    "b": (59, _WHITE_RIGHT, ([4, 3, 2, 1, 4, 3, 2], [1, 3, 2, 1, 4, 3, 2], 1)),
    "f": (65, _same([1, 2, 3, 4, 1, 2, 3], 4), _WHITE_LEFT),
    "fsharp": (66, _same([3, 4, 1, 2, 3, 1, 2], 3), _same([4, 3, 2, 1, 3, 2, 1], 4)),
    "csharp": (61, _same([3, 4, 1, 2, 3, 1, 2], 3), _same([3, 2, 1, 4, 3, 2, 1], 3)),
    "gsharp": (56, _same([3, 4, 1, 2, 3, 1, 2], 3), _same([3, 2, 1, 3, 2, 1, 4], 3)),
    "bflat": (58, ([2, 1, 2, 3, 1, 2, 3], [4, 1, 2, 3, 1, 2, 3], 4), _same([2, 1, 3, 2, 1, 4, 3], 2)),
    "eflat": (63, _same([3, 1, 2, 3, 4, 1, 2], 3), _same([2, 1, 4, 3, 2, 1, 3], 2)),
}


def write_minor_scales(out, form, up_steps, down_steps, scales):
    """`scales` (keys of `MINOR_SCALES`' shape) over two octaves up (`up_steps` from the tonic)
    and back down (`down_steps`, highest first), each degree on its finger both ways, hands in
    parallel two octaves apart: `scale_{key}_{form}_minor.txt`."""
    for key, (tonic, right, left) in scales.items():
        up = [tonic + 12 * o + step for o in range(2) for step in up_steps] + [tonic + 24]
        down = [tonic + 12 * o + step for o in (1, 0) for step in down_steps]
        notes = up + down

        def by_degree(fingers):
            first, second, top = fingers
            way_up = first + second + [top]
            return way_up + way_up[-2::-1]

        write(out / f"scale_{key}_{form}_minor.txt", list(zip(notes, by_degree(right))),
              list(zip([p - 24 for p in notes], by_degree(left))))


def melodic_minor_scales(out):
    """Melodic minor scales over two octaves, the sixth and seventh degrees raised going up and
    not coming down (the natural minor), on the seven tonics whose fingering the scale books
    give alike for every form of the minor scale and for both ways, each degree on its finger
    whichever key it takes (C, D, E, G and A minor: right hand 1 2 3 1 2 3 4, top 5; left hand
    5 4 3 2 1 3 2, then 1 4 3 2 1 3 2, top 1; B minor's left hand 4 3 2 1 4 3 2, then
    1 3 2 1 4 3 2, top 1; F minor's right hand 1 2 3 4 1 2 3, top 4). Hands in parallel two
    octaves apart, as the harmonic ones (`minor_scales`)."""
    up_steps, down_steps = [0, 2, 3, 5, 7, 9, 11], [10, 8, 7, 5, 3, 2, 0]
    alike = {key: MINOR_SCALES[key] for key in ("c", "d", "e", "g", "a", "b", "f")}
    write_minor_scales(out, "melodic", up_steps, down_steps, alike)


if __name__ == "__main__":
    main()
