"""Only what changed is rebuilt: the exact rules Snakemake would run after each kind of change.

Each test starts from the finished tiny run (2 categories x 2 items x 1 frame, the
silhouette and oracle reconstructions, 9 learned models) and changes one thing.
"""

from __future__ import annotations

import shutil
from collections import Counter

import numpy as np
import pandas as pd
import pytest

from workflow_utils import (
    TARGETS,
    clone_workdir,
    dry_run_jobs,
    executed_jobs,
    make_workdir,
    override,
    snakemake,
)

# The tiny-run tests share one xdist worker, so the session's tiny run is built once.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("tiny")]

# Downstream of the study tables: what any change to the model or its inputs must redo (and no more).
LEARNING = {"train": 9, "predict": 9, "predict_views": 2, "blend": 1, "real_scale_meshes": 1, "evaluate": 1, "plots": 1}
# Downstream of the features: the study tables (one per encoder x recon: silhouette, oracle), then LEARNING.
RESTUDY = {"study_table": 2, **LEARNING}
PER_ITEM_RULES = {
    "synthfood_item", "segment_item", "reconstruct", "render_views", "embed_item",
}


def test_changing_lr_retrains_but_never_reembeds(tiny_run):
    jobs = dry_run_jobs(tiny_run, *TARGETS, "--configfile", override(tiny_run, "lr", {"train": {"lr": 1e-3}}))
    assert jobs == LEARNING


def test_a_setting_of_one_method_retrains_only_that_method(tiny_run):
    change = {"train": {"methods": {"pairwise_geom": {"feature_noise": 2.0, "cues": ["has_ref", "log_food_area_m2"]}}}}
    jobs = dry_run_jobs(tiny_run, *TARGETS, "--configfile", override(tiny_run, "one_method", change))
    # pairwise_geom's two models (the tiny config's two encoder x recon combos) of the 9, its blend
    # with coin_prior, and nothing of the headline method's (pairwise) view ablation or real-scale meshes.
    assert jobs == {"train": 2, "predict": 2, "blend": 1, "evaluate": 1, "plots": 1}


def test_changing_encoder_reembeds_but_never_rerenders(tiny_run):
    config = override(tiny_run, "enc", {"features": {"encoder": "clip-vit-b-32"}})
    jobs = dry_run_jobs(tiny_run, *TARGETS, "--configfile", config)
    assert jobs == {"export_encoder": 1, "embed_item": 4, **RESTUDY}


def test_switching_the_runtime_reembeds_without_an_export(tiny_run):
    """features.runtime: torch loads the model in each embedding job; the features differ by ~1e-5."""
    config = override(tiny_run, "torch", {"features": {"runtime": "torch"}})
    assert dry_run_jobs(tiny_run, *TARGETS, "--configfile", config) == {"embed_item": 4, **RESTUDY}


def test_changing_views_rerenders_but_never_reconstructs(tiny_run):
    """The item's one embedding job also re-embeds its photos (a few images, far below the
    cost of a second process start-up per item)."""
    jobs = dry_run_jobs(tiny_run, *TARGETS, "--configfile", override(tiny_run, "views", {"render": {"views": 6}}))
    assert jobs == {"render_views": 8, "embed_item": 4, **RESTUDY}


def test_editing_a_library_module_reruns_the_rules_that_import_it(tiny_run, tmp_path):
    workdir = clone_workdir(tiny_run, tmp_path / "edited", own_code=True)
    assert dry_run_jobs(workdir, *TARGETS) == {}
    module = workdir / "workflow_scripts/realscale/encoders.py"
    module.write_text(module.read_text() + "\n# an edit that changes no behaviour\n")
    assert dry_run_jobs(workdir, *TARGETS) == {"export_encoder": 1, "embed_item": 4, **RESTUDY}


def test_editing_a_module_reached_only_indirectly_reruns_every_rule_that_reaches_it(tiny_run, tmp_path):
    """evaluate.py (the predictions table's contract and the metrics) is imported directly only by
    the evaluate script; the baseline, predict, blend, real-scale-mesh and plots jobs reach it
    through baselines.py, predict.py, blend.py and plots.py. Each rule's code digest follows the imports
    transitively, and train, which never reaches it, is not rerun."""
    workdir = clone_workdir(tiny_run, tmp_path / "indirect", own_code=True)
    module = workdir / "workflow_scripts/realscale/evaluate.py"
    module.write_text(module.read_text() + "\n# an edit that changes no behaviour\n")
    assert dry_run_jobs(workdir, *TARGETS) == {"baseline": 5, **{k: v for k, v in LEARNING.items() if k != "train"}}


