"""Procedural food meshes: closed-form volumes, watertight resting solids at true scale, size spread."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from realscale.foods import GENERATORS, load_foods
from realscale.seeding import rng_for
from realscale.synthfood import shapes

FOODS_CSV = Path(__file__).resolve().parents[1] / "config" / "foods.csv"
# The categories synthfood makes (rows with a generator; the others are real datasets' foods).
FOODS = {name: spec for name, spec in load_foods(FOODS_CSV).items() if spec.generator}
#: Foods whose size ranges are wide on purpose (ECUSTFD's own come in narrower ranges).
WIDE_RANGE_CATEGORIES = {
    "apple", "orange", "lemon", "egg", "banana", "bread_slice", "cheese", "bagel", "muffin", "cookie",
    "sushi_roll", "cake_slice", "potato", "rice_mound",
}
PORTION_CATEGORIES = {"cheese", "bread_slice", "cake_slice", "rice_mound", "potato"}
ITEMS_PER_CATEGORY = 6


@pytest.mark.parametrize(
    "mesh, expected_m3",
    [
        (shapes.sphere(0.04), shapes.sphere_volume(0.04)),
        (shapes.ellipsoid((0.05, 0.03, 0.02)), shapes.ellipsoid_volume((0.05, 0.03, 0.02))),
        (shapes.torus(0.04, 0.015), shapes.torus_volume(0.04, 0.015)),
        (shapes.torus(0.04, 0.015, 0.01), shapes.torus_volume(0.04, 0.015, 0.01)),
        (shapes.box((0.1, 0.05, 0.02)), shapes.box_volume((0.1, 0.05, 0.02))),
        (shapes.box((0.1, 0.05, 0.02), radius=0.005), shapes.box_volume((0.1, 0.05, 0.02), radius=0.005)),
        (shapes.cylinder(0.03, 0.02), shapes.cylinder_volume(0.03, 0.02)),
        (shapes.spherical_cap(0.05, 0.02), shapes.spherical_cap_volume(0.05, 0.02)),
        (shapes.spherical_cap(0.05, 0.08), shapes.spherical_cap_volume(0.05, 0.08)),
    ],
    ids=[
        "sphere",
        "ellipsoid",
        "torus",
        "flat-torus",
        "box",
        "rounded-box",
        "cylinder",
        "low-cap",
        "tall-cap",
    ],
)
def test_closed_form_blocks_match_their_formula_within_1pct(mesh, expected_m3):
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(expected_m3, rel=0.01)


def test_rounded_box_is_smaller_than_sharp_box_by_the_formula():
    sharp, rounded = shapes.box_volume((0.1, 0.05, 0.02)), shapes.box_volume((0.1, 0.05, 0.02), radius=0.005)
    assert rounded < sharp
    assert shapes.box_volume((0.1, 0.05, 0.02), radius=0.0) == pytest.approx(0.1 * 0.05 * 0.02)


def test_every_food_table_generator_exists():
    assert {spec.generator for spec in FOODS.values()} <= set(shapes.available_generators())


def test_the_food_table_knows_exactly_the_registered_generators():
    assert shapes.available_generators() == list(GENERATORS)


@pytest.mark.parametrize("category", sorted(FOODS))
def test_each_category_is_a_watertight_solid_resting_on_the_plate_at_its_size(category):
    spec = FOODS[category]
    for index in range(ITEMS_PER_CATEGORY):
        item = shapes.make_food_mesh(spec, rng_for("test", category, index))
        mesh = item.mesh
        assert mesh.is_watertight and mesh.is_winding_consistent, f"{category} #{index} not closed"
        assert mesh.volume > 0, f"{category} #{index} normals point inward"
        assert mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
        centre_xy = mesh.bounds.mean(axis=0)[:2]
        assert np.allclose(centre_xy, 0.0, atol=1e-9)
        measured = shapes.measure_size(mesh, spec.size_dim)
        assert spec.size_min <= item.size <= spec.size_max
        if item.params.get("bite"):
            # The size is the whole item's; a bite can only take some of it away.
            assert 0.8 * item.size <= measured <= item.size * (1 + 1e-6)
        else:
            assert measured == pytest.approx(item.size, rel=1e-6)
        assert item.volume_ml == pytest.approx(mesh.volume * 1e6)
        assert np.allclose(item.extents_m, mesh.extents)
        assert len(mesh.faces) <= shapes.DEFAULT_SHAPE_CONFIG.max_faces
        json.dumps(item.params)  # must be serialisable as is


def test_true_scale_is_plausible_for_known_foods():
    # A large egg (~57 g at ~1.08 g/mL) is ~50-60 mL; a 7.5 cm apple is ~150-250 mL.
    egg = shapes.make_food_mesh(FOODS["egg"], rng_for("scale", "egg"), size=0.058)
    apple = shapes.make_food_mesh(FOODS["apple"], rng_for("scale", "apple"), size=0.075)
    assert 45 < egg.volume_ml < 65
    assert 150 < apple.volume_ml < 250


def test_given_size_is_honoured_in_the_spec_units():
    cheese = shapes.make_food_mesh(FOODS["cheese"], rng_for("given"), size=42.0)
    banana = shapes.make_food_mesh(FOODS["banana"], rng_for("given"), size=0.2)
    assert cheese.volume_ml == pytest.approx(42.0, rel=1e-6)
    assert banana.extents_m.max() == pytest.approx(0.2, rel=1e-6)


def test_same_seed_same_item_and_different_seed_different_item():
    spec = FOODS["apple"]
    first = shapes.make_food_mesh(spec, rng_for(7, "apple", "a"))
    again = shapes.make_food_mesh(spec, rng_for(7, "apple", "a"))
    other = shapes.make_food_mesh(spec, rng_for(7, "apple", "b"))
    assert np.array_equal(first.mesh.vertices, again.mesh.vertices)
    assert np.array_equal(first.mesh.faces, again.mesh.faces)
    assert first.params == again.params
    assert first.volume_ml != other.volume_ml


@pytest.mark.parametrize("category", ["apple", "cookie"])
def test_bites_remove_material_and_stay_watertight(category):
    spec = FOODS[category]
    always = dataclasses.replace(shapes.DEFAULT_SHAPE_CONFIG, bite_probability=1.0)
    never = dataclasses.replace(shapes.DEFAULT_SHAPE_CONFIG, bite_probability=0.0)
    for index in range(4):
        size = (spec.size_min * spec.size_max) ** 0.5
        bitten = shapes.make_food_mesh(spec, rng_for("bite", index), size=size, config=always)
        whole = shapes.make_food_mesh(spec, rng_for("bite", index), size=size, config=never)
        assert bitten.params["bite"] is True and whole.params["bite"] is False
        assert bitten.mesh.is_watertight and bitten.mesh.volume > 0
        assert bitten.volume_ml < whole.volume_ml


def test_portion_categories_span_at_least_6x_in_volume():
    assert {name for name, spec in FOODS.items() if spec.portion} == PORTION_CATEGORIES
    for category in sorted(PORTION_CATEGORIES):
        spec = FOODS[category]
        smallest = min(
            shapes.make_food_mesh(spec, rng_for("span", category, i), size=spec.size_min).volume_ml
            for i in range(3)
        )
        largest = max(
            shapes.make_food_mesh(spec, rng_for("span", category, i), size=spec.size_max).volume_ml
            for i in range(3)
        )
        assert largest / smallest >= 6.0, category


def category_mean_mape(items_per_category: int = 10, seed: int = 0) -> dict[str, float]:
    """Leave-one-out category-mean volume baseline: MAPE (fraction) per category."""
    mape = {}
    for category, spec in sorted(FOODS.items()):
        if category not in WIDE_RANGE_CATEGORIES:
            continue  # ECUSTFD's foods come in narrower ranges, as ECUSTFD's own items do
        volumes = np.array(
            [
                shapes.make_food_mesh(spec, rng_for(seed, "mape", category, i)).volume_ml
                for i in range(items_per_category)
            ]
        )
        others_mean = (volumes.sum() - volumes) / (len(volumes) - 1)
        mape[category] = float(np.mean(np.abs(others_mean - volumes) / volumes))
    return mape


def test_category_mean_baseline_is_a_weak_predictor():
    per_category = category_mean_mape()
    mean_mape = float(np.mean(list(per_category.values())))
    print(f"category-mean baseline MAPE averaged over categories: {100 * mean_mape:.1f}%")
    assert mean_mape >= 0.5
    assert math.isfinite(mean_mape)


def test_union_has_the_volume_of_the_union_not_the_sum():
    # Two spheres of radius r, centres r apart: the lens they share is 5/12 pi r^3.
    r = 0.01
    first, second = shapes.sphere(r), shapes.sphere(r)
    second.apply_translation([r, 0.0, 0.0])
    union = shapes._union([first, second])
    assert union.is_watertight and union.body_count == 1
    expected = 2 * shapes.sphere_volume(r) - 5.0 / 12.0 * math.pi * r**3
    assert union.volume == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize("category", ["grape", "fried_dough_twist"])
def test_grape_and_fried_dough_twist_are_one_solid_of_their_drawn_volume(category):
    spec = FOODS[category]
    for index in range(8):
        item = shapes.make_food_mesh(spec, rng_for("own shape", category, index))
        mesh = item.mesh
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
        assert mesh.body_count == 1, f"{category} #{index} falls apart"
        assert mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(mesh.bounds.mean(axis=0)[:2], 0.0, atol=1e-9)
        # size_dim is volume (mL): the union's own volume, scaled to the drawn size, in the table's range.
        assert spec.size_dim == "volume" and spec.size_min <= item.volume_ml <= spec.size_max
        assert item.volume_ml == pytest.approx(item.size, rel=1e-6)
        assert item.volume_ml == pytest.approx(mesh.volume * 1e6)
    again = shapes.make_food_mesh(spec, rng_for("own shape", category, 7))
    assert np.array_equal(again.mesh.vertices, mesh.vertices) and again.params == item.params


def test_a_bunch_of_grapes_is_a_low_heap_of_grape_sized_berries():
    spec = FOODS["grape"]
    for index, size in enumerate([spec.size_min, 120.0, spec.size_max]):
        item = shapes.make_food_mesh(spec, rng_for("bunch", index), size=size)
        berries = item.params["berries"]
        assert 8 <= berries <= 34
        # Mean berry diameter after sizing: 1.5-2.5 cm grapes (up to ~2.7 cm in the biggest bunches).
        diameter = item.params["berry_diameter_m"] * item.params["rescale"]
        assert 0.015 <= diameter <= 0.028
        # A low heap: about two berries high, lower than it is wide.
        length, width, height = sorted(item.extents_m, reverse=True)
        assert height < 3.5 * diameter and height < width


def test_a_fried_dough_twist_is_a_long_braid_lying_along_x():
    spec = FOODS["fried_dough_twist"]
    for index, size in enumerate([spec.size_min, 70.0, spec.size_max]):
        item = shapes.make_food_mesh(spec, rng_for("twist", index), size=size)
        length, width, height = item.extents_m
        assert item.params["strands"] in (2, 3)
        assert 0.09 <= length <= 0.24  # ~10 cm at 30 mL to ~20 cm at 150 mL
        assert width < length / 3 and height < length / 3
