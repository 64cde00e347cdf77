"""Tests of the synthetic meal photographer: one tiny frame, its masks and its camera facts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from PIL import Image

from realscale.seeding import rng_for
from realscale.synthfood import materials
from realscale.synthfood.photo import (
    FrameSpec,
    PhotoSettings,
    camera_distance,
    plate_mesh,
    render_item_photos,
    sample_frame_specs,
)

TINY = PhotoSettings(resolution=64, samples=2, denoise=False)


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
