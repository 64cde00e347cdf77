"""Two photos of one food: the top and the side photo, each with a coin, give a two-photo baseline's volume."""

import json
import math
from dataclasses import replace

import cv2
import numpy as np
import pandas as pd
import pytest
from PIL import Image

from realscale.baselines import TwoViewFit, _ridge_fit
from realscale.estimate.given import Reference
from realscale.extents import REFERENCE_FEATURES, TWO_VIEW_CUE_NAMES, TWO_VIEWS, two_view_cues
from realscale.fill import FillFit
from realscale.find.given_or_found import ScaleObject
from realscale.references import ReferenceObject
from realscale.two_view import (
    checked_against_one_photo,
    item_cues,
    paired_references,
    side_photo_record,
    side_photo_volume,
    two_view_volume,
    widths_agree,
)

COIN = 0.025  # m
PX_PER_M = 4000.0  # the photos' scale: the coin is 100 px across


def _mask(tmp_path, name, width_m, height_m):
    """A food ellipse of ``width_m`` x ``height_m`` on a 400 x 300 photo at PX_PER_M."""
    mask = np.zeros((300, 400), np.uint8)
    cv2.ellipse(mask, (200, 150), (round(width_m * PX_PER_M / 2), round(height_m * PX_PER_M / 2)), 0, 0, 360, 255, -1)
    path = tmp_path / f"{name}.png"
    Image.fromarray(mask).save(path)
    return str(path)


def _coin(x0=10.0, y0=10.0):
    side = COIN * PX_PER_M
    return Reference("coin_cny_1yuan", f"{x0},{y0},{x0 + side},{y0 + side}", COIN)


def _fit():
    """A two-view ridge whose log volume is the sum of the top and side log extents (and a category offset)."""
    rng = np.random.default_rng(0)
    table = pd.DataFrame(rng.normal(-3.0, 0.3, (60, 6)), columns=pd.MultiIndex.from_product([REFERENCE_FEATURES, TWO_VIEWS]))
    categories = np.where(np.arange(60) % 2, "apple", "pear")
    y = table.to_numpy().sum(axis=1) / 2 + 16 + (categories == "pear") * 0.3
    x = np.hstack([table.to_numpy(), (categories[:, None] == np.array(["apple", "pear"])[None]).astype(float)])
    weights, intercept, mean, scale = _ridge_fit(x, y, 1e-6)
    return TwoViewFit(("apple", "pear"), weights, intercept, mean, scale, 1e-6, 60)


def test_the_top_and_side_photos_give_the_fits_volume_of_their_coin_scaled_extents(tmp_path):
    fit = _fit()
    top, side = _mask(tmp_path, "top", 0.08, 0.06), _mask(tmp_path, "side", 0.08, 0.05)
    answer = two_view_volume(fit, "apple", top, _coin(), side, _coin(300, 200))
    # the same extents measured by hand: sqrt(area), width and height in metres, per view
    extents = {}
    for view, (w, h) in (("top", (0.08, 0.06)), ("side", (0.08, 0.05))):
        mask = np.asarray(Image.open(tmp_path / f"{view}.png")) > 127
        ys, xs = np.nonzero(mask)
        extents[view] = [math.log(math.sqrt(mask.sum()) / PX_PER_M), math.log((xs.ptp() + 1) / PX_PER_M), math.log((ys.ptp() + 1) / PX_PER_M)]
    by_hand = pd.DataFrame([[extents[v][i] for i in range(3) for v in TWO_VIEWS]], columns=pd.MultiIndex.from_product([REFERENCE_FEATURES, TWO_VIEWS]))
    assert answer.volume_ml == pytest.approx(fit.predict(by_hand, ["apple"])[0], rel=0.02)
    # a larger food from the side is a larger volume; the category counts
    assert two_view_volume(fit, "apple", top, _coin(), _mask(tmp_path, "tall", 0.08, 0.07), _coin()).volume_ml > answer.volume_ml
    assert two_view_volume(fit, "pear", top, _coin(), side, _coin()).volume_ml == pytest.approx(answer.volume_ml * math.exp(0.3), rel=0.01)
    # the fit's JSON gives the same volumes
    assert TwoViewFit.from_dict(fit.to_dict()).predict(by_hand, ["apple"])[0] == pytest.approx(fit.predict(by_hand, ["apple"])[0])


