"""Throughput of the ``silhouette`` reconstructor against a bare trimesh load+save.

Run: python benchmarks/bench_reconstruct.py [--repeats N]
Times mask PNG -> canonical .ply + JSON sidecar (reconstruct_to_files), and, as the
bare baseline, trimesh.load + export of the very mesh it wrote, in the same run.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

import numpy as np  # noqa: E402
import trimesh  # noqa: E402
from PIL import Image  # noqa: E402

from realscale.reconstruct import reconstruct_to_files  # noqa: E402

PHOTO_SHAPE = (480, 640)  # pixels, a typical downsized phone photo


def _blob_mask(shape: tuple[int, int]) -> np.ndarray:
    """A food-like blob: an ellipse with a bump, about a quarter of the frame."""
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    ellipse = ((rows - 250) / 120) ** 2 + ((cols - 320) / 180) ** 2 < 1
    bump = (rows - 170) ** 2 + (cols - 420) ** 2 < 70**2
    return ellipse | bump


def _rate(function, repeats: int) -> float:
    function()  # warm-up: imports and caches
    started = time.perf_counter()
    for _ in range(repeats):
        function()
    return repeats / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=60)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        mask = _blob_mask(PHOTO_SHAPE)
        Image.fromarray(np.where(mask, 255, 0).astype(np.uint8)).save(folder / "mask.png")
        Image.fromarray(np.dstack([mask.astype(np.uint8) * 200] * 3)).save(folder / "photo.png")
        out_mesh, out_json = folder / "mesh.ply", folder / "mesh.json"

        def silhouette() -> None:
            reconstruct_to_files(
                "silhouette", folder / "photo.png", folder / "mask.png", out_mesh, out_json, {}, "bench", "f0"
            )

        def bare() -> None:
            trimesh.load(out_mesh).export(folder / "copy.ply")

        silhouette_rate = _rate(silhouette, args.repeats)
        bare_rate = _rate(bare, args.repeats)
        faces = len(trimesh.load(out_mesh).faces)
    print(
        f"mask {PHOTO_SHAPE[1]}x{PHOTO_SHAPE[0]} px, mesh {faces} faces, {args.repeats} repeats, OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}"
    )
    print(f"{'step':<40}{'meshes/s':>10}{'ms/mesh':>10}")
    print(f"{'silhouette (mask -> .ply + sidecar)':<40}{silhouette_rate:>10.1f}{1000 / silhouette_rate:>10.1f}")
    print(f"{'bare trimesh load + save':<40}{bare_rate:>10.1f}{1000 / bare_rate:>10.1f}")
    print(f"{'ratio silhouette / bare (throughput)':<40}{silhouette_rate / bare_rate:>10.3f}")


if __name__ == "__main__":
    main()
