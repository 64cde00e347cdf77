"""Fault injection: the real workflow on a tiny config, with bad input, killed jobs and full disks.

Every fault test checks three things:
- the run ends with a clear message naming the item and the file;
- nothing half-written is left that a later run would take as done;
- once the fault is fixed, a rerun completes with the metrics of a run that never had it.

One clean baseline is built per module; each test works on a fresh copy of it (mtimes and
.snakemake/ metadata kept), always at the same path.
"""

from __future__ import annotations

import base64
import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from workflow_utils import clone_workdir, dry_run_jobs, make_workdir, override, snakemake

# One xdist worker runs the whole module: its baseline run is built once.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("faults")]

TARGET = "results/metrics.csv"
FAULT_CONFIG = {
    # 2 categories x 3 items x 1 frame; no oracle reconstructions and one learned method (the
    # paper's), to keep the DAG small: every fault test reruns part of it.
    "dataset": {"synthfood": {"categories": ["apple", "cheese"], "items_per_category": 3}},
    "evaluate": {"extra_recons": [], "methods": ["dataset_mean", "category_mean", "pairwise"], "ablation_views": [3]},
}
ENCODER, RECON = "efficientnet-lite0", "silhouette"


@dataclass
class Baseline:
    work: Path  # where every test runs
    pristine: Path  # the finished clean run, copied onto ``work`` before each test
    metrics: pd.DataFrame
    items: pd.DataFrame


@pytest.fixture(scope="module")
def baseline(tmp_path_factory) -> Baseline:
    root = tmp_path_factory.mktemp("faults")
    work = make_workdir(root / "work", FAULT_CONFIG)
    snakemake(work, "-j2", TARGET)
    return Baseline(
        work=work,
        pristine=clone_workdir(work, root / "pristine"),
        metrics=pd.read_csv(work / TARGET),
        items=pd.read_csv(work / "results/items.csv"),
    )


@pytest.fixture
def run_dir(baseline) -> Path:
    """A fresh copy of the finished baseline."""
    shutil.rmtree(baseline.work, ignore_errors=True)
    return clone_workdir(baseline.pristine, baseline.work)


def first_item(baseline: Baseline, split: str) -> str:
    return str(baseline.items.item_id[baseline.items.split == split].iloc[0])


def output_text(result: subprocess.CompletedProcess) -> str:
    return result.stdout + result.stderr


def leftover_temps(workdir: Path) -> list[Path]:
    """Temp files/directories of our atomic writers under results/ and data/."""
    found = []
    for top in ("results", "data"):
        for path in (workdir / top).rglob(".*"):
            if ".tmp" in path.name or ".old-" in path.name:
                found.append(path)
    return found


def assert_nothing_pending(workdir: Path) -> None:
    """Snakemake sees every target done, with no incomplete marks and no temp files about."""
    assert dry_run_jobs(workdir, TARGET) == {}
    incomplete = workdir / ".snakemake" / "incomplete"
    assert not incomplete.exists() or not any(incomplete.iterdir())
    assert leftover_temps(workdir) == []


def assert_baseline_metrics(workdir: Path, baseline: Baseline) -> None:
    metrics = pd.read_csv(workdir / TARGET)
    pd.testing.assert_frame_equal(metrics, baseline.metrics, check_exact=False, rtol=1e-9, atol=1e-12)


def rerun_matches_baseline(workdir: Path, baseline: Baseline) -> None:
    snakemake(workdir, "-j2", TARGET)
    assert_nothing_pending(workdir)
    assert_baseline_metrics(workdir, baseline)


DOWNSTREAM_OF_FEATURES = (f"results/studies/{ENCODER}", f"results/models/{ENCODER}", f"results/predictions/{ENCODER}", TARGET)
# One model and its predictions: a missing intermediate is rebuilt only when a later file needs it.
PAIRWISE_CHAIN = (
    f"results/models/{ENCODER}/{RECON}/pairwise",
    f"results/predictions/{ENCODER}/{RECON}/pairwise.csv",
    TARGET,
)


def remove(workdir: Path, *paths: str) -> None:
    for path in paths:
        target = workdir / path
        if target.is_dir():
            shutil.rmtree(target)
        else:
            target.unlink()


# --------------------------------------------------------------------------- hanging reconstructor


