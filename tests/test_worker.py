"""The warm worker: a job handed over runs in a fork of the worker as its own process would have."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from realscale import worker
from realscale.code_digest import CodeGraph

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = REPO / "workflow_scripts"

# What Snakemake's script preamble does (a pickled ``snakemake`` object), then a rule script.
JOB = """\
import pickle, sys, types
sys.path.insert(0, {scripts!r})
snakemake = types.SimpleNamespace(bench_iteration={bench!r}, out={out!r})
__file__ = {script!r}
"""

SCRIPT = """\
from realscale.worker import hand_over

hand_over(snakemake)

import json, os, sys, time
record = {{"pid": os.getpid(), "cwd": os.getcwd(), "flavour": os.environ.get("FLAVOUR"),
          "child": os.environ.get("REALSCALE_WORKER_CHILD"), "argv": sys.argv}}
with open(snakemake.out, "w") as f:
    json.dump(record, f)
print("to stdout")
print("to stderr", file=sys.stderr)
{tail}
"""


@pytest.fixture
def running_worker(tmp_path):
    """A worker serving on a socket in tmp_path, preloading only json (fast)."""
    path = str(tmp_path / "socket")
    code = f"from realscale import worker; worker.serve({path!r}, {os.getpid()}, preload=('json',))"
    process = subprocess.Popen(
        [sys.executable, "-c", code], env=worker.worker_environment(SCRIPTS), stderr=subprocess.PIPE, text=True
    )
    for _ in range(200):
        if os.path.exists(path):
            break
        time.sleep(0.05)
    else:
        process.kill()
        pytest.fail(f"worker did not start: {process.stderr.read()}")
    yield path
    process.terminate()
    process.wait(timeout=10)
    assert not os.path.exists(path), "a stopped worker removes its socket"


def run_job(tmp_path, socket_path, tail="", bench=None, threads=worker.WORKER_THREADS, wait=True):
    script = tmp_path / "rule_script.py"
    script.write_text(SCRIPT.format(tail=tail))
    out = tmp_path / "record.json"
    runner = tmp_path / "job.py"
    runner.write_text(
        JOB.format(scripts=str(SCRIPTS), bench=bench, out=str(out), script=str(script)) + script.read_text()
    )
    env = {**os.environ, "FLAVOUR": "mint", **{name: threads for name in worker.THREAD_VARIABLES}}
    env.pop(worker.CHILD_ENV, None)
    if socket_path:
        env[worker.SOCKET_ENV] = socket_path
    else:
        env.pop(worker.SOCKET_ENV, None)
    workdir = tmp_path / "work"
    workdir.mkdir(exist_ok=True)
    process = subprocess.Popen(
        [sys.executable, str(runner)], cwd=workdir, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    if not wait:
        return process, out
    stdout, stderr = process.communicate(timeout=60)
    record = json.loads(out.read_text()) if out.exists() else None
    return process.returncode, stdout, stderr, record, process.pid


def test_job_runs_in_the_worker_with_the_jobs_cwd_env_and_stdio(tmp_path, running_worker):
    code, stdout, stderr, record, client_pid = run_job(tmp_path, running_worker)
    assert code == 0, stderr
    assert record["pid"] != client_pid, "the script ran in a fork of the worker"
    assert record["child"] == "1"
    assert record["cwd"] == str(tmp_path / "work")
    assert record["flavour"] == "mint"
    assert record["argv"] == [str(tmp_path / "rule_script.py")]
    assert "to stdout" in stdout and "to stderr" in stderr, "the child writes to the job's own stdout/stderr"


@pytest.mark.parametrize(
    "tail, code, message",
    [
        ("raise SystemExit(3)", 3, None),
        ("raise SystemExit('ERROR: bad photo data/x.png')", 1, "ERROR: bad photo data/x.png"),
        ("raise ValueError('boom')", 1, "ValueError: boom"),
    ],
)
def test_exit_status_and_error_reach_the_job(tmp_path, running_worker, tail, code, message):
    got, _, stderr, record, client_pid = run_job(tmp_path, running_worker, tail=tail)
    assert got == code
    assert record["pid"] != client_pid
    if message:
        assert message in stderr


def test_a_job_leaves_no_blender_session_folder(tmp_path, running_worker):
    """A child ends with os._exit, which skips Blender's removal of its session folder in /tmp."""
    pytest.importorskip("bpy")
    folder_file = tmp_path / "blender_folder.txt"
    tail = (
        "import bpy, pathlib\n"
        "bpy.ops.wm.read_factory_settings(use_empty=True)\n"
        f"pathlib.Path({str(folder_file)!r}).write_text(bpy.app.tempdir)\n"
    )
    code, _, stderr, record, client_pid = run_job(tmp_path, running_worker, tail=tail)
    assert code == 0, stderr
    assert record["pid"] != client_pid
    folder = folder_file.read_text()
    assert folder and not os.path.exists(folder), f"{folder} is left behind"


