"""Adapters in the workflow: meshes_csv end to end, and what the other datasets plan (dry runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh
import yaml

import adapter_layouts as layouts
from realscale.extents import TWO_VIEW_CUE_NAMES
from realscale.references import GEOM_CUE_NAMES
from realscale.scale_model import load_model
from workflow_utils import dry_run_jobs, make_workdir, snakemake

pytestmark = pytest.mark.slow

FOUR = ["tofu_1", "tofu_2", "carrot_1", "carrot_8"]
FOODS = {"tofu": "cheese", "carrot": "sushi_roll"}  # categories of config/foods.csv (looks, energy)


def test_meshes_csv_photographs_four_meshes_through_to_metrics(tmp_path):
    csv = layouts.meshes_csv(tmp_path / "collection", items=FOUR, categories=FOODS)
    # Fewer learned methods and no oracle than the tiny config: the photographs and the plate are the point here.
    methods = ["dataset_mean", "category_mean", "pairwise", "pairwise_geom", "plate_prior_nominal", "plate_prior_true"]
    workdir = make_workdir(
        tmp_path / "run",
        {
            "dataset": {"adapter": "meshes_csv", "meshes_csv": {"csv": str(csv)}},
            "evaluate": {"methods": methods, "extra_recons": [], "ablation_views": [3]},
        },
    )
    snakemake(workdir, "-j2", "results/metrics.csv")

    items = pd.read_csv(workdir / "results/items.csv").set_index("item_id")
    assert sorted(items.index) == sorted(FOUR)
    assert dict(items.category) == {i: FOODS[layouts.SOLIDS[i][0]] for i in FOUR}
    assert sorted(items.split) == ["test", "test", "train", "train"]
    for item in FOUR:
        assert items.loc[item, "gt_volume_ml"] == pytest.approx(layouts.volume_ml(item), rel=0.005), item
        mesh = trimesh.load(workdir / items.loc[item, "gt_mesh"], force="mesh")
        assert mesh.is_watertight and mesh.volume * 1e6 == pytest.approx(layouts.volume_ml(item), rel=0.005)
        assert items.loc[item, "gt_mesh"].startswith(f"data/meshes_csv/{item}/")
    frames = pd.read_csv(workdir / "results/frames.csv")
    assert len(frames) == 4 and frames.plate_diameter_m.between(0.18, 0.30).all()
    for row in frames.itertuples():
        assert (workdir / row.photo).is_file() and (workdir / row.plate_mask).is_file()

    metrics = pd.read_csv(workdir / "results/metrics.csv")
    assert set(metrics.method) == set(methods)  # meshes_csv photos show a plate: plate priors run
    assert (metrics.train_dataset == "meshes_csv").all() and (metrics.test_dataset == "meshes_csv").all()
    assert (metrics.n_items == 2).all() and np.isfinite(metrics.MAE_ml).all()


def _renamed(csv: Path, old: str, new: str) -> Path:
    csv.write_text(csv.read_text().replace(old, new))
    return csv


def test_datasets_without_plates_plan_without_plate_methods(tmp_path):
    root = layouts.metafood3d(tmp_path / "metafood3d")
    workdir = make_workdir(tmp_path / "run", {"dataset": {"adapter": "metafood3d", "frames_per_item": 2, "metafood3d": {"root": str(root)}}})
    result = snakemake(workdir, "-n", "results/metrics.csv")
    jobs = dry_run_jobs(workdir, "results/metrics.csv")
    assert jobs["stage_mesh"] == 6 and jobs["stage_photos"] == 6
    assert "plate_prior_nominal left out: dataset metafood3d has no plate" in result.stdout + result.stderr
    assert not any(rule.startswith("baseline") and "plate" in rule for rule in jobs)


def test_photos_csv_refuses_the_oracle_before_any_job(tmp_path):
    csv = layouts.photos_csv(tmp_path / "photos")
    workdir = make_workdir(tmp_path / "run", {"dataset": {"adapter": "photos_csv", "frames_per_item": 2, "photos_csv": {"csv": str(csv)}}})
    result = snakemake(workdir, "-n", "results/metrics.csv", check=False)
    assert result.returncode != 0
    assert "oracle needs ground-truth meshes" in result.stdout + result.stderr
    jobs = dry_run_jobs(workdir, "results/metrics.csv", "--config", "evaluate={'extra_recons': []}")
    assert jobs["stage_photos"] == 6 and "stage_mesh" not in jobs


def test_cross_dataset_trains_on_one_and_tests_on_the_other(tmp_path):
    omni = layouts.omniobject3d(tmp_path / "omni")
    csv = layouts.meshes_csv(tmp_path / "collection", items=FOUR, categories=FOODS)
    for old in FOUR:
        _renamed(csv, f"{old},", f"m{old},")
    workdir = make_workdir(
        tmp_path / "run",
        {"dataset": {"train_dataset": "omniobject3d", "test_dataset": "meshes_csv", "frames_per_item": 1,
                     "omniobject3d": {"root": str(omni)}, "meshes_csv": {"csv": str(csv)}}},
    )
    jobs = dry_run_jobs(workdir, "results/metrics.csv")
    assert jobs["stage_mesh"] == 10 and jobs["stage_photos"] == 6 and jobs["photograph_mesh"] == 4
    # The same ids in both datasets are refused.
    clash = make_workdir(
        tmp_path / "clash",
        {"dataset": {"train_dataset": "omniobject3d", "test_dataset": "metafood3d", "frames_per_item": 1,
                     "omniobject3d": {"root": str(omni)}, "metafood3d": {"root": str(layouts.metafood3d(tmp_path / "mf"))}}},
    )
    result = snakemake(clash, "-n", "results/metrics.csv", check=False)
    assert result.returncode != 0 and "occur in both dataset.train_dataset" in result.stdout + result.stderr


def test_photos_csv_stages_photos_and_lists_a_skipped_item(tmp_path):
    csv = layouts.photos_csv(tmp_path / "photos")
    (tmp_path / "photos/photos/carrot_8_1.png").unlink()
    workdir = make_workdir(
        tmp_path / "run",
        {
            "dataset": {"adapter": "photos_csv", "frames_per_item": 2, "skip_invalid": True, "photos_csv": {"csv": str(csv)}},
            "evaluate": {"extra_recons": []},
        },
    )
    result = snakemake(workdir, "-j2", "results/items.csv")
    assert "photos_csv: 5 items" in result.stderr and "1 skipped" in result.stderr
    items = pd.read_csv(workdir / "results/items.csv").set_index("item_id")
    assert sorted(items.index) == sorted(set(layouts.SOLIDS) - {"carrot_8"})
    for item in items.index:
        assert items.loc[item, "gt_volume_ml"] == pytest.approx(layouts.volume_ml(item), rel=0.005)
    assert items.gt_mesh.isna().all()  # no ground-truth mesh in a photo collection
    frames = pd.read_csv(workdir / "results/frames.csv")
    assert len(frames) == 10 and all((workdir / p).is_file() for p in frames.photo) and all((workdir / m).is_file() for m in frames["mask"])
    excluded = pd.read_csv(workdir / "results/excluded_items.csv")
    assert list(excluded.item_id) == ["carrot_8"] and "carrot_8_1.png" in excluded.reason[0]


def test_ecustfd_real_photo_layout_runs_through_to_metrics(tmp_path):
    """ECUSTFD's layout end to end: box-prompted masks at staging, coin and typical-portion peers,
    the prior-relative extension, and the flagged density kept."""
    root = layouts.make_ecustfd(tmp_path / "ecustfd")
    methods = ["dataset_mean", "category_mean", "typical_portion", "coin_prior", "coin_ridge", "coin_two_view", "pairwise",
               "pairwise_prior", "pairwise_two_view", "pairwise_two_view_coin"]
    workdir = make_workdir(
        tmp_path / "run",
        {
            "dataset": {"adapter": "ecustfd", "frames_per_item": 2, "ecustfd": {"root": str(root)}},
            "segment": {"method": "provided"},
            "evaluate": {"methods": methods, "extra_recons": [], "ablation_views": [3]},
            "train": {"val_fraction": 0.34, "patience": 3},
            "cross_validate": {"folds": 2},
        },
    )
    cv = "results/cv/efficientnet-lite0/silhouette/pairwise_two_view"
    snakemake(workdir, "-j2", "results/metrics.csv", f"{cv}.json", "results/cv/baselines/coin_prior.json")

    items = pd.read_csv(workdir / "results/items.csv", keep_default_na=False).set_index("item_id")
    assert sorted(items.index) == sorted(layouts.ECUSTFD_ITEMS)
    assert "implausible density" in items.loc["mango007", "flag"] and items.loc["apple001", "flag"] == ""
    frames = pd.read_csv(workdir / "results/frames.csv", keep_default_na=False)
    assert set(frames.view) == {"top", "side"}
    with_coin = frames[frames.ref_object == "coin_cny_1yuan"]
    assert len(with_coin) and (with_coin.ref_size_m.astype(float) == 0.025).all()
    meta = pd.read_json(workdir / "data/ecustfd/apple001/meta.json", typ="series")
    assert {f["mask_source"] for f in meta["frames"]} == {"grabcut_box"}
    # The staged mask lies inside the food box it was prompted with.
    from PIL import Image

    mask = np.asarray(Image.open(workdir / frames.iloc[0]["mask"])) > 0
    x0, y0, x1, y1 = (int(v) for v in frames.iloc[0].food_box.split(","))
    assert mask.sum() > 0.5 * mask[y0 : y1 + 1, x0 : x1 + 1].size * 0.6
    assert mask[y0 : y1 + 1, x0 : x1 + 1].sum() >= 0.95 * mask.sum()

    metrics = pd.read_csv(workdir / "results/metrics.csv")
    assert set(metrics.method) == set(methods)
    assert np.isfinite(metrics.MAPE_pct).all()
    card = pd.read_json(workdir / "results/models/efficientnet-lite0/silhouette/pairwise_prior/model.json", typ="series")
    # Three training items in three categories: each category keeps its one item, so none is held out.
    assert card["info"]["n_val_photos"] == 0 and card["info"]["best_epoch"] is None
    assert "category_priors_ml" in card["info"] and card["info"]["stopped_epoch"] >= 1
    # pairwise_two_view reads its item's top and side extent beside the photo's own cues (and the prior).
    two_view = load_model(workdir / "results/models/efficientnet-lite0/silhouette/pairwise_two_view/model.pt")
    assert two_view.geom_dim == len(GEOM_CUE_NAMES) + len(TWO_VIEW_CUE_NAMES) + 1
    # Its cross-validation predicts each training photo once, and no test photo.
    held_out = pd.read_csv(workdir / f"{cv}.csv")
    train_frames = frames.merge(items[items.split == "train"], left_on="item_id", right_index=True)
    assert sorted(zip(held_out.item_id, held_out.frame_id)) == sorted(zip(train_frames.item_id, train_frames.frame_id))
    assert pd.read_json(workdir / f"{cv}.json", typ="series")["folds"] == 2
    # A baseline's CV holds the same items out in the same folds (the train seed deals both).
    coin_cv = pd.read_csv(workdir / "results/cv/baselines/coin_prior.csv", dtype={"item_id": str})
    learned_folds = held_out.groupby("item_id").fold.first()
    assert set(coin_cv.item_id) <= set(learned_folds.index)
    assert (coin_cv.groupby("item_id").fold.first() == learned_folds.loc[sorted(set(coin_cv.item_id))]).all()
    # The CV table asks for every evaluated method's CV: the learned ones, the baselines', the blend's.
    jobs = dry_run_jobs(workdir, "results/cv_summary.csv")
    assert jobs.get("cross_validate") == 2 and jobs.get("cross_validate_baseline") == 5, jobs  # two of them are built
    assert jobs.get("cross_validate_blend") == 1 and jobs.get("cv_table") == 1, jobs
    # A cross-dataset run tests every item (a new split): it stages synthfood, and restages nothing.
    cross = workdir / "cross.yaml"
    cross.write_text(yaml.safe_dump({"dataset": {"train_dataset": "synthfood", "test_dataset": "ecustfd"}}))
    jobs = dry_run_jobs(workdir, "results/metrics.csv", "--configfile", str(cross))
    assert jobs.get("synthfood_item", 0) > 0 and "stage_photos" not in jobs, jobs