def test_hanging_reconstructor_is_killed_and_named(run_dir, baseline):
    item = first_item(baseline, "train")
    pid_file = run_dir / "hang.pid"
    hang = override(
        run_dir,
        "hang",
        {
            "reconstruct": {
                "method": "command",
                "command": f"bash -c 'echo $$ > {pid_file}; exec sleep 600'",
                "timeout_s": 2,
            }
        },
    )
    mesh = f"results/meshes/command/{item}/f00.ply"
    started = time.monotonic()
    result = snakemake(run_dir, "-j1", mesh, "--configfile", hang, check=False, timeout=300)
    assert result.returncode != 0
    text = output_text(result)
    assert "timed out after 2 s" in text
    assert f"item {item!r}" in text and f"data/synthfood/{item}/photos/f00.png" in text
    assert time.monotonic() - started < 200  # killed by the timeout, not by our own
    pid = int(pid_file.read_text())
    with pytest.raises(ProcessLookupError):  # the whole process group was killed
        os.kill(pid, 0)
    assert not (run_dir / mesh).exists()
    assert not (run_dir / mesh).with_suffix(".json").exists()
    # Fixed (the config back to the default reconstructor): nothing to redo, same metrics.
    assert_nothing_pending(run_dir)
    assert_baseline_metrics(run_dir, baseline)


# --------------------------------------------------------------------------- corrupt feature files


def _bad_photo_feature(path: Path) -> None:
    np.save(path, np.zeros((1, 7), np.float32))


def _nan_render_feature(path: Path) -> None:
    array = np.load(path)
    array[0, 0] = np.nan
    np.save(path, array)


@pytest.mark.parametrize(
    "kind,corrupt,message",
    [
        ("photos/{item}.npy", _bad_photo_feature, "are (1, 7), expected (1, 1280)"),
        (f"renders/{RECON}/{{item}}.npy", _nan_render_feature, "holds NaN or Inf"),
    ],
    ids=["wrong_shape", "nan"],
)
def test_corrupt_feature_file_is_refused_by_its_reader(run_dir, baseline, kind, corrupt, message):
    item = first_item(baseline, "train")
    feature = f"results/features/{ENCODER}/" + kind.format(item=item)
    table = run_dir / f"results/studies/{ENCODER}/{RECON}.npz"
    corrupt(run_dir / feature)  # newer than the study table: it is gathered again and must refuse it
    result = snakemake(run_dir, "-j2", TARGET, check=False)
    assert result.returncode != 0
    text = output_text(result)
    assert message in text
    assert f"item {item!r}" in text and feature in text
    # The failed gathering left no table behind that a later run would take as done, and no
    # model was trained on it.
    assert message in (run_dir / f"logs/study_table/{ENCODER}/{RECON}.log").read_text()
    assert not table.exists()
    assert "rule train:" not in text
    assert leftover_temps(run_dir) == []
    # Fixed by deleting the bad file: it is recomputed, and the metrics match.
    (run_dir / feature).unlink()
    rerun_matches_baseline(run_dir, baseline)


# --------------------------------------------------------------------------- SIGKILL mid-stage


def incomplete_outputs(workdir: Path) -> list[str]:
    """Outputs Snakemake has marked incomplete (jobs running, or killed while running)."""
    marks = workdir / ".snakemake" / "incomplete"
    names = [mark.name for mark in marks.iterdir()] if marks.is_dir() else []
    decoded = []
    for name in names:
        try:
            decoded.append(base64.urlsafe_b64decode(name).decode())
        except (ValueError, UnicodeDecodeError):
            continue  # a marker being written
    return decoded


def _kill_when(workdir: Path, ready, timeout: float = 300) -> subprocess.CompletedProcess:
    """Start snakemake in its own process group; SIGKILL the whole group once ``ready()``."""
    with tempfile.TemporaryFile("w+") as output:  # a file, not a pipe nobody reads while it runs
        process = start_snakemake(workdir, output, start_new_session=True)
        deadline = time.monotonic() + timeout
        try:
            while not ready():
                assert process.poll() is None, "snakemake finished before the fault could be injected"
                assert time.monotonic() < deadline, "the stage to interrupt never started"
                time.sleep(0.05)
        finally:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        output.seek(0)
        return subprocess.CompletedProcess(process.args, process.returncode, output.read(), "")


