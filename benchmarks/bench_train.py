"""Training throughput of train_scale_model against a bare torch loop of the same MLP.

Cases (pairwise method, batch size 64, hidden (512, 256), Adam):
  default-dataset : 400 train photos x 15 views = 6,000 pairs, d = 1280 (efficientnet-lite0)
  metafood3d-size : 400,000 pairs (5,334 photos x 75 views), the paper's MetaFood3D training size.
                    On a CPU one epoch at d = 1280 takes minutes, so by default this case uses
                    d = 128: the pair tables have the full size, the per-step work is 10x smaller,
                    which makes the loop's own overhead (gather, shuffle, logging) count *more*
                    in the ratio. ``--full`` runs d = 1280 (meant for a GPU).
The bare loop trains the same layers (Linear-ReLU-Linear-ReLU-Linear, same bounded output
and normalized L1 loss) with torch.optim.Adam's default CPU update (single-tensor), on a
pre-built, pre-standardized (pairs, 2d) tensor sliced by a random permutation. Ratio = bare seconds per epoch / train_scale_model seconds per epoch
(1.0: no overhead; target >= 0.9).

Run: python benchmarks/bench_train.py [--threads N] [--epochs E] [--full]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from realscale.scale_model import PairData, normalized_l1  # noqa: E402
from realscale.train import TrainConfig, train_scale_model  # noqa: E402

BATCH_SIZE = 64
HIDDEN = (512, 256)


def synthetic_pairs(n_photos: int, n_views: int, dim: int, seed: int) -> PairData:
    rng = np.random.default_rng(seed)
    return PairData(
        photo_feats=rng.standard_normal((n_photos, dim), dtype=np.float32),
        render_feats=rng.standard_normal((n_photos, n_views, dim), dtype=np.float32),
        photo_render=np.arange(n_photos),
        target=np.exp(rng.uniform(-1.0, 2.0, n_photos)).astype(np.float32),
    )


def time_library(data: PairData, epochs: int, threads: int, device: str) -> float:
    """Fastest epoch of train_scale_model, in seconds (training time from its history)."""
    cfg = TrainConfig(epochs=epochs, batch_size=BATCH_SIZE, hidden=HIDDEN, threads=threads, device=device)
    _, history = train_scale_model(data, np.arange(data.n_photos), "pairwise", cfg, log=lambda s: None)
    return min(row["seconds"] for row in history)


def time_bare(data: PairData, epochs: int, threads: int, device: str) -> float:
    """Fastest epoch, in seconds, of a minimal loop of the same MLP over an in-memory pair tensor."""
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    dev = torch.device(
        "cuda" if device == "auto" and torch.cuda.is_available() else ("cpu" if device == "auto" else device)
    )
    n, m, d = data.n_photos, data.n_views, data.feat_dim
    photo = np.repeat(data.photo_feats, m, axis=0)
    render = data.render_feats.reshape(n * m, d)
    pairs = torch.as_tensor(np.concatenate([photo, render], axis=1), device=dev)
    del photo
    pairs = (pairs - pairs.mean(0)) / pairs.std(0)
    target = torch.as_tensor(np.repeat(data.target, m), device=dev)
    lo, hi = float(np.log(data.target).min() - np.log(2)), float(np.log(data.target).max() + np.log(2))
    net = nn.Sequential(
        nn.Linear(2 * d, HIDDEN[0]),
        nn.ReLU(),
        nn.Linear(HIDDEN[0], HIDDEN[1]),
        nn.ReLU(),
        nn.Linear(HIDDEN[1], 1),
    ).to(dev)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-4)
    generator = torch.Generator().manual_seed(0)
    seconds = []
    for _ in range(epochs):
        started = time.perf_counter()
        order = torch.randperm(len(target), generator=generator).to(dev)
        for start in range(0, len(target), BATCH_SIZE):
            batch = order[start : start + BATCH_SIZE]
            pred = torch.exp(lo + (hi - lo) * torch.sigmoid(net(pairs[batch]).squeeze(-1)))
            loss = normalized_l1(pred, target[batch])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
        if dev.type == "cuda":
            torch.cuda.synchronize()
        seconds.append(time.perf_counter() - started)
    return min(seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--epochs", type=int, default=1, help="epochs per run")
    parser.add_argument("--repeats", type=int, default=2, help="alternated runs per loop and case")
    parser.add_argument("--device", default="auto")
    parser.add_argument("--full", action="store_true", help="d = 1280 for the 400k-pair case too")
    args = parser.parse_args()
    cases = [
        ("default-dataset", 400, 15, 1280),
        ("metafood3d-size", 5334, 75, 1280 if args.full else 128),
    ]
    print(
        f"torch {torch.__version__}, threads {args.threads}, device {args.device}, batch {BATCH_SIZE}, "
        f"hidden {HIDDEN}, best epoch of {args.repeats} x {args.epochs} per loop"
    )
    print(
        f"{'case':<16} {'pairs':>8} {'d':>5} {'bare s/ep':>10} {'lib s/ep':>10} "
        f"{'bare ep/s':>10} {'lib ep/s':>10} {'ratio':>6}"
    )
    for name, n_photos, n_views, dim in cases:
        data = synthetic_pairs(n_photos, n_views, dim, seed=0)
        # Warm-up so neither loop pays one-off allocator / kernel start-up costs.
        warm = synthetic_pairs(20, 4, dim, seed=1)
        time_library(warm, 1, args.threads, args.device)
        time_bare(warm, 1, args.threads, args.device)
        # Alternate the loops and keep each one's fastest epoch, so load from other
        # processes on a shared machine hits both alike.
        bare, lib = float("inf"), float("inf")
        for _ in range(args.repeats):
            bare = min(bare, time_bare(data, args.epochs, args.threads, args.device))
            lib = min(lib, time_library(data, args.epochs, args.threads, args.device))
        ratio = bare / lib
        print(
            f"{name:<16} {n_photos * n_views:>8} {dim:>5} {bare:>10.3f} {lib:>10.3f} "
            f"{1 / bare:>10.3f} {1 / lib:>10.3f} {ratio:>6.2f}"
        )


if __name__ == "__main__":
    main()
