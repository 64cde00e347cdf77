"""Reconstruction backends and the rule-facing reconstruct_to_files."""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from realscale import mesh as meshlib
from realscale import reconstruct as rec
from realscale.errors import ConfigError, InputError

STUB = Path(__file__).parent / "data_tools" / "stub_reconstructor.py"
SIDECAR_KEYS = {
    "item_id",
    "frame_id",
    "backend",
    "V_recon",
    "volume_method",
    "watertight",
    "pixels_per_unit",
    "n_faces",
    "source_scale",
}


def _disk(shape, centre, radius) -> np.ndarray:
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    return (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2 < radius**2


def _ellipse(scale: int) -> np.ndarray:
    rows, cols = np.mgrid[: 120 * scale, : 160 * scale] / scale
    return ((rows - 60) / 30) ** 2 + ((cols - 75) / 55) ** 2 < 1


def _photo_for(mask: np.ndarray, folder: Path, name: str = "photo.png") -> Path:
    """A grey photo the size of ``mask`` (the silhouette backend reads the photo's colours)."""
    path = folder / name
    Image.fromarray(np.full((*mask.shape, 3), 128, np.uint8)).save(path)
    return path


@pytest.fixture
def photo_and_mask(tmp_path):
    mask = _disk((120, 160), (60, 80), 40)
    photo = np.full((120, 160, 3), 40, np.uint8)
    photo[mask] = 200
    Image.fromarray(photo).save(tmp_path / "photo.png")
    Image.fromarray(np.where(mask, 255, 0).astype(np.uint8)).save(tmp_path / "mask.png")
    return tmp_path / "photo.png", tmp_path / "mask.png"


def test_registry():
    assert set(rec.available_reconstructors()) == {"silhouette", "command", "external", "oracle"}
    with pytest.raises(ConfigError, match="unknown reconstructor"):
        rec.get_reconstructor("nerf")


@pytest.mark.parametrize("radius", [25, 90])
def test_silhouette_of_a_disk_is_a_sphere_of_the_right_size(radius, tmp_path):
    mask = _disk((2 * radius + 40, 2 * radius + 60), (radius + 17, radius + 31), radius)
    mesh, info = rec.reconstruct("silhouette", _photo_for(mask, tmp_path), mask)
    assert info["watertight"] and info["volume_method"] == "exact"
    assert info["n_faces"] < 10000  # light enough to render many views
    volume_px = info["V_recon"] * info["pixels_per_unit"] ** 3
    assert volume_px == pytest.approx(4 / 3 * np.pi * radius**3, rel=0.10)
    assert info["pixels_per_unit"] == pytest.approx(radius, rel=0.03)  # a sphere fills its bounding sphere
    assert np.linalg.norm(mesh.vertices, axis=1).max() == pytest.approx(1.0)


def test_silhouette_is_invariant_to_mask_resolution(tmp_path):
    _, small = rec.reconstruct("silhouette", _photo_for(_ellipse(1), tmp_path, "small.png"), _ellipse(1))
    _, large = rec.reconstruct("silhouette", _photo_for(_ellipse(2), tmp_path, "large.png"), _ellipse(2))
    assert large["V_recon"] == pytest.approx(small["V_recon"], rel=0.02)
    assert large["pixels_per_unit"] == pytest.approx(2 * small["pixels_per_unit"], rel=0.02)


def test_silhouette_thickness_follows_the_narrow_side(tmp_path):
    mesh, _ = rec.reconstruct("silhouette", _photo_for(_ellipse(1), tmp_path), _ellipse(1))
    width, height, depth = mesh.extents
    assert height / width == pytest.approx(30 / 55, rel=0.05)
    assert depth == pytest.approx(height, rel=0.06)  # circular cross-section across the minor axis


def test_reconstruct_to_files_writes_mesh_and_sidecar(photo_and_mask, tmp_path):
    photo, mask = photo_and_mask
    out_mesh, out_json = tmp_path / "out" / "mesh.ply", tmp_path / "out" / "mesh.json"
    sidecar = rec.reconstruct_to_files("silhouette", photo, mask, out_mesh, out_json, {}, "apple_01", "f0")
    assert set(sidecar) >= SIDECAR_KEYS
    assert json.loads(out_json.read_text()) == sidecar
    saved = meshlib.load_mesh(out_mesh)
    assert saved.is_watertight and saved.volume == pytest.approx(sidecar["V_recon"], rel=1e-5)
    assert sidecar["item_id"] == "apple_01" and sidecar["frame_id"] == "f0"
    again = rec.reconstruct_to_files(
        "silhouette", photo, mask, tmp_path / "b.ply", tmp_path / "b.json", {}, "apple_01", "f0"
    )
    assert again == sidecar  # deterministic
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["mesh.json", "mesh.ply"]


def _command(mode: str, *extra: str) -> str:
    return " ".join([sys.executable, str(STUB), "{photo}", "--output-dir", "{outdir}", "--mode", mode, *extra])


def test_command_backend_picks_up_the_stub_mesh(photo_and_mask, tmp_path):
    photo, mask = photo_and_mask
    params = {"command": _command("ok"), "timeout_s": 60}
    sidecar = rec.reconstruct_to_files(
        "command", photo, mask, tmp_path / "m.ply", tmp_path / "m.json", params, "it", "fr"
    )
    # Ellipsoid with semi-axes 2, 1, 0.5 normalized by its longest semi-axis.
    assert sidecar["V_recon"] == pytest.approx(4 / 3 * np.pi * 0.5 * 0.25, rel=0.03)
    assert sidecar["source_scale"] == pytest.approx(0.5, rel=1e-6)
    assert sidecar["pixels_per_unit"] is None and sidecar["watertight"]


def test_command_placeholders_reach_the_tool(photo_and_mask, tmp_path):
    photo, mask = photo_and_mask
    params = {"command": _command("ok").replace("{photo}", "{grey_photo}"), "mesh_glob": "**/mesh.obj"}
    sidecar = rec.reconstruct_to_files(
        "command", photo, mask, tmp_path / "m.ply", tmp_path / "m.json", params, "it", "fr"
    )
    assert sidecar["n_faces"] > 0


@pytest.mark.parametrize(
    "mode, message",
    [
        ("fail", r"(?s)item 'it', frame 'fr': .*exited with code 3.*simulated CUDA out of memory"),
        ("nothing", r"item 'it'.*wrote no mesh"),
    ],
)
def test_command_failures_are_named(photo_and_mask, tmp_path, mode, message):
    photo, mask = photo_and_mask
    with pytest.raises(InputError, match=message):
        rec.reconstruct_to_files(
            "command", photo, mask, tmp_path / "m.ply", tmp_path / "m.json", {"command": _command(mode)}, "it", "fr"
        )
    assert not (tmp_path / "m.ply").exists() and not (tmp_path / "m.json").exists()


def test_command_timeout_kills_the_process_group(photo_and_mask, tmp_path):
    photo, mask = photo_and_mask
    pid_file = tmp_path / "pid.txt"
    params = {"command": _command("hang", "--pid-file", str(pid_file)), "timeout_s": 2}
    started = time.monotonic()
    with pytest.raises(InputError, match=r"item 'it', frame 'fr': reconstructor timed out after 2 s"):
        rec.reconstruct_to_files("command", photo, mask, tmp_path / "m.ply", tmp_path / "m.json", params, "it", "fr")
    assert time.monotonic() - started < 30
    with pytest.raises(ProcessLookupError):
        os.kill(int(pid_file.read_text()), 0)


def test_external_reads_item_frame_layout(tmp_path, photo_and_mask):
    photo, mask = photo_and_mask
    (tmp_path / "meshes" / "it").mkdir(parents=True)
    trimesh.creation.box(extents=(1, 1, 1)).export(tmp_path / "meshes" / "it" / "fr.obj")
    params = {"root": str(tmp_path / "meshes"), "ext": "obj"}
    sidecar = rec.reconstruct_to_files(
        "external", photo, None, tmp_path / "m.ply", tmp_path / "m.json", params, "it", "fr"
    )
    assert sidecar["V_recon"] == pytest.approx((2 / np.sqrt(3)) ** 3)  # unit cube in a unit sphere
    with pytest.raises(InputError, match=r"item 'it', frame 'other'.*other.obj"):
        rec.reconstruct_to_files(
            "external", photo, None, tmp_path / "n.ply", tmp_path / "n.json", params, "it", "other"
        )


def test_oracle_recovers_the_true_volume_through_source_scale(tmp_path, photo_and_mask):
    photo, _ = photo_and_mask
    gt = trimesh.creation.box(extents=(0.04, 0.06, 0.02))  # metres
    gt.export(tmp_path / "gt.ply")
    sidecar = rec.reconstruct_to_files(
        "oracle",
        photo,
        None,
        tmp_path / "m.ply",
        tmp_path / "m.json",
        {"gt_mesh": str(tmp_path / "gt.ply")},
        "it",
        "fr",
    )
    assert sidecar["V_recon"] / sidecar["source_scale"] ** 3 == pytest.approx(gt.volume, rel=1e-6)


def test_degenerate_inputs_raise_named_errors(tmp_path, photo_and_mask):
    photo, _ = photo_and_mask
    Image.fromarray(np.zeros((120, 160), np.uint8)).save(tmp_path / "empty_mask.png")
    with pytest.raises(InputError, match=r"item 'it', frame 'fr'.*empty_mask.png.*empty"):
        rec.reconstruct_to_files(
            "silhouette", photo, tmp_path / "empty_mask.png", tmp_path / "a.ply", tmp_path / "a.json", {}, "it", "fr"
        )
    Image.fromarray(np.full((120, 160), 255, np.uint8)).save(tmp_path / "full_mask.png")
    with pytest.raises(InputError, match=r"full_mask.png.*whole image"):
        rec.reconstruct_to_files(
            "silhouette", photo, tmp_path / "full_mask.png", tmp_path / "a.ply", tmp_path / "a.json", {}, "it", "fr"
        )
    trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]).export(tmp_path / "flat.ply")
    with pytest.raises(InputError, match=r"item 'it'.*no volume.*flat.ply"):
        rec.reconstruct_to_files(
            "oracle",
            photo,
            None,
            tmp_path / "a.ply",
            tmp_path / "a.json",
            {"gt_mesh": str(tmp_path / "flat.ply")},
            "it",
            "fr",
        )
    (tmp_path / "garbage.ply").write_bytes(b"ply\nformat nonsense\n\x00\x01")
    with pytest.raises(InputError, match=r"item 'it'.*garbage.ply"):
        rec.reconstruct_to_files(
            "oracle",
            photo,
            None,
            tmp_path / "a.ply",
            tmp_path / "a.json",
            {"gt_mesh": str(tmp_path / "garbage.ply")},
            "it",
            "fr",
        )
    (tmp_path / "broken.png").write_bytes(b"not a png")
    _, mask = photo_and_mask
    with pytest.raises(InputError, match=r"item 'it'.*broken.png"):
        rec.reconstruct_to_files(
            "command",
            tmp_path / "broken.png",
            mask,
            tmp_path / "a.ply",
            tmp_path / "a.json",
            {"command": _command("ok")},
            "it",
            "fr",
        )
    assert not (tmp_path / "a.ply").exists() and not (tmp_path / "a.json").exists()


