"""Reference objects and the baselines a user would pick on real photos (typical portion, coin)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from realscale import baselines, extents, fill, references
from realscale.errors import ConfigError, InputError
from realscale.foods import load_foods
from realscale.references import load_references, metres_per_pixel

REPO_TABLE = "config/reference_objects.csv"
FOODS = "config/foods.csv"


def _mask(path, side_px: int, size: int = 64) -> str:
    mask = np.zeros((size, size), np.uint8)
    mask[:side_px, :side_px] = 255
    Image.fromarray(mask).save(path)
    return str(path)


def _study(tmp_path, rows):
    """items, frames and masks for (item, split, category, view, food side px, coin px, gt mL) rows."""
    items, frames, masks = [], [], {}
    for item, split, category, view, side, coin, gt in rows:
        if item not in {i["item_id"] for i in items}:
            items.append({"item_id": item, "category": category, "split": split, "gt_volume_ml": gt})
        frame = f"f{sum(f['item_id'] == item for f in frames):02d}"
        masks[(item, frame)] = _mask(tmp_path / f"{item}_{frame}.png", side)
        frames.append(
            {
                "item_id": item,
                "frame_id": frame,
                "view": view,
                "ref_object": "coin_cny_1yuan" if coin else "",
                "ref_box": f"5,5,{5 + coin},{5 + coin}" if coin else "",
                "ref_size_m": 0.025 if coin else float("nan"),
                "headline": frame == "f00",
            }
        )
    return pd.DataFrame(items), pd.DataFrame(frames), masks


def _sheets_on_disk(tmp_path, items, frames, masks) -> list[str]:
    """items.csv and frames.csv in ``tmp_path``, the masks laid out as the workflow's
    (masks/{item}/{frame}.png); returns the mask paths."""
    items.to_csv(tmp_path / "items.csv", index=False)
    frames.to_csv(tmp_path / "frames.csv", index=False)
    mask_paths = []
    for (item, frame), path in masks.items():
        (tmp_path / "masks" / item).mkdir(parents=True, exist_ok=True)
        mask_paths.append(str(Path(path).rename(tmp_path / "masks" / item / f"{frame}.png")))
    return mask_paths


KINDS = {"coin_cny_1yuan": "coin"}


def test_reference_table_has_sourced_sizes():
    table = load_references(REPO_TABLE)
    coin = table["coin_cny_1yuan"]
    assert coin.size_m == pytest.approx(0.025) and coin.kind == "coin" and coin.source
    assert metres_per_pixel(coin, (10, 10, 60, 58)) == pytest.approx(0.025 / 50)


def test_reference_table_refuses_a_size_without_source(tmp_path):
    bad = tmp_path / "refs.csv"
    bad.write_text("name,kind,shape,size_m,measure,source\ncoin_x,coin,disc,0.02,diameter,\n")
    with pytest.raises(ConfigError, match="source"):
        load_references(bad)


def test_coin_prior_matches_a_hand_computed_example(tmp_path):
    # Train: 20 px food with a 10 px coin, and 40 px with 20 px: both 2.5e-3 m^2, V_metric =
    # (2.5e-3)^1.5 * 1e6 = 125 mL, gt 250 mL -> correction 2. Test: 30 px with a 10 px coin:
    # 900 * (0.0025 m)^2 = 5.625e-3 m^2 -> 421.875 mL * 2 = 843.75 mL.
    items, frames, masks = _study(
        tmp_path,
        [
            ("a1", "train", "apple", "top", 20, 10, 250.0),
            ("a2", "train", "apple", "top", 40, 20, 250.0),
            ("a3", "test", "apple", "top", 30, 10, 800.0),
        ],
    )
    out = baselines.coin_prior(baselines.reference_study(items, frames, masks, KINDS, log=lambda _: None))
    assert list(out.item_id) == ["a3"]
    assert out.V_est_ml.iloc[0] == pytest.approx(843.75)
    assert out.correction.iloc[0] == pytest.approx(2.0)


def test_coin_prior_corrects_per_view_and_skips_photos_without_a_coin(tmp_path):
    items, frames, masks = _study(
        tmp_path,
        [
            ("a1", "train", "apple", "top", 20, 10, 250.0),
            ("a1", "train", "apple", "side", 20, 10, 250.0),
            ("a2", "train", "apple", "side", 20, 10, 500.0),  # side views: correction sqrt(2*4)
            ("a3", "test", "apple", "side", 20, 10, 300.0),
            ("a3", "test", "apple", "top", 20, 0, 300.0),  # no coin in this photo
        ],
    )
    notes = []
    out = baselines.coin_prior(baselines.reference_study(items, frames, masks, KINDS, log=notes.append))
    assert list(out.frame_id) == ["f00"]
    assert out.correction.iloc[0] == pytest.approx(math.sqrt(2.0 * 4.0))
    assert any("show no coin" in n and "a3/f01" in n for n in notes)


def test_coin_ridge_recovers_a_power_law(tmp_path):
    rng = np.random.default_rng(0)
    rows = []
    for i in range(24):
        side = int(rng.integers(12, 40))
        category = "apple" if i % 2 else "pear"
        gt = (side * 0.0025) ** 3 * 1e6 * (1.0 if category == "apple" else 1.5)
        rows.append((f"x{i:02d}", "test" if i >= 20 else "train", category, "top", side, 10, gt))
    items, frames, masks = _study(tmp_path, rows)
    study = baselines.reference_study(items, frames, masks, KINDS, what="coin_ridge", log=lambda _: None)
    out = baselines.coin_ridge(study, folds=4, log=lambda _: None)
    ape = np.abs(out.V_est_ml - out.gt_volume_ml) / out.gt_volume_ml
    assert len(out) == 4 and ape.max() < 0.1


def test_two_view_cues_give_every_photo_its_items_top_and_side_extent(tmp_path):
    # x0: two top photos (food 20 and 30 px square) and a side photo (16 px), a 10 px coin of
    # 25 mm in each; y0: a top photo only; z0: a side photo whose coin is missing.
    rows = [("x0", "train", "apple", "top", 20, 10, 1.0), ("x0", "train", "apple", "side", 16, 10, 1.0),
            ("x0", "train", "apple", "top", 30, 10, 1.0), ("y0", "train", "apple", "top", 12, 10, 1.0),
            ("z0", "test", "apple", "side", 12, 0, 1.0)]
    _, frames, masks = _study(tmp_path, rows)
    cues = pd.DataFrame(extents.two_view_cues(frames, masks), columns=extents.TWO_VIEW_CUE_NAMES)
    m = 0.025 / 10  # metres per pixel
    top_x0 = np.mean([math.log(20 * m), math.log(30 * m)])  # the mean over the top photos, in logs
    for row in range(3):  # every photo of x0 carries the item's row, whichever view it is
        assert cues.top_shown[row] == 1 and cues.side_shown[row] == 1
        for name in ("top_log_sqrt_area_m", "top_log_box_w_m", "top_log_box_h_m"):
            assert cues[name][row] == pytest.approx(top_x0, rel=1e-5)
        assert cues.side_log_box_h_m[row] == pytest.approx(math.log(16 * m), rel=1e-5)
    assert cues.top_shown[3] == 1 and cues.side_shown[3] == 0
    assert cues.top_log_box_w_m[3] == pytest.approx(math.log(12 * m), rel=1e-5)
    assert (cues.iloc[3][[c for c in cues if c.startswith("side_")]] == 0).all()
    assert (cues.iloc[4] == 0).all()  # no coin: no scale, in either view


def test_coin_two_view_reads_the_area_from_above_and_the_height_from_the_side(tmp_path):
    # V = top side^2 x side-view side (m^3): one view alone cannot tell it, both together can.
    rng = np.random.default_rng(1)
    rows = []
    for i in range(28):
        top, height = int(rng.integers(12, 40)), int(rng.integers(12, 40))
        gt = (top * 0.0025) ** 2 * (height * 0.0025) * 1e6
        split = "test" if i >= 22 else "train"
        rows += [(f"x{i:02d}", split, "apple", "top", top, 10, gt), (f"x{i:02d}", split, "apple", "side", height, 10, gt)]
    rows.append(("y00", "test", "apple", "top", 20, 10, 100.0))  # no side photo: skipped
    items, frames, masks = _study(tmp_path, rows)
    notes = []
    study = baselines.reference_study(items, frames, masks, KINDS, what="coin_two_view", log=notes.append)
    out = baselines.coin_two_view(study, folds=4, log=notes.append)
    assert sorted(set(out.item_id)) == [f"x{i:02d}" for i in range(22, 28)] and len(out) == 12
    ape = np.abs(out.V_est_ml - out.gt_volume_ml) / out.gt_volume_ml
    assert ape.max() < 0.05
    # Both photos of an item carry its one estimate.
    assert (out.groupby("item_id").V_est_ml.nunique() == 1).all()
    assert any("y00/f00" in n and "skipped" in n for n in notes)
    one_view = baselines.coin_ridge(study, folds=4, log=lambda _: None)
    one_ape = np.abs(one_view.V_est_ml - one_view.gt_volume_ml) / one_view.gt_volume_ml
    assert one_ape.mean() > 3 * ape.mean()

    train_only_top = [r for r in rows if not (r[1] == "train" and r[3] == "side")]
    items, frames, masks = _study(tmp_path, train_only_top)
    study = baselines.reference_study(items, frames, masks, KINDS, log=lambda _: None)
    with pytest.raises(InputError, match="both a top and a side photo"):
        baselines.coin_two_view(study, log=lambda _: None)


def test_coin_fill_fits_one_photo_factor_over_the_shapes_fill(tmp_path):
    # V = 0.5 x the shape's fill x top area x side height: one factor, whatever the item's sizes
    foods = load_foods("config/foods.csv")
    rng = np.random.default_rng(2)
    rows = []
    for i in range(12):
        category = ("apple", "cheese")[i % 2]
        top, height = int(rng.integers(12, 40)), int(rng.integers(12, 40))
        gt = 0.5 * fill.shape_fill(foods[category]) * (top * 0.0025) ** 2 * (height * 0.0025) * 1e6
        split = "test" if i >= 8 else "train"
        rows += [(f"x{i:02d}", split, category, "top", top, 10, gt), (f"x{i:02d}", split, category, "side", height, 10, gt)]
    items, frames, masks = _study(tmp_path, rows)
    notes = []
    study = baselines.reference_study(items, frames, masks, KINDS, what="coin_fill", log=notes.append)
    out = baselines.coin_fill(study, foods, log=notes.append)
    assert sorted(set(out.item_id)) == [f"x{i:02d}" for i in range(8, 12)] and len(out) == 8
    assert np.abs(out.V_est_ml / out.gt_volume_ml - 1).max() < 1e-6
    assert any("photo factor 0.500 from 8 training items" in n for n in notes)


def test_typical_portion_is_the_middle_of_the_foods_range(tmp_path):
    items = pd.DataFrame(
        [
            {"item_id": "p1", "category": "pear", "split": "train", "gt_volume_ml": 999.0},
            {"item_id": "p2", "category": "pear", "split": "test", "gt_volume_ml": 150.0},
            {"item_id": "z1", "category": "zucchini", "split": "test", "gt_volume_ml": 150.0},
        ]
    )
    frames = pd.DataFrame([{"item_id": i, "frame_id": "f00", "headline": True} for i in ("p2", "z1")])
    notes = []
    out = baselines.typical_portion(items, frames, load_foods(FOODS), log=notes.append)
    by_item = dict(zip(out.item_id, out.V_est_ml))
    assert by_item["p2"] == pytest.approx((140 + 240) / 2)  # no training volume is used
    assert by_item["z1"] == pytest.approx(999.0) and "zucchini" in notes[0]


def test_geom_cues_carry_the_reference_scale(tmp_path):
    mask = _mask(tmp_path / "m.png", 20)
    plain = references.geom_cues(mask)
    cued = references.geom_cues(mask, None, "0,0,10,8", 0.025)
    names = list(references.GEOM_CUE_NAMES)
    assert plain[names.index("has_ref")] == 0 and cued[names.index("has_ref")] == 1
    assert cued[names.index("food_sqrt_area_m")] == pytest.approx(20 * 0.0025)
    assert cued[names.index("log_food_area_m2")] == pytest.approx(math.log(400 * 0.0025**2), rel=1e-5)


def test_the_saved_coin_prior_fit_predicts_what_coin_prior_predicts(tmp_path):
    """An estimate blends with the fit read back from JSON: it must give coin_prior's own volumes."""
    from realscale.priors import ReferencePriors

    items, frames, masks = _study(
        tmp_path,
        [
            ("a1", "train", "apple", "top", 20, 10, 250.0),
            ("a2", "train", "apple", "side", 30, 10, 500.0),
            ("b1", "train", "bread", "top", 25, 10, 120.0),
            ("a3", "test", "apple", "side", 24, 10, 300.0),
            ("b2", "test", "bread", "side", 18, 10, 100.0),  # no bread side view in training
        ],
    )
    study = baselines.reference_study(items, frames, masks, KINDS, log=lambda _: None)
    predicted = baselines.coin_prior(study)
    fit = ReferencePriors.from_dict(baselines.fit_coin_prior(study).to_dict())
    metric = study.test["area_m2"].to_numpy() ** 1.5 * 1e6
    assert fit.lookup(study.test.category, study.test.view, metric) == pytest.approx(predicted.V_est_ml.to_numpy())


