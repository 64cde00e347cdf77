"""Tiny copies of each adapter's layout on disk, built from closed-form solids.

Three categories x two items, two frames each: ``tofu`` boxes, ``carrot`` cylinders and
``bun`` domes (half spheres). Sizes are in metres; ``volume_ml`` holds the exact volumes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

SOLIDS = {
    # item id: (category, kind, size parameters in metres)
    "tofu_1": ("tofu", "box", (0.06, 0.04, 0.03)),
    "tofu_2": ("tofu", "box", (0.09, 0.05, 0.025)),
    "carrot_1": ("carrot", "cylinder", (0.015, 0.12)),
    "carrot_8": ("carrot", "cylinder", (0.02, 0.15)),
    "bun_1": ("bun", "dome", (0.04,)),
    "bun_2": ("bun", "dome", (0.055,)),
}


def volume_ml(item: str) -> float:
    _, kind, size = SOLIDS[item]
    if kind == "box":
        cubic = size[0] * size[1] * size[2]
    elif kind == "cylinder":
        cubic = math.pi * size[0] ** 2 * size[1]
    else:
        cubic = 2.0 / 3.0 * math.pi * size[0] ** 3
    return cubic * 1e6


def dome(radius: float, closed: bool, rings: int = 48, segments: int = 96) -> trimesh.Trimesh:
    """A half sphere on z = 0: a pole, latitude rings down to the equator, and (closed) a base fan."""
    polar = np.linspace(0, math.pi / 2, rings + 1)[1:]
    azimuth = np.linspace(0, 2 * math.pi, segments, endpoint=False)
    ring = np.stack(
        [np.outer(np.sin(polar), np.cos(azimuth)), np.outer(np.sin(polar), np.sin(azimuth)), np.repeat(np.cos(polar)[:, None], segments, 1)],
        axis=-1,
    ).reshape(-1, 3)
    vertices = np.vstack([[0, 0, 1], ring]) * radius
    faces = []
    nxt = np.roll(np.arange(segments), -1)
    faces.append(np.column_stack([np.zeros(segments, int), 1 + np.arange(segments), 1 + nxt]))
    for r in range(rings - 1):
        a, b = 1 + r * segments, 1 + (r + 1) * segments
        faces.append(np.column_stack([a + np.arange(segments), b + np.arange(segments), b + nxt]))
        faces.append(np.column_stack([a + np.arange(segments), b + nxt, a + nxt]))
    if closed:
        centre = len(vertices)
        vertices = np.vstack([vertices, [0, 0, 0]])
        last = 1 + (rings - 1) * segments
        faces.append(np.column_stack([last + nxt, last + np.arange(segments), np.full(segments, centre)]))
    mesh = trimesh.Trimesh(vertices, np.vstack(faces), process=True)
    trimesh.repair.fix_normals(mesh)
    return mesh


def solid(item: str, open_base: bool = False) -> trimesh.Trimesh:
    """The item's solid resting on z = 0; ``open_base`` removes its bottom (a scan cut at the table)."""
    _, kind, size = SOLIDS[item]
    if kind == "box":
        mesh = trimesh.creation.box(extents=size)
    elif kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=size[0], height=size[1], sections=96)
    else:
        mesh = dome(size[0], closed=not open_base)
    mesh.apply_translation([0, 0, -mesh.bounds[0, 2]])
    if open_base and kind != "dome":
        centres, normals = mesh.triangles_center, mesh.face_normals
        bottom = (centres[:, 2] < 1e-9) & (normals[:, 2] < -0.99)
        mesh.update_faces(~bottom)
        mesh.remove_unreferenced_vertices()
    return mesh


