"""The warm worker's gain: the tiny workflow end to end with and without it, in one run.

Both runs build the same targets from scratch in fresh work directories, with ``-j2``:
  cold : ``REALSCALE_WORKER=off``, every job starts its own Python and imports what it needs
         (the bare baseline), and
  warm : ``REALSCALE_WORKER=on``, jobs run in forks of one worker that preloaded torch, bpy,
         trimesh and pandas (``realscale/worker.py``).
It reports each run's wall time, its per-rule job-seconds (from Snakemake's log), the ratio,
and whether ``results/metrics.csv`` came out byte-identical. The two runs alternate
(``--repeats``) so that a drift of the machine's speed hits both. Only the ratios mean
anything: the machine's speed varies.

Run: python benchmarks/bench_worker.py [--repeats 1] [--target results/metrics.csv]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "benchmarks"))

from job_seconds import job_seconds  # noqa: E402
from workflow_utils import make_workdir  # noqa: E402


def run(workdir: Path, switch: str, target: str) -> float:
    env = {**os.environ, "REALSCALE_WORKER": switch}
    started = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-j2", target], cwd=workdir, env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - started
    if result.returncode != 0:
        raise RuntimeError(f"snakemake ({switch}) failed in {workdir}:\n{result.stderr[-3000:]}")
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--target", default="results/metrics.csv")
    args = parser.parse_args()
    walls = {"off": [], "on": []}
    with tempfile.TemporaryDirectory(prefix="bench-worker-") as scratch:
        for repeat in range(args.repeats):
            for switch in ("off", "on"):
                workdir = make_workdir(Path(scratch) / f"{switch}{repeat}")
                walls[switch].append(run(workdir, switch, args.target))
                log = sorted((workdir / ".snakemake" / "log").glob("*.log"))[-1]
                seconds = job_seconds(log.read_text().splitlines())
                total = sum(sum(times) for times in seconds.values())
                print(f"{'cold' if switch == 'off' else 'warm'} run {repeat + 1}: {walls[switch][-1]:.1f} s wall, "
                      f"{total:.0f} job-s")
                for rule, times in sorted(seconds.items(), key=lambda kv: -sum(kv[1]))[:8]:
                    print(f"    {rule:20s} {len(times):4d} jobs {sum(times):7.0f} job-s")
        same = all(
            (Path(scratch) / f"on{r}" / args.target).read_bytes() == (Path(scratch) / "off0" / args.target).read_bytes()
            for r in range(args.repeats)
        )
    cold, warm = min(walls["off"]), min(walls["on"])
    print(f"\nbest of {args.repeats}: cold {cold:.1f} s, warm {warm:.1f} s, warm/cold = {warm / cold:.2f}")
    print(f"{args.target} identical in both: {same}")


if __name__ == "__main__":
    main()
