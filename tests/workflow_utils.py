"""Run the real workflow on a tiny config in a temporary directory."""

from __future__ import annotations

import copy
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
CODE = ("Snakefile", "rules", "workflow_scripts", "report", "profiles")
TARGETS = ("results/metrics.csv", "results/plots/est_vs_gt.png")

TINY = {
    "dataset": {
        "seed": 0,
        "test_fraction": 0.5,
        "frames_per_item": 1,
        "synthfood": {
            "categories": ["apple", "cheese"],
            "items_per_category": 2,
            "photo": {"resolution": 96, "samples": 2, "denoise": False},
        },
    },
    "render": {"views": 3, "resolution": 64, "samples": 2},
    "features": {"batch_size": 8},
    "train": {"epochs": 3, "hidden": [32, 16]},
    "predict": {"views": 3},
    "evaluate": {"ablation_views": [1, 3], "extra_recons": ["oracle"]},
    "cross_validate": {"folds": 2},  # the main job's two training items; the estimates' CV has all four
    # the finders' own photos: two small ones, without a card (the fresh-photos test checks that none is sought)
    "find": {"shoot": {"items": 2, "frames_per_item": 1, "photo": {"resolution": 128, "cards": {"probability": 0.0}}}},
}


def deep_update(base: dict, extra: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_update(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def make_workdir(root: Path, overrides: dict | None = None) -> Path:
    """A workflow checkout in ``root`` (code symlinked, config copied) with the tiny config applied."""
    root.mkdir(parents=True, exist_ok=True)
    for name in CODE:
        target = root / name
        if not target.exists():
            target.symlink_to(REPO / name)
    shutil.copytree(REPO / "config", root / "config", dirs_exist_ok=True)
    base = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    config = deep_update(deep_update(base, TINY), overrides or {})
    (root / "config" / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    return root


def readme_commands() -> tuple[list[str], list[str]]:
    """The arguments of the README's quick-start ``snakemake`` command and of its report command."""
    readme = (REPO / "README.md").read_text()
    section = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block, "README's Quick start has no ```bash block"
    runs = [part.strip() for part in block.group(1).split("&&") if part.strip().startswith("snakemake")]
    assert runs, f"README's quick start runs no snakemake command: {block.group(1)!r}"
    report = re.findall(r"`(snakemake --report [^`]+)`", readme)
    assert report, "README names no `snakemake --report ...` command"
    return shlex.split(runs[-1])[1:], shlex.split(report[0])[1:]


def snakemake(
    workdir: Path,
    *args: str,
    check: bool = True,
    timeout: float = 900,
    env: dict | None = None,
    exact: bool = False,
    launcher: Path | None = None,
) -> subprocess.CompletedProcess:
    """Run ``snakemake`` in ``workdir`` with the venv's interpreter; output is captured.

    Unless ``exact``, training jobs get one thread: on the tiny config two of them then run
    side by side (threads are no rerun trigger, so nothing else changes). ``launcher``: a
    script that runs snakemake in place of ``-m snakemake`` (tests/slurm_paced.py).
    """
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONHASHSEED="0", **(env or {}))
    extra = [] if exact or "-n" in args or "--unlock" in args else ["--set-threads", "train=1"]
    program = ["-m", "snakemake"] if launcher is None else [str(launcher)]
    cmd = [sys.executable, *program, *args, *extra]
    result = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True, timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed ({result.returncode}):\n{result.stdout[-4000:]}\n{result.stderr[-6000:]}")
    return result


def dry_run_jobs(workdir: Path, *args: str) -> dict[str, int]:
    """Job counts per rule that a dry run would execute ({} when there is nothing to do)."""
    result = snakemake(workdir, "-n", *args)
    counts: dict[str, int] = {}
    in_table = False
    for line in (result.stdout + result.stderr).splitlines():
        if line.startswith("Job stats:"):
            in_table, counts = True, {}
            continue
        parts = line.split()
        if in_table and parts and parts[0] == "total":
            in_table = False
        elif in_table and len(parts) == 2 and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
    return counts


def override(workdir: Path, name: str, config: dict) -> str:
    """A config file in ``workdir`` for ``--configfile`` (applied on top of config/config.yaml)."""
    path = workdir / f"{name}.yaml"
    path.write_text(yaml.safe_dump(config))
    return str(path)


def clone_workdir(source: Path, target: Path, own_code: bool = False) -> Path:
    """A copy of a (finished) workdir with mtimes and Snakemake's metadata kept.

    ``own_code`` copies the code instead of keeping the symlinks, so a test may edit it.
    """
    shutil.copytree(source, target, symlinks=not own_code, copy_function=shutil.copy2)
    return target


def executed_jobs(output: str) -> list[tuple[str, dict[str, str]]]:
    """(rule, wildcards) of every job a real run's log says it executed."""
    jobs: list[tuple[str, dict[str, str]]] = []
    for line in output.splitlines():
        words = line.split()
        if len(words) == 2 and words[0] in ("rule", "localrule", "checkpoint", "localcheckpoint") and words[1].endswith(":"):
            jobs.append((words[1][:-1], {}))
        elif jobs and line.startswith("    wildcards: "):
            pairs = (part.split("=", 1) for part in line.removeprefix("    wildcards: ").split(", "))
            jobs[-1][1].update({key: value for key, value in pairs})
    return jobs
