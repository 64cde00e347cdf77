"""Shared pytest set-up: make the library importable and keep tests on few threads."""

from __future__ import annotations

import os
import sys

import pytest
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow_scripts"))
# Two xdist workers share the 2 cores: one thread each, so none spins against the other.
os.environ.setdefault("OMP_NUM_THREADS", "1" if os.environ.get("PYTEST_XDIST_WORKER") else "2")


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """The real workflow run once on the tiny config by exactly the README's quick-start command;
    tests that change it work on a clone."""
    from workflow_utils import make_workdir, readme_commands, snakemake

    workdir = make_workdir(tmp_path_factory.mktemp("tiny"))
    quick_start, _ = readme_commands()
    snakemake(workdir, *quick_start, exact=True, timeout=2400)
    return workdir
