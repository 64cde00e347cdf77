"""The finders of a bare photo: the logistic fit, the coin detector, the category probe, and
which of given and found an estimate takes."""

import json
import re

import cv2
import numpy as np
import pytest
from PIL import Image

from realscale.find.category import CategoryProbe, fit_category_probe, look_features
from realscale.find.coins import (
    CoinDetector,
    box_iou,
    coin_candidates,
    crops,
    find_coins,
    fit_detector,
    load_gated_detector,
    photo_proposals,
)
from realscale.find.food import mask_box
from realscale.find.given_or_found import MIN_DISC_SCORE, PLATE_DIAMETER_M, food_category, plate_checked_coin, plate_diameter_px, scale_object
from realscale.find.logistic import Logistic, fit_logistic
from realscale.references import load_references
from workflow_utils import REPO

REFERENCES = load_references(REPO / "config" / "reference_objects.csv")


def test_logistic_fit_separates_classes_and_survives_json():
    rng = np.random.default_rng(0)
    centres = np.array([[0, 0, 0], [3, 0, 0], [0, 3, 1]], dtype=float)
    labels = np.repeat(np.arange(3), 60)
    x = centres[labels] + rng.normal(0, 0.6, (180, 3))
    model = fit_logistic(x, labels, ("a", "b", "c"), l2=0.01)
    p = model.probabilities(x)
    assert (p.argmax(axis=1) == labels).mean() > 0.95
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    again = Logistic.from_dict(json.loads(json.dumps(model.to_dict())))
    np.testing.assert_allclose(again.probabilities(x), p)
    # a stronger penalty pulls the probabilities toward uniform
    flat = fit_logistic(x, labels, ("a", "b", "c"), l2=10.0).probabilities(x)
    assert flat.max(axis=1).mean() < p.max(axis=1).mean()


