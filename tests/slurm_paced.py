"""``python -m snakemake`` with the SLURM plugin's pacing shortened, for the test cluster.

snakemake-executor-plugin-slurm 2.6.0 paces itself for shared clusters: it waits 5 s before
every ``sbatch``, and while no job finishes it waits 10 s longer before each status check
(up to 180 s). The test cluster is one private node that runs a handful of short jobs, so
that pacing was most of the SLURM test's time. Here the pause before ``sbatch`` is cut to
``SUBMIT_PAUSE_S`` and the status interval is capped at ``STATUS_INTERVAL_S``. Submission,
status queries (squeue), cancels and resubmission are the plugin's own, unchanged.

Usage: python tests/slurm_paced.py <snakemake arguments>
"""

from __future__ import annotations

import sys
import time
import types

import snakemake_executor_plugin_slurm as plugin
from snakemake.cli import main

SUBMIT_PAUSE_S = 0.1
STATUS_INTERVAL_S = 1.0


def _short_sleep(seconds: float) -> None:
    time.sleep(min(seconds, SUBMIT_PAUSE_S))


def pace_plugin() -> None:
    """Shorten the plugin's fixed pauses and cap its status-check back-off."""
    clock = {name: getattr(time, name) for name in dir(time) if not name.startswith("__")}
    plugin.time = types.SimpleNamespace(**{**clock, "sleep": _short_sleep})
    interval = plugin.Executor.next_seconds_between_status_checks  # RemoteExecutor's property

    def capped(executor, seconds):
        interval.fset(executor, None if seconds is None else min(seconds, STATUS_INTERVAL_S))

    plugin.Executor.next_seconds_between_status_checks = property(interval.fget, capped)


if __name__ == "__main__":
    pace_plugin()
    main(sys.argv[1:])
