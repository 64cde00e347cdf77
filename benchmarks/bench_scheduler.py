"""Snakemake's own CPU in a local run, with and without rules/scheduling.smk's hook.

For each job count the benchmark writes a workflow of that many trivial jobs (a short sleep,
two at a time, like the main job's short per-item jobs) and runs it with ``-j2`` twice:
  bare : Snakemake as it comes (its job rate limit re-arms timer threads, one chain per
         finished job), and
  hook : the same Snakefile including ``rules/scheduling.smk`` (no rate limit in local runs).
It reports the wall time, the CPU seconds of the Snakemake process itself (its jobs' shells
excluded) and the most threads it had at once. Only the ratios of a run mean anything: the
machine's speed varies.

Run: python benchmarks/bench_scheduler.py [--jobs 100 300] [--sleep 0.3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

REPO = Path(__file__).resolve().parents[1]


def write_workflow(workdir: Path, n_jobs: int, sleep_s: float, hook: bool) -> None:
    include = f'include: "{REPO / "rules" / "scheduling.smk"}"\n\n' if hook else ""
    (workdir / "Snakefile").write_text(
        f"{include}"
        "rule all:\n"
        f"    input: expand('out/{{i}}.txt', i=range({n_jobs}))\n\n"
        "rule one:\n"
        "    output: 'out/{i}.txt'\n"
        f"    shell: 'sleep {sleep_s}; touch {{output}}'\n"
    )


def run(workdir: Path) -> dict[str, float]:
    """Wall seconds, the Snakemake process's own CPU seconds and its peak thread count."""
    command = [sys.executable, "-m", "snakemake", "-j2", "--quiet", "all"]
    start = time.perf_counter()
    process = subprocess.Popen(command, cwd=workdir, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    watched = psutil.Process(process.pid)
    cpu, threads = 0.0, 0
    while process.poll() is None:
        try:
            times = watched.cpu_times()
            cpu, threads = times.user + times.system, max(threads, watched.num_threads())
        except psutil.Error:
            pass
        time.sleep(0.2)
    wall = time.perf_counter() - start
    if process.returncode != 0:
        raise RuntimeError(f"snakemake failed in {workdir}:\n{process.stderr.read().decode()[-2000:]}")
    return {"wall_s": wall, "cpu_s": cpu, "threads": threads}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--jobs", type=int, nargs="+", default=[100, 300])
    parser.add_argument("--sleep", type=float, default=0.3, help="seconds each job sleeps")
    args = parser.parse_args()
    print(f"{'jobs':>5} {'variant':>7} {'wall s':>8} {'own CPU s':>10} {'threads':>8}  {'CPU vs bare':>11}")
    for n_jobs in args.jobs:
        bare_cpu = None
        for variant in ("bare", "hook"):
            with tempfile.TemporaryDirectory(prefix=f"bench_scheduler_{variant}_") as tmp:
                workdir = Path(tmp)
                write_workflow(workdir, n_jobs, args.sleep, hook=variant == "hook")
                result = run(workdir)
            bare_cpu = result["cpu_s"] if variant == "bare" else bare_cpu
            ratio = result["cpu_s"] / bare_cpu if bare_cpu else float("nan")
            print(
                f"{n_jobs:>5} {variant:>7} {result['wall_s']:>8.1f} {result['cpu_s']:>10.1f} "
                f"{result['threads']:>8d}  {ratio:>11.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
