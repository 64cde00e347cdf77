"""The training loop's optimiser: realscale.optim.Adam against torch.optim.Adam (foreach, fused).

Case: the main job's training (config/config.yaml): 84 training items x 3 photos = 252 photos
x 12 render views = 3,024 pairs (48 batches of 64), d = 1280 (efficientnet-lite0), hidden
(512, 256), the pairwise method, one torch thread (rule train's). train_scale_model runs with
each optimiser in its place, alternated, from the same seed on the same synthetic data.

  start-up s : building the optimiser and its first step in a fresh process (torch.optim
               imports torch's compiler on first use), median of --repeats processes
  step ms    : one optimiser step alone on the case's 1.4 M weights (gradients set once), median
               of --chunks alternated chunks of 50 steps
  s/epoch    : train_scale_model's epoch time, median of --repeats alternated runs
  spread     : (max - min) / median of those start-ups, chunks or runs
  opt s/job  : start-up + 100 epochs (the config's) x 48 steps x step ms: the optimiser's own time in a train job
  job s      : start-up + 100 epochs x s/epoch: a train job's fit
  ratio      : job s / ours' (above 1: slower than ours)
  max |dp|   : the largest parameter difference from ours after the timed epochs ("small": after
               --check-epochs epochs of a small case with dropout, feature noise and weight decay)
  max |dloss|: the largest difference from ours of an epoch's training loss in the timed runs

Run: python benchmarks/bench_optim.py [--repeats R] [--chunks C] [--epochs E] [--threads N]
"""

from __future__ import annotations

import argparse
import copy
import statistics
import subprocess
import sys
import time
from pathlib import Path
from unittest import mock

import numpy as np
import torch

SCRIPTS = Path(__file__).resolve().parents[1] / "workflow_scripts"
sys.path.insert(0, str(SCRIPTS))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import realscale.train as train_module  # noqa: E402
from bench_train import synthetic_pairs  # noqa: E402
from realscale.optim import Adam  # noqa: E402
from realscale.scale_model import ScaleMLP  # noqa: E402
from realscale.train import TrainConfig, train_scale_model  # noqa: E402

MAIN_CASE = (252, 12, 1280)  # photos, views, feature width
CONFIG_EPOCHS = 100
CHUNK_STEPS = 50


class TorchAdam:
    """torch.optim.Adam and StepLR behind realscale.optim.Adam's interface."""

    def __init__(self, params, lr, weight_decay=0.0, step_size=1, gamma=1.0, **options):
        self.optimizer = torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, **options)
        self.schedule = torch.optim.lr_scheduler.StepLR(self.optimizer, step_size=step_size, gamma=gamma)

    @property
    def lr(self) -> float:
        return self.optimizer.param_groups[0]["lr"]

    def zero_grad(self) -> None:
        self.optimizer.zero_grad(set_to_none=True)

    def step(self) -> None:
        self.optimizer.step()

    def end_epoch(self) -> None:
        self.schedule.step()


#: name: (factory with realscale.optim.Adam's signature, the code that builds it in a fresh process)
VARIANTS = {
    "ours": (Adam, "from realscale.optim import Adam as make"),
    "torch foreach": (
        lambda *a, **k: TorchAdam(*a, foreach=True, **k),
        "make = lambda p, lr: torch.optim.Adam(p, lr=lr, foreach=True)",
    ),
    "torch fused": (
        lambda *a, **k: TorchAdam(*a, fused=True, **k),
        "make = lambda p, lr: torch.optim.Adam(p, lr=lr, fused=True)",
    ),
}