def test_an_unseen_category_takes_the_correction_of_its_shape_family(tmp_path):
    """ECUSTFD's bread is made by synthfood's bread_slice generator: a model that saw bread slices
    corrects a bread photo as a slice; grape has a generator of its own, which no training photo
    shows, and takes the mean over all photos."""
    from realscale.foods import shape_families

    families = shape_families(load_foods(FOODS))
    assert families["bread"] == "bread_slice" and families["grape"] == "grape"
    # correction 0.5 for bread_slice (gt 62.5 mL on 125 mL), 2 for apple (250 mL)
    train = [("s1", "train", "bread_slice", "top", 20, 10, 62.5), ("a1", "train", "apple", "top", 20, 10, 250.0)]
    test = [("b1", "test", "bread", "top", 20, 10, 60.0), ("g1", "test", "grape", "top", 20, 10, 100.0)]
    mask_paths = _sheets_on_disk(tmp_path, *_study(tmp_path, train + test))
    out = baselines.run_baseline(
        "coin_prior", str(tmp_path / "items.csv"), str(tmp_path / "frames.csv"), [], 1, 0, str(tmp_path / "out.csv"),
        log=lambda _: None, mask_paths=mask_paths, foods_table=FOODS, references_table=REPO_TABLE,
    ).set_index("item_id")
    assert out.correction["b1"] == pytest.approx(0.5)
    assert out.correction["g1"] == pytest.approx(1.0)  # exp(mean(log 0.5, log 2))
    fit = baselines.write_coin_prior_fit(
        str(tmp_path / "items.csv"), str(tmp_path / "frames.csv"), mask_paths, REPO_TABLE, 1, 0,
        str(tmp_path / "fit.json"), log=lambda _: None, foods_table=FOODS,
    )
    assert fit.correction_source("bread") == "family bread_slice"


