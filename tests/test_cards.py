"""The bank-card finder: quad proposals, the fitted detector, its file, cards in synthfood's
photos, and which of a found coin and a found card sets the scale."""

import json

import cv2
import numpy as np
import pandas as pd
import pytest
import trimesh
from PIL import Image

from realscale.errors import ConfigError, InputError
from realscale.find.cards import (
    CardDetector,
    crops,
    find_cards,
    fit_card_detector,
    load_card_detector,
    photo_proposals,
    propose,
    quad_box,
)
from realscale.find.coins import box_iou
from realscale.find.fit import fit_cards_on_frames
from realscale.find.given_or_found import scale_object
from realscale.references import CARD_ASPECT, load_references
from realscale.seeding import rng_for
from realscale.synthfood.generate import photo_settings
from realscale.synthfood.photo import (
    CARD_THICKNESS_M,
    FrameSpec,
    PhotoSettings,
    card_box,
    card_corners,
    card_mesh,
    render_item_photos,
    sample_frame_specs,
    spec_as_dict,
)
from test_find import pixel_embed
from workflow_utils import REPO

REFERENCES = load_references(REPO / "config" / "reference_objects.csv")
CARDS = PhotoSettings(card_probability=1.0, cards=(("card_id1", 0.0856),))


def table(rng, size=(320, 240)):
    """A grainy table with a food blob on it."""
    width, height = size
    photo = np.empty((height, width, 3), np.float32)
    photo[:] = rng.uniform(90, 160, 3)
    photo += rng.normal(0, 6, (height, width, 1))
    photo = np.clip(photo, 0, 255).astype(np.uint8)
    colour = tuple(int(v) for v in rng.uniform([150, 40, 20], [230, 140, 90]))
    cv2.ellipse(photo, (width // 2, height // 2), (60, 45), float(rng.uniform(0, 180)), 0, 360, colour, -1)
    return photo


def draw_card(photo, rng, long_px=None):
    """A saturated card with a stripe, turned and seen at a slant (a perspective warp); its box."""
    long_px = long_px or float(rng.uniform(55, 80))
    w, h = long_px, long_px / CARD_ASPECT
    card = np.zeros((int(h), int(w), 3), np.uint8)
    card[:] = rng.choice([[200, 30, 40], [20, 60, 190], [30, 150, 60], [230, 170, 20]])
    top = int(rng.uniform(0.2, 0.6) * h)
    card[top : top + max(2, int(h / 6))] = rng.choice([[240, 240, 240], [20, 20, 20]])
    cx, cy = float(rng.choice([rng.uniform(55, 80), rng.uniform(240, 265)])), float(rng.uniform(60, 180))
    angle, squash = np.radians(rng.uniform(0, 180)), rng.uniform(0.75, 1.0)
    corners = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
    turn = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    placed = corners @ turn.T * [1.0, squash]
    placed[:2, 0] *= rng.uniform(0.85, 1.0)  # the far side shorter: perspective
    placed += [cx, cy]
    warp = cv2.getPerspectiveTransform(np.float32([[0, 0], [w, 0], [w, h], [0, h]]), placed.astype(np.float32))
    size = photo.shape[1::-1]
    seen = cv2.warpPerspective(card, warp, size)
    inside = cv2.warpPerspective(np.full(card.shape[:2], 255, np.uint8), warp, size) > 127
    photo[inside] = seen[inside]
    return tuple(quad_box(placed))


def test_proposals_find_a_card_under_perspective_and_not_a_disc():
    rng = np.random.default_rng(0)
    for _ in range(4):
        photo = table(rng)
        box = draw_card(photo, rng)
        boxes = np.array([quad_box(q) for q in propose(photo)])
        assert box_iou(box, boxes).max() >= 0.8
    disc = np.full((240, 320, 3), 120, np.uint8)
    cv2.circle(disc, (80, 120), 30, (220, 40, 40), -1, lineType=cv2.LINE_AA)
    disc_box = (50, 90, 110, 150)
    quads = propose(disc)
    assert not len(quads) or box_iou(disc_box, np.array([quad_box(q) for q in quads])).max() < 0.5


def test_crops_rectify_a_quad_long_side_across():
    photo = np.zeros((200, 200, 3), np.uint8)
    quad = np.array([[50.0, 40.0], [50.0, 160.0], [110.0, 160.0], [110.0, 40.0]])  # tall: long side upright
    cv2.fillPoly(photo, [quad.astype(np.int32)], (255, 255, 255))
    proposal = propose(photo)
    assert len(proposal) >= 1
    crop = crops(photo, proposal[:1])[0]
    assert crop.shape == (64, 96, 3)
    assert crop[32, 48].min() == 255 and crop[2, 2].max() < 60  # the card fills the middle, the margin is black


def test_card_detector_finds_cards_and_stays_quiet_without_one():
    rng = np.random.default_rng(1)
    train = []
    for i in range(18):
        photo = table(rng)
        box = draw_card(photo, rng) if i % 3 else None
        train.append(photo_proposals(photo, pixel_embed, box).labelled)
    assert sum(p.matches.any() for p in train) >= 9
    detector = fit_card_detector(train, l2=0.01)
    assert 0.5 <= detector.threshold < 1.0 and detector.info["photos_with_card"] == 12
    # the threshold is no lower than the one that held-out photos set
    assert detector.threshold >= detector.info["held_out_threshold"] >= 0.5
    again = CardDetector.from_dict(json.loads(json.dumps(detector.to_dict())))
    assert again.threshold == detector.threshold and again.box_scale == detector.box_scale
    found, false = [], []
    for _ in range(6):
        photo = table(rng)
        box = draw_card(photo, rng)
        cards = find_cards(photo, again, pixel_embed)
        found.append(bool(cards) and box_iou(box, np.array([cards[0].box]))[0] >= 0.5)
        false.append(bool(find_cards(table(rng), again, pixel_embed)))
    assert sum(found) >= 5, found
    assert sum(false) <= 1, false
    if any(found):
        card = find_cards(photo, again, pixel_embed)[0]
        assert len(card.to_dict()["quad"]) == 4 and card.long_side_px > 40


def test_card_model_file_loads_and_a_bad_one_is_named(tmp_path):
    path = tmp_path / "cards.json"
    with pytest.raises(InputError, match="cards.json"):
        load_card_detector(path)
    path.write_text(json.dumps({"model": None, "reason": "no card in the training photos"}))
    assert load_card_detector(path) == (None, "no card in the training photos")
    path.write_text(json.dumps({"coins": []}))
    with pytest.raises(InputError, match=r"cards\.json: not a card detector"):
        load_card_detector(path)
    path.write_text(json.dumps({"model": {"classes": ["other", "card"]}, "threshold": 0.6}))
    with pytest.raises(InputError, match=r"cards\.json: invalid card detector"):
        load_card_detector(path)
    path.write_text("{not json")
    with pytest.raises(InputError, match="cards.json"):
        load_card_detector(path)


def test_no_training_card_gives_a_file_that_says_why_without_proposing():
    frames = pd.DataFrame({"photo": ["never/read.png"] * 3, "ref_object": ["coin_eur_1", "", ""], "ref_box": ["1,1,5,5", "", ""]})
    fitted = fit_cards_on_frames(frames, pixel_embed, REFERENCES, 0.01, log=lambda _: None)
    assert fitted["model"] is None and "none of the 3 training photos" in fitted["reason"]


def test_a_found_card_sets_the_scale_where_it_outscores_the_coin(tmp_path):
    coins, cards = tmp_path / "coins.json", tmp_path / "cards.json"
    card = {"box": [10, 20, 96, 74], "score": 0.9, "quad": [[10, 20], [96, 20], [96, 74], [10, 74]], "long_side_px": 86.0}
    cards.write_text(json.dumps({"cards": [card], "threshold": 0.6}))
    coins.write_text(json.dumps({"coins": [{"box": [150, 20, 175, 45], "score": 0.7}], "threshold": 0.6}))
    found = scale_object(None, str(coins), REFERENCES, "coin_cny_1yuan", [200, 200], [200, 200], str(cards), "card_id1")
    assert (found.source, found.reference.name, found.score) == ("found", "card_id1", 0.9)
    record = found.to_dict()
    assert record["long_side_px"] == 86.0 and record["metres_per_pixel_quad"] == pytest.approx(0.0856 / 86.0)
    coins.write_text(json.dumps({"coins": [{"box": [150, 20, 175, 45], "score": 0.95}], "threshold": 0.6}))
    assert scale_object(None, str(coins), REFERENCES, "coin_cny_1yuan", [1, 1], [1, 1], str(cards)).reference.name == "coin_cny_1yuan"
    coins.write_text(json.dumps({"coins": [], "threshold": None}))
    assert scale_object(None, str(coins), REFERENCES, "coin_cny_1yuan", [1, 1], [1, 1], str(cards)).reference.name == "card_id1"
    with pytest.raises(ConfigError, match="find.card_object"):
        scale_object(None, str(coins), REFERENCES, "coin_cny_1yuan", [1, 1], [1, 1], str(cards), "card_gold")


# --------------------------------------------------------------------------- cards in synthfood


def test_card_probability_zero_keeps_the_frames_and_their_records_of_before():
    ids = [f"f{i}" for i in range(12)]
    coins = dict(coin_probability=0.7, coins=(("coin_cny_1yuan", 0.025),), view_mix=(("top", 1.0), ("oblique", 1.0)))
    before = sample_frame_specs(rng_for(5, "x"), ids, PhotoSettings(**coins))
    off = sample_frame_specs(rng_for(5, "x"), ids, PhotoSettings(**coins, card_probability=0.0, cards=CARDS.cards))
    assert off == before
    assert all("card" not in spec_as_dict(s) for s in off)
    on = sample_frame_specs(rng_for(5, "x"), ids, PhotoSettings(**coins, card_probability=0.5, cards=CARDS.cards))
    with_card = [s for s in on if s.card]
    assert 0 < len(with_card) < len(ids)
    for a, b in zip(before, on):  # a card takes the coin's place; nothing else moves
        assert (a.elevation_deg, a.view, a.seed, a.sensor) == (b.elevation_deg, b.view, b.seed, b.sensor)
        assert b == a if not b.card else (b.coin == "" and b.card == "card_id1" and spec_as_dict(b)["card"] == "card_id1")


def test_the_card_config_is_checked_by_name():
    base = {"resolution": 64, "samples": 2, "denoise": False, "distance_m": [0.2, 0.45], "elevation_deg": [30, 75],
            "plate_diameter_m": [0.18, 0.3], "cutlery": True}
    table_csv = str(REPO / "config" / "reference_objects.csv")
    assert photo_settings(base).cards == () and photo_settings({**base, "cards": {"probability": 0.0}}).cards == ()
    on = photo_settings({**base, "cards": {"probability": 0.5, "objects": ["card_id1"]}}, references_table=table_csv)
    assert on.cards == (("card_id1", 0.0856),) and on.card_probability == 0.5
    with pytest.raises(ConfigError, match="coin_eur_1"):
        photo_settings({**base, "cards": {"probability": 0.5, "objects": ["coin_eur_1"]}}, references_table=table_csv)


def test_card_mesh_is_a_closed_slab_of_the_cards_size():
    vertices, faces = card_mesh(0.0856)
    slab = trimesh.Trimesh(vertices, faces)
    assert slab.is_watertight and slab.volume > 0
    assert slab.extents == pytest.approx((0.0856, 0.05398, CARD_THICKNESS_M), rel=0.002)


def test_card_box_is_given_only_for_a_wholly_seen_card():
    mask = np.zeros((60, 80), bool)
    mask[20:40, 10:42] = True
    corners = np.array([[10, 20], [42, 20], [42, 40], [10, 40]], float)
    assert card_box(mask, corners) == "10,20,42,40"
    hidden = mask.copy()
    hidden[20:40, 26:42] = False  # half behind the food
    assert card_box(hidden, corners) == ""
    cut = np.zeros_like(mask)
    cut[20:40, 0:30] = True  # runs off the left edge
    assert card_box(cut, corners) == ""
    assert card_box(np.zeros_like(mask), corners) == ""


def test_a_frame_with_a_card_records_its_box(tmp_path):
    apple = trimesh.creation.icosphere(subdivisions=2, radius=0.04)
    apple.apply_translation((0.0, 0.0, 0.04))
    settings = PhotoSettings(resolution=128, samples=2, denoise=False, view_mix=(("top", 1.0),),
                             card_probability=1.0, cards=CARDS.cards)
    spec = sample_frame_specs(rng_for(4), ["f0"], settings)[0]
    spec = FrameSpec(**{**spec.__dict__, "fill_fraction": 0.2, "cutlery": "none", "card_yaw_deg": 0.0, "card_bearing_deg": 90.0})
    paths = [[tmp_path / f"{kind}.png"] for kind in ("photo", "mask", "plate")]
    record = render_item_photos(apple.vertices, apple.faces, "apple", [spec], *paths, settings, log=lambda _: None)[0]
    assert record["ref_object"] == "card_id1"
    x0, y0, x1, y1 = (int(v) for v in record["ref_box"].split(","))
    # From overhead, square to its bearing: the box's sides keep the card's 85.60 : 53.98
    assert max(x1 - x0, y1 - y0) / min(x1 - x0, y1 - y0) == pytest.approx(CARD_ASPECT, rel=0.15)
    food = np.asarray(Image.open(paths[1][0])) > 0
    assert not food[y0:y1, x0:x1].any()  # beside the plate, not under the food
    assert card_corners(spec, record["plate_diameter_m"]).shape == (4, 3)


def test_the_estimates_picture_draws_a_found_cards_box_and_quad():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from realscale.estimate.figure import _draw_photo

    figure, axis = plt.subplots()
    found = {"name": "card_id1", "box": "28,85,60,124", "source": "found", "score": 0.97,
             "quad": [[58.7, 92.6], [49.3, 122.8], [28.8, 116.4], [38.2, 86.2]]}
    _draw_photo(axis, np.zeros((128, 128, 3), np.uint8), np.zeros((128, 128)), {"reference_object": found, "category": "apple"})
    assert [type(p).__name__ for p in axis.patches] == ["Rectangle", "Polygon"]
    assert "card_id1 (found 0.97)" in [t.get_text() for t in axis.texts]
    plt.close(figure)