def startup_seconds(make_code: str) -> float:
    """Seconds to build an optimiser and take its first step, in a fresh process (torch imported first)."""
    code = (
        f"import sys, time; sys.path.insert(0, {str(SCRIPTS)!r}); import torch; {make_code}\n"
        "net = torch.nn.Linear(8, 1); net(torch.ones(2, 8)).sum().backward()\n"
        "t = time.perf_counter(); make(net.parameters(), lr=1e-3).step(); print(time.perf_counter() - t)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(result.stdout)


def step_seconds(net: torch.nn.Module, chunks: int) -> dict[str, list[float]]:
    """Per variant, the mean seconds of one step in each of ``chunks`` chunks, the variants alternated."""
    optimizers = {}
    for name, (make, _) in VARIANTS.items():
        own = copy.deepcopy(net)
        for param in own.parameters():
            param.grad = torch.randn_like(param)
        optimizers[name] = make(own.parameters(), lr=1e-4)
        optimizers[name].step()  # allocates the moments
    times = {name: [] for name in VARIANTS}
    for _ in range(chunks):
        for name, optimizer in optimizers.items():
            started = time.perf_counter()
            for _ in range(CHUNK_STEPS):
                optimizer.step()
            times[name].append((time.perf_counter() - started) / CHUNK_STEPS)
    return times


def train(make, data, cfg: TrainConfig):
    """(median epoch seconds, state dict, train losses) of train_scale_model with ``make`` as its Adam."""
    with mock.patch.object(train_module, "Adam", make):
        model, history = train_scale_model(data, np.arange(data.n_photos), "pairwise", cfg, log=lambda _: None)
    state = {k: v.detach().clone() for k, v in model.net.state_dict().items()}
    return median([row["seconds"] for row in history]), state, [row["train_loss"] for row in history]


def max_difference(a: dict, b: dict) -> float:
    return max(float((a[k].double() - b[k].double()).abs().max()) for k in a if a[k].numel())


def median(values: list[float]) -> float:
    return statistics.median(values)


def spread(values: list[float]) -> float:
    return (max(values) - min(values)) / statistics.median(values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="training runs and fresh processes per optimiser")
    parser.add_argument("--chunks", type=int, default=40, help="chunks of 50 timed steps per optimiser")
    parser.add_argument("--epochs", type=int, default=3, help="timed epochs per training run")
    parser.add_argument("--check-epochs", type=int, default=30, help="epochs of the small equivalence case")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)  # for the step timing; train_scale_model sets its own
    n_photos, n_views, dim = MAIN_CASE
    data = synthetic_pairs(n_photos, n_views, dim, seed=0)
    cfg = TrainConfig(epochs=args.epochs, threads=args.threads, device="cpu")
    steps_per_job = CONFIG_EPOCHS * -(-n_photos * n_views // cfg.batch_size)
    # The small case runs what the main one leaves at 0 (dropout, feature noise, weight decay),
    # and warms up: torch.optim's compiler import belongs to start-up, not to the timed runs.
    small_cfg = TrainConfig(epochs=args.check_epochs, lr=3e-3, hidden=(64, 32), dropout=0.1, feature_noise=0.5,
                            weight_decay=1e-3, threads=args.threads, device="cpu")
    small = {name: train(make, synthetic_pairs(60, 4, 32, seed=1), small_cfg)[1] for name, (make, _) in VARIANTS.items()}
    steps = step_seconds(ScaleMLP(2 * dim, cfg.hidden, 0.0, 1.0), args.chunks)
    epochs, startup, final = {name: [] for name in VARIANTS}, {name: [] for name in VARIANTS}, {}
    for _ in range(args.repeats):
        for name, (make, code) in VARIANTS.items():
            seconds, state, losses = train(make, data, cfg)
            epochs[name].append(seconds)
            final.setdefault(name, (state, losses))
            startup[name].append(startup_seconds(code))
    print(
        f"torch {torch.__version__}, threads {args.threads}, {n_photos} photos x {n_views} views = "
        f"{n_photos * n_views} pairs, d = {dim}, batch {cfg.batch_size}, hidden {cfg.hidden}; "
        f"{args.repeats} runs of {args.epochs} epochs and {args.chunks} x {CHUNK_STEPS} steps per optimiser"
    )
    print(
        f"{'optimiser':<14} {'start-up s':>10} {'spread':>6} {'step ms':>7} {'spread':>6} {'s/epoch':>7} {'spread':>6} "
        f"{'opt s/job':>9} {'job s':>6} {'ratio':>6} {'max |dp|':>9} {'max |dloss|':>11} {'small |dp|':>10}"
    )
    job = {name: median(startup[name]) + CONFIG_EPOCHS * median(epochs[name]) for name in VARIANTS}
    for name in VARIANTS:
        (state, losses), (ours_state, ours_losses) = final[name], final["ours"]
        loss_gap = max(abs(a - b) for a, b in zip(losses, ours_losses))
        print(
            f"{name:<14} {median(startup[name]):>10.3f} {spread(startup[name]):>6.0%} "
            f"{1e3 * median(steps[name]):>7.2f} {spread(steps[name]):>6.0%} "
            f"{median(epochs[name]):>7.3f} {spread(epochs[name]):>6.0%} "
            f"{median(startup[name]) + steps_per_job * median(steps[name]):>9.1f} "
            f"{job[name]:>6.1f} {job[name] / job['ours']:>6.3f} {max_difference(state, ours_state):>9.2e} "
            f"{loss_gap:>11.2e} {max_difference(small[name], small['ours']):>10.2e}"
        )


if __name__ == "__main__":
    main()