def test_adding_one_item_builds_only_its_chain_then_retrains(tiny_run, tmp_path):
    workdir = clone_workdir(tiny_run, tmp_path / "more")
    config = override(workdir, "more", {"dataset": {"synthfood": {"item_counts": {"apple": 3}}}})
    result = snakemake(workdir, "-j2", *TARGETS, "--configfile", config)
    jobs = executed_jobs(result.stdout + result.stderr)
    per_item = [(rule, wildcards["item"]) for rule, wildcards in jobs if rule in PER_ITEM_RULES]
    assert {item for _, item in per_item} == {"apple_002"}
    assert Counter(rule for rule, _ in per_item) == {
        "synthfood_item": 1, "segment_item": 1, "embed_item": 1,
        "reconstruct": 2, "render_views": 2,  # silhouette and oracle
    }
    rules = Counter(rule for rule, _ in jobs)
    assert {rule for rule in rules if rule not in PER_ITEM_RULES} == {
        "item_sheets", "baseline", *RESTUDY,
    }
    items = pd.read_csv(workdir / "results/items.csv")
    assert len(items) == 5 and "apple_002" in set(items.item_id)
    # The gate read only the new item's files; the others' checks were current.
    assert "input checks: 1 item(s) read, 4 unchanged" in (workdir / "logs/item_sheets.log").read_text()
    assert rules["real_scale_meshes"] == 1
    assert len(list((workdir / "results/real_scale/efficientnet-lite0/silhouette").glob("*.glb"))) == (items.split == "test").sum()


def test_a_fresh_checkout_plans_every_job_before_any_has_run(tmp_path):
    """Without dataset.skip_invalid the item list is the plan's, so no checkpoint defers the
    training and evaluation: the first dry run counts every job of the tiny run."""
    jobs = dry_run_jobs(make_workdir(tmp_path / "fresh"), *TARGETS)
    assert jobs == {
        "synthfood_item": 4, "item_sheets": 1, "segment_item": 4, "reconstruct": 8, "render_views": 8,
        "export_encoder": 1, "embed_item": 4, "baseline": 5, **RESTUDY,
    }


def test_skip_invalid_defers_the_aggregates_to_the_usable_items_checkpoint(tiny_run):
    """With it the checks decide which items train, so the stages that read the items wait
    for the checkpoint; switching it never reruns a check or a per-item job."""
    config = override(tiny_run, "skip", {"dataset": {"skip_invalid": True}})
    jobs = dry_run_jobs(tiny_run, *TARGETS, "--configfile", config)
    assert jobs["item_sheets"] == jobs["usable_items"] == 1
    assert not PER_ITEM_RULES & set(jobs)


def test_second_checkout_reuses_cached_features(tiny_run, tmp_path):
    """A fresh checkout of the same dataset, sharing SNAKEMAKE_OUTPUT_CACHE, runs no embedding job
    (only the encoder's one-off ONNX export, a few seconds).

    Both checkouts build only the feature files: what follows them is the same code on the
    same arrays, so identical arrays are the claim.
    """
    cache = tmp_path / "cache"
    cache.mkdir()
    env = {"SNAKEMAKE_OUTPUT_CACHE": str(cache)}
    items = pd.read_csv(tiny_run / "results/items.csv").item_id
    targets = [
        f"results/features/efficientnet-lite0/{kind}/{item}.npy"
        for kind in ("photos", "renders/silhouette", "renders/oracle")
        for item in items
    ]
    first = clone_workdir(tiny_run, tmp_path / "first")
    snakemake(first, "-j2", *targets, "--cache", "--forcerun", "embed_item", env=env)
    assert any(cache.iterdir()), "the first checkout stored nothing in the cache"

    second = clone_workdir(tiny_run, tmp_path / "second")
    for name in ("results", ".snakemake", "logs"):
        shutil.rmtree(second / name)
    result = snakemake(second, "-j2", *targets, "--cache", env=env)
    output = result.stdout + result.stderr
    ran = Counter(rule for rule, _ in executed_jobs(output))
    # Each feature file comes from the cache, and no embedding job wrote a line to its log.
    features = sorted((second / "results/features").rglob("*.npy"))
    assert len(features) == 12 and all(path.is_symlink() for path in features)
    assert output.count("from cache") == 12
    assert all(log.stat().st_size == 0 for log in (second / "logs/features").rglob("*.log")), "an encoder ran"
    assert ran["export_encoder"] == 1
    assert ran["reconstruct"] == 8  # everything upstream of the features really ran
    for target in targets:
        assert np.array_equal(np.load(first / target), np.load(second / target)), target
