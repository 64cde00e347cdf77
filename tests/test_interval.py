"""An estimate's interval: conformal quantiles of held-out log errors, and what makes an answer confident."""

import math

import numpy as np
import pandas as pd
import pytest

from realscale.interval import (
    CONFIDENT_ERROR,
    CONFIDENT_MAX_RATIO,
    confident_max_ratio,
    answer_interval,
    conformal_quantile,
    coverage,
    fit_interval,
    with_interval,
)


def _predictions(rng, n, sigma, blended=None):
    truth = rng.uniform(50, 400, n)
    table = pd.DataFrame({"V_est_ml": truth * np.exp(rng.normal(0, sigma, n)), "gt_volume_ml": truth})
    if blended is not None:
        table["blended"] = blended
    return table


def test_the_conformal_quantile_is_the_ceil_n_plus_one_level_th_residual():
    r = np.arange(1, 11, dtype=float)  # ten residuals 1..10
    assert conformal_quantile(r, 0.8) == 9.0  # ceil(11 * 0.8) = 9th
    assert conformal_quantile(r, 0.5) == 6.0  # ceil(5.5) = 6th
    assert math.isinf(conformal_quantile(r[:3], 0.8))  # ceil(4 * 0.8) = 4 > 3: too few for the level
    assert conformal_quantile(np.array([1.0, np.nan, 2.0, 3.0, 4.0]), 0.5) == 3.0  # NaN rows are left out


def test_held_out_calibration_covers_new_photos_at_its_level():
    rng = np.random.default_rng(0)
    fit = fit_interval(_predictions(rng, 400, 0.3))
    fresh = [coverage(fit, _predictions(rng, 400, 0.3)) for _ in range(20)]
    assert 0.77 < np.mean(fresh) < 0.85  # at least 80% in expectation, not much more
    assert fit["all"]["log_q"] == pytest.approx(0.3 * 1.2816, rel=0.1)  # the normal's 80% two-sided
    # errors twice as large are covered far less: the level holds only for photos like the held-out ones
    assert coverage(fit, _predictions(rng, 400, 0.6)) < 0.55


def test_photos_with_a_reference_get_their_own_narrower_interval():
    rng = np.random.default_rng(1)
    table = pd.concat([_predictions(rng, 200, 0.1, True), _predictions(rng, 200, 0.5, False)], ignore_index=True)
    fit = fit_interval(table)
    assert fit["reference"]["log_q"] < 0.5 * fit["no_reference"]["log_q"]
    assert 0.75 < coverage(fit, table) < 0.86
    few = fit_interval(pd.concat([_predictions(rng, 10, 0.1, True), _predictions(rng, 200, 0.5, False)]))
    assert "reference" not in few  # too few photos with a reference for a stratum of their own


def test_the_answer_takes_its_sources_interval_and_is_confident_only_when_it_is_narrow():
    calibration = {
        "model": {"level": 0.8, "all": {"photos": 100, "log_q": 0.2}, "reference": {"photos": 50, "log_q": 0.1},
                  "no_reference": {"photos": 50, "log_q": 0.5}},
        "typical_portion": {"level": 0.8, "all": {"photos": 100, "log_q": 0.6}},
    }
    base = {"volume_ml": 100.0, "mass_g": 80.0, "kcal": 40.0, "warnings": [], "confident": True, "volume_source": "model"}
    coin = with_interval({**base, "parts": {"pairwise_geom": 120.0, "coin_prior": 90.0}}, calibration)
    assert coin["interval_ml"] == [round(100 / math.exp(0.1), 1), round(100 * math.exp(0.1), 1)]
    assert coin["mass_g_interval"] == [round(80 / math.exp(0.1), 1), round(80 * math.exp(0.1), 1)]
    assert coin["confident"] and coin["warnings"] == [] and "(reference)" in coin["interval_basis"]
    bare = with_interval({**base, "parts": {"pairwise_geom": 100.0, "coin_prior": None}}, calibration)
    ratio = bare["interval_ml"][1] / bare["interval_ml"][0]
    assert ratio == pytest.approx(math.exp(1.0), rel=1e-2) and ratio > CONFIDENT_MAX_RATIO
    assert "(no reference)" in bare["interval_basis"]
    assert not bare["confident"] and "spans more than a factor 1.62" in bare["warnings"][0]
    # blended with the correction of all foods (a guessed category): the blend's own stratum
    any_food = with_interval({**coin, "warnings": [], "reference_object": {"name": "coin_cny_1yuan"}, "reference_correction": "all foods"},
                             calibration)
    assert any_food["interval_ml"][1] == round(100 * math.exp(0.1), 1)
    typical = answer_interval(calibration, 100.0, "typical portion", with_reference=False)
    assert typical["interval_ml"][1] == round(100 * math.exp(0.6), 1) and "typical_portion" in typical["interval_basis"]
    two_view = with_interval({**base, "method": "coin_two_view"}, {**calibration, "two_view": {"level": 0.8, "all": {"photos": 30, "log_q": 0.15}}})
    assert two_view["interval_ml"][1] == round(100 * math.exp(0.15), 1) and "coin_two_view" in two_view["interval_basis"]
    # blended with the top photo's own volume: the wider of the two intervals (the pair's 0.15 over the top photo's 0.1)
    top = with_interval({**base, "method": "coin_two_view", "two_photo_top_weight": 0.5, "parts": {"pairwise_geom": 120.0, "coin_prior": 90.0}},
                        {**calibration, "two_view": {"level": 0.8, "all": {"photos": 30, "log_q": 0.15}}})
    assert top["interval_ml"][1] == round(100 * math.exp(0.15), 1) and "coin_two_view" in top["interval_basis"]
    # (and the top photo's 0.5 without its reference part over the pair's 0.15)
    wide_top = with_interval({**base, "method": "coin_two_view", "two_photo_top_weight": 0.5, "parts": {"pairwise_geom": 100.0, "coin_prior": None}},
                             {**calibration, "two_view": {"level": 0.8, "all": {"photos": 30, "log_q": 0.15}}})
    assert wide_top["interval_ml"][1] == round(100 * math.exp(0.5), 1) and wide_top["interval_basis"].startswith("the wider of coin_two_view's")
    # the learned two-photo blend takes its held-out photos whose two views both showed a coin
    blend_fit = {"level": 0.8, "all": {"photos": 60, "log_q": 0.5}, "reference": {"photos": 24, "log_q": 0.2},
                 "no_reference": {"photos": 36, "log_q": 0.7}}
    learned = with_interval({**base, "method": "pairwise_two_view_coin"}, {**calibration, "two_view": blend_fit})
    assert learned["interval_ml"][1] == round(100 * math.exp(0.2), 1)
    assert "pairwise_two_view_coin's held-out training photos: 24 photos" in learned["interval_basis"]
    uncalibrated = with_interval(base, None)
    assert uncalibrated["interval_ml"] is None and not uncalibrated["confident"]
    assert "interval.json" in uncalibrated["warnings"][0]
    warned = with_interval({**base, "warnings": ["no plate"], "parts": {"pairwise_geom": 1.0, "coin_prior": 1.0}}, calibration)
    assert not warned["confident"] and warned["warnings"] == ["no plate"]  # narrow, but warned before


