"""Images/s of the feature step (embed_images on PNG files) against a bare torch loop.

The bare loop runs the same model and batch size over tensors that were decoded and
preprocessed beforehand, so the ratio shows what decoding, batching and checks cost.
CLIP ViT-L/14@336 runs with RANDOM weights (full-size architecture): timing only.

    python benchmarks/bench_features.py [--threads 2]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from realscale import encoders, features  # noqa: E402
from realscale.io import load_image, save_image  # noqa: E402
from realscale.seeding import rng_for  # noqa: E402

PHOTO_SHAPE = (480, 640)  # typical phone-photo aspect, downsized
CASES = (
    # name, images, batch size, random weights?, timed rounds (each: bare then step, order alternating)
    ("efficientnet-lite0", 48, 16, False, 2),
    ("clip-vit-l-14-336", 2, 2, True, 1),
)


def _write_photos(folder: Path, count: int) -> list[Path]:
    paths = []
    for index in range(count):
        rng = rng_for("bench_features", index)
        base = rng.integers(0, 256, (PHOTO_SHAPE[0] // 16, PHOTO_SHAPE[1] // 16, 3), dtype=np.uint8)
        image = np.kron(base, np.ones((16, 16, 1), np.uint8))  # blocky, so PNG size is realistic
        paths.append(folder / f"photo_{index:03d}.png")
        save_image(paths[-1], image)
    return paths


def _bare_loop(model, batches: list[torch.Tensor]) -> float:
    start = time.perf_counter()
    for batch in batches:
        model(batch)
    return time.perf_counter() - start


def _workflow(model, preprocess, paths, batch_size) -> float:
    start = time.perf_counter()
    features.embed_images(paths, model, preprocess, batch_size=batch_size, device="cpu")
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, count, batch_size, random_weights, rounds in CASES:
            paths = _write_photos(Path(tmp), count)
            if random_weights:
                model, preprocess, _ = encoders.random_init_encoder(name, seed=0)
            else:
                model, preprocess, _ = encoders.load_encoder(name)
            tensors = [preprocess(load_image(p, mode="RGBA")) for p in paths]
            batches = [torch.stack(tensors[i : i + batch_size]) for i in range(0, count, batch_size)]
            model(batches[0])  # warm-up: allocator, oneDNN kernels
            bare_times, flow_times = [], []
            for round_index in range(rounds):
                # Alternate the order so drift on a shared CPU does not favour one side.
                if round_index % 2 == 0:
                    bare_times.append(_bare_loop(model, batches))
                    flow_times.append(_workflow(model, preprocess, paths, batch_size))
                else:
                    flow_times.append(_workflow(model, preprocess, paths, batch_size))
                    bare_times.append(_bare_loop(model, batches))
            bare_s, flow_s = min(bare_times), min(flow_times)
            rows.append((name + (" (RANDOM weights)" if random_weights else ""), count, batch_size,
                         count / bare_s, count / flow_s, bare_s / flow_s))
    print(f"threads={args.threads}, device=cpu, photos {PHOTO_SHAPE[1]}x{PHOTO_SHAPE[0]} PNG, best of rounds")
    print(f"{'encoder':36s} {'images':>6s} {'batch':>5s} {'bare img/s':>10s} {'step img/s':>10s} {'ratio':>6s}")
    for name, count, batch, bare, flow, ratio in rows:
        print(f"{name:36s} {count:6d} {batch:5d} {bare:10.2f} {flow:10.2f} {ratio:6.2f}")


if __name__ == "__main__":
    main()