def write_png(path: Path, size: int = 24, value: int = 128, mask: bool = False) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if mask:
        array = np.zeros((size, size), np.uint8)
        array[size // 4 : 3 * size // 4, size // 4 : 3 * size // 4] = 255
    else:
        array = np.full((size, size, 3), value, np.uint8)
    Image.fromarray(array).save(path)
    return path


def export(mesh: trimesh.Trimesh, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(path)
    return path


WORKBOOK_HEADER = [
    "Object_name",
    "Food_Type",
    "FNDDS Food Code",
    "Weight (g)",
    "Energy (Kcal)",
    "Protein (g)",
    "Fat (g)",
    "Carbs (g)",
    "Volume",
]


def metafood3d(root: Path, typo: bool = True, frames: int = 2, drop_column: str | None = None) -> Path:
    """MetaFood3D: open-based meshes (odd items flipped upside down and offset), swapped workbook names, one typo."""
    from openpyxl import Workbook

    rows = []
    for number, (item, (category, _, _)) in enumerate(SOLIDS.items()):
        mesh = solid(item, open_base=True)
        if number % 2:  # z points down in this scan
            mesh.apply_transform(np.diag([1.0, -1.0, -1.0, 1.0]))
        mesh.apply_translation([0.3 * number, -0.1, 0.7 - 0.2 * number])
        export(mesh, root / "3D_Mesh" / category / item / f"{item}_mesh.obj")
        video = root / "RGBD_videos" / category / item
        for k in range(frames + (1 if item == "tofu_1" else 0)):  # tofu_1 has a spare frame to pick from
            write_png(video / "original" / f"{k}.png", value=40 * k)
            write_png(video / "masks" / f"{k}.png", mask=True)
            write_png(video / "depth" / f"{k}.png")
        weight = volume_ml(item) * 0.8
        workbook_id = "carrrot_8" if (typo and item == "carrot_8") else item
        rows.append([category, workbook_id, 11111000 + number, weight, weight * 1.5, 1, 1, 1, round(volume_ml(item), 2)])
    rows.append(["ghost", "ghost_1", 1, 10.0, 10.0, 1, 1, 1, 12.0])  # a workbook row with no folder
    book = Workbook()
    sheet = book.active
    header = [c for c in WORKBOOK_HEADER if c != drop_column]
    sheet.append(header)
    for row in rows:
        sheet.append([v for c, v in zip(WORKBOOK_HEADER, row) if c != drop_column])
    book.save(root / "complete_dataset_nutrition_v2.xlsx")
    return root


def omniobject3d(root: Path, frames: int = 2) -> Path:
    """OmniObject3D: closed scans in millimetres (tofu_2 has a hole), Blender renders and processed videos."""
    for item, (category, _, _) in SOLIDS.items():
        mesh = solid(item)
        mesh.apply_scale(1000.0)
        if item == "tofu_2":  # not watertight: one side's two triangles are missing
            side = np.flatnonzero(mesh.face_normals[:, 0] > 0.99)
            mesh.update_faces(np.setdiff1d(np.arange(len(mesh.faces)), side))
        export(mesh, root / "raw_scans" / category / item / "Scan" / "Scan.obj")
        render = root / "blender_renders" / category / item / "render"
        names = [f"r_{k}.png" for k in range(frames)]
        for k, name in enumerate(names):
            write_png(render / "images" / name, value=30 * k)
        (render / "transforms.json").write_text('{"frames": []}')
        standard = root / "videos_processed" / category / item / "standard"
        for k in range(frames):
            write_png(standard / "images" / f"{k:03d}.png")
            write_png(standard / "matting" / f"{k:03d}.png", mask=True)
    return root


UNITS = {"tofu_1": "m", "tofu_2": "cm", "carrot_1": "mm", "carrot_8": "m", "bun_1": "m", "bun_2": "in"}


def meshes_csv(
    root: Path,
    items: list[str] | None = None,
    units: dict | None = None,
    given_volume: bool = True,
    categories: dict | None = None,
) -> Path:
    """A meshes CSV: each mesh stored in its own units (column ``units``); bun_1's volume given in the CSV.

    ``categories`` renames categories (e.g. to foods of config/foods.csv).
    """
    units = units or UNITS
    lines = ["item_id,category,mesh_path,volume_ml,units"]
    for item in items or list(SOLIDS):
        category = (categories or {}).get(SOLIDS[item][0], SOLIDS[item][0])
        mesh = solid(item)
        mesh.apply_scale(1.0 / {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}[UNITS[item]])
        export(mesh, root / "meshes" / f"{item}.ply")
        volume = f"{volume_ml(item):.3f}" if (given_volume and item == "bun_1") else ""
        lines.append(f"{item},{category},meshes/{item}.ply,{volume},{units[item]}")
    (root / "meshes.csv").write_text("\n".join(lines) + "\n")
    return root / "meshes.csv"


def photos_csv(root: Path, frames: int = 2) -> Path:
    """A photos CSV: ``frames`` photos per item with masks, frame ids given, and the items' volumes."""
    lines = ["item_id,category,photo,mask,gt_volume_ml,frame_id"]
    for item, (category, _, _) in SOLIDS.items():
        for k in reversed(range(frames)):  # rows out of order: frame_id decides
            write_png(root / "photos" / f"{item}_{k}.png", value=50 * k)
            write_png(root / "photos" / f"{item}_{k}.mask.png", mask=True)
            lines.append(f"{item},{category},photos/{item}_{k}.png,photos/{item}_{k}.mask.png,{volume_ml(item):.2f},v{k}")
    (root / "photos.csv").write_text("\n".join(lines) + "\n")
    return root / "photos.csv"
