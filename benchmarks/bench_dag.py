"""DAG scale: dry run and no-op check of the real workflow at 1k, 10k and 50k item-frames.

For each size the benchmark writes a workdir whose dataset stage looks finished
(synthetic item sheets, per-item check records and empty data files; nothing is
rendered), then times
  dry run : ``snakemake -n results/metrics.csv`` (every per-item job still to do), and
  no-op   : the same on a workdir whose every output exists (``Nothing to be done``).
The bare baseline is a generated Snakefile with the same number of jobs (one chain of
plain rules per item-frame feeding one aggregate), so "vs bare" is the workflow's own
cost over Snakemake's. "vs linear" is (t / t_smallest) / (n / n_smallest): 1.0 is linear.

Run: python benchmarks/bench_dag.py [--sizes 1000 10000 50000]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow_scripts"))
sys.path.insert(0, str(REPO / "tests"))

from realscale import dataset as ds  # noqa: E402
from realscale.foods import generated_categories, load_foods  # noqa: E402
from workflow_utils import deep_update  # noqa: E402

TARGET = "results/metrics.csv"
DIRECTORY_RULES = {"render_views"}


CPU_SECONDS: dict[str, float] = {}


def snakemake(workdir: Path, *args: str) -> tuple[float, str]:
    """Wall seconds and output of one snakemake call; its CPU seconds go to CPU_SECONDS["last"]."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", *args], cwd=workdir, capture_output=True, text=True
    )
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU_SECONDS["last"] = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    if result.returncode != 0:
        raise RuntimeError(f"snakemake {' '.join(args)} failed in {workdir}:\n{(result.stdout + result.stderr)[-3000:]}")
    return seconds, result.stdout + result.stderr


def job_count(output: str) -> int:
    for line in output.splitlines():
        words = line.split()
        if len(words) == 2 and words[0] == "total" and words[1].isdigit():
            return int(words[1])
    return 0


def make_workdir(root: Path, item_frames: int, frames_per_item: int = 10) -> Path:
    """A checkout whose dataset stage is done: synthetic sheets, check records, empty data files."""
    root.mkdir()
    for name in ("Snakefile", "rules", "workflow_scripts", "report", "profiles"):
        (root / name).symlink_to(REPO / name)
    shutil.copytree(REPO / "config", root / "config")
    foods = generated_categories(load_foods(REPO / "config/foods.csv"))  # the categories synthfood plans
    per_category = max(2, round(item_frames / frames_per_item / len(foods)))
    config = deep_update(
        yaml.safe_load((REPO / "config/config.yaml").read_text()),
        {"dataset": {"frames_per_item": frames_per_item,
                     "synthfood": {"categories": foods, "items_per_category": per_category}}},
    )
    (root / "config/config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    plan = ds.plan_synthfood(
        foods, per_category, frames_per_item, config["dataset"]["seed"], config["dataset"]["test_fraction"]
    )
    items = plan.items.assign(
        gt_volume_ml=100.0, gt_mesh="", food_code="", density_g_per_ml=1.0, kcal_per_g=1.0, gt_mass_g=100.0, gt_kcal=100.0, flag=""
    )
    items["dataset_split"] = items.split
    for item in items.item_id:
        base = root / "data/synthfood" / item
        for sub in ("photos", "masks", "plate_masks"):
            (base / sub).mkdir(parents=True)
            for frame in plan.frames:
                (base / sub / f"{frame}.png").touch()
        (base / "mesh.ply").touch()
        (base / "meta.json").touch()
    (root / "results").mkdir(parents=True, exist_ok=True)
    items[ds.ITEM_COLUMNS].to_csv(root / "results/items.csv", index=False)
    frames = items[["item_id"]].merge(pd.DataFrame({"frame_id": plan.frames}), how="cross")
    frames.reindex(columns=ds.FRAME_COLUMNS).to_csv(root / "results/frames.csv", index=False)
    (root / "results/excluded_items.csv").write_text("item_id,category,split,frame_id,path,reason\n")
    _stagger(root, [root / "data"], [root / "results" / n for n in ("items.csv", "frames.csv", "excluded_items.csv")])
    return root


class Clock:
    """Past mtimes, one second apart, all newer than the code (which is an input of every rule)."""

    def __init__(self) -> None:
        code = max(p.stat().st_mtime for p in (REPO / "workflow_scripts").rglob("*.py"))
        self.stamp = max(code, time.time() - 120) + 1

    def next(self) -> float:
        self.stamp += 1
        return self.stamp


CLOCK: Clock | None = None


def _stagger(root: Path, *stages: list[Path]) -> None:
    """Give each stage's files a later mtime than the one before, as a real run would."""
    for stage in stages:
        stamp = CLOCK.next()
        for top in stage:
            paths = [top] if top.is_file() else [p for p in top.rglob("*") if p.is_file()]
            for path in paths:
                os.utime(path, (stamp, stamp))


