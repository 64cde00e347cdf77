"""Tests of the synthetic meal photographer: one tiny frame, its masks and its camera facts."""

from __future__ import annotations

import math
from dataclasses import replace

from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from realscale.errors import ConfigError
from realscale.seeding import rng_for
from realscale.synthfood import materials
from realscale.synthfood.photo import (
    frame_size,
    COIN_BEARING_RANGE_DEG,
    FrameSpec,
    PhotoSettings,
    camera_distance,
    coin_box,
    coin_mesh,
    coin_position,
    plate_mesh,
    render_item_photos,
    sample_frame_specs,
    placed_coin,
    stand_coin,
)
from realscale.synthfood.sensor import SensorEffects, SensorRanges, apply_sensor, sample_sensor

TINY = PhotoSettings(resolution=64, samples=2, denoise=False)
REFERENCES = Path(__file__).resolve().parents[1] / "config" / "reference_objects.csv"


def _apple() -> trimesh.Trimesh:
    apple = trimesh.creation.icosphere(subdivisions=2, radius=0.04)
    apple.apply_translation((0.0, 0.0, 0.04))  # rest on z=0, metres
    return apple


def test_frame_specs_are_reproducible_and_within_ranges():
    ids = [f"f{i}" for i in range(20)]
    first = sample_frame_specs(rng_for(3, "apple"), ids, PhotoSettings())
    again = sample_frame_specs(rng_for(3, "apple"), ids, PhotoSettings())
    assert first == again
    settings = PhotoSettings()
    for spec in first:
        assert settings.elevation_range_deg[0] <= spec.elevation_deg <= settings.elevation_range_deg[1]
        assert settings.plate_diameter_range_m[0] <= spec.plate_diameter_m <= settings.plate_diameter_range_m[1]
        assert settings.fill_range[0] <= spec.fill_fraction <= settings.fill_range[1]
    assert len({spec.seed for spec in first}) == len(first)


def test_camera_distance_follows_fill_fraction_and_clamps():
    spec = sample_frame_specs(rng_for(0), ["f"], PhotoSettings())[0]
    settings = PhotoSettings()
    wide = FrameSpec(**{**spec.__dict__, "fill_fraction": 0.3})
    # 0.1 m food at 30% of a 36/26 frame-width-per-metre camera: 0.241 m away.
    assert camera_distance(wide, 0.1, settings) == pytest.approx(0.1 / (0.3 * 36 / 26))
    assert camera_distance(wide, 0.001, settings) == settings.distance_range_m[0]
    assert camera_distance(wide, 5.0, settings) == settings.distance_range_m[1]


def test_a_coin_lies_beside_the_food_and_the_camera_steps_back_to_frame_it():
    settings = PhotoSettings(coin_probability=1.0, coins=(("coin_cny_1yuan", 0.025),))
    specs = sample_frame_specs(rng_for(3), [f"f{i}" for i in range(40)], settings)
    bearings = np.array([spec.coin_bearing_deg for spec in specs])
    low, high = COIN_BEARING_RANGE_DEG
    # Left and right of the food, never in front of it: about as far from the camera as the food.
    assert ((np.abs(bearings) >= low) & (np.abs(bearings) <= high)).all()
    assert (bearings < 0).any() and (bearings > 0).any()
    spec = FrameSpec(**{**specs[0].__dict__, "fill_fraction": 0.5, "coin_bearing_deg": 90.0, "coin_gap_m": 0.01,
                        "coin_on_plate": False})
    # 6 cm food at half the frame: 0.087 m, clamped to 0.20 m, which would cut the coin off.
    assert camera_distance(spec, 0.06, settings) == settings.distance_range_m[0]
    reach = 0.13 + 0.01 + 0.025  # plate radius, gap, coin diameter: the coin's far edge
    distance = camera_distance(spec, 0.06, settings, plate_diameter_m=0.26)
    half_frame = 0.5 * distance * 36 / 26
    assert half_frame == pytest.approx(1.3 * reach)
    no_coin = FrameSpec(**{**spec.__dict__, "coin": ""})
    assert camera_distance(no_coin, 0.06, settings, plate_diameter_m=0.26) == settings.distance_range_m[0]


