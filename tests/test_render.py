"""Tests of the multi-view render rig: camera maths, silhouettes, determinism, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh
from PIL import Image
from scipy.spatial import ConvexHull

import adapter_layouts as layouts

from realscale import blender
from realscale.errors import ConfigError, InputError
from realscale.render import (
    RenderSettings,
    View,
    camera_position,
    camera_rig,
    render_mesh_views,
    render_settings,
    render_views,
    subsample_views,
    views_per_elevation,
)

FAST = RenderSettings(n_views=4, elevations_deg=(0.0, 45.0), resolution=64, samples=2, contact_sheet=False)


def test_six_views_over_three_elevations_sit_on_the_sphere_and_look_at_the_origin():
    views = camera_rig((-45.0, 0.0, 45.0), 6)
    assert [v.index for v in views] == list(range(6))
    assert sorted((v.elevation_deg, v.azimuth_deg) for v in views) == [
        (e, a) for e in (-45.0, 0.0, 45.0) for a in (0.0, 180.0)
    ]
    for view in views:
        position = camera_position(view, 3.0)
        assert np.linalg.norm(position) == pytest.approx(3.0)
        assert math.degrees(math.asin(position[2] / 3.0)) == pytest.approx(view.elevation_deg)
        rotation = blender.look_at_rotation(position, (0.0, 0.0, 0.0))
        forward = -rotation[:, 2]  # Blender cameras look down local -Z
        assert forward == pytest.approx(-position / 3.0)
        assert np.allclose(rotation.T @ rotation, np.eye(3))


def test_uneven_view_counts_go_to_the_middle_ring_and_stay_evenly_spaced():
    assert views_per_elevation(16, 3) == [5, 6, 5]
    views = camera_rig((-45.0, 0.0, 45.0), 16)
    for elevation, count in zip((-45.0, 0.0, 45.0), (5, 6, 5)):
        azimuths = sorted(v.azimuth_deg for v in views if v.elevation_deg == elevation)
        assert azimuths == pytest.approx([360.0 * k / count for k in range(count)])


def test_25_of_75_views_are_even_in_azimuth_and_cover_every_elevation():
    views = camera_rig((-45.0, 0.0, 45.0), 75)
    subset = subsample_views(views, 25)
    assert len({v.index for v in subset}) == 25
    azimuths = sorted(v.azimuth_deg for v in subset)
    assert np.diff(azimuths) == pytest.approx([14.4] * 24)
    counts = [sum(v.elevation_deg == e for v in subset) for e in (-45.0, 0.0, 45.0)]
    assert sorted(counts) == [8, 8, 9]
    five = subsample_views(views, 5)
    assert sorted(v.azimuth_deg for v in five) == pytest.approx([0.0, 72.0, 144.0, 216.0, 288.0])
    assert {v.elevation_deg for v in five} == {-45.0, 0.0, 45.0}


def _expected_cube_area_px(view: View, settings: RenderSettings) -> float:
    cube = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    position = camera_position(view, settings.camera_distance)
    matrix = np.eye(4)
    matrix[:3, :3] = blender.look_at_rotation(position, (0.0, 0.0, 0.0))
    matrix[:3, 3] = position
    intrinsics = blender.pinhole_intrinsics(settings.focal_mm, settings.sensor_mm, settings.resolution, settings.resolution)
    pixels = blender.project_points(cube.vertices, matrix, intrinsics)
    return ConvexHull(pixels).volume  # 2-D hull "volume" is its area


def test_unit_cube_silhouette_area_matches_projection(tmp_path):
    settings = RenderSettings(
        n_views=4, elevations_deg=(0.0, 45.0), resolution=96, samples=2, background_grey=0.0, contact_sheet=False
    )
    cube = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    views = render_views(cube.vertices, cube.faces, tmp_path / "cube", settings, log=lambda _: None)
    records = json.loads((tmp_path / "cube" / "views.json").read_text())
    assert [r["index"] for r in records] == [v.index for v in views]
    for view, record in zip(views, records):
        assert f"e{view.elevation_deg:+03.0f}" in record["file"]
        image = np.asarray(Image.open(tmp_path / "cube" / record["file"]).convert("L"))
        area = float((image > 3).sum())
        expected = _expected_cube_area_px(view, settings)
        assert area == pytest.approx(expected, rel=0.05), (view, area, expected)
    # At 45 degrees the camera also sees the top, so the silhouette is larger than face-on.
    level = next(v for v in views if v.elevation_deg == 0.0)
    raised = next(v for v in views if v.elevation_deg == 45.0)
    assert _expected_cube_area_px(raised, settings) > 1.1 * _expected_cube_area_px(level, settings)


def test_same_mesh_and_settings_give_identical_pixels(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.8)
    settings = RenderSettings(n_views=2, elevations_deg=(30.0,), resolution=48, samples=4, contact_sheet=True)
    render_views(sphere.vertices, sphere.faces, tmp_path / "a", settings, log=lambda _: None)
    render_views(sphere.vertices, sphere.faces, tmp_path / "b", settings, log=lambda _: None)
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "b").iterdir())
    assert "contact.png" in names
    for name in names:
        if name.endswith(".png"):
            a = np.asarray(Image.open(tmp_path / "a" / name))
            b = np.asarray(Image.open(tmp_path / "b" / name))
            assert np.array_equal(a, b), name


def test_rerender_replaces_directory_and_leaves_no_temp(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=1, radius=0.8)
    out = tmp_path / "views"
    out.mkdir()
    (out / "stale.png").write_bytes(b"old")
    render_views(sphere.vertices, sphere.faces, out, FAST, log=lambda _: None)
    assert not (out / "stale.png").exists()
    assert len(list(out.glob("view_*.png"))) == FAST.n_views
    assert [p.name for p in tmp_path.iterdir()] == ["views"]


def test_blank_render_names_the_mesh_and_writes_nothing(tmp_path):
    far = trimesh.creation.icosphere(subdivisions=1, radius=0.1)
    far.apply_translation((0.0, 0.0, 40.0))  # far above every camera's field of view
    with pytest.raises(InputError, match="bowl_7"):
        render_views(far.vertices, far.faces, tmp_path / "out", FAST, log=lambda _: None, mesh_name="bowl_7")
    assert list(tmp_path.iterdir()) == []


def test_empty_mesh_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="empty"):
        render_views(np.zeros((0, 3)), np.zeros((0, 3), dtype=int), tmp_path / "out", FAST, log=lambda _: None)
    assert not (tmp_path / "out").exists()


def test_a_mesh_file_renders_alike_through_the_fast_ply_reader_and_through_trimesh(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.8)
    sphere.export(tmp_path / "sphere.ply")  # read with numpy (realscale.io.read_triangle_ply)
    sphere.export(tmp_path / "sphere.obj")  # not a PLY: read with trimesh
    config = {"elevations_deg": [30.0], "views": 2, "resolution": 48, "samples": 2, "background": 0.5,
              "contact_sheet": False}
    for name in ("sphere.ply", "sphere.obj"):
        render_mesh_views(str(tmp_path / name), str(tmp_path / f"views_{name}"), config, log=lambda _: None)
    for view in sorted((tmp_path / "views_sphere.ply").glob("view_*.png")):
        a = np.asarray(Image.open(view))
        b = np.asarray(Image.open(tmp_path / "views_sphere.obj" / view.name))
        assert np.array_equal(a, b), view.name


# --------------------------------------------------------------------------- colour

COLOUR_CONFIG = {"elevations_deg": [0.0], "views": 2, "resolution": 32, "samples": 2, "background": 0.5,
                 "contact_sheet": False}


def _views(folder) -> dict[str, np.ndarray]:
    return {p.name: np.asarray(Image.open(p)).astype(int) for p in sorted(folder.glob("view_*.png"))}


def _object_pixels(image: np.ndarray, background: int = 128) -> np.ndarray:
    return image[(np.abs(image - background) > 6).any(axis=-1)]


def test_grey_renders_ignore_the_mesh_colours_and_are_todays(tmp_path):
    """render.colour: grey (the default) draws a coloured mesh exactly as the uncoloured one."""
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.8)
    sphere.export(tmp_path / "plain.ply")
    sphere.visual.vertex_colors = np.tile([230, 20, 20, 255], (len(sphere.vertices), 1))
    sphere.export(tmp_path / "red.ply")
    render_mesh_views(str(tmp_path / "plain.ply"), str(tmp_path / "plain"), COLOUR_CONFIG, log=lambda _: None)
    grey = {**COLOUR_CONFIG, "colour": "grey"}
    render_mesh_views(str(tmp_path / "red.ply"), str(tmp_path / "red_grey"), grey, log=lambda _: None)
    plain, red_grey = _views(tmp_path / "plain"), _views(tmp_path / "red_grey")
    assert plain.keys() == red_grey.keys() and all(np.array_equal(plain[k], red_grey[k]) for k in plain)
    pixels = _object_pixels(next(iter(red_grey.values())))
    assert len(pixels) > 50 and (pixels.max(axis=1) - pixels.min(axis=1) <= 1).all()  # grey: R = G = B


def test_mesh_renders_show_the_mesh_colours_and_a_plain_mesh_stays_grey(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.8)
    sphere.export(tmp_path / "plain.ply")
    sphere.visual.vertex_colors = np.tile([230, 20, 20, 255], (len(sphere.vertices), 1))
    sphere.export(tmp_path / "red.ply")
    mesh = {**COLOUR_CONFIG, "colour": "mesh"}
    for name in ("plain", "red"):
        render_mesh_views(str(tmp_path / f"{name}.ply"), str(tmp_path / name), mesh, log=lambda _: None)
    red = _object_pixels(next(iter(_views(tmp_path / "red").values())))
    assert (red[:, 0] > 2 * red[:, 1] + 20).mean() > 0.9  # red, shaded
    plain = _object_pixels(next(iter(_views(tmp_path / "plain").values())))
    assert (plain.max(axis=1) - plain.min(axis=1) <= 1).all()


def test_a_textured_scan_renders_with_its_texture(tmp_path):
    """An OBJ + MTL + PNG ball, red where x > 0, blue elsewhere: the view from +x is red, from -x blue."""
    path = layouts.textured_ball(tmp_path, "ball", radius=0.8)
    for colour in ("mesh", "grey"):
        render_mesh_views(str(path), str(tmp_path / colour), {**COLOUR_CONFIG, "colour": colour}, log=lambda _: None)
    front, back = (_object_pixels(image) for image in _views(tmp_path / "mesh").values())  # azimuths 0 and 180
    assert (front[:, 0] > front[:, 2] + 40).mean() > 0.8
    assert (back[:, 2] > back[:, 0] + 40).mean() > 0.8
    grey = _object_pixels(next(iter(_views(tmp_path / "grey").values())))
    assert (grey.max(axis=1) - grey.min(axis=1) <= 1).all()


def test_colour_setting_and_colours_are_checked(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=1, radius=0.8)
    with pytest.raises(ConfigError, match="render.colour='rainbow'"):
        render_settings({**COLOUR_CONFIG, "colour": "rainbow"})
    with pytest.raises(InputError, match="bowl_7.*colours of shape"):
        render_views(sphere.vertices, sphere.faces, tmp_path / "out", FAST, log=lambda _: None, mesh_name="bowl_7",
                     colours=np.zeros((3, 4), np.uint8))
