"""Baselines: mean predictors, plate-prior scaling and geometric cues on constructed cases."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from realscale.baselines import (
    PlatePriorConfig,
    category_mean,
    choose_headline_frames,
    dataset_mean,
    metric_volume_ml,
    plate_prior_predictions,
)
from realscale.dataset import frame_order
from realscale.errors import InputError
from realscale.evaluate import PREDICTION_COLUMNS, write_predictions
from realscale.io import save_image
from realscale.references import GEOM_CUE_NAMES, fit_ellipse_major_axis_px, geom_cues

SIDE_PX = 400


def _plate_mask(
    major_half_px: int, minor_half_px: int, angle_deg: float = 0.0, food_half_px: int = 0
) -> np.ndarray:
    mask = np.zeros((SIDE_PX, SIDE_PX), np.uint8)
    centre = (SIDE_PX // 2, SIDE_PX // 2 + 5)
    cv2.ellipse(mask, centre, (major_half_px, minor_half_px), angle_deg, 0, 360, 255, -1)
    if food_half_px:  # the food hides the plate's centre
        cv2.circle(mask, centre, food_half_px, 0, -1)
    return mask


@pytest.mark.parametrize(
    "half_axes, angle", [((120, 70), 0.0), ((150, 100), 35.0), ((60, 58), 80.0)]
)
def test_ellipse_fit_recovers_major_axis_despite_central_food(half_axes, angle):
    major_half, minor_half = half_axes
    mask = _plate_mask(major_half, minor_half, angle, food_half_px=int(0.75 * minor_half))
    drawn_major_px = 2 * major_half + 1  # cv2 draws centre +- half axis, inclusive
    assert fit_ellipse_major_axis_px(mask) == pytest.approx(drawn_major_px, rel=0.02)


def test_ellipse_fit_survives_food_over_the_rim():
    mask = _plate_mask(140, 90)
    cv2.circle(
        mask, (SIDE_PX // 2 + 140, SIDE_PX // 2 + 5), 25, 0, -1
    )  # bites into one end of the major axis
    assert fit_ellipse_major_axis_px(mask) == pytest.approx(281, rel=0.02)


def test_ellipse_fit_ignores_the_image_border_where_the_photo_crops_the_plate():
    mask = np.zeros((SIDE_PX, SIDE_PX), np.uint8)
    cv2.ellipse(mask, (SIDE_PX // 2, 40), (150, 100), 0, 0, 360, 255, -1)  # top 60 px cut off
    cv2.circle(mask, (SIDE_PX // 2, 40), 50, 0, -1)
    assert fit_ellipse_major_axis_px(mask) == pytest.approx(301, rel=0.02)


def test_ellipse_fit_rejects_empty_mask():
    with pytest.raises(InputError, match="empty"):
        fit_ellipse_major_axis_px(np.zeros((20, 20), np.uint8))


def _items_frames():
    items = pd.DataFrame(
        {
            "item_id": ["t1", "t2", "t3", "u1", "u2"],
            "category": ["rice", "rice", "apple", "rice", "kiwi"],
            "split": ["train", "train", "train", "test", "test"],
            "gt_volume_ml": [10.0, 30.0, 200.0, 1000.0, 5.0],
        }
    )
    frames = pd.DataFrame({"item_id": ["u1", "u1", "u2"], "frame_id": ["f0", "f1", "f0"]})
    return items, frames


def test_category_mean_uses_training_items_only():
    items, frames = _items_frames()
    out = category_mean(items, frames)
    assert list(out.columns) == list(PREDICTION_COLUMNS)
    rice = out[out["item_id"] == "u1"]["V_est_ml"]
    assert rice.tolist() == pytest.approx(
        [20.0, 20.0]
    )  # train rice mean, the test item's 1000 mL excluded
    kiwi = out[out["item_id"] == "u2"]["V_est_ml"].iloc[0]
    assert kiwi == pytest.approx(80.0)  # unseen category: the training dataset mean
    assert out["v_hat"].isna().all() and out["V_recon"].isna().all()
    assert dataset_mean(items, frames)["V_est_ml"].tolist() == pytest.approx([80.0] * 3)
    with_train = pd.concat([frames, pd.DataFrame({"item_id": ["t1"], "frame_id": ["f0"]})])
    assert len(category_mean(items, with_train)) == 3  # rows of training items are not predicted


def test_headline_frames_one_per_item_and_stable():
    _, frames = _items_frames()
    flags = choose_headline_frames(frames, seed=3)
    assert flags.groupby(frames["item_id"]).sum().tolist() == [1, 1]
    assert (
        frames[flags & (frames["item_id"] == "u1")]["frame_id"].item()
        == frame_order("u1", ["f0", "f1"], 3)[0]
    )
    shuffled = frames.iloc[::-1]
    assert choose_headline_frames(shuffled, seed=3).sort_index().tolist() == flags.tolist()
    assert dataset_mean(*_items_frames(), seed=3)["headline"].tolist() == flags.tolist()


def _plate_case(tmp_path, with_plate_masks=True):
    """Frames whose plates differ in true size and apparent size; gt = 1.3 x metric volume (rice)."""
    pixels_per_unit, v_recon, factor = 40.0, 2.0, 1.3
    spec = [  # item, split, plate diameter (m), plate major half-axis (px)
        ("a", "train", 0.22, 110),
        ("b", "train", 0.26, 150),
        ("c", "train", 0.30, 130),
        ("d", "test", 0.20, 120),
        ("e", "test", 0.32, 90),
    ]
    items, frames, sidecars = [], [], {}
    for item, split, diameter_m, half_px in spec:
        mask_path = tmp_path / f"{item}_plate.png"
        save_image(
            mask_path,
            _plate_mask(half_px, int(0.7 * half_px), 20.0, food_half_px=int(0.4 * half_px)),
        )
        major_px = 2 * half_px + 1
        metric = metric_volume_ml(v_recon * pixels_per_unit**3, diameter_m, major_px)
        items.append((item, "rice", split, factor * metric))
        frames.append((item, "f0", str(mask_path) if with_plate_masks else "", diameter_m, SIDE_PX))
        sidecars[(item, "f0")] = {"V_recon": v_recon, "pixels_per_unit": pixels_per_unit}
    items = pd.DataFrame(items, columns=["item_id", "category", "split", "gt_volume_ml"])
    frames = pd.DataFrame(
        frames, columns=["item_id", "frame_id", "plate_mask", "plate_diameter_m", "width"]
    )
    return items, frames, sidecars


def test_plate_prior_true_recovers_scale(tmp_path):
    items, frames, sidecars = _plate_case(tmp_path)
    out = plate_prior_predictions(items, frames, sidecars, "true")
    assert list(out["item_id"]) == ["d", "e"] and out["upper_bound"].all()
    np.testing.assert_allclose(out["V_est_ml"], out["gt_volume_ml"], rtol=0.03)
    np.testing.assert_allclose(out["correction"], 1.3, rtol=0.03)
    np.testing.assert_allclose(out["v_hat"] * out["V_recon"], out["V_est_ml"])


def test_plate_prior_corrects_per_category_and_view_where_photos_say_their_view(tmp_path):
    items, frames, sidecars = _plate_case(tmp_path)
    frames["view"] = ["top", "side", "top", "side", "top"]  # items a..e
    side = items.item_id.isin(["b", "d"])
    items.loc[side, "gt_volume_ml"] *= 2.0  # a side-view silhouette misses twice as much here
    out = plate_prior_predictions(items, frames, sidecars, "true").set_index("item_id")
    assert out.loc["d", "correction"] == pytest.approx(2.6, rel=0.03)
    assert out.loc["e", "correction"] == pytest.approx(1.3, rel=0.03)
    np.testing.assert_allclose(out.V_est_ml, out.gt_volume_ml, rtol=0.03)


def test_plate_prior_nominal_is_off_by_the_cube_of_the_diameter_ratio(tmp_path):
    items, frames, sidecars = _plate_case(tmp_path)
    out = plate_prior_predictions(items, frames, sidecars, "nominal")
    assert not out["upper_bound"].any()
    nominal_m = 0.26  # median training diameter
    assert out["plate_diameter_used_m"].tolist() == pytest.approx([nominal_m, nominal_m])
    true_m = frames.set_index("item_id").loc[["d", "e"], "plate_diameter_m"].to_numpy()
    # the training correction absorbs the train frames' nominal error on average (geometric mean)
    train_m = np.array([0.22, 0.26, 0.30])
    train_bias = np.exp(np.mean(np.log((train_m / nominal_m) ** 3)))
    expected = (nominal_m / true_m) ** 3 * train_bias
    np.testing.assert_allclose(out["V_est_ml"] / out["gt_volume_ml"], expected, rtol=0.04)


def test_plate_prior_skips_photos_without_a_plate_and_errors_name_the_frame(tmp_path):
    items, frames, sidecars = _plate_case(tmp_path)
    full = plate_prior_predictions(items, frames, sidecars, "true")
    frames.loc[frames.item_id.isin(["b", "e"]), "plate_mask"] = ""  # no plate found in these photos
    notes = []
    out = plate_prior_predictions(items, frames, sidecars, "true", log=notes.append)
    assert list(out.item_id) == ["d"] and notes == ["plate_prior_true: 1 test photo(s) have no plate mask and are skipped (e/f0)"]
    assert out.V_est_ml.iloc[0] == pytest.approx(full.V_est_ml.iloc[0], rel=0.03)  # b's absence moves d little
    items, frames, sidecars = _plate_case(tmp_path, with_plate_masks=False)
    with pytest.raises(InputError, match="training frames with a plate mask"):
        plate_prior_predictions(items, frames, sidecars, "true")
    items, frames, sidecars = _plate_case(tmp_path)
    del sidecars[("d", "f0")]
    with pytest.raises(InputError, match="sidecar") as info:
        plate_prior_predictions(
            items, frames, sidecars, "nominal", PlatePriorConfig(correction="median")
        )
    assert info.value.item == "d"


def test_write_predictions_is_complete(tmp_path):
    items, frames = _items_frames()
    path = tmp_path / "out" / "dataset_mean.csv"
    write_predictions(path, dataset_mean(items, frames))
    back = pd.read_csv(path)
    assert list(back.columns) == list(PREDICTION_COLUMNS) and len(back) == 3
    assert [p.name for p in path.parent.iterdir()] == ["dataset_mean.csv"]  # no temp left behind
    with pytest.raises(InputError):
        write_predictions(path, back.drop(columns=["headline"]))


def test_geom_cues_with_and_without_plate(tmp_path):
    food = np.zeros((200, 400), np.uint8)
    food[50:90, 100:180] = 255  # 80 x 40 px rectangle
    plate = np.zeros((200, 400), np.uint8)
    cv2.circle(plate, (140, 70), 80, 255, -1)
    food_path, plate_path = tmp_path / "food.png", tmp_path / "plate.png"
    save_image(food_path, food)
    save_image(plate_path, plate)
    cues = dict(zip(GEOM_CUE_NAMES, geom_cues(food_path, plate_path)))
    assert cues["food_area_frac"] == pytest.approx(3200 / 80000)
    assert cues["food_bbox_w_frac"] == pytest.approx(80 / 400)
    assert cues["food_bbox_h_frac"] == pytest.approx(40 / 200)
    assert cues["has_plate"] == 1.0
    assert cues["plate_major_frac"] == pytest.approx(161 / 400, rel=0.02)
    assert cues["plate_minor_to_major"] == pytest.approx(1.0, rel=0.02)
    assert cues["food_bbox_to_plate_major"] == pytest.approx(80 / 161, rel=0.02)
    assert cues["has_known_plate"] == 0.0 and cues["food_sqrt_area_m_plate"] == 0.0  # a plate of unknown size
    known = dict(zip(GEOM_CUE_NAMES, geom_cues(food_path, plate_path, plate_size_m=0.207)))
    assert known["has_known_plate"] == 1.0
    assert known["food_sqrt_area_m_plate"] == pytest.approx(np.sqrt(3200) * 0.207 / 161, rel=0.02)
    assert known["log_food_area_m2_plate"] == pytest.approx(np.log(3200 * (0.207 / 161) ** 2), abs=0.04)
    new_cues = {"has_known_plate", "food_sqrt_area_m_plate", "log_food_area_m2_plate"}
    assert {k: v for k, v in known.items() if k not in new_cues} == {k: v for k, v in cues.items() if k not in new_cues}
    bare = dict(zip(GEOM_CUE_NAMES, geom_cues(food_path)))
    assert bare["has_plate"] == 0.0 and bare["plate_major_frac"] == 0.0
    assert bare["food_area_frac"] == cues["food_area_frac"]
    save_image(tmp_path / "empty.png", np.zeros((10, 10), np.uint8))
    with pytest.raises(InputError, match="empty.png"):
        geom_cues(tmp_path / "empty.png")


def test_plate_prior_scales_unreconstructed_photos_through_their_pair_frame(tmp_path):
    items, frames, sidecars = _plate_case(tmp_path)
    frames["pair_frame"] = "f0"
    frames["headline"] = True
    extra = frames.assign(
        frame_id="f1", plate_mask="", headline=False
    )  # no recon, no plate of its own
    out = plate_prior_predictions(
        items, pd.concat([frames, extra], ignore_index=True), sidecars, "true"
    )
    by_frame = out.set_index(["item_id", "frame_id"])["V_est_ml"]
    assert by_frame[("d", "f1")] == pytest.approx(by_frame[("d", "f0")])
    assert out[out["headline"]]["frame_id"].tolist() == [
        "f0",
        "f0",
    ]  # the sheet's headline flag is kept
    np.testing.assert_allclose(out["V_est_ml"], out["gt_volume_ml"], rtol=0.03)