def test_a_confident_interval_is_one_whose_errors_average_at_most_15_percent():
    # log errors whose mean size is 15%: their 80% interval spans the confident limit
    s = CONFIDENT_ERROR / math.sqrt(2 / math.pi)
    errors = np.random.default_rng(0).normal(0.0, s, 200_000)
    assert np.abs(errors).mean() == pytest.approx(CONFIDENT_ERROR, rel=0.01)
    assert math.exp(2 * conformal_quantile(np.abs(errors))) == pytest.approx(CONFIDENT_MAX_RATIO, rel=0.01)
    assert confident_max_ratio(0.10) < CONFIDENT_MAX_RATIO < confident_max_ratio(0.20)


def test_photos_blended_with_the_plate_part_get_a_stratum_of_their_own():
    rng = np.random.default_rng(2)
    coin = _predictions(rng, 100, 0.1, True)
    alone = _predictions(rng, 100, 0.6, False).assign(plate_blended=False)
    plate = _predictions(rng, 100, 0.3, False).assign(plate_blended=True)
    fit = fit_interval(pd.concat([coin.assign(plate_blended=False), alone, plate], ignore_index=True))
    # the model alone is the photos that neither part scaled, not those the plate part did
    assert fit["plate"]["photos"] == 100 and fit["no_reference"]["photos"] == 100
    assert fit["reference"]["log_q"] < fit["plate"]["log_q"] < fit["no_reference"]["log_q"]
    assert fit["plate"]["log_q"] == pytest.approx(0.3 * 1.2816, rel=0.25)
    calibration = {"model": fit, "typical_portion": {"level": 0.8, "all": {"photos": 100, "log_q": 0.6}}}
    base = {"volume_ml": 100.0, "warnings": [], "volume_source": "model"}
    answer = with_interval({**base, "parts": {"pairwise_geom": 80.0, "coin_prior": None, "plate_share": 125.0}}, calibration)
    assert answer["interval_ml"][1] == round(100 * math.exp(fit["plate"]["log_q"]), 1)
    assert "blended with the plate part" in answer["interval_basis"]
    # the plate part unused (a plate seen from the side): the model alone's stratum
    unused = with_interval({**base, "parts": {"pairwise_geom": 100.0, "coin_prior": None, "plate_share": None}}, calibration)
    assert unused["interval_ml"][1] == round(100 * math.exp(fit["no_reference"]["log_q"]), 1)
    # a calibration made without the plate part gives a plate-blended answer no interval, rather than another's
    without = {**calibration, "model": {k: v for k, v in fit.items() if k != "plate"}}
    none = with_interval({**base, "parts": {"pairwise_geom": 80.0, "coin_prior": None, "plate_share": 125.0}}, without)
    assert none["interval_ml"] is None and not none["confident"]
    few = fit_interval(pd.concat([coin.assign(plate_blended=False), alone, plate[:5]], ignore_index=True))
    assert few["plate"]["log_q"] is None  # too few such photos: no interval for them
