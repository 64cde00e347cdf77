"""A stand-in external single-view reconstructor for the ``command`` backend tests.

Usage: python stub_reconstructor.py PHOTO --output-dir DIR [--mode ok|fail|nothing|hang]
       [--radii A B C]

``ok`` reads the photo (as a real tool would) and writes an ellipsoid to
``DIR/0/mesh.obj``, the layout TripoSR uses; ``fail`` exits 3 with a message on
stderr; ``nothing`` exits 0 without writing; ``hang`` sleeps far past any test
timeout. Only numpy and Pillow, so it starts fast.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image

RINGS, SEGMENTS = 16, 32  # latitude rings and longitude segments of the ellipsoid
HANG_SECONDS = 600


def ellipsoid_obj(radii: tuple[float, float, float]) -> str:
    """OBJ text of a closed, outward-wound UV ellipsoid with the given semi-axes."""
    lines = [f"v 0 0 {radii[2]}"]
    for ring in range(1, RINGS):
        theta = np.pi * ring / RINGS
        for seg in range(SEGMENTS):
            phi = 2 * np.pi * seg / SEGMENTS
            x, y, z = np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)
            lines.append(f"v {radii[0] * x:.6f} {radii[1] * y:.6f} {radii[2] * z:.6f}")
    lines.append(f"v 0 0 {-radii[2]}")
    bottom = 1 + (RINGS - 1) * SEGMENTS  # 0-based index of the south pole

    def ring_vertex(ring: int, seg: int) -> int:  # 1-based OBJ index
        return 2 + (ring - 1) * SEGMENTS + seg % SEGMENTS

    for seg in range(SEGMENTS):
        lines.append(f"f 1 {ring_vertex(1, seg)} {ring_vertex(1, seg + 1)}")
        lines.append(f"f {bottom + 1} {ring_vertex(RINGS - 1, seg + 1)} {ring_vertex(RINGS - 1, seg)}")
    for ring in range(1, RINGS - 1):
        for seg in range(SEGMENTS):
            a, b = ring_vertex(ring, seg), ring_vertex(ring, seg + 1)
            c, d = ring_vertex(ring + 1, seg), ring_vertex(ring + 1, seg + 1)
            lines.append(f"f {a} {c} {d}")
            lines.append(f"f {a} {d} {b}")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("photo")
    parser.add_argument("--output-dir", required=True)
    parser.add_argument("--mode", choices=["ok", "fail", "nothing", "hang"], default="ok")
    parser.add_argument("--radii", type=float, nargs=3, default=(2.0, 1.0, 0.5))
    parser.add_argument("--pid-file", help="write this process's id here (lets tests check it was killed)")
    args = parser.parse_args()
    if args.mode == "fail":
        print("stub reconstructor: simulated CUDA out of memory", file=sys.stderr)
        return 3
    if args.pid_file:
        Path(args.pid_file).write_text(str(os.getpid()))
    if args.mode == "hang":
        time.sleep(HANG_SECONDS)
        return 0
    Image.open(args.photo).load()
    if args.mode == "ok":
        out = Path(args.output_dir) / "0"
        out.mkdir(parents=True, exist_ok=True)
        (out / "mesh.obj").write_text(ellipsoid_obj(tuple(args.radii)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