def test_without_a_worker_the_script_runs_in_its_own_process(tmp_path):
    code, _, stderr, record, client_pid = run_job(tmp_path, None)
    assert code == 0, stderr
    assert record["pid"] == client_pid and record["child"] is None


def test_gone_worker_means_own_process(tmp_path):
    code, _, _, record, client_pid = run_job(tmp_path, str(tmp_path / "no-such-socket"))
    assert code == 0 and record["pid"] == client_pid


@pytest.mark.parametrize("bench, threads", [(0, worker.WORKER_THREADS), (None, "2")])
def test_benchmarked_or_multithreaded_jobs_run_in_their_own_process(tmp_path, running_worker, bench, threads):
    """A benchmark measures the job's own process; a job of other threads needs libraries set up for them."""
    code, _, stderr, record, client_pid = run_job(tmp_path, running_worker, bench=bench, threads=threads)
    assert code == 0, stderr
    assert record["pid"] == client_pid


def test_killing_the_job_kills_its_child(tmp_path, running_worker):
    marker = tmp_path / "child_pid"
    tail = f"open({str(marker)!r}, 'w').write(str(os.getpid()))\ntime.sleep(60)"
    process, _ = run_job(tmp_path, running_worker, tail=tail, wait=False)
    for _ in range(200):
        if marker.exists() and marker.read_text():
            break
        time.sleep(0.05)
    child = int(marker.read_text())
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=10)
    for _ in range(100):
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    pytest.fail(f"child {child} outlived its killed job")


def test_switch(monkeypatch):
    monkeypatch.delenv(worker.SWITCH_ENV, raising=False)
    assert worker.wanted(worker.MIN_JOBS, local=True)
    assert not worker.wanted(worker.MIN_JOBS - 1, local=True), "a run of few jobs does not pay the preload"
    assert not worker.wanted(1000, local=False), "SLURM jobs run in their own processes"
    monkeypatch.setenv(worker.SWITCH_ENV, "off")
    assert not worker.wanted(1000, local=True)
    monkeypatch.setenv(worker.SWITCH_ENV, "on")
    assert worker.wanted(1, local=True)
    monkeypatch.setenv(worker.SWITCH_ENV, "sometimes")
    with pytest.raises(ValueError, match="REALSCALE_WORKER"):
        worker.wanted(1000, local=True)


def test_worker_module_is_not_in_rule_digests(tmp_path):
    """Editing the worker changes where jobs run, never what they compute: it reruns nothing."""
    closure = CodeGraph(SCRIPTS).closure(SCRIPTS / "synthfood_item.py")
    names = {path.relative_to(SCRIPTS).as_posix() for path in closure}
    assert "realscale/synthfood/generate.py" in names
    assert "realscale/worker.py" not in names


def test_every_rule_script_hands_over_before_its_other_imports():
    """Otherwise the job's own process pays the imports the worker exists to save."""
    for script in sorted(SCRIPTS.glob("*.py")):
        source = script.read_text()
        if "snakemake." not in source:
            continue
        body = textwrap.dedent(source.split('"""', 2)[2])
        statements = [line for line in body.splitlines() if line and not line.startswith("#")]
        assert statements[:2] == [
            "from realscale.worker import hand_over",
            statements[1],
        ] and statements[1].startswith("hand_over(snakemake)"), script.name
