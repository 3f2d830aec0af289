"""Writes a FürElise-layout release of made-up pieces at real sizes, for bench/furelise_bench.sh.

    python bench/make_release.py OUT PIECES FRAMES VERTS MESHES

PIECES pieces of FRAMES frames each (59.94 fps; 36 000 is a ten-minute capture), each hand with
VERTS MANO vertices per frame (the release has 778) as float32, pickled with protocol 4 as
Python's default pickles; the right thumb presses C4 once a second. MESHES is a folder of key
meshes (`tipiano piano mesh --out MESHES`). Needs numpy.
"""
import json
import os
import pickle
import shutil
import struct
import sys

import numpy as np

FPS = 60000 / 1001


def hands(frames):
    """Both hands' joints, frames x 21 x 3, piano frame: resting over five white keys, the right
    thumb down on C4 for the first 0.4 s of every second."""
    t = np.arange(frames) / FPS
    down = (t % 1.0) < 0.4
    out = {}
    for side, base in (("left", 14), ("right", 23)):
        j = np.zeros((frames, 21, 3), np.float32)
        j[:, 0] = [0.25, (base + 2) * 0.0235 + 0.01125, 0.06]
        for finger in range(5):
            y = (base + finger) * 0.0235 + 0.01125
            tip_z = np.full(frames, 0.014)
            if side == "right" and finger == 0:
                tip_z[down] = -0.004
            for seg in range(4):
                s = (seg + 1) / 4
                j[:, 1 + 4 * finger + seg, 0] = 0.25 - 0.13 * s
                j[:, 1 + 4 * finger + seg, 1] = y
                j[:, 1 + 4 * finger + seg, 2] = 0.06 + (tip_z - 0.06) * s
        out[side] = j
    return out


def midi_file(seconds):
    """C4 for 0.4 s at every whole second, 120 bpm, 480 ticks a quarter."""
    track = b"\x00\xff\x51\x03" + (500000).to_bytes(3, "big")
    now = 0
    for second in range(int(seconds)):
        for tick, status, vel in ((second * 960, 0x90, 80), (second * 960 + 384, 0x80, 0)):
            delta, now = tick - now, tick
            var = bytearray([delta & 0x7F])
            delta >>= 7
            while delta:
                var.insert(0, 0x80 | (delta & 0x7F))
                delta >>= 7
            track += bytes(var) + bytes([status, 60, vel])
    track += b"\x00\xff\x2f\x00"
    return b"MThd" + struct.pack(">IHHH", 6, 0, 1, 480) + b"MTrk" + struct.pack(">I", len(track)) + track


def main():
    out, pieces, frames, verts, meshes = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
    shutil.rmtree(out, ignore_errors=True)
    shutil.copytree(meshes, os.path.join(out, "piano_meshes"))
    joints = hands(frames)
    # One array per hand, as the release has (a shared one would be pickled once).
    vertices = {side: np.full((frames, verts, 3), 0.1 if side == "left" else 0.2, np.float32)
                for side in ("left", "right")}
    listing = []
    for number in range(pieces):
        folder = os.path.join(out, "dataset", f"{number:03d}")
        os.makedirs(folder)
        motion = {side: {"joints": joints[side], "mano_params": {"betas": np.zeros(10, np.float32)},
                         "vertices": vertices[side]} for side in ("left", "right")}
        with open(os.path.join(folder, "motion.pkl"), "wb") as fh:
            pickle.dump(motion, fh, protocol=4)
        with open(os.path.join(folder, "midi.mid"), "wb") as fh:
            fh.write(midi_file(frames / FPS))
        listing.append({"name": f"Bench piece {number}", "composer": "Nobody", "piece_id": number,
                        "subject_id": number % 15})
    with open(os.path.join(out, "metadata.json"), "w") as fh:
        json.dump(listing, fh)


if __name__ == "__main__":
    main()
