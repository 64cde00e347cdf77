"""The plate part: a food's share of its plate seen from above, scaled by a fitted correction."""

import math

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from realscale.blend import with_plate_part
from realscale.errors import InputError
from realscale.plate_share import PART, VIEWS, fit_plate_share, frame_metrics, held_out_volumes, share_metric


def test_the_share_counts_the_food_beside_a_plate_mask_that_leaves_it_out():
    plate = np.zeros((100, 100), bool)
    plate[10:90, 10:90] = True  # 6400 px of plate
    food = np.zeros_like(plate)
    food[30:70, 30:70] = True  # 1600 px of food on it
    # a fitted ellipse covers the food; a rendered plate mask leaves it out: the same share, 1/4
    assert share_metric(food, plate) == pytest.approx(0.25**1.5)
    assert share_metric(food, plate & ~food) == pytest.approx(0.25**1.5)
    assert math.isnan(share_metric(food, np.zeros_like(plate)))
    assert math.isnan(share_metric(np.zeros_like(plate), plate))
    assert VIEWS == ("top",)  # a plate seen from the side or at an angle is no scale


def _frames(tmp_path, views, shares, categories):
    rows, masks = [], {}
    for i, (view, share, category) in enumerate(zip(views, shares, categories)):
        item, frame = f"{category}_{i:03d}", "f00"
        plate = np.zeros((60, 60), np.uint8)
        plate[:, :] = 255
        food = np.zeros_like(plate)
        side = int(round(60 * math.sqrt(share)))
        food[:side, :side] = 255
        Image.fromarray(plate).save(tmp_path / f"plate{i}.png")
        Image.fromarray(food).save(tmp_path / f"food{i}.png")
        masks[(item, frame)] = str(tmp_path / f"food{i}.png")
        rows.append({"item_id": item, "frame_id": frame, "view": view, "category": category,
                     "plate_mask": str(tmp_path / f"plate{i}.png") if share else ""})
    return pd.DataFrame(rows), masks


def test_the_fit_learns_a_plates_volume_per_view_and_holds_items_out(tmp_path):
    # every food fills a share s of its plate, and its volume is 2000 mL * s^1.5 (a plate's worth: 2 L)
    shares = [0.1, 0.2, 0.3, 0.15, 0.25, 0.35, 0.2, 0.0]
    views = ["top"] * 6 + ["side", "top"]
    categories = ["apple", "apple", "apple", "pear", "pear", "pear", "apple", "pear"]
    frames, masks = _frames(tmp_path, views, shares, categories)
    metrics = frame_metrics(frames, masks)
    assert np.isnan(metrics[6]) and np.isnan(metrics[7])  # seen from the side; no plate
    assert np.isnan(frame_metrics(frames, {})).all()  # no food mask (an item left out of the run)
    volumes = {item: 2000.0 * s**1.5 if s else 100.0 for item, s in zip(frames.item_id, shares)}
    fit = fit_plate_share(frames, metrics, volumes)
    assert math.exp(fit.by_view["top"]) == pytest.approx(2000.0, rel=0.02)
    folds = {item: i % 2 for i, item in enumerate(frames.item_id)}
    held = held_out_volumes(frames, metrics, volumes, folds)
    seen = np.isfinite(metrics)
    assert held.V_plate_ml[seen].to_numpy() == pytest.approx(np.array(list(volumes.values()))[seen], rel=0.05)
    assert held.V_plate_ml[~seen].isna().all()


def test_the_blends_held_out_photos_without_a_reference_take_the_plate_part():
    predictions = pd.DataFrame({
        "item_id": ["a", "b", "c"], "frame_id": ["f00"] * 3, "fold": [0, 1, 1],
        "V_est_ml": [100.0, 100.0, 100.0], "gt_volume_ml": [100.0] * 3, "blended": [True, False, False],
    })
    plate = pd.DataFrame({"item_id": ["a", "b", "c"], "frame_id": ["f00"] * 3, "fold": [0, 1, 1],
                          "V_plate_ml": [400.0, 400.0, np.nan]})
    out = with_plate_part(predictions, plate)
    # a photo with a coin keeps its blend, one without takes the plate part, one without a plate neither
    assert out.V_est_ml.tolist() == pytest.approx([100.0, 200.0, 100.0])
    assert out.plate_blended.tolist() == [False, True, False]
    with pytest.raises(InputError, match="other folds"):
        with_plate_part(predictions, plate.assign(fold=[1, 0, 0]))
    assert PART == "plate_share"


def test_a_dataset_without_plates_fits_no_part_and_says_so(tmp_path):
    import json

    from realscale.plate_share import write_plate_share

    items = pd.DataFrame({"item_id": ["a_0", "a_1", "b_0", "b_1"], "category": ["a", "a", "b", "b"],
                          "split": ["train"] * 4, "gt_volume_ml": [100.0, 120.0, 200.0, 220.0]})
    frames = pd.DataFrame({"item_id": items.item_id, "frame_id": ["f00"] * 4})  # no view, no plate_mask
    items.to_csv(tmp_path / "items.csv", index=False)
    frames.to_csv(tmp_path / "frames.csv", index=False)
    masks = []
    for item in items.item_id:
        (tmp_path / item).mkdir()
        Image.fromarray(np.full((8, 8), 255, np.uint8)).save(tmp_path / item / "f00.png")
        masks.append(str(tmp_path / item / "f00.png"))
    write_plate_share(str(tmp_path / "items.csv"), str(tmp_path / "frames.csv"), masks, 2, 0,
                      str(tmp_path / "fit.json"), str(tmp_path / "held.csv"), log=lambda *_: None)
    assert json.loads((tmp_path / "fit.json").read_text())["training_photos"] == 0
    held = pd.read_csv(tmp_path / "held.csv")
    assert len(held) == 4 and held.V_plate_ml.isna().all() and sorted(held.fold.unique()) == [0, 1]