def test_coin_fill_is_the_top_area_times_the_side_height_times_the_shapes_fill(tmp_path):
    fit = FillFit({"apple": 0.7}, photo_factor=0.8, items=20)
    top, side = _mask(tmp_path, "top", 0.08, 0.06), _mask(tmp_path, "side", 0.08, 0.05)
    answer, warnings = side_photo_volume(fit.to_dict(), "apple", top, _coin(), side, _coin(300, 200))
    area_px = (np.asarray(Image.open(top)) > 127).sum()
    height_px = np.ptp(np.nonzero(np.asarray(Image.open(side)) > 127)[0]) + 1
    prism_ml = area_px / PX_PER_M**2 * height_px / PX_PER_M * 1e6
    assert answer.method == "coin_fill" and warnings == []
    assert answer.volume_ml == pytest.approx(0.7 * 0.8 * prism_ml, rel=1e-6)
    # a category the fit has no fill for is taken as an ellipsoid
    other, _ = side_photo_volume(fit.to_dict(), "plum", top, _coin(), side, _coin(300, 200))
    assert other.volume_ml == pytest.approx(2 / 3 * 0.8 * prism_ml, rel=1e-6)
    answer, warnings = side_photo_volume({"method": "coin_fill", "model": None, "reason": "no coin"}, "apple", top, _coin(), side, _coin())
    assert answer is None and "coin_fill is not fitted (no coin)" in warnings[0]


def test_without_a_coin_in_either_photo_or_a_fit_the_side_photo_is_not_used_and_says_why(tmp_path):
    fit = _fit()
    top, side = _mask(tmp_path, "top", 0.08, 0.06), _mask(tmp_path, "side", 0.08, 0.05)
    missing = two_view_volume(fit, "apple", top, _coin(), side, None)
    assert missing.volume_ml is None and "side photo" in missing.reason
    answer, warnings = side_photo_volume(fit.to_dict(), "apple", top, None, side, None)
    assert answer.volume_ml is None and "top and the side photo" in warnings[0]
    answer, warnings = side_photo_volume({"model": None, "reason": "no training item has both views"}, "apple", top, _coin(), side, _coin())
    assert answer is None and "no training item has both views" in warnings[0]
    answer, warnings = side_photo_volume(fit.to_dict(), "apple", top, _coin(), side, _coin(), foods_in_photo=2)
    assert answer is None and "2 foods" in warnings[0]
    answer, warnings = side_photo_volume(fit.to_dict(), "apple", top, _coin(), side, _coin())
    assert answer.volume_ml > 0 and warnings == []


def test_the_learned_two_view_part_reads_the_cues_its_training_items_had_and_is_blended(tmp_path):
    fit = _fit()
    top, side = _mask(tmp_path, "top", 0.08, 0.06), _mask(tmp_path, "side", 0.08, 0.05)
    cues = item_cues(top, _coin(), side, _coin(300, 200))
    # the same row as a training item of two photos gets (extents.two_view_cues), both views shown
    frames = pd.DataFrame({"item_id": ["a", "a"], "frame_id": ["f0", "f1"], "view": ["top", "side"], "ref_object": "coin_cny_1yuan",
                           "ref_box": [_coin().box, _coin(300, 200).box], "ref_size_m": COIN})
    training = two_view_cues(frames, {("a", "f0"): top, ("a", "f1"): side})
    np.testing.assert_allclose(cues, training[0])
    assert cues.shape == (len(TWO_VIEW_CUE_NAMES),) and cues[TWO_VIEW_CUE_NAMES.index("top_shown")] == 1.0
    assert cues[TWO_VIEW_CUE_NAMES.index("side_shown")] == 1.0
    seen = []

    def learned(row):
        seen.append(row)
        return 50.0

    answer, warnings = side_photo_volume(fit.to_dict(), "apple", top, _coin(), side, _coin(300, 200), learned=learned)
    ridge = two_view_volume(fit, "apple", top, _coin(), side, _coin(300, 200)).volume_ml
    np.testing.assert_allclose(seen[0], cues)
    assert answer.method == "pairwise_two_view_coin" and warnings == []
    assert answer.parts == {"pairwise_two_view": 50.0, "coin_two_view": pytest.approx(ridge)}
    assert answer.volume_ml == pytest.approx(math.sqrt(50.0 * ridge))
    # without a coin in the side photo neither part is used
    answer, warnings = side_photo_volume(fit.to_dict(), "apple", top, _coin(), side, None, learned=learned)
    assert answer.volume_ml is None and len(seen) == 1 and "side photo is not used" in warnings[0]


