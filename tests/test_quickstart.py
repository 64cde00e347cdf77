"""The README's quick start, then its report command, in that order, on a fresh checkout."""

from __future__ import annotations

import re
import shlex

import pytest

from workflow_utils import REPO, make_workdir, snakemake

PLOTS = ("est_vs_gt", "size_buckets", "loss_curves", "error_vs_plate", "best_worst")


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


def test_readme_quick_start_builds_the_default_target():
    """The default target, rule all, holds the plots that the report needs; naming results/metrics.csv
    alone leaves them unbuilt and `snakemake --report` then fails."""
    quick_start, report = readme_commands()
    targets = [arg for arg in quick_start if not arg.startswith("-")]
    assert targets in ([], ["all"]), f"the quick start builds {targets}, not rule all"
    assert report[0] == "--report" and len(report) == 2


@pytest.mark.slow
def test_quick_start_then_report(tmp_path):
    quick_start, report = readme_commands()
    workdir = make_workdir(tmp_path / "fresh")
    snakemake(workdir, *quick_start, timeout=2400)
    for name in PLOTS:
        assert (workdir / "results/plots" / f"{name}.png").stat().st_size > 1000, name
    snakemake(workdir, *report, timeout=600)
    html = workdir / report[1]
    assert html.stat().st_size > 10_000
    text = html.read_text(errors="replace")
    assert all(f"{name}.png" in text for name in PLOTS), "a plot is missing from the report"