def start_snakemake(workdir: Path, output, **popen) -> subprocess.Popen:
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONHASHSEED="0")
    return subprocess.Popen(
        [sys.executable, "-m", "snakemake", "-j2", TARGET],
        cwd=workdir, env=env, stdout=output, stderr=subprocess.STDOUT, text=True, **popen,
    )


def unlock_after_kill(workdir: Path) -> None:
    """A killed snakemake leaves its lock: the next run is refused with advice, then --unlock clears it."""
    refused = snakemake(workdir, "-j1", TARGET, check=False)
    assert refused.returncode != 0
    text = output_text(refused)
    assert "Directory cannot be locked" in text and "--unlock" in text
    snakemake(workdir, "--unlock")


def test_sigkill_mid_render_then_rerun_incomplete(run_dir, baseline):
    render_root = run_dir / f"results/renders/{RECON}"
    rerendered = [first_item(baseline, "train"), first_item(baseline, "test")]
    # Their renders and everything downstream: Snakemake rebuilds a missing intermediate only
    # when something after it needs updating.
    for item in rerendered:
        remove(run_dir, f"results/renders/{RECON}/{item}/f00", f"results/features/{ENCODER}/renders/{RECON}/{item}.npy")
    remove(run_dir, *DOWNSTREAM_OF_FEATURES)

    def rendering():  # a render job has made its temp directory and not yet renamed it
        return any(render_root.glob("*/.f00.*.tmp"))

    killed = _kill_when(run_dir, rendering)
    assert killed.returncode == -signal.SIGKILL
    # Every render directory that exists is complete; the half-done one is only a hidden temp.
    for item in rerendered:
        done = render_root / item / "f00"
        if done.exists():
            views = json.loads((done / "views.json").read_text())
            assert len(views) == 3 and all((done / v["file"]).is_file() for v in views)
    assert dry_run_jobs(run_dir, TARGET).get("render_views", 0) >= 1
    unlock_after_kill(run_dir)
    # The profile sets --rerun-incomplete: the rerun finishes (and clears the stale temps).
    rerun_matches_baseline(run_dir, baseline)


def test_sigkill_mid_training_then_rerun_incomplete(run_dir, baseline):
    remove(run_dir, *PAIRWISE_CHAIN)

    def training():  # a train job is running: Snakemake has marked its model incomplete
        return any(path.startswith("results/models/") for path in incomplete_outputs(run_dir))

    killed = _kill_when(run_dir, training)
    assert killed.returncode == -signal.SIGKILL
    pending = dry_run_jobs(run_dir, TARGET)
    assert pending.get("train", 0) >= 1 and pending.get("evaluate") == 1
    unlock_after_kill(run_dir)
    rerun_matches_baseline(run_dir, baseline)


# --------------------------------------------------------------------------- disk full


