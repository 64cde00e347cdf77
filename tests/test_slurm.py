"""The workflow on a real SLURM cluster (the single node that .ci/slurm_up.sh starts).

Runs go through ``snakemake --profile profiles/slurm`` with the squeue status command and no
account, as on a cluster without an accounting database. Without a cluster these tests
skip, except under CI (``CI`` set), where a missing cluster is a failure.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from workflow_utils import REPO, make_workdir, snakemake

pytestmark = [pytest.mark.slow, pytest.mark.slurm, pytest.mark.xdist_group("slurm")]

SLURM_ARGS = (
    "--profile", "profiles/slurm",
    # profiles/default is the workflow profile of local runs; it must not override this one.
    "--workflow-profile", "none",
    "--slurm-status-command", "squeue",
    "--slurm-no-account",
)
# Fewer jobs than the tiny default (no oracle chain, one learned method) so a run stays
# short on 2 cores.
SLURM_TINY = {"evaluate": {"extra_recons": [], "methods": ["dataset_mean", "pairwise"], "ablation_views": [3]}}
# This cluster is one small node without GPUs: requests are capped to fit it.
NODE_CAPS = {"mem_mb": 3000, "cpus_per_task": 1}
PER_ITEM_ROOTS = ("data/synthfood", "results/masks", "results/meshes", "results/renders", "results/features")
# snakemake with the plugin's pauses cut to fit this private node (see that file).
PACED = Path(__file__).with_name("slurm_paced.py")
SUBMITTED_RE = re.compile(r"SLURM job ?id (\d+)|SLURM job ID (\d+)", re.IGNORECASE)


def cluster_problem() -> str | None:
    """Why no SLURM cluster answers here, or None when a node takes jobs."""
    for tool in ("sbatch", "sinfo", "squeue", "scancel", "scontrol"):
        if shutil.which(tool) is None:
            return f"{tool} is not installed (bash .ci/slurm_up.sh starts a local cluster)"
    try:
        states = subprocess.run(
            ["sinfo", "--noheader", "--format=%T"], capture_output=True, text=True, timeout=20
        )
    except subprocess.TimeoutExpired:
        return "sinfo did not answer in 20 s"
    if states.returncode != 0:
        return f"sinfo failed: {states.stderr.strip()}"
    usable = {"idle", "mixed", "allocated", "completing"}
    if not usable & set(states.stdout.split()):
        return f"no node takes jobs (sinfo states: {states.stdout.split()})"
    return None


@pytest.fixture(scope="module")
def cluster() -> None:
    problem = cluster_problem()
    if problem is None:
        return
    if os.environ.get("CI"):
        pytest.fail(f"CI is set but there is no SLURM cluster: {problem}")
    pytest.skip(f"no SLURM cluster: {problem}")


def capped(resources: dict) -> dict:
    """The profile's resource expressions, capped to this node, without the GPU request."""
    out = {}
    for name, value in resources.items():
        if name == "gpu":
            continue
        out[name] = f"min({value}, {NODE_CAPS[name]})" if name in NODE_CAPS else value
    return out


def slurm_workdir(root: Path) -> Path:
    """A tiny checkout whose profiles/slurm is the repository's, fitted to this one-node cluster."""
    profile = yaml.safe_load((REPO / "profiles/slurm/config.yaml").read_text())
    profile["default-resources"] = capped(profile["default-resources"])
    profile["set-resources"] = {rule: capped(res) for rule, res in profile["set-resources"].items()}
    profile["set-threads"] = {rule: min(n, NODE_CAPS["cpus_per_task"]) for rule, n in profile["set-threads"].items()}
    # One item chain per SLURM job (so a cancel hits one item), all embeddings in one job.
    profile["group-components"] = {"items": 1, "embeddings": 8}
    profile["resources"] = {"mem_mb": 2 * NODE_CAPS["mem_mb"], "cpus_per_task": 2}
    profile["slurm-init-seconds-before-status-checks"] = 2
    profile["slurm-keep-successful-logs"] = True
    overlay = root / "profiles/slurm/config.yaml"
    overlay.parent.mkdir(parents=True)
    overlay.write_text(yaml.safe_dump(profile, sort_keys=False))
    return make_workdir(root, SLURM_TINY)  # keeps this profiles/ folder, links the code


def submitted_ids(log: str) -> list[str]:
    return [a or b for a, b in SUBMITTED_RE.findall(log)]


def item_group_ids(log: str) -> list[str]:
    """SLURM ids of the grouped per-item jobs (group "items" of profiles/slurm)."""
    return re.findall(r"SLURM jobid (\d+) \(log: \S*/group_items_", log)


def scontrol_job(job_id: str) -> dict[str, str]:
    """``scontrol show job`` as a dict (finished jobs stay listed for MinJobAge)."""
    shown = subprocess.run(
        ["scontrol", "--oneliner", "show", "job", job_id], capture_output=True, text=True, check=True
    )
    first = shown.stdout.splitlines()[0]
    return dict(field.split("=", 1) for field in first.split() if "=" in field)