def finish_workdir(workdir: Path) -> None:
    """Create every output of the DAG (empty files) with mtimes in rule order, so nothing is left to do."""
    _, summary = snakemake(workdir, TARGET, "--summary")
    by_rule: dict[str, list[str]] = defaultdict(list)
    for line in summary.splitlines():
        fields = line.split("\t")
        if len(fields) >= 3 and fields[0] != "output_file" and fields[2] != "-":
            by_rule[fields[2]].append(fields[0])
    order = _rule_order(workdir)
    for rule in sorted(by_rule, key=order.index):
        stamp = CLOCK.next()
        for name in by_rule[rule]:
            path = workdir / name
            if rule in DIRECTORY_RULES:
                path.mkdir(parents=True, exist_ok=True)
            elif not path.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                path.touch()
            os.utime(path, (stamp, stamp))


def _rule_order(workdir: Path) -> list[str]:
    """Rules in dependency order, from ``snakemake --rulegraph``."""
    _, dot = snakemake(workdir, TARGET, "--rulegraph")
    names, edges = {}, []
    for line in dot.splitlines():
        line = line.strip()
        if "[label = " in line:
            node, label = line.split("[label = ", 1)
            names[node.strip()] = label.split('"')[1]
        elif "->" in line:
            a, b = (part.strip() for part in line.split("->"))
            edges.append((a, b))
    order, placed = [], set()
    while len(order) < len(names):
        for node in names:
            if node not in placed and all(a in placed for a, b in edges if b == node):
                order.append(names[node])
                placed.add(node)
    return order + [r for r in ("item_sheets", "synthfood_item") if r not in order]


BARE_RULES = ("a", "b", "c", "d", "e")


def make_bare(root: Path, item_frames: int, finished: bool) -> Path:
    """The same number of jobs as plain rules: no input functions, no config, no library."""
    root.mkdir()
    chain = []
    for prev, rule in zip((None, *BARE_RULES), BARE_RULES):
        source = f'        "bare/{prev}/{{item}}.txt",\n' if prev else ""
        chain.append(
            f"rule {rule}:\n    input:\n{source}    output:\n        \"bare/{rule}/{{item}}.txt\",\n"
            "    shell:\n        \"touch {output}\"\n"
        )
    snakefile = (
        f"ITEMS = [f'i{{n:06d}}' for n in range({item_frames})]\n\n"
        f"rule aggregate:\n    input:\n        expand('bare/{BARE_RULES[-1]}/{{item}}.txt', item=ITEMS),\n"
        "    output:\n        'bare/all.txt',\n    shell:\n        'touch {output}'\n\n" + "\n".join(chain)
    )
    (root / "Snakefile").write_text(snakefile)
    if finished:
        for rule in BARE_RULES:
            stamp = CLOCK.next()
            folder = root / "bare" / rule
            folder.mkdir(parents=True)
            for n in range(item_frames):
                path = folder / f"i{n:06d}.txt"
                path.touch()
                os.utime(path, (stamp, stamp))
        (root / "bare/all.txt").touch()
    return root


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 50000])
    args = parser.parse_args()
    global CLOCK
    CLOCK = Clock()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_dag_") as tmp:
        for n in args.sizes:
            workdir = make_workdir(Path(tmp) / f"wf{n}", n)
            dry, out = snakemake(workdir, TARGET, "-n", "--quiet", "rules")
            dry_cpu = CPU_SECONDS["last"]
            jobs = job_count(out)
            bare_dry, _ = snakemake(make_bare(Path(tmp) / f"bare{n}", jobs // len(BARE_RULES), False), "-n", "--quiet", "rules")
            finish_workdir(workdir)
            noop, out = snakemake(workdir, TARGET, "-n")
            noop_cpu = CPU_SECONDS["last"]
            if "Nothing to be done" not in out:
                raise RuntimeError(f"the finished workdir at n={n} still has work:\n{out[-2000:]}")
            bare_noop, _ = snakemake(make_bare(Path(tmp) / f"bare_done{n}", jobs // len(BARE_RULES), True), "-n")
            rows.append((n, jobs, dry, bare_dry, noop, bare_noop))
            print(
                f"n={n}: {jobs} jobs, dry run {dry:.1f} s wall / {dry_cpu:.1f} s CPU (bare {bare_dry:.1f} s), "
                f"no-op {noop:.1f} s wall / {noop_cpu:.1f} s CPU (bare {bare_noop:.1f} s)",
                flush=True,
            )
            shutil.rmtree(workdir)
    n0, _, dry0, _, noop0, _ = rows[0]
    print("\n| item-frames | jobs | dry run (s) | vs bare | vs linear | no-op (s) | vs bare | vs linear |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for n, jobs, dry, bare_dry, noop, bare_noop in rows:
        print(
            f"| {n:,} | {jobs:,} | {dry:.1f} | {dry / bare_dry:.2f} | {(dry / dry0) / (n / n0):.2f} "
            f"| {noop:.1f} | {noop / bare_noop:.2f} | {(noop / noop0) / (n / n0):.2f} |"
        )


if __name__ == "__main__":
    main()