def test_baseline_cv_holds_out_whole_items_in_the_learned_methods_folds(tmp_path, monkeypatch):
    from realscale.folds import stratified_folds

    rng = np.random.default_rng(3)
    rows = []
    for category, n, factor in (("apple", 6, 1.0), ("pear", 5, 1.5)):
        for i in range(n + 2):  # the last two of each category are test items
            side = int(rng.integers(12, 40))
            gt = (side * 0.0025) ** 3 * 1e6 * factor
            rows.append((f"{category}{i}", "test" if i >= n else "train", category, "top", side, 10, gt))
    items, frames, masks = _study(tmp_path, rows)
    mask_paths = _sheets_on_disk(tmp_path, items, frames, masks)
    measured = []
    real_extents = baselines.reference_scaled_extents
    monkeypatch.setattr(baselines, "reference_scaled_extents", lambda frames, *a: measured.append(len(frames)) or real_extents(frames, *a))
    tables_read = []
    real_load = baselines.load_references
    monkeypatch.setattr(baselines, "load_references", lambda path: tables_read.append(path) or real_load(path))

    def cv(method, items_csv="items.csv"):
        inputs = baselines.BaselineInputs.from_paths(mask_paths=mask_paths, foods_table=FOODS, references_table=REPO_TABLE)
        return baselines.cross_validate_baseline(
            method, str(tmp_path / items_csv), str(tmp_path / "frames.csv"), inputs, 1, 0, 3, 7, log=lambda _: None
        )

    out = cv("category_mean")
    train = items[items.split == "train"]
    assert sorted(out.item_id) == sorted(train.item_id)  # every training photo once, no test photo
    folds = stratified_folds(train.item_id, train.category, 3, seed=7)
    assert out.set_index("item_id").fold.to_dict() == folds
    for row in out.itertuples():  # the mean of the other folds' items of its category
        others = train[(train.category == row.category) & (train.item_id.map(folds) != row.fold)]
        assert row.V_est_ml == pytest.approx(others.gt_volume_ml.mean())

    ridge = cv("coin_ridge")
    ape = np.abs(ridge.V_est_ml - ridge.gt_volume_ml) / ridge.gt_volume_ml
    assert ape.max() < 0.1  # the power law is fitted without the held-out items
    assert measured == [len(train)]  # the extents are measured once, not once a fold, and never of a test photo
    assert tables_read == [REPO_TABLE]  # so is the references table

    # The test split is never read: its volumes scrambled, every held-out estimate stays.
    items.assign(gt_volume_ml=np.where(items.split == "test", 1e6, items.gt_volume_ml)).to_csv(tmp_path / "scrambled.csv", index=False)
    pd.testing.assert_frame_equal(cv("coin_ridge", "scrambled.csv"), ridge)
    with pytest.raises(InputError, match="unknown baseline"):
        cv("pairwise")
