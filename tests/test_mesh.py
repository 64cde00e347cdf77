"""Mesh loading, hygiene, volume and canonical normalization."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from realscale import mesh as meshlib
from realscale.errors import InputError
from realscale.io import read_coloured_triangle_ply, read_triangle_ply

import adapter_layouts as layouts


def _holed_sphere(cap_height: float) -> tuple[trimesh.Trimesh, trimesh.Trimesh]:
    sphere = trimesh.creation.icosphere(subdivisions=3)
    holed = sphere.copy()
    holed.update_faces(holed.triangles_center[:, 2] < cap_height)
    holed.remove_unreferenced_vertices()
    return sphere, holed


@pytest.mark.parametrize("ext", ["ply", "obj", "stl", "off", "glb"])
def test_load_roundtrip_keeps_volume(tmp_path, ext):
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    path = tmp_path / f"box.{ext}"
    meshlib.save_mesh(box, path)
    loaded = meshlib.clean_mesh(meshlib.load_mesh(path))
    assert meshlib.robust_volume(loaded) == (pytest.approx(6.0, rel=1e-6), "exact")


def test_scene_parts_are_concatenated(tmp_path):
    scene = trimesh.Scene(
        [trimesh.creation.box(extents=(1, 1, 1)), trimesh.creation.box(extents=(1, 1, 1)).apply_translation((3, 0, 0))]
    )
    path = tmp_path / "two.glb"
    scene.export(path)
    loaded = meshlib.load_mesh(path)
    assert len(loaded.faces) == 24
    assert loaded.extents[0] == pytest.approx(4.0)


@pytest.mark.parametrize("content", [b"this is not a mesh at all \x00\xff", b""])
def test_garbage_or_empty_mesh_file_names_the_file(tmp_path, content):
    path = tmp_path / "broken.ply"
    path.write_bytes(content)
    with pytest.raises(InputError, match="broken.ply"):
        meshlib.load_mesh(path)


def test_missing_and_faceless_mesh_files(tmp_path):
    with pytest.raises(InputError, match="missing.obj"):
        meshlib.load_mesh(tmp_path / "missing.obj")
    points = tmp_path / "points.obj"
    points.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(InputError, match="points.obj"):
        meshlib.load_mesh(points)


def test_clean_mesh_caps_a_small_hole():
    sphere, holed = _holed_sphere(cap_height=0.95)
    assert not holed.is_watertight
    closed = meshlib.clean_mesh(holed)
    assert closed.is_watertight and closed.metadata[meshlib.REPAIR_KEY] == meshlib.REPAIR_HOLES
    assert closed.volume == pytest.approx(sphere.volume, rel=0.02)


def test_clean_mesh_merges_duplicates_and_fixes_inverted_winding():
    box = trimesh.creation.box(extents=(1, 1, 1))
    soup = trimesh.Trimesh(box.triangles.reshape(-1, 3), np.arange(36).reshape(-1, 3)[:, ::-1], process=False)
    assert not soup.is_watertight
    cleaned = meshlib.clean_mesh(soup)
    assert cleaned.is_watertight and cleaned.volume == pytest.approx(1.0)
    assert len(cleaned.vertices) == 8


def test_large_hole_falls_back_to_voxels_and_says_so():
    sphere, holed = _holed_sphere(cap_height=0.8)
    closed = meshlib.clean_mesh(holed, max_hole_edges=4)
    assert closed.metadata[meshlib.REPAIR_KEY] == meshlib.REPAIR_VOXEL
    assert closed.is_watertight
    cap = np.pi * 0.2**2 * (3 - 0.2) / 3  # volume of the missing spherical cap
    assert closed.volume == pytest.approx(sphere.volume - cap, rel=0.06)
    volume, method = meshlib.robust_volume(holed)
    assert method == "voxel" and volume == pytest.approx(sphere.volume - cap, rel=0.06)


def test_normalize_canonical_is_unit_sphere_and_invertible():
    box = trimesh.creation.box(extents=(2.0, 4.0, 6.0)).apply_translation((10, -5, 3))
    canonical, scale, offset = meshlib.normalize_canonical(box)
    norms = np.linalg.norm(canonical.vertices, axis=1)
    assert norms.max() == pytest.approx(1.0)
    assert np.allclose(canonical.bounds.mean(axis=0), 0.0)
    assert np.allclose((box.vertices + offset) * scale, canonical.vertices)
    assert canonical.volume == pytest.approx(box.volume * scale**3)


def test_check_mesh_refuses_degenerate_meshes():
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    with pytest.raises(InputError, match=r"no volume.*flat.ply"):
        meshlib.check_mesh(flat, "flat.ply")
    with pytest.raises(InputError, match="no faces"):
        meshlib.check_mesh(trimesh.Trimesh(np.zeros((3, 3)), np.zeros((0, 3), int)), "empty.ply")
    assert meshlib.check_mesh(trimesh.creation.box(), "box.ply") == pytest.approx(1.0)


def test_save_mesh_leaves_no_temp_files_on_failure(tmp_path):
    target = tmp_path / "out.ply"
    with pytest.raises(Exception):
        meshlib.save_mesh(trimesh.creation.box(), tmp_path / "out.unknownformat")
    assert list(tmp_path.iterdir()) == []
    meshlib.save_mesh(trimesh.creation.box(), target)
    assert [p.name for p in tmp_path.iterdir()] == ["out.ply"]


def test_the_fast_ply_reader_matches_trimesh_and_leaves_other_files_to_it(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=2)
    path = tmp_path / "sphere.ply"
    meshlib.save_mesh(sphere, path)  # the workflow's own layout: binary, triangles
    vertices, faces = read_triangle_ply(path)
    reference = meshlib.load_mesh(path)
    assert np.array_equal(vertices, np.asarray(reference.vertices, dtype=np.float64))
    assert np.array_equal(faces, np.asarray(reference.faces))
    ascii_path = tmp_path / "ascii.ply"
    ascii_path.write_bytes(trimesh.exchange.ply.export_ply(sphere, encoding="ascii"))
    assert read_triangle_ply(ascii_path) is None
    quads = tmp_path / "quads.ply"
    header = "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
    header += "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
    body = np.zeros((4, 3), "<f4").tobytes() + np.uint8(4).tobytes() + np.arange(4, dtype="<i4").tobytes()
    quads.write_bytes(header.encode() + body)
    assert read_triangle_ply(quads) is None
    truncated = tmp_path / "truncated.ply"
    truncated.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(InputError, match="truncated.ply.*truncated"):
        read_triangle_ply(truncated)


# --------------------------------------------------------------------------- colour


def _two_coloured(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """``mesh`` painted red where x > 0 and blue elsewhere (vertex colours)."""
    mesh.visual.vertex_colors = np.where(mesh.vertices[:, :1] > 0, [200, 0, 0, 255], [0, 0, 200, 255])
    return mesh


def _red_where_x_is_positive(mesh: trimesh.Trimesh, margin: float) -> bool:
    colours, x = meshlib.vertex_colours(mesh), mesh.vertices[:, 0]
    return bool((colours[x > margin, 0] == 200).all() and (colours[x < -margin, 2] == 200).all())


@pytest.mark.parametrize("cap_height, max_hole_edges, repair", [(0.95, 64, "holes_filled"), (0.8, 4, "voxel_remesh")])
def test_repairs_hand_the_colours_on_to_the_vertices_they_make(cap_height, max_hole_edges, repair):
    _, holed = _holed_sphere(cap_height)
    closed = meshlib.clean_mesh(_two_coloured(holed), max_hole_edges=max_hole_edges)
    assert closed.metadata[meshlib.REPAIR_KEY] == repair
    assert len(meshlib.vertex_colours(closed)) == len(closed.vertices)
    assert _red_where_x_is_positive(closed, margin=0.1)


def test_a_scan_closed_against_its_base_keeps_its_colours():
    _, holed = _holed_sphere(cap_height=0.0)  # a bowl, open at the top: turned over (about x) and lifted
    closed, repair, flipped = meshlib.close_against_base(_two_coloured(holed))
    assert repair == "base_closed" and flipped
    assert _red_where_x_is_positive(closed, margin=0.1)
    lit = _two_coloured(_holed_sphere(cap_height=0.0)[1])
    lit.visual.vertex_colors[lit.vertices[:, 1] > 0.5] = [0, 200, 0, 255]  # green where y > 0.5, before the turn
    turned, _, _ = meshlib.close_against_base(lit)
    assert (meshlib.vertex_colours(turned)[turned.vertices[:, 1] < -0.6, 1] == 200).all()


def test_a_mesh_without_colour_has_none():
    assert meshlib.vertex_colours(trimesh.creation.icosphere()) is None
    assert meshlib.vertex_colours(meshlib.clean_mesh(trimesh.creation.icosphere())) is None


@pytest.mark.parametrize("form", ["obj", "glb", "obj_bare"])
def test_a_uv_texture_becomes_vertex_colours(tmp_path, form):
    """An OBJ with its MTL, a GLB with its texture baked in, or bare UVs textured by a named image."""
    path = layouts.textured_ball(tmp_path, "ball", form=form)
    mesh = meshlib.load_mesh(path)
    if form == "obj_bare":
        assert meshlib.vertex_colours(mesh) is None  # UVs alone are no colour
        mesh = meshlib.with_texture(mesh, tmp_path / "ball.png")
    closed = meshlib.clean_mesh(mesh)
    colours, x = meshlib.vertex_colours(closed), closed.vertices[:, 0]
    assert (colours[x > 0.003, :3] == layouts.TEXTURE_RED).all()
    assert (colours[x < -0.003, :3] == layouts.TEXTURE_BLUE).all()


def test_a_texture_that_cannot_be_read_names_its_file(tmp_path):
    path = layouts.textured_ball(tmp_path, "ball", form="obj_bare")
    (tmp_path / "ball.png").write_bytes(b"not a png")
    with pytest.raises(InputError, match="ball.png"):
        meshlib.with_texture(meshlib.load_mesh(path), tmp_path / "ball.png")


def test_the_fast_ply_reader_reads_vertex_colours(tmp_path):
    sphere = _two_coloured(trimesh.creation.icosphere(subdivisions=2))
    sphere.export(tmp_path / "coloured.ply")
    vertices, faces, colours = read_coloured_triangle_ply(tmp_path / "coloured.ply")
    assert np.array_equal(colours, sphere.visual.vertex_colors) and len(faces) == len(sphere.faces)
    trimesh.creation.icosphere().export(tmp_path / "plain.ply")
    assert read_coloured_triangle_ply(tmp_path / "plain.ply")[2] is None