def test_plate_mesh_has_the_requested_diameter_and_is_closed():
    vertices, faces = plate_mesh(0.26)
    plate = trimesh.Trimesh(vertices, faces)
    assert plate.is_watertight
    assert plate.bounds[1, 0] - plate.bounds[0, 0] == pytest.approx(0.26, rel=0.01)
    assert plate.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)


def test_unknown_category_falls_back_to_neutral_look():
    assert materials.food_look("durian") == materials.NEUTRAL_LOOK
    assert materials.food_look("apple") != materials.NEUTRAL_LOOK


def test_one_tiny_frame_writes_photo_and_masks(tmp_path):
    apple = _apple()
    spec = sample_frame_specs(rng_for(1), ["f0"], TINY)[0]
    spec = FrameSpec(**{**spec.__dict__, "cutlery": "both", "fill_fraction": 0.3})
    photo, mask, plate = tmp_path / "p.png", tmp_path / "m.png", tmp_path / "pm.png"
    logs: list[str] = []
    records = render_item_photos(apple.vertices, apple.faces, "apple", [spec], [photo], [mask], [plate], TINY, log=logs.append)
    record = records[0]
    rgb = np.asarray(Image.open(photo))
    food = np.asarray(Image.open(mask))
    plate_mask = np.asarray(Image.open(plate))
    assert rgb.shape == (64, 64, 3) and rgb.std() > 5
    assert food.dtype == np.uint8 and set(np.unique(food)) == {0, 255}
    assert set(np.unique(plate_mask)) == {0, 255}
    # The whole apple is in frame (its mask does not touch the border) and the plate is visible around it.
    assert not (food[0].any() or food[-1].any() or food[:, 0].any() or food[:, -1].any())
    assert not np.any((food > 0) & (plate_mask > 0))
    assert record["food_area_fraction"] == pytest.approx((food > 0).mean())
    assert record["plate_area_fraction"] > 0.02
    assert 0.15 <= record["food_width_fraction"] <= 0.5
    assert record["fx"] == pytest.approx(26.0 / 36.0 * 64) and record["fy"] == record["fx"]
    assert (record["cx"], record["cy"], record["width"], record["height"]) == (32.0, 32.0, 64, 64)
    assert record["plate_diameter_m"] >= spec.plate_diameter_m
    assert len(logs) == 1 and "f0" in logs[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.png", "p.png", "pm.png"]


def test_a_scan_is_photographed_in_its_own_colours(tmp_path):
    """meshes_csv: a scan's vertex colours (here a blue no category has) replace its category's look."""
    apple = _apple()
    spec = FrameSpec(**{**sample_frame_specs(rng_for(1), ["f0"], TINY)[0].__dict__, "fill_fraction": 0.4})
    blue = np.tile([20, 40, 230, 255], (len(apple.vertices), 1)).astype(np.uint8)
    looks = {}
    for name, colours in (("look", None), ("scan", blue)):
        paths = [tmp_path / f"{name}.png"], [tmp_path / f"{name}_m.png"], [tmp_path / f"{name}_pm.png"]
        render_item_photos(apple.vertices, apple.faces, "apple", [spec], *paths, TINY, log=lambda _: None, colours=colours)
        food = np.asarray(Image.open(paths[1][0])) > 0
        looks[name] = np.asarray(Image.open(paths[0][0])).astype(int)[food].mean(axis=0)
    assert looks["scan"][2] > looks["scan"][0] + 40  # blue
    assert looks["look"][0] > looks["look"][2] + 20  # the apple's red


def test_a_phone_shaped_frame_is_four_wide_by_three_high_with_the_food_in_it(tmp_path):
    settings = replace(TINY, aspect="4:3")
    assert frame_size(settings) == (64, 48) and frame_size(TINY) == (64, 64)
    spec = FrameSpec(**{**sample_frame_specs(rng_for(1), ["f0"], settings)[0].__dict__, "fill_fraction": 0.3})
    paths = [tmp_path / "p.png"], [tmp_path / "m.png"], [tmp_path / "pm.png"]
    apple = _apple()
    record = render_item_photos(apple.vertices, apple.faces, "apple", [spec], *paths, settings, log=lambda _: None)[0]
    rgb, food = np.asarray(Image.open(paths[0][0])), np.asarray(Image.open(paths[1][0]))
    assert rgb.shape == (48, 64, 3) and food.shape == (48, 64)
    assert (record["width"], record["height"], record["cx"], record["cy"]) == (64, 48, 32.0, 24.0)
    # the food fills the same share of the frame's width as in a square frame, and lies wholly in it
    assert 0.15 <= record["food_width_fraction"] <= 0.5
    assert food.any() and not (food[0].any() or food[-1].any() or food[:, 0].any() or food[:, -1].any())
    with pytest.raises(ConfigError, match="aspect"):
        frame_size(replace(TINY, aspect="16:9"))


def test_rerendering_a_denoised_frame_is_pixel_identical(tmp_path):
    apple = _apple()
    settings = PhotoSettings(resolution=48, samples=2, denoise=True)
    spec = sample_frame_specs(rng_for(2), ["f0"], settings)[0]
    images = []
    for run in ("a", "b"):
        paths = [[tmp_path / f"{run}_{kind}.png"] for kind in ("photo", "mask", "plate")]
        render_item_photos(apple.vertices, apple.faces, "orange", [spec], *paths, settings, log=lambda _: None, item_id="it1")
        images.append([np.asarray(Image.open(p[0])) for p in paths])
    for first, second in zip(*images):
        assert np.array_equal(first, second)


# --------------------------------------------------------------------------- views, coins, sensor


def test_options_off_keep_the_frames_of_before():
    ids = [f"f{i}" for i in range(8)]
    plain = sample_frame_specs(rng_for(5, "x"), ids, PhotoSettings())
    assert all(s.view == "oblique" and s.coin == "" and s.sensor is None for s in plain)
    # Turning an option on draws from each frame's own stream: the shared draws are unchanged.
    coins = PhotoSettings(coin_probability=1.0, coins=(("coin_cny_1yuan", 0.025),))
    with_coins = sample_frame_specs(rng_for(5, "x"), ids, coins)
    for a, b in zip(plain, with_coins):
        assert (a.elevation_deg, a.distance_m, a.seed) == (b.elevation_deg, b.distance_m, b.seed)
        assert b.coin == "coin_cny_1yuan" and b.coin_diameter_m == 0.025


def test_plate_probability_below_one_puts_some_foods_on_the_bare_table(tmp_path):
    ids = [f"f{i}" for i in range(40)]
    plain = sample_frame_specs(rng_for(5, "x"), ids, PhotoSettings())
    some = sample_frame_specs(rng_for(5, "x"), ids, PhotoSettings(plate_probability=0.5))
    assert all(s.plate for s in plain)
    assert 5 < sum(not s.plate for s in some) < 35
    # a frame keeping its plate is the frame of before
    assert all(a == b for a, b in zip(plain, some) if b.plate)
    spec = FrameSpec(**{**plain[0].__dict__, "plate": False, "fill_fraction": 0.3, "cutlery": "none"})
    paths = [[tmp_path / f"{kind}.png"] for kind in ("photo", "mask", "plate")]
    apple = _apple()
    record = render_item_photos(apple.vertices, apple.faces, "apple", [spec], *paths, TINY, log=lambda _: None)[0]
    food, plate = (np.asarray(Image.open(p[0])) for p in paths[1:])
    assert food.any() and not plate.any()
    assert record["plate_area_fraction"] == 0.0 and math.isnan(record["plate_diameter_m"])


def test_view_mix_draws_each_kind_within_its_elevation_range():
    settings = PhotoSettings(view_mix=(("top", 1.0), ("oblique", 1.0), ("side", 1.0)))
    specs = sample_frame_specs(rng_for(0), [f"f{i}" for i in range(60)], settings)
    kinds = {s.view for s in specs}
    assert kinds == {"top", "oblique", "side"}
    ranges = {
        "top": settings.top_elevation_range_deg,
        "oblique": settings.elevation_range_deg,
        "side": settings.side_elevation_range_deg,
    }
    for spec in specs:
        low, high = ranges[spec.view]
        assert low <= spec.elevation_deg <= high, spec
    only_top = sample_frame_specs(rng_for(0), ["a", "b"], PhotoSettings(view_mix=(("top", 1.0), ("side", 0.0))))
    assert {s.view for s in only_top} == {"top"}


def test_coin_box_is_given_only_for_a_wholly_seen_coin():
    mask = np.zeros((40, 50), dtype=bool)
    yy, xx = np.mgrid[:40, :50]
    disc = (xx - 20) ** 2 + (yy - 15) ** 2 <= 6**2
    assert coin_box(disc) == "14,9,27,22"
    assert coin_box(mask) == ""
    cut = (xx - 2) ** 2 + (yy - 15) ** 2 <= 6**2  # runs off the left edge
    assert coin_box(cut) == ""
    half = disc & (xx < 20)  # half hidden behind the food
    assert coin_box(half | (disc & (yy < 10))) == ""
    assert coin_box((xx - 20) ** 2 + (yy - 15) ** 2 <= 2**2) == ""  # too small to measure


def test_standing_coin_faces_the_camera_and_rests_on_its_edge():
    vertices, faces = coin_mesh(0.025)
    lying = trimesh.Trimesh(vertices, faces)
    assert lying.is_watertight and lying.extents[0] == pytest.approx(0.025, rel=0.01)
    standing = trimesh.Trimesh(stand_coin(vertices, 90.0, 0.025), faces)
    assert standing.is_volume and standing.volume == pytest.approx(lying.volume)
    # Facing a camera on +y: thin along y, a full disc in x and z, its lowest point on the table.
    assert standing.extents[1] == pytest.approx(0.0019, rel=0.01)
    assert standing.extents[0] == pytest.approx(0.025, rel=0.01)
    assert standing.bounds[0, 2] == pytest.approx(0.0, abs=1e-6)


def test_a_standing_coin_beside_the_food_faces_the_camera_whatever_its_bearing():
    base = sample_frame_specs(rng_for(0), ["f"], PhotoSettings())[0]
    for bearing in (-90.0, 0.0, 80.0):
        spec = FrameSpec(**{**base.__dict__, "coin": "c", "coin_diameter_m": 0.025, "coin_gap_m": 0.01,
                            "coin_bearing_deg": bearing, "coin_standing": True, "azimuth_deg": 30.0})
        vertices, _ = placed_coin(spec, food_width_m=0.06, plate_diameter_m=0.26)
        toward = np.array([math.cos(math.radians(30.0)), math.sin(math.radians(30.0)), 0.0])
        across = np.array([-toward[1], toward[0], 0.0])
        # Seen from the camera: the full diameter across, only the thickness along the view.
        assert np.ptp(vertices @ across) == pytest.approx(0.025, rel=0.01)
        assert np.ptp(vertices @ toward) == pytest.approx(0.0019, rel=0.01)


def test_coin_lies_on_the_plate_when_there_is_room_else_beyond_the_rim():
    base = sample_frame_specs(rng_for(0), ["f"], PhotoSettings())[0]
    spec = FrameSpec(**{**base.__dict__, "coin": "c", "coin_diameter_m": 0.025, "coin_gap_m": 0.01,
                        "coin_bearing_deg": 0.0, "coin_on_plate": True, "azimuth_deg": 0.0})
    x, y, z = coin_position(spec, food_width_m=0.06, plate_diameter_m=0.26)
    assert (x, y) == pytest.approx((0.03 + 0.01 + 0.0125, 0.0)) and z > 0
    x, _, z = coin_position(spec, food_width_m=0.16, plate_diameter_m=0.26)  # no room on the well
    assert x == pytest.approx(0.13 + 0.01 + 0.0125) and z == 0.0


def test_a_frame_with_a_coin_records_its_box_and_view(tmp_path):
    apple = _apple()
    settings = PhotoSettings(resolution=96, samples=2, denoise=False, coin_probability=1.0,
                             coins=(("coin_cny_1yuan", 0.025),), view_mix=(("top", 1.0),))
    spec = sample_frame_specs(rng_for(4), ["f0"], settings)[0]
    spec = FrameSpec(**{**spec.__dict__, "coin_on_plate": True, "coin_gap_m": 0.01, "fill_fraction": 0.2, "cutlery": "none"})
    paths = [[tmp_path / f"{kind}.png"] for kind in ("photo", "mask", "plate")]
    record = render_item_photos(apple.vertices, apple.faces, "apple", [spec], *paths, settings, log=lambda _: None)[0]
    assert record["view"] == "top" and record["ref_object"] == "coin_cny_1yuan"
    x0, y0, x1, y1 = (int(v) for v in record["ref_box"].split(","))
    # From overhead the coin is a near-circle; its pixel width against the apple's gives their
    # real widths' ratio (0.025 m / 0.08 m), up to the apple's greater height (perspective).
    food = np.asarray(Image.open(paths[1][0])) > 0
    cols = np.flatnonzero(food.any(axis=0))
    ratio = (x1 - x0) / (cols[-1] - cols[0] + 1)
    assert abs((x1 - x0) - (y1 - y0)) <= 2
    assert 0.2 < ratio < 0.34


def test_sensor_effects_are_deterministic_and_change_the_pixels_not_the_scene():
    rng = np.random.default_rng(0)
    clean = (np.mgrid[:48, :64][1] * 4).astype(np.uint8)[..., None].repeat(3, axis=2)
    effects = sample_sensor(rng, SensorRanges())
    once, twice = apply_sensor(clean, effects), apply_sensor(clean, effects)
    assert once.shape == clean.shape and once.dtype == np.uint8
    assert np.array_equal(once, twice)
    assert np.abs(once.astype(int) - clean).mean() > 1
    assert np.array_equal(apply_sensor(clean, SensorEffects()), clean)  # the identity camera
    darker = apply_sensor(clean, SensorEffects(exposure=0.5))
    assert darker.mean() < clean.mean()
    warm = apply_sensor(clean, SensorEffects(gain_r=1.1, gain_b=0.9))
    assert warm[..., 0].mean() > clean[..., 0].mean() > warm[..., 2].mean()
    with pytest.raises(ValueError):
        apply_sensor(clean[..., 0], effects)


def test_photo_config_of_views_and_coins_is_checked_by_name():
    from realscale.errors import ConfigError
    from realscale.synthfood.generate import photo_settings

    base = {"resolution": 64, "samples": 2, "denoise": False, "distance_m": [0.2, 0.45], "elevation_deg": [30, 75],
            "plate_diameter_m": [0.18, 0.3], "cutlery": True}
    table = str(REFERENCES)
    plain = photo_settings(base)
    assert plain.view_mix == (("top", 0.0), ("oblique", 1.0), ("side", 0.0)) and plain.coins == () and plain.sensor is None
    mixed = photo_settings({**base, "views": {"top": 2, "side": 1}, "coins": {"probability": 0.5, "objects": ["coin_eur_1"]},
                            "sensor": {"enabled": True}}, references_table=table)
    assert dict(mixed.view_mix) == {"top": 2.0, "oblique": 0.0, "side": 1.0}
    assert mixed.coins == (("coin_eur_1", 0.02325),) and mixed.sensor == SensorRanges()
    with pytest.raises(ConfigError, match="photo.views"):
        photo_settings({**base, "views": {"aerial": 1.0}})
    with pytest.raises(ConfigError, match="card_id1"):
        photo_settings({**base, "coins": {"probability": 0.5, "objects": ["card_id1"]}}, references_table=table)
    with pytest.raises(ConfigError, match="reference-object table"):
        photo_settings({**base, "coins": {"probability": 0.5, "objects": ["coin_eur_1"]}})
