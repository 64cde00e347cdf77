"""End to end: the real workflow on a tiny config (2 categories x 2 items x 1 frame) in a temp dir."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest
import trimesh
import yaml

from workflow_utils import TARGETS, dry_run_jobs, snakemake

# The tiny-run tests share one xdist worker, so the session's tiny run is built once.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("tiny")]

METHODS = {
    "dataset_mean", "category_mean", "image_direct", "image_only", "render_only",
    "pairwise", "pairwise_geom", "plate_prior_nominal", "plate_prior_true", "pairwise_geom_coin",
}


def test_item_sheets_follow_the_contract(tiny_run):
    items = pd.read_csv(tiny_run / "results/items.csv")
    frames = pd.read_csv(tiny_run / "results/frames.csv")
    assert list(items.columns[:5]) == ["item_id", "category", "split", "gt_volume_ml", "gt_mesh"]
    assert sorted(items.category.unique()) == ["apple", "cheese"]
    assert len(items) == 4 and len(frames) == 4
    for _, group in items.groupby("category"):
        assert set(group.split) == {"train", "test"}
    for _, item in items.iterrows():
        mesh = trimesh.load(tiny_run / item.gt_mesh, force="mesh")
        assert mesh.is_watertight
        assert item.gt_volume_ml == pytest.approx(mesh.volume * 1e6, rel=1e-3)
    assert frames.plate_diameter_m.between(0.18, 0.30).all()
    assert (frames.fx > 0).all()


def test_metrics_has_every_method_with_finite_values(tiny_run):
    metrics = pd.read_csv(tiny_run / "results/metrics.csv")
    # coin_prior has a row only where a test photo shows a coin (none does in the tiny run)
    assert set(metrics.method) - {"coin_prior"} == METHODS
    oracle = metrics[metrics.recon == "oracle"]
    assert set(oracle.method) == {"image_only", "render_only", "pairwise", "pairwise_geom"}
    assert oracle.upper_bound.all()
    assert (metrics.n_items == 2).all()
    for column in ("MAE_ml", "MAPE_pct", "cos_sim", "kcal_MAE", "kcal_MAPE_pct"):
        assert np.isfinite(metrics[column]).all(), column
    assert metrics.set_index("method").loc["plate_prior_true", "upper_bound"]


def test_metrics_are_computed_from_the_predictions(tiny_run):
    metrics = pd.read_csv(tiny_run / "results/metrics.csv")
    metrics = metrics[metrics.recon.fillna("").isin(["", "silhouette"])].set_index("method")
    pred = pd.read_csv(tiny_run / "results/predictions/efficientnet-lite0/silhouette/pairwise.csv")
    head = pred[pred.headline]
    ape = (head.V_est_ml - head.gt_volume_ml).abs() / head.gt_volume_ml
    assert metrics.loc["pairwise", "MAPE_pct"] == pytest.approx(100 * ape.mean())
    assert np.allclose(head.V_est_ml, head.v_hat * head.V_recon)


def test_breakdowns_and_ablations_exist(tiny_run):
    for name in ("metrics_all_frames", "metrics_by_size", "metrics_by_category", "metrics_by_dataset_split",
                 "ablation_views", "ablation_inputs"):
        table = pd.read_csv(tiny_run / f"results/{name}.csv")
        assert len(table), name
    views = pd.read_csv(tiny_run / "results/ablation_views.csv")
    assert list(views.setting) == ["m=1", "m=3"]
    recon = pd.read_csv(tiny_run / "results/ablation_recon.csv")
    assert set(recon.recon) == {"silhouette", "oracle"}


def test_real_scale_meshes_hold_the_estimated_volume(tiny_run):
    pred = pd.read_csv(tiny_run / "results/predictions/efficientnet-lite0/silhouette/pairwise.csv")
    for _, row in pred[pred.headline].iterrows():
        mesh = trimesh.load(tiny_run / f"results/real_scale/efficientnet-lite0/silhouette/{row.item_id}.glb", force="mesh")
        assert abs(mesh.volume) * 1e6 == pytest.approx(row.V_est_ml, rel=0.005)


def test_renders_have_views_json_and_contact_sheet(tiny_run):
    views = sorted((tiny_run / "results/renders/silhouette").glob("*/f00/views.json"))
    assert len(views) == 4
    rig = yaml.safe_load(views[0].read_text())
    assert [v["elevation_deg"] for v in rig] == [-45, 0, 45] or len(rig) == 3
    assert (views[0].parent / "contact.png").is_file()
    # One file per item and reconstructor: (reconstructed frames, views, d).
    features = np.load(tiny_run / "results/features/efficientnet-lite0/renders/silhouette/apple_000.npy")
    assert features.shape == (1, 3, 1280) and features.dtype == np.float32


def test_second_dry_run_has_nothing_to_do(tiny_run):
    assert dry_run_jobs(tiny_run, *TARGETS) == {}
    assert dry_run_jobs(tiny_run, "results/items.csv", "results/frames.csv") == {}


def test_report_renders_in_headless_chromium(tiny_run, tmp_path):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("chromium is not installed (.ci/run installs it)")
    snakemake(tiny_run, "--report", "results/report.html", *TARGETS)
    report = tiny_run / "results/report.html"
    assert report.stat().st_size > 10_000
    flags = [
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=15000",
    ]
    dom = subprocess.run(
        [chromium, *flags, "--dump-dom", report.as_uri()], capture_output=True, text=True, timeout=120
    ).stdout
    assert "metrics.csv" in dom
    shot = tmp_path / "report.png"
    subprocess.run([chromium, *flags, "--window-size=1280,900", f"--screenshot={shot}", report.as_uri()],
                   capture_output=True, timeout=120)
    assert shot.is_file() and shot.stat().st_size > 5_000