# --------------------------------------------------------------------------- colour


def _red_food_on_a_white_plate(tmp_path):
    """A red ellipse (the food) on a white disk (the plate) on a dark table; its photo and mask paths."""
    rows, cols = np.mgrid[:120, :160]
    plate = (rows - 60) ** 2 + (cols - 80) ** 2 < 58**2
    food = ((rows - 60) / 25) ** 2 + ((cols - 80) / 45) ** 2 < 1
    photo = np.full((120, 160, 3), 60, np.uint8)
    photo[plate] = 250
    photo[food] = (210, 40, 30)
    Image.fromarray(photo).save(tmp_path / "photo.png")
    Image.fromarray(np.where(food, 255, 0).astype(np.uint8)).save(tmp_path / "mask.png")
    return tmp_path / "photo.png", tmp_path / "mask.png"


def test_silhouette_mesh_of_a_red_food_on_a_white_plate_is_red_on_both_sides(tmp_path):
    photo, mask = _red_food_on_a_white_plate(tmp_path)
    rec.reconstruct_to_files("silhouette", photo, mask, tmp_path / "m.ply", tmp_path / "m.json", {}, "it", "fr")
    saved = trimesh.load(tmp_path / "m.ply", process=False)
    colours = np.asarray(saved.visual.vertex_colors)
    assert len(colours) == len(saved.vertices)
    assert (colours[:, :3] == (210, 40, 30)).all()  # no plate white nor table grey on the rim
    assert (saved.vertices[:, 2] < -0.1).sum() > 50  # the hidden side has vertices, and they are red too