def test_a_photo_without_a_coin_takes_its_best_disc_where_the_two_photos_agree_on_the_foods_width(tmp_path):
    top, side = _mask(tmp_path, "top", 0.08, 0.06), _mask(tmp_path, "side", 0.08, 0.05)
    coin_px = COIN * PX_PER_M

    def disc(side_px, score, x0=10.0):
        return {"box": [x0, 10.0, x0 + side_px, 10.0 + side_px], "score": score}

    def as_coin(d):
        return Reference("coin_cny_1yuan", ",".join(f"{v:.1f}" for v in d["box"]), COIN)

    # under the coins' scales the side photo's width (0.08 m) lies within the top's footprint
    # (0.06-0.08 m); a wrong disc in either photo puts it at 0.2 m, or the footprint at 0.12-0.16 m
    right_top, right_side, wrong_top, wrong_side = disc(coin_px, 0.8, 200), disc(coin_px, 0.7, 300), disc(50, 0.9), disc(40, 0.9)
    assert widths_agree(top, as_coin(right_top), side, as_coin(right_side))
    assert not widths_agree(top, as_coin(wrong_top), side, as_coin(right_side))
    assert not widths_agree(top, as_coin(right_top), side, as_coin(wrong_side))
    # the same wrong size in both photos cannot be told by their widths alone
    assert widths_agree(top, as_coin(disc(60, 0.9)), side, as_coin(disc(60, 0.9)))
    # seen from the side a food may read narrower than from above (0.05 m against 0.06 m, the
    # top's perspective), but not by much more (0.04 m)
    narrower, much_narrower = _mask(tmp_path, "narrower", 0.05, 0.05), _mask(tmp_path, "much_narrower", 0.04, 0.05)
    assert widths_agree(top, as_coin(right_top), narrower, as_coin(right_side))
    assert not widths_agree(top, as_coin(right_top), much_narrower, as_coin(right_side))

    paths = {}
    for name, discs in (("top", [right_top, wrong_top]), ("side", [right_side, wrong_side]), ("wrong", [wrong_side]),
                        ("second", [wrong_side, right_side]), ("top_second", [wrong_top, right_top])):
        paths[name] = str(tmp_path / f"{name}_coins.json")
        (tmp_path / f"{name}_coins.json").write_text(json.dumps({"coins": [], "threshold": None, "candidates": discs}))
    coin = ReferenceObject("coin_cny_1yuan", "coin", "disc", COIN, "test")
    none = ScaleObject(None, "none")
    # neither photo has a coin: both best discs, which agree
    top_ref, side_ref, checked, disagreed = paired_references(none, none, paths["top"], paths["side"], top, side, coin)
    assert checked == ("top", "side") and (top_ref, side_ref) == (as_coin(right_top), as_coin(right_side)) and disagreed == ()
    # a given coin is kept, and the other photo's best disc is checked against it
    given = ScaleObject(as_coin(right_top), "given")
    assert paired_references(given, none, None, paths["side"], top, side, coin) == (given.reference, as_coin(right_side), ("side",), ())
    # a disc that does not agree is not taken, and the pairing says whose discs were tried in vain
    assert paired_references(given, none, None, paths["wrong"], top, side, coin) == (given.reference, None, (), ("side",))
    assert paired_references(given, given, None, None, top, side, coin) == (given.reference, given.reference, (), ())
    # beside a photo's own coin the other's next discs are tried where its best does not agree ...
    assert paired_references(given, none, None, paths["second"], top, side, coin) == (given.reference, as_coin(right_side), ("side",), ())
    side_given = ScaleObject(as_coin(right_side), "given")
    assert paired_references(none, side_given, paths["top_second"], None, top, side, coin)[:3] == (as_coin(right_top), side_given.reference, ("top",))
    # ... but where neither photo has its own coin, only the two best discs are
    assert paired_references(none, none, paths["top"], paths["second"], top, side, coin) == (None, None, (), ("top", "side"))
    assert paired_references(none, none, paths["top_second"], paths["side"], top, side, coin) == (None, None, (), ("top", "side"))
    # no coin sought: nothing is tried
    assert paired_references(none, none, paths["top"], paths["side"], top, side, None) == (None, None, (), ())
    # the answer says that the discs disagreed, not that there was no coin
    fit = FillFit({"apple": 0.7}, 0.8).to_dict()
    refused, warnings = side_photo_volume(fit, "apple", top, given.reference, side, None, disagreed=("side",))
    assert refused.volume_ml is None and warnings[0].startswith("the side photo is not used: no disc of the side photo agrees")
    assert "no coin" not in warnings[0]
    fit = FillFit({"apple": 0.7}, 0.8).to_dict()
    answer, warnings = side_photo_volume(fit, "apple", top, top_ref, side, side_ref, cross_checked=checked)
    assert answer.volume_ml > 0 and answer.cross_checked == checked and warnings == []
    # the cross-checked answer stands beside a one-photo volume within a factor 3 of it ...
    kept, warnings = checked_against_one_photo(answer, answer.volume_ml * 2.5)
    assert kept == answer and "coin of the top and the side photo is the coin finder's best disc" in warnings[0]
    # ... and is refused beyond: two false discs of one size pass the width check
    refused, warnings = checked_against_one_photo(answer, answer.volume_ml / 3.5)
    assert refused.volume_ml is None and "side photo is not used" in warnings[0] and "3.5 times" in warnings[0]
    # coins of the user's own are not second-guessed
    given_answer = replace(answer, cross_checked=())
    assert checked_against_one_photo(given_answer, answer.volume_ml / 10) == (given_answer, [])
    record = side_photo_record(none, kept.volume_ml is not None, top_ref, side_ref, checked)
    assert record["used"] and record["cross_checked_coins"] == {
        "name": "coin_cny_1yuan", "top": top_ref.box, "side": side_ref.box, "views": ["top", "side"]}


