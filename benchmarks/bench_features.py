"""Images/s of the feature step (embed_images on PNG files) against a bare torch loop, and one
embedding job's seconds with each runtime.

The bare loop runs the same model and batch size over tensors that were decoded and
preprocessed beforehand, so the ratio shows what decoding, batching and checks cost; the
step runs once on the torch model and once on its ONNX export (features.runtime: onnx).
CLIP ViT-L/14@336 runs with RANDOM weights (full-size architecture): timing only.
The job table times a fresh process embedding one main-job item (3 photos of 224x168, 12
renders of 128 px, one thread as in the workflow), start-up and model load included.

    python benchmarks/bench_features.py [--threads 2]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from realscale import encoders, features, versions  # noqa: E402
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


JOB_CODE = """
import sys, glob
from realscale.features import Encoding, embed_item
folder = sys.argv[1]
onnx = sys.argv[2] or None
embed_item(sorted(glob.glob(folder + "/photo_*.png")), {"silhouette": [folder + "/renders"]}, folder + "/p.npy",
           {"silhouette": folder + "/r.npy"}, Encoding("efficientnet-lite0", threads=1, onnx=onnx))
"""


def _item_folder(folder: Path) -> None:
    import json

    for index in range(3):
        save_image(folder / f"photo_{index}.png", rng_for("bench_job", index).integers(0, 256, (168, 224, 3), dtype=np.uint8))
    (folder / "renders").mkdir()
    views = []
    for index in range(12):
        save_image(folder / "renders" / f"view_{index:02d}.png", rng_for("bench_view", index).integers(0, 256, (128, 128, 4), dtype=np.uint8))
        views.append({"file": f"view_{index:02d}.png"})
    (folder / "renders" / "views.json").write_text(json.dumps(views))


def _job_seconds(folder: Path, onnx: Path, rounds: int = 3) -> tuple[float, float]:
    """Best-of-``rounds`` seconds of one embedding job with torch and with ``onnx``, interleaved."""
    scripts = Path(__file__).resolve().parents[1] / "workflow_scripts"
    times: dict[str, list[float]] = {"": [], str(onnx): []}
    for round_index in range(rounds):
        order = list(times) if round_index % 2 == 0 else list(times)[::-1]
        for runtime in order:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", JOB_CODE, str(folder), runtime], cwd=scripts, check=True)
            times[runtime].append(time.perf_counter() - start)
    return min(times[""]), min(times[str(onnx)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    exported: dict[str, Path] = {}  # encoder -> its ONNX export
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
            runtimes = {"torch": (model, preprocess)}
            if not random_weights:  # ViT-L's export takes minutes; the runtime's gain is measured on lite0
                exported[name] = Path(tmp) / f"{name}.onnx"
                encoders.export_onnx(model, preprocess, exported[name], versions.feature_version(name))
                onnx = features.OnnxEncoder(exported[name], threads=args.threads)
                runtimes["onnx"] = (onnx, onnx.preprocess)
            bare_times, flow_times = [], {runtime: [] for runtime in runtimes}
            for round_index in range(rounds):
                # Alternate the order so drift on a shared CPU does not favour one side.
                order = list(runtimes) if round_index % 2 == 0 else list(runtimes)[::-1]
                bare_times.append(_bare_loop(model, batches))
                for runtime in order:
                    flow_times[runtime].append(_workflow(*runtimes[runtime], paths, batch_size))
            bare_s = min(bare_times)
            for runtime, times in flow_times.items():
                flow_s = min(times)
                rows.append((name + (" (RANDOM weights)" if random_weights else ""), runtime, count, batch_size,
                             count / bare_s, count / flow_s, bare_s / flow_s))
        item = Path(tmp) / "item"
        item.mkdir()
        _item_folder(item)
        job_torch, job_onnx = _job_seconds(item, exported["efficientnet-lite0"])
    print(f"threads={args.threads}, device=cpu, photos {PHOTO_SHAPE[1]}x{PHOTO_SHAPE[0]} PNG, best of rounds")
    print(f"{'encoder':36s} {'step':>5s} {'images':>6s} {'batch':>5s} {'bare img/s':>10s} {'step img/s':>10s} {'ratio':>6s}")
    for name, runtime, count, batch, bare, flow, ratio in rows:
        print(f"{name:36s} {runtime:>5s} {count:6d} {batch:5d} {bare:10.2f} {flow:10.2f} {ratio:6.2f}")
    print("\none embedding job (fresh process, 15 images, 1 thread), best of 3:")
    print(f"  torch {job_torch:.2f} s, onnx {job_onnx:.2f} s: {job_torch / job_onnx:.2f}x faster")


if __name__ == "__main__":
    main()