def test_silhouette_colours_land_on_their_own_pixels(tmp_path):
    """Each quadrant of the photo colours the same quadrant of the mesh (x right, y up)."""
    rows, cols = np.mgrid[:100, :140]
    mask = ((rows - 50) / 35) ** 2 + ((cols - 70) / 55) ** 2 < 1
    photo = np.zeros((100, 140, 3), np.uint8)
    photo[..., 0] = np.where(cols >= 70, 255, 0)  # red: image right
    photo[..., 1] = np.where(rows < 50, 255, 0)  # green: image top
    Image.fromarray(photo).save(tmp_path / "photo.png")
    mesh, _ = rec.reconstruct("silhouette", tmp_path / "photo.png", mask)
    colours, (x, y) = np.asarray(mesh.visual.vertex_colors), mesh.vertices[:, :2].T
    clear = (np.abs(x) > 0.1) & (np.abs(y) > 0.1)  # half a voxel from the boundaries
    assert ((colours[clear, 0] == 255) == (x[clear] > 0)).all()
    assert ((colours[clear, 1] == 255) == (y[clear] > 0)).all()


def test_a_mesh_made_elsewhere_keeps_its_colours_and_an_uncoloured_one_stays_so(tmp_path, photo_and_mask):
    photo, _ = photo_and_mask
    (tmp_path / "meshes" / "it").mkdir(parents=True)
    coloured = trimesh.creation.icosphere(subdivisions=2)
    coloured.visual.vertex_colors = np.where(coloured.vertices[:, :1] > 0, [0, 200, 0, 255], [0, 0, 200, 255])
    coloured.export(tmp_path / "meshes" / "it" / "green.ply")
    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "meshes" / "it" / "plain.ply")
    params = {"root": str(tmp_path / "meshes"), "ext": "ply"}
    for frame in ("green", "plain"):
        rec.reconstruct_to_files("external", photo, None, tmp_path / f"{frame}.ply", tmp_path / f"{frame}.json", params, "it", frame)
    green = trimesh.load(tmp_path / "green.ply", process=False)
    assert (np.asarray(green.visual.vertex_colors)[green.vertices[:, 0] > 0.2, 1] == 200).all()
    assert trimesh.load(tmp_path / "plain.ply", process=False).visual.kind is None
