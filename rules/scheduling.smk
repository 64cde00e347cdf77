"""Local runs: the scheduler without Snakemake's job rate limit.

While a rate limit is set (``--max-jobs-per-timespan``, default 100/1s), Snakemake 9 arms a
timer thread at the end of every pass of its scheduler loop, and each timer's wake-up runs
another pass, which arms another. Every finished job starts one more such chain, so near
the end of the main job some 500 chains wake the scheduler every second: the Snakemake
process used about a fifth of a core, in a churn of short-lived threads, and the main job
took 929 s instead of 718 s (docs/cluster.md, ``benchmarks/bench_scheduler.py``). A local
run has nothing to pace, so its scheduler runs without the limit and wakes only when a job
ends. Remote executors (SLURM) keep it.
"""


def drop_local_job_rate_limit(workflow):
    """Clear the scheduler's job rate limiter for local execution (called from onstart)."""
    scheduler = getattr(workflow, "scheduler", None)
    if (
        workflow.local_exec
        and scheduler is not None
        and hasattr(scheduler, "job_rate_limiter")
    ):
        scheduler.job_rate_limiter = None


onstart:
    drop_local_job_rate_limit(workflow)
