"""The plan (realscale.plan): items, frames, methods and result files from a config, without Snakemake."""

from __future__ import annotations

import copy
import subprocess
import sys

import pandas as pd
import pytest
import yaml
from snakemake.utils import validate

from adapter_layouts import photos_csv
from realscale.dataset import every_item_trains
from realscale.methods import BASELINE_METHODS, BLEND_METHODS, COIN_METHODS, LEARNED_METHODS
from realscale.plan import make_plan, runnable_methods
from workflow_utils import REPO, deep_update

SCHEMA = str(REPO / "config" / "schema.yaml")


def config_with(extra: dict | None = None) -> dict:
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    config = deep_update(config, copy.deepcopy(extra or {}))
    validate(config, SCHEMA)
    return config


def small(extra: dict | None = None) -> dict:
    base = {"dataset": {"synthfood": {"categories": ["apple", "banana"], "items_per_category": 5}}}
    return config_with(deep_update(base, extra or {}))


def test_synthfood_plan_has_every_item_with_its_headline_among_its_reconstructed_frames():
    notes = []
    plan = make_plan(small(), log=notes.append)
    assert len(plan.items) == 10 and set(plan.items.category) == {"apple", "banana"}
    assert set(plan.items.split) == {"train", "test"}
    for item in plan.items.item_id:
        assert plan.recon_frames[item] and set(plan.recon_frames[item]) <= set(plan.frames)
        assert plan.primary_frame[item] in plan.recon_frames[item]
        assert plan.item_dir(item) == f"data/synthfood/{item}"
        assert plan.gate_inputs(item)["gt_mesh"] == f"data/synthfood/{item}/mesh.ply"
    # the default methods all run on synthfood photos that may show a coin
    assert plan.methods == small()["evaluate"]["methods"]
    # the same config plans the same items and frames
    again = make_plan(small(), log=notes.append)
    assert again.recon_frames == plan.recon_frames and again.primary_frame == plan.primary_frame


def test_without_a_coin_in_any_photo_the_coin_methods_and_their_blends_are_left_out():
    notes = []
    plan = make_plan(small({"dataset": {"synthfood": {"photo": {"coins": {"probability": 0.0}}}}}), log=notes.append)
    assert not set(plan.methods) & set(COIN_METHODS)
    for method in small()["evaluate"]["methods"]:
        if method in COIN_METHODS:
            assert any(note.startswith(f"{method} left out: no photo") for note in notes)
        elif method in BLEND_METHODS and BLEND_METHODS[method][1] in COIN_METHODS:
            assert method not in plan.methods
            assert f"{method} left out: its part {BLEND_METHODS[method][1]} cannot run here" in notes


def test_a_blend_runs_only_where_its_reference_part_can():
    asked = ["pairwise_geom", "pairwise_geom_coin"]
    assert BLEND_METHODS["pairwise_geom_coin"] == ("pairwise_geom", "coin_prior")
    assert runnable_methods(["synthfood"], asked, shows_reference=True) == (asked, [])
    kept, notes = runnable_methods(["synthfood"], asked, shows_reference=False)
    assert kept == ["pairwise_geom"]
    assert notes == ["pairwise_geom_coin left out: its part coin_prior cannot run here"]


def test_result_files_follow_the_methods_and_the_ablations():
    config = small({"evaluate": {"extra_encoders": ["deit-s"], "extra_recons": ["oracle"]}})
    plan = make_plan(config, log=lambda _: None)
    files = plan.prediction_files()
    baselines = [m for m in plan.methods if m in BASELINE_METHODS]
    assert files[: len(baselines)] == [f"results/predictions/baselines/{m}.csv" for m in baselines]
    assert "results/predictions/deit-s/silhouette/pairwise.csv" in files
    learned = [m for m in plan.methods if m in LEARNED_METHODS]
    oracle = [m for e, r, m in plan.method_combos() if r == "oracle"]
    assert oracle == [m for m in learned if m != "image_direct"]
    assert plan.recons == ["silhouette", "oracle"]
    assert len(plan.cv_summary_files()) == len(plan.methods)
    views = [int(f.rsplit("_m", 1)[1][:-4]) for f in plan.view_ablation_files()]
    assert views == sorted(views) and max(views) <= config["render"]["views"]
    assert config["predict"]["views"] in views


def test_study_table_inputs_cover_every_frame_of_the_given_items():
    plan = make_plan(small(), log=lambda _: None)
    items = list(plan.items.item_id[:3])
    inputs = plan.study_table_inputs("efficientnet-lite0", "silhouette", items)
    assert len(inputs["photo_features"]) == 3
    assert len(inputs["masks"]) == 3 * len(plan.frames)
    assert len(inputs["sidecars"]) == sum(len(plan.recon_frames[item]) for item in items)


def test_a_meshless_dataset_is_planned_without_meshes_and_refuses_the_oracle(tmp_path):
    table = photos_csv(tmp_path, frames=3)
    config = config_with({"dataset": {"adapter": "photos_csv", "photos_csv": {"csv": str(table)}}})
    notes = []
    plan = make_plan(config, log=notes.append)
    assert len(plan.items) and all(plan.gate_inputs(i)["gt_mesh"] is None for i in plan.items.item_id)
    assert notes  # the scan's count of what it read
    with pytest.raises(Exception, match="oracle"):
        make_plan(config_with({**config, "evaluate": {**config["evaluate"], "extra_recons": ["oracle"]}}), log=notes.append)


def test_the_plan_imports_no_heavy_package():
    code = "import sys, realscale.plan; print(' '.join(p for p in ('torch', 'cv2', 'trimesh', 'scipy', 'matplotlib') if p in sys.modules))"
    loaded = subprocess.run([sys.executable, "-c", code], cwd=REPO / "workflow_scripts", capture_output=True, text=True, check=True)
    assert loaded.stdout.split() == []


def test_estimates_fit_on_every_synthfood_item_but_keep_a_real_datasets_test_split(tmp_path):
    """The synthfood test split scores only the main job, so estimates may fit on it; a real
    dataset's test photos are what a benchmark of the estimates photographs, so they stay out."""
    every = "results/for_estimates/items.csv"
    assert make_plan(small(), log=lambda _: None).estimate_item_sheet == every
    own_split = small({"estimate": {"train_items": "train"}})
    assert make_plan(own_split, log=lambda _: None).estimate_item_sheet == "results/items.csv"
    csv_path = photos_csv(tmp_path, frames=3)
    real = small({"dataset": {"test_dataset": "photos_csv", "photos_csv": {"csv": str(csv_path)}}})
    assert make_plan(real, log=lambda _: None).estimate_item_sheet == "results/items.csv"


def test_every_item_trains_keeps_every_other_cell():
    items = pd.DataFrame({"item_id": ["a_000", "a_001"], "split": ["train", "test"], "flag": ["", "dense"]})
    out = every_item_trains(items)
    assert list(out.split) == ["train", "train"] and list(items.split) == ["train", "test"]
    assert out.drop(columns="split").equals(items.drop(columns="split"))
