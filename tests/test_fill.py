"""coin_fill: the top photo's coin-scaled area times the side photo's height times the fill of
the food's shape, measured on its meshes, and a photo factor fitted on the training items."""

import math

import numpy as np
import pandas as pd
import pytest
import trimesh

from realscale import fill
from realscale.extents import REFERENCE_FEATURES, TWO_VIEWS
from realscale.foods import FoodSpec, load_foods


def _spec(category, generator, size_dim="volume", low=100.0, high=200.0):
    return FoodSpec(category, generator, size_dim, low, high, False, "", "", 1.0, 1.0, "", "")


def _table(sides_m, heights_m):
    """An extents.view_means table of items whose top mask is a square of ``sides_m`` and whose
    side mask is ``heights_m`` tall."""
    columns = pd.MultiIndex.from_product([REFERENCE_FEATURES, TWO_VIEWS])
    rows = [[math.log(s), math.log(h), math.log(s), math.log(s), math.log(s), math.log(h)] for s, h in zip(sides_m, heights_m)]
    # columns are (feature, view): sqrt-area top/side, width top/side, height top/side
    return pd.DataFrame(rows, columns=columns)


def test_the_footprint_is_the_shadow_straight_down():
    box = trimesh.creation.box(extents=(0.08, 0.05, 0.03))
    assert fill.footprint_area_m2(box.vertices, box.faces) == pytest.approx(0.08 * 0.05, rel=0.01)
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.04)
    assert fill.footprint_area_m2(ball.vertices, ball.faces) == pytest.approx(math.pi * 0.04**2, rel=0.02)


def test_a_shape_fills_what_its_geometry_says():
    foods = load_foods("config/foods.csv")
    # an ellipsoid fills 2/3 of footprint x height, a block of cheese nearly all, a ring less than a ball
    assert fill.shape_fill(foods["orange"]) == pytest.approx(2 / 3, abs=0.05)
    assert fill.shape_fill(foods["cheese"]) > 0.9
    assert fill.shape_fill(_spec("mystery", "")) == fill.ELLIPSOID_FILL
    fills = fill.fill_factors(foods, ["orange", "litchi", "cheese", "not_a_food"])
    assert fills["litchi"] == fills["orange"]  # one generator, one shape
    assert fills["not_a_food"] == fill.ELLIPSOID_FILL


def test_the_photo_factor_is_fitted_per_category_where_enough_items_have_it():
    sides, heights = [0.05, 0.06, 0.07, 0.08, 0.06, 0.07], [0.04, 0.05, 0.05, 0.06, 0.03, 0.04]
    table = _table(sides, heights)
    prism = fill.prism_ml(table)
    assert prism == pytest.approx([s * s * h * 1e6 for s, h in zip(sides, heights)], rel=1e-9)
    categories = ["apple"] * 4 + ["pear"] * 2
    fills = {"apple": 0.7, "pear": 0.6}
    truth = prism * np.array([0.7 * 0.5] * 4 + [0.6 * 0.8] * 2)
    fit = fill.fit_fill(table, categories, truth, fills, min_category_items=3)
    assert fit.by_category == pytest.approx({"apple": 0.5})  # pear has 2 items: the global factor
    assert fit.photo_factor == pytest.approx(0.5)  # the median over all six
    predicted = fit.predict(table, categories)
    assert predicted[:4] == pytest.approx(truth[:4])
    assert predicted[4:] == pytest.approx(prism[4:] * 0.6 * 0.5)
    # an unseen category takes the ellipsoid's fill; the JSON gives the same fit back
    assert fit.predict(table.iloc[:1], ["plum"])[0] == pytest.approx(prism[0] * fill.ELLIPSOID_FILL * 0.5)
    again = fill.FillFit.from_dict(fit.to_dict())
    assert again.predict(table, categories) == pytest.approx(predicted)
    # no training item with both views: the meshes alone
    assert fill.fit_fill(table.iloc[:0], [], [], fills).photo_factor == 1.0