def per_item_files(workdir: Path, items: set[str]) -> dict[Path, int]:
    """Modification times of every per-item file of ``items``."""
    return {
        path: path.stat().st_mtime_ns
        for root in PER_ITEM_ROOTS
        for path in (workdir / root).rglob("*")
        if path.is_file() and items & set(path.relative_to(workdir).parts)
    }


def running_job(workdir: Path, rule: str, deadline: float) -> str:
    """The SLURM id of a RUNNING job of ``rule`` (or group) started from ``workdir`` (waits for one)."""
    while time.monotonic() < deadline:
        queue = subprocess.run(
            ["squeue", "--noheader", "--states=RUNNING", "--format=%i|%k|%Z"],
            capture_output=True, text=True, check=True,
        )
        for line in queue.stdout.splitlines():
            job_id, comment, cwd = line.split("|", 2)
            if comment.startswith(f"rule_{rule}_") and Path(cwd).resolve() == workdir.resolve():
                return job_id
        time.sleep(1)
    raise AssertionError(f"no {rule} job ran before the deadline")


def test_workflow_runs_through_sbatch_and_resumes_after_a_cancel(cluster, tmp_path):
    """One run through sbatch that loses an item's job to scancel (as to a lost node), then the
    rerun that finishes it: what SLURM ran, and that nothing finished is redone."""
    workdir = slurm_workdir(tmp_path / "run")
    first_log = tmp_path / "first.log"
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONHASHSEED="0")
    # No retries in the first run, so the cancel stops it the way a lost node would.
    cmd = [sys.executable, str(PACED), "results/metrics.csv", *SLURM_ARGS, "--retries", "0"]
    with first_log.open("w") as out:
        first = subprocess.Popen(cmd, cwd=workdir, env=env, stdout=out, stderr=subprocess.STDOUT)
        try:
            # Once one item's chain has rendered, the running "items" jobs are other items' chains.
            deadline = time.monotonic() + 900
            while not any((workdir / "results/renders/silhouette").glob("*/*/views.json")):
                assert first.poll() is None and time.monotonic() < deadline, "no item chain finished"
                time.sleep(1)
            victim = running_job(workdir, "items", deadline)
            subprocess.run(["scancel", victim], check=True)
            first.wait(timeout=900)
        finally:
            if first.poll() is None:
                first.terminate()
                first.wait(timeout=60)
    log = first_log.read_text()
    assert first.returncode != 0, f"the cancelled run should fail:\n{log[-3000:]}"
    assert "CANCELLED" in log and victim in log, log[-3000:]
    assert not (workdir / "results/metrics.csv").exists()
    # Each item's whole chain (photos, mask, meshes, renders) went out as one grouped SLURM job:
    # it waits for no other item.
    assert len(item_group_ids(log)) == 4, "each item's chain should be one grouped SLURM job"

    # Items whose chain finished (their renders exist); the cancelled one is not among them.
    rendered = {p.parts[-3] for p in (workdir / "results/renders/silhouette").glob("*/*/views.json")}
    assert 0 < len(rendered) < 4, f"the cancel should leave some items done and some not: {rendered}"
    before = per_item_files(workdir, rendered)

    rerun = snakemake(workdir, "results/metrics.csv", *SLURM_ARGS, timeout=1500, launcher=PACED)
    log = rerun.stdout + rerun.stderr
    metrics = pd.read_csv(workdir / "results/metrics.csv")
    assert set(metrics.method) == {"dataset_mean", "pairwise"}
    after = per_item_files(workdir, rendered)
    redone = sorted(str(p.relative_to(workdir)) for p, mtime in before.items() if after.get(p) != mtime)
    assert not redone, f"the rerun redid finished items: {redone}"
    # Only the items the cancel left unfinished go to SLURM again.
    assert len(item_group_ids(log)) == 4 - len(rendered)

    ids = submitted_ids(log)
    # the unfinished item chains, the embeddings group, train, predict, predict_views, ...
    assert len(ids) >= 4 and len(set(ids)) == len(ids), f"sbatch submissions: {ids}\n{log[-3000:]}"
    run_id = re.search(r"SLURM run ID: (\S+)", log).group(1)
    # Every job id has its SLURM log file, named by the id.
    logs = {p.stem for p in (workdir / ".snakemake/slurm_logs").rglob("*.log")}
    assert set(ids) <= logs, f"job ids without a SLURM log: {sorted(set(ids) - logs)}"
    # SLURM itself knows the jobs: named by this run, run in this workdir, completed.
    train_ids = re.findall(r"SLURM jobid (\d+) \(log: \S*/rule_train/", log)
    assert train_ids, "train jobs should be submitted one by one"
    job = scontrol_job(train_ids[-1])
    assert job["JobName"] == run_id
    assert Path(job["WorkDir"]).resolve() == workdir.resolve()
    assert job["JobState"] == "COMPLETED"
    # The profile's per-rule runtime for train (240 min on attempt 1) reached sbatch.
    assert job["TimeLimit"] == "04:00:00"
