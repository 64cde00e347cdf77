"""Local runs: the scheduler without Snakemake's job rate limit, and a warm worker for the jobs.

While a rate limit is set (``--max-jobs-per-timespan``, default 100/1s), Snakemake 9 arms a
timer thread at the end of every pass of its scheduler loop, and each timer's wake-up runs
another pass, which arms another. Every finished job starts one more such chain, so near
the end of the main job hundreds of chains wake the scheduler every second, and the Snakemake
process takes CPU from the jobs in a churn of short-lived threads (docs/cluster.md;
``benchmarks/bench_scheduler.py`` measures it). A local run has nothing to pace, so its
scheduler runs without the limit and wakes only when a job ends. Remote executors (SLURM)
keep it.

A local run of many jobs also starts a warm worker (``realscale/worker.py``): it imports
torch, bpy, trimesh and pandas once, and each rule script's job runs in a fork of it instead
of paying those imports again (``benchmarks/bench_worker.py``). ``REALSCALE_WORKER=off``
runs every job in its own process; SLURM jobs always do.
"""

import sys
from pathlib import Path

# This file is also included alone (benchmarks/bench_scheduler.py), so it finds the library itself.
SCRIPTS_DIR = Path(workflow.current_basedir).parent / "workflow_scripts"
if str(SCRIPTS_DIR) not in sys.path:
    sys.path.insert(0, str(SCRIPTS_DIR))

from realscale import worker as warm_worker

WARM_WORKER = []


def drop_local_job_rate_limit(workflow):
    """Clear the scheduler's job rate limiter for local execution (called from onstart)."""
    scheduler = getattr(workflow, "scheduler", None)
    if (
        workflow.local_exec
        and scheduler is not None
        and hasattr(scheduler, "job_rate_limiter")
    ):
        scheduler.job_rate_limiter = None


def start_warm_worker(workflow):
    """Start the run's warm worker where it pays (a local run of enough jobs)."""
    if warm_worker.wanted(len(workflow.dag), workflow.local_exec):
        WARM_WORKER.append(warm_worker.start(SCRIPTS_DIR, "logs/warm_worker.log"))


def stop_warm_worker():
    while WARM_WORKER:
        warm_worker.stop(*WARM_WORKER.pop())


onstart:
    drop_local_job_rate_limit(workflow)
    start_warm_worker(workflow)


onsuccess:
    stop_warm_worker()


onerror:
    stop_warm_worker()
