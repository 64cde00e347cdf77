"""The plate scorer: a plate is reported only where its candidate scores as one."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from realscale.errors import InputError
from realscale.find.logistic import Logistic
from realscale.find.plates import (
    SCORED_FEATURES,
    PlatePhoto,
    PlateScorer,
    fit_plate_scorer,
    label_candidates,
    load_plate_scorer,
    plate_photo,
    write_plate_mask,
)
from realscale.segment.plates import CANDIDATE_FEATURES, Plate, PlateCandidate


def _disc(shape, cx, cy, rx, ry):
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return ((xx - cx) / rx) ** 2 + ((yy - cy) / ry) ** 2 <= 1.0


def _plate_photo(height=240, width=320):
    """A brown table, a white plate and a red food on it; the plate's visible pixels and the food's."""
    photo = np.zeros((height, width, 3), np.uint8) + np.array([120, 80, 40], np.uint8)
    plate = _disc((height, width), 160, 120, 110, 80)
    food = _disc((height, width), 160, 115, 30, 25)
    photo[plate] = (235, 235, 230)
    photo[food] = (200, 40, 30)
    return photo, plate & ~food, food


def _constant_scorer(score: float, threshold: float) -> PlateScorer:
    d = len(SCORED_FEATURES)
    bias = np.array([0.0, np.log(score / (1 - score))])
    return PlateScorer(Logistic(("other", "plate"), np.zeros(d), np.ones(d), np.zeros((d, 2)), bias), threshold, {})


def test_a_candidate_is_the_plate_only_where_it_covers_it_and_little_else():
    shape = (100, 100)
    plate = _disc(shape, 50, 50, 30, 30)
    food = _disc(shape, 50, 50, 10, 10)
    visible = plate & ~food
    right = plate
    too_wide = _disc(shape, 50, 50, 48, 48)  # the plate and the table around it
    elsewhere = _disc(shape, 90, 90, 8, 8)
    matches, apart = label_candidates([right, too_wide, elsewhere], visible, food)
    assert matches.tolist() == [True, False, False]
    assert apart.tolist() == [False, False, True]  # a wrong outline of the plate is neither
    matches, apart = label_candidates([right], None, None)
    assert not matches.any() and apart.all()  # no plate: every candidate is something else


def test_fitted_scorer_ranks_plates_first_and_sets_a_threshold_that_keeps_false_plates_rare():
    rng = np.random.default_rng(0)
    held = CANDIDATE_FEATURES.index("held_share")
    photos = []
    for i in range(60):
        n = 3
        features = rng.normal(size=(n, len(CANDIDATE_FEATURES)))
        features[0, held] += 4.0  # the plate holds the food; the others do not
        photos.append(PlatePhoto(features, np.array([True, False, False]), np.array([False, True, True]), True))
    scorer = fit_plate_scorer(photos)
    assert 0.5 <= scorer.threshold < 1.0
    assert scorer.info["train_found_share"] > 0.9
    assert scorer.info["train_false_share_apart_from_plate"] <= 0.02
    again = PlateScorer.from_dict(json.loads(json.dumps(scorer.to_dict())))
    x = photos[0].features
    assert np.allclose(again.scores(x), scorer.scores(x))
    with pytest.raises(ValueError, match="no training photo has a plate candidate"):
        fit_plate_scorer([PlatePhoto(x, np.zeros(3, bool), np.ones(3, bool), False)])
    with pytest.raises(ValueError, match="refit"):
        PlateScorer.from_dict({**scorer.to_dict(), "features": ["major_share"]})


def test_the_plate_chosen_for_segmenting_is_the_best_scoring_candidate_not_the_widest():
    d = len(SCORED_FEATURES)
    weights = np.zeros((d, 2))
    weights[SCORED_FEATURES.index("contrast"), 1] = 1.0  # p(plate) = sigmoid(contrast)
    scorer = PlateScorer(Logistic(("other", "plate"), np.zeros(d), np.ones(d), weights, np.zeros(2)), 0.7, {})

    def candidate(rank, contrast, ry=40):
        features = np.zeros(len(CANDIDATE_FEATURES))
        features[CANDIDATE_FEATURES.index("contrast")] = contrast
        plate = Plate(np.zeros(2), 10.0, 80.0, _disc((100, 120), 60, 50, 50, ry), 100.0)
        return PlateCandidate(plate, rank, features)

    table, plate = candidate(500.0, 0.0), candidate(400.0, 3.0)
    assert scorer.choose([table, plate]) is plate.plate  # the widest is a patch of table that fades into it
    assert scorer.choose([table]) is None  # its score, 0.5, is under the threshold: no plate
    assert scorer.choose([]) is None
    side = candidate(500.0, 0.0, ry=12)  # a flat ellipse: a plate seen from the side
    assert side.plate.seen_from_side and scorer.choose([side, plate]) is side.plate


def test_a_drawn_plate_is_a_candidate_on_the_plate(tmp_path):
    photo, visible, food = _plate_photo()
    Image.fromarray(photo).save(tmp_path / "p.png")
    found = plate_photo(str(tmp_path / "p.png"), visible, food)
    assert found.has_plate and found.matches.any()
    Image.fromarray(np.zeros_like(photo) + np.array([120, 80, 40], np.uint8)).save(tmp_path / "t.png")
    assert not plate_photo(str(tmp_path / "t.png"), None, None).features.size


def test_the_plate_mask_is_written_only_where_the_score_clears_the_threshold(tmp_path):
    photo, visible, _ = _plate_photo()
    Image.fromarray(photo).save(tmp_path / "p.png")
    found = write_plate_mask(str(tmp_path / "p.png"), str(tmp_path / "yes.png"), _constant_scorer(0.9, 0.5))
    assert found["found"] and found["how"] == "scored" and found["score"] == pytest.approx(0.9)
    mask = np.asarray(Image.open(tmp_path / "yes.png")) > 0
    assert (mask & visible).sum() > 0.9 * visible.sum()
    refused = write_plate_mask(str(tmp_path / "p.png"), str(tmp_path / "no.png"), _constant_scorer(0.9, 0.95))
    assert not refused["found"] and refused["score"] == pytest.approx(0.9)
    assert not np.asarray(Image.open(tmp_path / "no.png")).any()


def test_a_scorer_file_that_was_not_fitted_leaves_the_unscored_finder_and_a_broken_one_is_named(tmp_path):
    unfitted = tmp_path / "plates.json"
    unfitted.write_text(json.dumps({"model": None, "reason": "the training photos have no plate masks"}))
    assert load_plate_scorer(str(unfitted)) is None
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps({"model": {"classes": ["other", "plate"]}, "threshold": 0.5, "features": list(SCORED_FEATURES)}))
    with pytest.raises(InputError, match="broken.json"):
        load_plate_scorer(str(broken))
