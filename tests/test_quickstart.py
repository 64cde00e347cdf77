"""The README's quick start, then its report command, in that order, on a fresh checkout."""

from __future__ import annotations

import pytest

from workflow_utils import readme_commands, snakemake

PLOTS = ("est_vs_gt", "size_buckets", "loss_curves", "error_vs_plate", "best_worst")


def test_readme_quick_start_builds_the_default_target():
    """The default target, rule all, holds the plots that the report needs; naming results/metrics.csv
    alone leaves them unbuilt and `snakemake --report` then fails."""
    quick_start, report = readme_commands()
    targets = [arg for arg in quick_start if not arg.startswith("-")]
    assert targets in ([], ["all"]), f"the quick start builds {targets}, not rule all"
    assert report[0] == "--report" and len(report) == 2


@pytest.mark.slow
@pytest.mark.xdist_group("tiny")  # with the other users of the session's tiny run
def test_quick_start_then_report(tiny_run):
    """``tiny_run`` is a fresh checkout on the tiny config after exactly the README's quick start."""
    _, report = readme_commands()
    for name in PLOTS:
        assert (tiny_run / "results/plots" / f"{name}.png").stat().st_size > 1000, name
    snakemake(tiny_run, *report, exact=True, timeout=600)
    html = tiny_run / report[1]
    assert html.stat().st_size > 10_000
    text = html.read_text(errors="replace")
    assert all(f"{name}.png" in text for name in PLOTS), "a plot is missing from the report"