def test_disk_full_while_writing_features_leaves_nothing(tmp_path, monkeypatch):
    """The disk fills half-way through a feature file: no target, no temp, a message naming the file."""
    from realscale import features, io
    from realscale.errors import DiskFullError

    class FillsUp:
        def __init__(self, handle):
            self.handle = handle

        def write(self, data):
            self.handle.write(bytes(data)[: len(data) // 2])
            raise OSError(errno.ENOSPC, "No space left on device")

        def __getattr__(self, name):
            return getattr(self.handle, name)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

    monkeypatch.setattr(io, "open", lambda *args, **kwargs: FillsUp(open(*args, **kwargs)), raising=False)
    target = tmp_path / "photos" / "apple_000" / "f00.npy"
    with pytest.raises(DiskFullError) as info:
        features.save_npy(target, np.ones(1280, np.float32))
    assert "disk full" in str(info.value) and str(target) in str(info.value)
    assert info.value.errno == errno.ENOSPC
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_disk_full_is_one_clear_line_from_a_rule_script(tmp_path):
    from realscale import logs
    from realscale.errors import DiskFullError

    log = logs.configure(str(tmp_path / "rule.log"), "faults")
    with pytest.raises(SystemExit) as info:
        with logs.reported_errors(log):
            raise DiskFullError(tmp_path / "x.npy")
    assert str(info.value).startswith("ERROR: disk full")
    assert "x.npy" in (tmp_path / "rule.log").read_text()


def _mount_tmpfs(where: Path, size: str) -> str:
    """Mount a tmpfs of ``size`` on ``where``; the reason it could not, or "" when it did."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return "needs root and mount(8)"
    where.mkdir(parents=True, exist_ok=True)
    result = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True, text=True
    )
    return "" if result.returncode == 0 else f"mount failed: {result.stderr.strip()}"


def test_disk_full_on_a_real_small_tmpfs(run_dir, baseline):
    """Photo features written onto a one-page tmpfs (a feature file is bigger than 4 KiB)."""
    # The tmpfs holds the encoder's folder, so the photos/ folder that Snakemake tidies up
    # after the failed job is an ordinary directory, not the mount point.
    encoder_dir = run_dir / f"results/features/{ENCODER}"
    kept = run_dir / "kept_features"
    encoder_dir.rename(kept)
    problem = _mount_tmpfs(encoder_dir, "4k")
    if problem:
        if encoder_dir.exists():
            encoder_dir.rmdir()
        kept.rename(encoder_dir)
        pytest.skip(f"cannot mount a tmpfs here ({problem})")
    photos = encoder_dir / "photos"
    try:
        photos.mkdir()
        features = [f"results/features/{ENCODER}/photos/{item}.npy" for item in baseline.items.item_id]
        result = snakemake(run_dir, "-j1", *features, check=False)
        assert result.returncode != 0
        text = output_text(result)
        assert "disk full (no space left on device) while writing" in text
        assert f"results/features/{ENCODER}/photos/" in text and "Traceback" not in text
        assert [p for p in encoder_dir.rglob("*") if p.is_file()] == []  # no half-written feature, no temp
    finally:
        subprocess.run(["umount", str(encoder_dir)], check=True)
        shutil.rmtree(encoder_dir)
        kept.rename(encoder_dir)
    # Space back: the rerun completes and the metrics match.
    rerun_matches_baseline(run_dir, baseline)


# --------------------------------------------------------------------------- bad dataset files (the item gate)


def _garbage(path: Path) -> None:
    path.write_bytes(b"\x00not a real file\xff" * 64)


def _truncated(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _zero_bytes(path: Path) -> None:
    path.write_bytes(b"")


def _all_white(path: Path) -> None:
    from PIL import Image

    with Image.open(path) as image:
        size = image.size
    Image.new("L", size, 255).save(path)


def _holes(path: Path) -> None:
    import trimesh

    mesh = trimesh.load(path, force="mesh")
    mesh.update_faces(np.arange(len(mesh.faces)) % 7 != 0)
    mesh.export(path)


GATE_FAULTS = [
    ("truncated_photo", "photos/f00.png", _truncated, "cannot decode image"),
    ("garbage_photo", "photos/f00.png", _garbage, "cannot decode image"),
    ("zero_byte_mask", "masks/f00.png", _zero_bytes, "empty (0 bytes)"),
    ("all_white_mask", "masks/f00.png", _all_white, "covers the whole image"),
    ("garbage_gt_mesh", "mesh.ply", _garbage, "cannot read mesh"),
    ("gt_mesh_with_holes", "mesh.ply", _holes, "not watertight"),
]


def test_bad_dataset_files_stop_the_run_naming_each_item_and_file(run_dir, baseline):
    """Six items, each with a different kind of bad file, in one run: the gate names every one."""
    items = [str(item) for item in baseline.items.item_id]
    assert len(items) >= len(GATE_FAULTS)
    bad = {}
    for item, (_, file, corrupt, message) in zip(items, GATE_FAULTS):
        bad[item] = (f"data/synthfood/{item}/{file}", message)
        corrupt(run_dir / bad[item][0])
    result = snakemake(run_dir, "-j2", TARGET, check=False)
    assert result.returncode != 0
    text = output_text(result)
    assert f"problem(s) with the inputs of {len(bad)} item(s)" in text
    assert "skip_invalid" in text  # the message says how to go on without the items
    for item, (path, message) in bad.items():
        line = next((line for line in text.splitlines() if path in line and f"item {item!r}" in line), "")
        assert message in line, (item, path, message)
        # The check recorded the problem and the gate refused it: no item sheet is left behind.
        record = json.loads((run_dir / f"results/checks/{item}.json").read_text())
        assert not record["ok"] and record["problems"][0]["path"] == path
    assert not (run_dir / "results/items.csv").exists()
    assert leftover_temps(run_dir) == []
    # The original files put back, as a user would: the metrics match the clean run's.
    for path, _ in bad.values():
        shutil.copyfile(baseline.pristine / path, run_dir / path)
    rerun_matches_baseline(run_dir, baseline)


def test_skip_invalid_leaves_out_one_bad_item_and_says_so(run_dir, baseline):
    item = first_item(baseline, "test")
    bad = f"data/synthfood/{item}/photos/f00.png"
    _garbage(run_dir / bad)
    skip = override(run_dir, "skip", {"dataset": {"skip_invalid": True}})
    snakemake(run_dir, "-j2", TARGET, "--configfile", skip)
    metrics = pd.read_csv(run_dir / TARGET)
    assert (metrics.n_items == baseline.metrics.n_items - 1).all()
    assert metrics.MAE_ml.notna().all()
    failed = pd.read_csv(run_dir / "results/failed_items.csv")
    assert list(failed.item_id) == [item]
    assert bad in failed.path.iloc[0] and "cannot decode image" in failed.reason.iloc[0]
    items = pd.read_csv(run_dir / "results/items.csv")
    assert item not in set(items.item_id) and len(items) == len(baseline.items) - 1
    predictions = pd.read_csv(run_dir / f"results/predictions/{ENCODER}/{RECON}/pairwise.csv")
    assert item not in set(predictions.item_id)
    assert set(predictions.item_id) == set(baseline.items.item_id[baseline.items.split == "test"]) - {item}
    # Fixed, and without the setting: the item is checked again, comes back, and the metrics
    # are the clean run's.
    shutil.copyfile(baseline.pristine / bad, run_dir / bad)
    rerun_matches_baseline(run_dir, baseline)
    assert pd.read_csv(run_dir / "results/failed_items.csv").empty


# --------------------------------------------------------------------------- invalid config


BAD_SECTIONS = [
    ("dataset", {"test_fraction": 1.5}, "test_fraction"),
    ("segment", {"sam_checkpoint": 3}, "sam_checkpoint"),
    ("reconstruct", {"timeout_s": 0}, "timeout_s"),
    ("render", {"resolution": 8.5}, "resolution"),
    ("features", {"batch_size": 0}, "batch_size"),
    ("train", {"dropout": 2}, "dropout"),
    ("predict", {"views": "all"}, "views"),
    ("evaluate", {"ablation_views": "3"}, "ablation_views"),
    ("estimate", {"segment": "magic"}, "segment"),
]


# These need no finished run, so they leave the baseline's worker to the tests that do.
@pytest.mark.xdist_group("faults_up_front")
@pytest.mark.parametrize("section,value,key", BAD_SECTIONS, ids=[s for s, _, _ in BAD_SECTIONS])
def test_invalid_config_value_is_refused_before_any_job(tmp_path, section, value, key):
    """Each top-level section: the schema refuses the value, naming the key, and nothing runs."""
    run_dir = make_workdir(tmp_path / "work", FAULT_CONFIG)
    (run_dir / "results").mkdir()
    (run_dir / "results/items.csv").write_text("item_id,category,split\n")  # what a run left
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({section: value}))
    before = {p: p.stat().st_mtime_ns for p in (run_dir / "results").rglob("*")}
    result = snakemake(run_dir, "-n", TARGET, "--configfile", str(bad), check=False)
    assert result.returncode != 0
    text = output_text(result)
    assert key in text and "schema" in text.lower()
    assert "Job stats" not in text
    after = {p: p.stat().st_mtime_ns for p in (run_dir / "results").rglob("*")}
    assert after == before


# --------------------------------------------------------------------------- item ids


@pytest.mark.xdist_group("faults_up_front")
@pytest.mark.parametrize("category", ["green apple", "apple/red", "pâté"], ids=["space", "slash", "unicode"])
def test_unusable_item_id_is_refused_up_front(tmp_path, category):
    workdir = make_workdir(tmp_path, FAULT_CONFIG)
    foods = workdir / "config/foods.csv"
    table = pd.read_csv(foods, dtype=str, keep_default_na=False)
    row = table[table.category == "apple"].copy()
    row["category"] = category
    pd.concat([table, row]).to_csv(foods, index=False)
    categories = override(workdir, "ids", {"dataset": {"synthfood": {"categories": ["apple", category]}}})
    result = snakemake(workdir, "-n", TARGET, "--configfile", categories, check=False)
    assert result.returncode != 0
    text = output_text(result)
    assert f"item id '{category}_000'" in text and "not supported" in text
    assert "Job stats" not in text and not (workdir / "results").exists()


@pytest.mark.parametrize("category", ["green apple", "apple/red", "pâté", "-apple"])
def test_plan_refuses_unusable_item_ids(category):
    from realscale import dataset as ds
    from realscale.errors import ConfigError

    with pytest.raises(ConfigError, match=r"item id .* not supported") as info:
        ds.plan_synthfood(["apple", category], 2, 1, 0, 0.5)
    assert repr(category) in str(info.value)


# --------------------------------------------------------------------------- two snakemake processes


def test_second_snakemake_on_the_same_directory_is_locked_out(run_dir, baseline):
    remove(run_dir, *PAIRWISE_CHAIN)  # gives the first run work to do
    locks = run_dir / ".snakemake" / "locks"
    with tempfile.TemporaryFile("w+") as first_output:
        first = start_snakemake(run_dir, first_output)
        deadline = time.monotonic() + 120
        while not (locks.exists() and any(locks.iterdir())):
            assert first.poll() is None and time.monotonic() < deadline, "the first run never took its lock"
            time.sleep(0.05)
        second = snakemake(run_dir, "-j1", TARGET, check=False)
        first.wait(timeout=600)
        first_output.seek(0)
        assert first.returncode == 0, first_output.read()[-4000:]
    assert second.returncode != 0
    assert "Directory cannot be locked" in output_text(second)
    assert_nothing_pending(run_dir)
    assert_baseline_metrics(run_dir, baseline)


# --------------------------------------------------------------------------- atomic writes (audit)

WRITER_METHODS = {"save", "savefig", "export", "to_csv", "to_json", "to_parquet", "write_text", "write_bytes", "tofile"}
SHUTIL_WRITERS = {"copy", "copy2", "copyfile", "copytree", "move"}
# Writers that are not outputs: an in-memory buffer, a reconstructor's captured stdout/stderr in
# its own temp directory, the warm worker's own log (a stream, like Snakemake's).
NOT_OUTPUTS = {
    ("io.py", "save_npy", "save"),
    ("reconstruct.py", "_run_reconstructor", "open"),
    ("worker.py", "start", "open"),
}


def _unguarded_writes(path: Path) -> list[str]:
    import ast

    tree = ast.parse(path.read_text())
    found = []

    def guarded_by(node: ast.With) -> bool:
        return any(
            isinstance(item.context_expr, ast.Call)
            and getattr(item.context_expr.func, "id", getattr(item.context_expr.func, "attr", "")) == "atomic_path"
            for item in node.items
        )

    def visit(node, function: str, guarded: bool):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            function = node.name
        if isinstance(node, (ast.With, ast.AsyncWith)) and guarded_by(node):
            guarded = True
        if isinstance(node, ast.Call) and not guarded:
            name = getattr(node.func, "attr", getattr(node.func, "id", ""))
            on_shutil = getattr(getattr(node.func, "value", None), "id", "") == "shutil"
            is_method = isinstance(node.func, ast.Attribute)  # a bare write_text() is realscale.io's own
            writes_file = (is_method and name in WRITER_METHODS) or (on_shutil and name in SHUTIL_WRITERS) or (
                name == "open"
                and any(isinstance(a, ast.Constant) and isinstance(a.value, str) and set(a.value) & set("wax") for a in node.args[1:2])
            )
            if writes_file and (path.name, function, name) not in NOT_OUTPUTS:
                found.append(f"{path.name}:{node.lineno} {function}: {name}(...)")
        for child in ast.iter_child_nodes(node):
            visit(child, function, guarded)

    visit(tree, "<module>", False)
    return found


def test_every_writer_goes_through_atomic_path():
    """No library or rule script writes a file except inside ``with atomic_path(...)``."""
    scripts = Path(__file__).resolve().parents[1] / "workflow_scripts"
    offenders = [hit for path in sorted(scripts.rglob("*.py")) for hit in _unguarded_writes(path)]
    assert offenders == [], "\n".join(offenders)
