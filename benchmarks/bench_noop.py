"""No-op check: ``snakemake -n results/metrics.csv`` on a finished workdir, with and without the
Snakefile's ``gc.freeze()``.

The workdir is bench_dag's (the real workflow, a dataset stage that looks finished, every
output present as an empty file) at the main job's size by default: 84 items x 3 frames. The
bare baseline is the same Snakefile less its ``gc.freeze()`` line, written beside it so that
its includes resolve to the same rules. The two are timed in turn, ``--repeats`` times each,
so that a slow spell of the machine hits both.

Run: python benchmarks/bench_noop.py [--item-frames 252] [--repeats 10]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_dag  # noqa: E402

FREEZE = "gc.freeze()\n"


def unfrozen_snakefile(workdir: Path) -> str:
    """Write the workdir's Snakefile less its gc.freeze() line beside it; its name."""
    text = (workdir / "Snakefile").read_text()
    if FREEZE not in text:
        raise SystemExit("the Snakefile has no gc.freeze() line: nothing to compare")
    name = "Snakefile.unfrozen"
    (workdir / name).write_text(text.replace(FREEZE, ""))
    return name


def noop_seconds(workdir: Path, *extra: str) -> float:
    seconds, out = bench_dag.snakemake(workdir, *extra, bench_dag.TARGET, "-n")
    if "Nothing to be done" not in out:
        raise RuntimeError(f"the finished workdir still has work:\n{out[-2000:]}")
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--item-frames", type=int, default=252)
    parser.add_argument("--frames-per-item", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    bench_dag.CLOCK = bench_dag.Clock()
    with tempfile.TemporaryDirectory(prefix="bench_noop_") as tmp:
        workdir = bench_dag.make_workdir(Path(tmp) / "wf", args.item_frames, args.frames_per_item)
        bench_dag.finish_workdir(workdir)
        unfrozen = unfrozen_snakefile(workdir)
        noop_seconds(workdir)  # warm the file cache for both
        frozen, bare = [], []
        for _ in range(args.repeats):
            frozen.append(noop_seconds(workdir))
            bare.append(noop_seconds(workdir, "-s", unfrozen))
    print(f"no-op at {args.item_frames} item-frames, {args.repeats} runs each (seconds):")
    print("| Snakefile | min | median | max |")
    print("| --- | ---: | ---: | ---: |")
    for name, times in (("with gc.freeze()", frozen), ("without (bare)", bare)):
        print(f"| {name} | {min(times):.2f} | {statistics.median(times):.2f} | {max(times):.2f} |")
    print(f"median ratio with / without: {statistics.median(frozen) / statistics.median(bare):.2f}")


if __name__ == "__main__":
    main()