def scene(rng, coin=True, size=(320, 240)):
    """A table with grain, a coloured food blob and, optionally, a coin: a grey disc with a dark rim."""
    width, height = size
    table = np.empty((height, width, 3), np.float32)
    table[:] = rng.uniform(90, 160, 3)
    table += rng.normal(0, 6, (height, width, 1))
    table += np.linspace(-15, 15, width)[None, :, None]
    photo = np.clip(table, 0, 255).astype(np.uint8)
    food_colour = tuple(int(v) for v in rng.uniform([150, 40, 20], [230, 140, 90]))
    cv2.ellipse(photo, (width // 2, height // 2), (60, 45), float(rng.uniform(0, 180)), 0, 360, food_colour, -1)
    if not coin:
        return photo, None
    r = int(rng.integers(9, 16))
    cx = int(rng.choice([rng.integers(r + 4, 70), rng.integers(width - 70, width - r - 4)]))
    cy = int(rng.integers(r + 4, height - r - 4))
    cv2.circle(photo, (cx, cy), r, (70, 70, 70), -1, lineType=cv2.LINE_AA)
    cv2.circle(photo, (cx, cy), r - 2, (200, 200, 195), -1, lineType=cv2.LINE_AA)
    cv2.circle(photo, (cx, cy), max(2, r // 3), (170, 170, 165), 1, lineType=cv2.LINE_AA)
    return photo, (cx - r, cy - r, cx + r, cy + r)


def pixel_embed(batch):
    """A fixed, weightless stand-in for the frozen encoder: each crop at 8x8, grey and saturation."""
    small = np.stack([cv2.resize(c, (8, 8), interpolation=cv2.INTER_AREA) for c in batch]).astype(np.float64)
    grey = small.mean(axis=3).reshape(len(batch), -1) / 255.0
    saturation = (small.max(axis=3) - small.min(axis=3)).reshape(len(batch), -1) / 255.0
    return np.hstack([grey, saturation])


def test_crops_centre_each_proposal_at_the_crop_size():
    photo = np.zeros((100, 100, 3), np.uint8)
    cv2.circle(photo, (30, 60), 10, (255, 255, 255), -1)
    out = crops(photo, np.array([[30.0, 60.0, 10.0]]))
    assert out.shape == (1, 64, 64, 3)
    assert out[0, 32, 32].min() == 255 and out[0, 2, 2].max() == 0


def test_coin_detector_finds_coins_and_stays_quiet_without_one(tmp_path):
    rng = np.random.default_rng(1)
    train = [photo_proposals(*(lambda p, b: (p, pixel_embed, b))(*scene(rng, coin=i % 4 != 0))) for i in range(40)]
    assert sum(p.matches.any() for p in train) >= 25  # the proposals reach the coins
    detector = fit_detector(train, l2=0.01)
    assert 0.5 <= detector.threshold < 1.0
    again = CoinDetector.from_dict(json.loads(json.dumps(detector.to_dict())))
    found, false = [], []
    for _ in range(12):
        photo, box = scene(rng)
        coins = find_coins(photo, again, pixel_embed)
        found.append(bool(coins) and box_iou(box, np.array([coins[0].box]))[0] >= 0.5)
        false.append(bool(find_coins(scene(rng, coin=False)[0], again, pixel_embed)))
    assert sum(found) >= 10, found
    assert sum(false) <= 1, false
    # the candidates are the best discs whatever their score; the found coins, those over the threshold
    below = []
    for photo in [photo] + [scene(rng, coin=False)[0] for _ in range(6)]:
        candidates = coin_candidates(photo, again, pixel_embed)
        assert len(candidates) <= 3 and [c.score for c in candidates] == sorted((c.score for c in candidates), reverse=True)
        assert find_coins(photo, again, pixel_embed) == [c for c in candidates if c.score >= again.threshold]
        below += [c for c in candidates if c.score < again.threshold]
    assert below  # the coinless photos' discs are kept too
    # a detector not trusted on its own is still read for its candidates
    gated = tmp_path / "coins.json"
    gated.write_text(json.dumps({"model": None, "reason": "too few found", "fitted": detector.to_dict(), "encoder": "efficientnet-lite0"}))
    assert load_gated_detector(gated).threshold == again.threshold and load_gated_detector(gated).info["encoder"] == "efficientnet-lite0"


def test_shape_scored_coin_detector_needs_no_encoder_and_carries_over_to_larger_photos():
    rng = np.random.default_rng(4)
    train = [photo_proposals(*(lambda p, b: (p, None, b, "shape"))(*scene(rng, coin=i % 4 != 0))) for i in range(40)]
    detector = fit_detector(train, l2=0.1, features="shape")
    again = CoinDetector.from_dict(json.loads(json.dumps(detector.to_dict())))
    assert again.features == "shape" and {p.features.shape[1] for p in train if len(p.features)} == {11}
    found, false = [], []
    for _ in range(12):  # photos twice as large as the training ones, as a phone's are beside synthfood's
        photo, box = scene(rng)
        large = cv2.resize(photo, None, fx=2, fy=2, interpolation=cv2.INTER_LINEAR)
        coins = find_coins(large, again, None)
        found.append(bool(coins) and box_iou([2 * v for v in box], np.array([coins[0].box]))[0] >= 0.5)
        false.append(bool(find_coins(cv2.resize(scene(rng, coin=False)[0], None, fx=2, fy=2), again, None)))
    assert sum(found) >= 10, found
    assert sum(false) <= 1, false
    with pytest.raises(ValueError, match="coin features"):
        photo_proposals(photo, None, None, "colour")


def test_coin_detector_needs_a_coin_to_learn_from():
    rng = np.random.default_rng(2)
    with pytest.raises(ValueError, match="no training photo"):
        fit_detector([photo_proposals(scene(rng, coin=False)[0], pixel_embed) for _ in range(3)])


def clusters(rng, n=30):
    centres = {"apple": [2, 0, 0, 0], "banana": [0, 2, 0, 0], "bread": [0, 0, 2, 0], "egg": [0, 0, 0, 2]}
    feats, cats, items = [], [], []
    for c, centre in centres.items():
        feats.append(np.array(centre) + rng.normal(0, 0.35, (n, 4)))
        cats += [c] * n
        items += [f"{c}{i // 2:03d}" for i in range(n)]  # two photos an item
    return np.concatenate(feats), cats, items


def test_category_probe_guesses_known_foods_and_admits_an_unknown_one():
    rng = np.random.default_rng(3)
    x, cats, items = clusters(rng)
    probe = CategoryProbe.from_dict(json.loads(json.dumps(fit_category_probe(x, cats, items).to_dict())))
    assert probe.info["heldout_top1"] > 0.95
    guess = probe.guess(np.array([0.1, 2.1, 0.0, -0.1]))
    assert guess["category"] == "banana" and guess["top"][0]["category"] == "banana"
    assert len(guess["top"]) == 3 and guess["top"][0]["probability"] >= guess["top"][1]["probability"]
    # a food halfway between all four is none of them
    assert probe.guess(np.array([0.5, 0.5, 0.5, 0.5]))["category"] == ""


def looked_food(rng, category, size=(160, 120), tint=(1.0, 1.0, 1.0)):
    """A grey table under a tint, with a red round 'apple' or a yellow long 'banana', and its mask."""
    width, height = size
    photo = np.empty((height, width, 3), np.float32)
    photo[:] = rng.uniform(110, 170)
    colour, axes = ((200, 40, 40), (26, 24)) if category == "apple" else ((225, 200, 60), (45, 12))
    angle = float(rng.uniform(0, 180))
    cv2.ellipse(photo, (width // 2, height // 2), axes, angle, 0, 360, tuple(float(v) for v in rng.normal(colour, 12)), -1)
    photo += rng.normal(0, 8, (height, width, 3))  # grain and speckle, on the food as on the table
    photo = np.clip(photo * np.asarray(tint, np.float32), 0, 255).astype(np.uint8)
    mask = cv2.ellipse(np.zeros((height, width), np.uint8), (width // 2, height // 2), axes, angle, 0, 360, 255, -1)
    return photo, mask > 0


def test_look_probe_tells_foods_by_colour_and_outline_under_another_light_and_size(tmp_path):
    rng = np.random.default_rng(5)
    cats = ["apple", "banana"] * 20
    looks = [look_features(*looked_food(rng, c)) for c in cats]
    fitted = fit_category_probe(np.array(looks), cats, [f"{c}{i // 2}" for i, c in enumerate(cats)], kind="look")
    probe_file = tmp_path / "category.json"
    probe_file.write_text(json.dumps(fitted.to_dict()))
    assert CategoryProbe.from_dict(fitted.to_dict()).features == "look"
    assert look_features(np.zeros((10, 10, 3), np.uint8), np.zeros((10, 10), bool)) is None  # no food to look at
    for category in ("apple", "banana"):  # twice the size, under a warm light
        photo, mask = looked_food(rng, category, tint=(1.1, 1.0, 0.85))
        photo = cv2.resize(photo, (320, 240))
        mask = cv2.resize(mask.astype(np.uint8) * 255, (320, 240), interpolation=cv2.INTER_NEAREST)
        Image.fromarray(photo).save(tmp_path / "photo.png")
        Image.fromarray(mask).save(tmp_path / "mask.png")
        found = food_category(None, str(probe_file), None, "", look=(str(tmp_path / "photo.png"), str(tmp_path / "mask.png")))
        assert found.top[0]["category"] == category and found.top[0]["probability"] > 0.9
        # the look of the found food's own mask takes the place of the box probe's guess
        box_guess = {"category": "cheese", "top": [{"category": "cheese", "probability": 0.95}]}
        found = food_category(None, str(probe_file), None, "", box_guess=box_guess, look=(str(tmp_path / "photo.png"), str(tmp_path / "mask.png")))
        assert found.top[0]["category"] == category and found.name != "cheese"


def test_given_files_override_what_was_found(tmp_path):
    coins = tmp_path / "coins.json"
    coins.write_text(json.dumps({"coins": [{"box": [10, 20, 40, 50], "score": 0.9}], "threshold": 0.6}))
    found = scale_object(None, str(coins), REFERENCES, "coin_cny_1yuan", [100, 100], [100, 100])
    assert found.source == "found" and found.reference.name == "coin_cny_1yuan" and found.score == 0.9
    assert found.reference.box == "10.0,20.0,40.0,50.0"
    ref = tmp_path / "lunch.ref.txt"
    ref.write_text("coin_eur_1 200,200,260,260")
    given = scale_object(str(ref), str(coins), REFERENCES, "coin_cny_1yuan", [400, 400], [200, 200])
    assert given.source == "given" and given.reference.name == "coin_eur_1"
    assert given.reference.box == "100,100,130,130"  # in the prepared (halved) photo's pixels
    coins.write_text(json.dumps({"coins": [], "threshold": 0.6}))
    assert scale_object(None, str(coins), REFERENCES, "coin_cny_1yuan", [1, 1], [1, 1]).reference is None

    rng = np.random.default_rng(4)
    x, cats, items = clusters(rng)
    probe = tmp_path / "category.json"
    probe.write_text(json.dumps(fit_category_probe(x, cats, items).to_dict()))
    feature = tmp_path / "photo.npy"
    np.save(feature, np.array([2.0, 0.0, 0.1, 0.0], dtype=np.float32))
    assert food_category(None, str(probe), str(feature), "").name == "apple"
    assert food_category(None, str(probe), str(feature), "").source == "found"
    # a probe of the photo's feature gives way to the box probe's guess for the food
    box_guess = {"category": "egg", "top": [{"category": "egg", "probability": 0.8}]}
    assert food_category(None, str(probe), str(feature), "", box_guess=box_guess).name == "egg"
    typed = tmp_path / "lunch.txt"
    typed.write_text("Egg\n")
    chosen = food_category(str(typed), str(probe), str(feature), "")
    assert (chosen.name, chosen.source, chosen.top[0]["category"]) == ("egg", "given", "apple")
    np.save(feature, np.array([0.5, 0.5, 0.5, 0.5], dtype=np.float32))
    assert food_category(None, str(probe), str(feature), "").source == "unknown"
    assert food_category(None, str(probe), str(feature), "apple").source == "default"


def _plate_png(path, axes, size=(480, 640), centre=(320, 240)):
    """A white filled ellipse of full ``axes`` (width, height) on black, clipped by the photo's edge where it runs off."""
    canvas = np.zeros(size, np.uint8)
    cv2.ellipse(canvas, centre, (axes[0] // 2, axes[1] // 2), 0, 0, 360, 255, -1)
    Image.fromarray(canvas).save(path)
    return str(path)


def test_a_photos_view_is_read_from_its_plates_ellipse(tmp_path):
    from realscale.errors import ConfigError
    from realscale.find.view import nearest_view, photo_view, view_ranges

    ranges = view_ranges({"top_elevation_deg": [80, 89.5], "elevation_deg": [30, 75], "side_elevation_deg": [10, 25]})
    read = lambda path: np.asarray(Image.open(path)) > 127
    # a round plate is seen from above, minor/major 0.8 at 53 degrees up, 0.2 at 12
    top = photo_view(read(_plate_png(tmp_path / "round.png", (300, 298))), ranges)
    assert top.view == "top" and top.elevation_deg > 80
    oblique = photo_view(read(_plate_png(tmp_path / "oblique.png", (300, 240))), ranges)
    assert oblique.view == "oblique" and oblique.elevation_deg == pytest.approx(53.1, abs=1.5)
    assert photo_view(read(_plate_png(tmp_path / "side.png", (400, 80))), ranges).view == "side"
    # half a round plate off the photo is still seen from above: the photo's edge is no rim
    assert photo_view(read(_plate_png(tmp_path / "cut.png", (300, 298), centre=(320, 470))), ranges).view == "top"
    assert photo_view(np.zeros((40, 40), bool), ranges) is None
    # the nearest range's middle: 77 degrees is nearer the top's (84.75) than the oblique's (52.5)
    assert nearest_view(77.0, ranges) == "top" and nearest_view(68.0, ranges) == "oblique"
    assert nearest_view(34.0, ranges) == "side" and nearest_view(90.0, ranges) == "top"
    assert top.to_dict()["from"] == "plate"
    with pytest.raises(ConfigError, match="side_elevation_deg"):
        view_ranges({"top_elevation_deg": [80, 89.5], "elevation_deg": [30, 75], "side_elevation_deg": [25, 10]})


def test_a_plate_seen_from_above_measures_its_diameter_even_cut_by_the_photos_edge(tmp_path):
    read = lambda path: np.asarray(Image.open(path)) > 127
    assert plate_diameter_px(read(_plate_png(tmp_path / "round.png", (300, 280)))) == pytest.approx(300, abs=4)
    # half the plate off the photo: its rim's ellipse keeps the whole width
    assert plate_diameter_px(read(_plate_png(tmp_path / "cut.png", (300, 280), centre=(320, 470)))) == pytest.approx(300, abs=8)
    assert plate_diameter_px(read(_plate_png(tmp_path / "side.png", (300, 90)))) is None  # seen from the side
    assert plate_diameter_px(np.zeros((40, 40), bool)) is None


@pytest.mark.parametrize("disc_px, taken", [(30, True), (9, False), (100, False)])
def test_an_untrusted_best_disc_is_the_coin_only_where_the_plate_it_implies_is_plate_sized(tmp_path, disc_px, taken):
    # a 300-pixel plate: a 30-pixel disc makes it 0.25 m across, a 9-pixel highlight 0.83 m, a 100-pixel bowl 0.075 m
    coin = REFERENCES["coin_cny_1yuan"]
    coins = tmp_path / "coins.json"
    coins.write_text(json.dumps({"candidates": [{"box": [50, 60, 50 + disc_px, 60 + disc_px], "score": 0.9}], "coins": []}))
    plate = _plate_png(tmp_path / "plate.png", (300, 290))
    none = scale_object(None, str(coins), REFERENCES, "coin_cny_1yuan", [640, 480], [640, 480])
    assert none.reference is None
    said = []
    checked, warnings = plate_checked_coin(none, str(coins), plate, coin, log=said.append)
    assert (checked.reference is not None) == taken and bool(warnings) == taken
    assert len(said) == 1 and ("is the coin" if taken else "is no coin") in said[0]  # the log says why
    if taken:
        assert checked.source == "plate_checked" and checked.reference.box == f"50.0,60.0,{50 + disc_px:.1f},{60 + disc_px:.1f}"
        implied = checked.to_dict()["plate_diameter_m"]
        assert PLATE_DIAMETER_M[0] <= implied <= PLATE_DIAMETER_M[1] and implied == pytest.approx(300 / disc_px * coin.size_m, rel=0.03)
        assert "0.25 m across" in warnings[0]
    # a plate seen from the side checks nothing, and a coin of the user's own is never replaced
    assert plate_checked_coin(none, str(coins), _plate_png(tmp_path / "flat.png", (300, 80)), coin)[0].reference is None
    ref = tmp_path / "lunch.ref.txt"
    ref.write_text("coin_eur_1 200,200,260,260")
    given = scale_object(str(ref), str(coins), REFERENCES, "coin_cny_1yuan", [640, 480], [640, 480])
    assert plate_checked_coin(given, str(coins), plate, coin) == (given, [])
    # a disc that scores under MIN_DISC_SCORE is no coin, whatever the plate it implies
    coins.write_text(json.dumps({"candidates": [{"box": [50, 60, 50 + disc_px, 60 + disc_px], "score": MIN_DISC_SCORE - 0.01}], "coins": []}))
    said = []
    assert plate_checked_coin(none, str(coins), plate, coin, log=said.append) == (none, [])
    assert "under 0.8" in said[0]


def test_a_best_disc_that_no_plate_can_check_sets_no_scale_but_names_the_line_that_would(tmp_path):
    coin = REFERENCES["coin_cny_1yuan"]
    coins = tmp_path / "coins.json"
    coins.write_text(json.dumps({"candidates": [{"box": [50, 60, 80, 90], "score": 0.9}], "coins": []}))
    none = scale_object(None, str(coins), REFERENCES, "coin_cny_1yuan", [1280, 960], [640, 480])
    Image.fromarray(np.zeros((480, 640), np.uint8)).save(tmp_path / "none.png")  # no plate found
    for plate in (_plate_png(tmp_path / "flat.png", (300, 80)), str(tmp_path / "none.png")):
        unchecked, warnings = plate_checked_coin(none, str(coins), plate, coin, sizes=([1280, 960], [640, 480]))
        assert unchecked.reference is None and unchecked.to_dict() is None and unchecked.source == "unchecked"
        disc = unchecked.found["disc"]
        assert disc["box"] == "50.0,60.0,80.0,90.0" and disc["score"] == pytest.approx(0.9)
        assert disc["ref_line"] == "coin_cny_1yuan 100,120,160,180"  # the original photo's pixels, twice the prepared
        assert len(warnings) == 1 and "'coin_cny_1yuan 100,120,160,180' in <name>.ref.txt" in warnings[0]
    coins.write_text(json.dumps({"candidates": [], "coins": []}))
    assert plate_checked_coin(none, str(coins), plate, coin) == (none, [])  # no disc: nothing to name


def test_the_estimates_picture_draws_an_unchecked_disc_dashed_and_a_coin_that_set_the_scale_solid():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from realscale.estimate.figure import _draw_photo

    disc = {"name": "coin_cny_1yuan", "box": "50.0,60.0,80.0,90.0", "score": 0.87, "ref_line": "coin_cny_1yuan 50,60,80,90"}
    for answer, style, label in (
        ({"unchecked_disc": disc, "reference_object": None}, "--", "coin_cny_1yuan? (unchecked 0.87)"),
        ({"unchecked_disc": None, "reference_object": {**disc, "source": "plate_checked"}}, "-", "coin_cny_1yuan (plate_checked 0.87)"),
    ):
        figure, axis = plt.subplots()
        _draw_photo(axis, np.zeros((128, 128, 3), np.uint8), np.zeros((128, 128)), {**answer, "category": "apple"})
        (box,) = axis.patches
        assert box.get_linestyle() == style and box.get_xy() == (50.0, 60.0)
        assert label in [t.get_text() for t in axis.texts]
        plt.close(figure)


def test_mask_quality_passes_a_food_and_flags_slivers_rags_and_cut_offs():
    from realscale.find.food import mask_quality

    mask = np.zeros((200, 300), np.uint8)
    cv2.ellipse(mask, (150, 100), (50, 35), 20, 0, 360, 1, -1)
    good = mask_quality(mask > 0)
    assert good.problems == () and good.score > 0.5 and good.solidity > 0.95
    sliver = np.zeros((200, 300), bool)
    sliver[100:104, 140:150] = True  # a gap between two fingers
    assert any("too little" in p for p in mask_quality(sliver).problems) and mask_quality(sliver).score == 0.0
    comb = np.zeros((200, 300), bool)
    for x in range(100, 200, 20):
        comb[50:150, x : x + 6] = True  # split into fingers
    comb[145:150, 100:206] = True
    assert any("ragged" in p for p in mask_quality(comb).problems)
    cut = np.zeros((200, 300), bool)
    cut[:, :120] = True
    assert any("edge" in p for p in mask_quality(cut).problems)
    assert mask_quality(np.zeros((10, 10), bool)).problems[0].startswith("no food")


def test_found_boxes_follow_the_training_boxes_convention():
    """Training boxes 25% wider than the proposals on their coins make found boxes grow by 25%."""
    from realscale.find.coins import PhotoProposals

    rng = np.random.default_rng(5)
    photos = []
    for i in range(20):
        cx, cy, r = rng.uniform(50, 150), rng.uniform(50, 150), rng.uniform(8, 20)
        found = [cx - r, cy - r, cx + r, cy + r]
        coin = (cx - 1.25 * r, cy - 1.25 * r, cx + 1.25 * r, cy + 1.25 * r)
        other = [cx + 60, cy, cx + 60 + 2 * r, cy + 2 * r]
        features = np.array([[1.0, rng.normal()], [0.0, rng.normal()]])
        photos.append(PhotoProposals(features, np.array([found, other]), np.array([True, False]), np.array([False, True]), coin))
    detector = fit_detector(photos)
    assert detector.box_scale == pytest.approx(1.25)
    assert CoinDetector.from_dict(json.loads(json.dumps(detector.to_dict()))).box_scale == detector.box_scale


def cell_colours(photo):
    """A weightless stand-in for the encoder's feature maps: each 8-pixel cell's mean colour."""
    h, w = photo.shape[0] // 8, photo.shape[1] // 8
    return cv2.resize(photo, (w, h), interpolation=cv2.INTER_AREA).astype(np.float64) / 255.0


def food_scene(rng, size=(320, 240)):
    """A table with grain and one warm food ellipse somewhere on it: the photo and its mask."""
    width, height = size
    photo = np.clip(rng.uniform(90, 160, 3) + rng.normal(0, 6, (height, width, 1)), 0, 255).astype(np.uint8)
    mask = np.zeros((height, width), np.uint8)
    axes = (int(rng.integers(25, 70)), int(rng.integers(20, 50)))
    centre = (int(rng.integers(axes[0] + 5, width - axes[0] - 5)), int(rng.integers(axes[1] + 5, height - axes[1] - 5)))
    cv2.ellipse(mask, centre, axes, 0, 0, 360, 1, -1)
    photo[mask > 0] = rng.integers([180, 60, 20], [240, 120, 60])
    return photo, mask > 0


def test_max_sum_box_holds_the_positive_block_and_nothing_else():
    from realscale.find.food_box import max_sum_box

    values = np.full((12, 15), -1.0)
    values[3:7, 5:11] = 2.0
    values[0, 0] = 3.0  # a lone cell worth less than the block
    assert max_sum_box(values) == (5, 3, 11, 7)
    assert max_sum_box(np.full((4, 4), -0.1)) is None


def test_food_box_finder_finds_the_food_and_its_refinement_tightens_the_proposal():
    from realscale.find.food_box import THRESHOLD, FoodBoxFinder, find_food_box, fit_food_box_finder, max_sum_box
    from realscale.find.segmenter import fit_food_segmenter

    rng = np.random.default_rng(6)
    size = (160, 120)
    train = [food_scene(rng, size) for _ in range(24)]
    maps = [cell_colours(p) for p, _ in train]
    segmenter = fit_food_segmenter(maps, [m for _, m in train])
    finder = fit_food_box_finder(maps, [mask_box(m) for _, m in train], [p.shape[:2] for p, _ in train], segmenter)
    finder = FoodBoxFinder.from_dict(json.loads(json.dumps(finder.to_dict())))
    found_iou, proposal_iou = [], []
    for _ in range(12):
        photo, truth = food_scene(rng, size)
        found = find_food_box(cell_colours(photo), finder, photo.shape[:2])
        assert found.score > 0.5
        found_iou.append(box_iou(found.box, np.array([mask_box(truth)]))[0])
        scores, _ = finder.grid(cell_colours(photo))
        x0, y0, x1, y1 = max_sum_box(scores - THRESHOLD)
        sx, sy = size[0] / scores.shape[1], size[1] / scores.shape[0]
        proposal_iou.append(box_iou((x0 * sx, y0 * sy, x1 * sx, y1 * sy), np.array([mask_box(truth)]))[0])
    assert np.mean(np.array(found_iou) >= 0.7) >= 0.9 and np.median(found_iou) > 0.85, found_iou
    assert np.mean(found_iou) > np.mean(proposal_iou) + 0.03, (found_iou, proposal_iou)
    table = np.full((120, 160, 3), 120, np.uint8)  # no food: no cell scores as food
    assert find_food_box(cell_colours(table), finder, table.shape[:2]) is None
    with pytest.raises(ValueError, match="one kind"):
        fit_food_segmenter(maps[:1], [np.zeros_like(train[0][1])])


def _two_food_photo(rng, size, colours=((210, 90, 40), (210, 90, 40))):
    """An empty table with two foods far apart, the left one larger; the photo and their boxes."""
    photo, _ = food_scene(rng, size)
    photo[:] = photo[0, 0]
    truths = []
    for (centre, axes), colour in zip((((40, 60), (28, 22)), ((122, 60), (20, 16))), colours):
        mask = np.zeros(photo.shape[:2], np.uint8)
        cv2.ellipse(mask, centre, axes, 0, 0, 360, 1, -1)
        photo[mask > 0] = colour
        truths.append(mask_box(mask > 0))
    return photo, truths


def test_two_foods_apart_get_a_box_and_a_category_each():
    from realscale.find.category import fit_category_probe
    from realscale.find.food import found_foods
    from realscale.find.food_box import box_feature, find_food_boxes, fit_food_box_finder
    from realscale.find.segmenter import fit_food_segmenter

    rng = np.random.default_rng(8)
    size = (160, 120)
    train = [food_scene(rng, size) for _ in range(24)]
    maps = [cell_colours(p) for p, _ in train]
    finder = fit_food_box_finder(maps, [mask_box(m) for _, m in train], [p.shape[:2] for p, _ in train], fit_food_segmenter(maps, [m for _, m in train]))
    photo, truths = _two_food_photo(rng, size)
    found = find_food_boxes(cell_colours(photo), finder, photo.shape[:2])
    assert len(found) == 2
    for box, truth in zip(found, truths):  # the largest first
        assert box_iou(box.box, np.array([truth]))[0] > 0.6, (box, truth)
    single, _ = food_scene(rng, size)
    assert len(find_food_boxes(cell_colours(single), finder, single.shape[:2])) == 1
    # A box's own features tell its food apart from the other food of the photo: a probe fitted
    # on the boxes of red and yellow foods names each of a red and a yellow food in one photo.
    features, categories = [], []
    for k in range(30):
        colour, category = ((200, 40, 40), "tomato") if k % 2 else ((220, 200, 40), "banana")
        scene, mask = food_scene(rng, size)
        scene[mask] = colour
        features.append(box_feature(cell_colours(scene), mask_box(mask), scene.shape[:2]))
        categories.append(category)
    probe = fit_category_probe(np.stack(features), categories, [f"item{k}" for k in range(30)], l2=0.01)
    photo, _ = _two_food_photo(rng, size, colours=((220, 200, 40), (200, 40, 40)))
    maps_of_photo = cell_colours(photo)
    foods = found_foods(find_food_boxes(maps_of_photo, finder, photo.shape[:2]), probe, maps_of_photo, photo.shape[:2])
    assert [f["category_guess"]["top"][0]["category"] for f in foods] == ["banana", "tomato"]
    assert all(f["source"] == "found" and len(f["box"]) == 4 for f in foods)


def test_a_photos_foods_are_units_of_their_own_and_the_first_lists_them():
    from realscale.errors import InputError
    from realscale.find.food import food_entry, photo_foods
    from realscale.user_inputs import UNIT_REGEX, food_unit, unit_parts
    from realscale.layout import ID_PATTERN

    assert food_unit("lunch", 1) == "lunch" and food_unit("lunch", 3) == "lunch~3"
    assert unit_parts("lunch~3") == ("lunch", 3) and unit_parts("lunch") == ("lunch", 1)
    assert unit_parts(food_unit("a.b-c", 12)) == ("a.b-c", 12)
    with pytest.raises(ValueError, match="2 or more"):
        unit_parts("lunch~1")
    assert not ID_PATTERN.match("lunch~2")  # a photo's name never looks like one of its foods
    assert re.fullmatch(UNIT_REGEX, "lunch~2") and not re.fullmatch(UNIT_REGEX, "lunch~")
    foods = {"foods": [{"source": "found", "box": [1, 2, 3, 4]}, {"source": "found", "box": [5, 6, 7, 8]}]}
    assert food_entry(foods, "lunch~2") == {"source": "found", "box": [5, 6, 7, 8], "index": 2, "of": 2}
    with pytest.raises(InputError, match="2 food"):
        food_entry(foods, "lunch~3")

    def answer(name, volume, kcal, box):
        return {"name": name, "category": "apple", "volume_ml": volume, "mass_g": volume * 0.8, "kcal": kcal,
                "confident": True, "food_found": {"box": box, "score": 0.9}}

    listed = photo_foods(answer("lunch", 100.0, 52.0, [1, 2, 3, 4]), [answer("lunch~2", 50.0, None, [5, 6, 7, 8])])
    assert [f["name"] for f in listed["foods"]] == ["lunch", "lunch~2"] and listed["foods"][1]["box"] == [5, 6, 7, 8]
    assert listed["foods"][0]["interval_ml"] is None  # none in these answers
    assert listed["total"] == {"volume_ml": 150.0, "mass_g": 120.0, "kcal": None}  # one food's kcal is unknown