def test_the_answers_picture_shows_the_side_photo_its_coin_and_why_it_was_not_used():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from realscale.estimate.figure import _draw_photo, _draw_side_photo

    photo, mask = np.zeros((120, 160, 3), np.uint8), np.zeros((120, 160), bool)
    mask[40:80, 60:100] = True
    checked = {"name": "coin_cny_1yuan", "top": "10,10,30,30", "side": "100,90,120,110", "views": ["top", "side"]}
    used = {"side_photo": {"reference_object": None, "used": True, "cross_checked_coins": checked}, "category": "apple", "warnings": []}
    figure, (top_axis, side_axis) = plt.subplots(1, 2)
    _draw_photo(top_axis, photo, mask, {**used, "reference_object": None})
    _draw_side_photo(side_axis, photo, mask, used)
    # each photo shows the disc that scaled it, said to be cross-checked
    assert [p.get_xy() for p in top_axis.patches] == [(10.0, 10.0)] and [p.get_xy() for p in side_axis.patches] == [(100.0, 90.0)]
    assert "coin_cny_1yuan (cross-checked)" in [t.get_text() for t in side_axis.texts]
    assert side_axis.get_title() == "side photo (used)"
    # a side photo that was not used says why, and shows no coin it did not use
    refused = {
        "side_photo": {"reference_object": None, "used": False, "cross_checked_coins": checked}, "category": "apple",
        "warnings": ["the side photo is not used: no coin in the side photo: the top photo is estimated alone"],
    }
    figure_b, axis = plt.subplots()
    _draw_side_photo(axis, photo, np.zeros_like(mask), refused)
    assert axis.get_title() == "side photo (not used)" and not axis.patches
    assert any("no coin in the side photo" in t.get_text() for t in axis.texts)
    plt.close(figure)
    plt.close(figure_b)
