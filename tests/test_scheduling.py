"""rules/scheduling.smk: a local run's scheduler keeps no job rate limit and no timer chains."""

from __future__ import annotations

import json
from pathlib import Path

from workflow_utils import REPO, snakemake

N_JOBS = 24


def _workflow(workdir: Path, hook: bool) -> dict:
    """Run ``N_JOBS`` short jobs; an ``onsuccess`` hook (it runs in the Snakemake process, after
    the last job) records the scheduler's rate limiter and the process's live threads."""
    include = f'include: "{REPO / "rules" / "scheduling.smk"}"\n\n' if hook else ""
    (workdir / "Snakefile").write_text(
        f"{include}"
        "import json, threading\n\n"
        "rule all:\n"
        f"    input: expand('out/{{i}}.txt', i=range({N_JOBS}))\n\n"
        "rule one:\n"
        "    output: 'out/{i}.txt'\n"
        "    shell: 'sleep 0.05; touch {output}'\n\n"
        "onsuccess:\n"
        "    record = {'limiter': workflow.scheduler.job_rate_limiter is not None,\n"
        "              'threads': threading.active_count()}\n"
        "    with open('probe.json', 'w') as handle:\n"
        "        json.dump(record, handle)\n"
    )
    snakemake(workdir, "-j2", exact=True)
    return json.loads((workdir / "probe.json").read_text())


def test_local_run_has_no_rate_limiter_and_no_timer_chains(tmp_path):
    probe = _workflow(tmp_path, hook=True)
    assert probe["limiter"] is False
    # The main thread and the executor's workers: no timer chain per finished job.
    assert probe["threads"] < N_JOBS // 2, probe


def test_without_the_hook_each_finished_job_leaves_a_timer_chain(tmp_path):
    """Why the hook exists. If a Snakemake upgrade stops this, rules/scheduling.smk can go."""
    probe = _workflow(tmp_path, hook=False)
    assert probe["limiter"] is True
    assert probe["threads"] >= N_JOBS // 2, probe
