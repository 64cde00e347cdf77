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


#: The 2 x 1 px texture of :func:`textured_ball`: its +x half takes the left pixel, the rest the right.
TEXTURE_RED, TEXTURE_BLUE = (220, 30, 30), (30, 30, 220)


def textured_ball(folder: Path, stem: str, radius: float = 0.03, form: str = "obj") -> Path:
    """A ball (metres) with UVs into a small PNG texture: red where x > 0, blue elsewhere.

    ``form``: ``obj`` (OBJ + MTL + PNG, as scans come), ``glb`` (the texture baked in) or
    ``obj_bare`` (an OBJ with UVs but no MTL, beside ``{stem}.png``: meshes_csv's ``texture`` column
    names the image).
    """
    ball = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    uv = np.where(ball.vertices[:, :1] > 0, [0.25, 0.5], [0.75, 0.5])
    image = Image.fromarray(np.array([[TEXTURE_RED, TEXTURE_BLUE]], np.uint8))
    ball.visual = trimesh.visual.TextureVisuals(uv=uv, image=image)
    folder.mkdir(parents=True, exist_ok=True)
    if form != "obj_bare":
        return export(ball, folder / f"{stem}.{form}")
    image.save(folder / f"{stem}.png")
    text = ball.export(file_type="obj", include_texture=True, mtl_name=f"{stem}.mtl")  # the MTL is not written
    lines = [line for line in text.splitlines() if not line.startswith(("mtllib", "usemtl"))]
    (folder / f"{stem}.obj").write_text("\n".join(lines) + "\n")
    return folder / f"{stem}.obj"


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


# ECUSTFD: item id -> (volume mL, mass g, top shots, side shots, split list of its photos).
# mango007 is the dataset's own implausible density (1.42 g/mL); pear001's top shots are
# listed in trainval.txt and its side shots in test.txt; egg002's second side shot has a
# lower-case ``s`` (as egg002s(3) in the dataset).
ECUSTFD_ITEMS = {
    "apple001": (310.0, 244.5, 3, 2, "trainval"),
    "apple002": (290.0, 232.5, 2, 3, "test"),
    "qiwi001": (180.0, 154.4, 2, 2, "trainval"),
    "egg002": (50.0, 62.0, 2, 2, "test"),
    "mango007": (50.0, 70.9, 2, 2, "trainval"),
    "pear001": (260.0, 249.0, 2, 2, "both"),
}
ECUSTFD_SIZE = (80, 60)  # photo width, height in pixels
ECUSTFD_FOOD_BOX = (20, 10, 60, 50)
ECUSTFD_COIN_BOX = (2, 40, 14, 52)


def _voc(path: Path, stem: str, objects: list[tuple[str, tuple]], size: tuple[int, int] = ECUSTFD_SIZE) -> None:
    """A Pascal VOC annotation as ECUSTFD writes it (folder VOC2007, one <object> per box)."""
    parts = [
        f"<annotation><folder>VOC2007</folder><filename>{stem}.JPG</filename>",
        f"<size><width>{size[0]}</width><height>{size[1]}</height><depth>3</depth></size><segmented>0</segmented>",
    ]
    for name, (x0, y0, x1, y1) in objects:
        parts.append(
            f"<object><name>{name}</name><pose>Unspecified</pose><truncated>0</truncated><difficult>0</difficult>"
            f"<bndbox><xmin>{x0}</xmin><ymin>{y0}</ymin><xmax>{x1}</xmax><ymax>{y1}</ymax></bndbox></object>"
        )
    path.write_text("\n".join(parts) + "</annotation>\n")


def make_ecustfd(
    root: Path,
    items: dict | None = None,
    extras: bool = True,
    zero_box: str | None = None,
    few_photos: str | None = None,
) -> Path:
    """ECUSTFD's layout: tiny JPEGs, VOC XMLs with food and coin boxes, the split lists and density.xls.

    Each photo's food box is ECUSTFD_FOOD_BOX shifted right by its shot number; the coin is at
    ECUSTFD_COIN_BOX. apple001T(1) shows two foods (left out, so apple001's frames start at T(2)),
    apple002T(2) has no coin and apple002S(2) no XML. ``extras`` adds what the scan must leave
    out: mix001 photos and workbook rows, banana001 (photos, no workbook row), tomato001 (its XML
    names "durian"), and a workbook row lemon009 with no photos. ``zero_box`` gives that item's
    first top photo a food box of zero area; ``few_photos`` drops that item's side photos but one.
    """
    import xlwt  # tests only: writes the old .xls format the dataset ships

    items = dict(ECUSTFD_ITEMS if items is None else items)
    photo_dir, xml_dir, lists = root / "JPEGImages", root / "Annotations", root / "ImageSets" / "Main"
    for folder in (photo_dir, xml_dir, lists):
        folder.mkdir(parents=True, exist_ok=True)
    listed = {"trainval": [], "test": []}
    workbook = {}  # sheet -> rows (id, type, volume, weight)
    photographed = dict(items)
    if extras:
        photographed["banana001"] = (150.0, 149.8, 2, 2, "trainval")
        photographed["tomato001"] = (210.0, 214.5, 2, 2, "trainval")
        photographed["mix001"] = (0.0, 0.0, 1, 1, "trainval")
    for item, (volume, mass, tops, sides, split) in photographed.items():
        food = item.rstrip("0123456789")
        shots = [("T", k) for k in range(1, tops + 1)]
        shots += [("S", k) for k in range(1, (1 if item == few_photos else sides) + 1)]
        for letter, k in shots:
            if item == "egg002" and letter == "S" and k == 2:
                letter = "s"
            stem = f"{item}{letter}({k})"
            value = 40 + 20 * k + (60 if letter == "T" else 0)
            pixels = np.full((ECUSTFD_SIZE[1], ECUSTFD_SIZE[0], 3), value, np.uint8)
            # A reddish food disc inside its box and a grey coin, so box-prompted GrabCut has something to find.
            yy, xx = np.mgrid[: ECUSTFD_SIZE[1], : ECUSTFD_SIZE[0]]
            fx0, fy0, fx1, fy1 = ECUSTFD_FOOD_BOX
            cx, cy, r = (fx0 + fx1) / 2 + k, (fy0 + fy1) / 2, min(fx1 - fx0, fy1 - fy0) / 2 - 3
            pixels[(xx - cx) ** 2 + (yy - cy) ** 2 <= r**2] = (200, 40, 30)
            qx0, qy0, qx1, qy1 = ECUSTFD_COIN_BOX
            pixels[(xx - (qx0 + qx1) / 2) ** 2 + (yy - (qy0 + qy1) / 2) ** 2 <= ((qx1 - qx0) / 2) ** 2] = (160, 160, 170)
            Image.fromarray(pixels).save(photo_dir / f"{stem}.JPG", format="JPEG")
            side = "test" if split == "both" and letter != "T" else ("trainval" if split == "both" else split)
            listed[side].append(stem)
            if stem == "apple002S(2)":
                continue  # a photo without an annotation
            x0, y0, x1, y1 = ECUSTFD_FOOD_BOX
            box = (x0 + k, y0, x1 + k, y1)
            if item == zero_box and letter == "T" and k == 1:
                box = (x0, y0, x0, y1)
            name = "durian" if item == "tomato001" else food
            objects = [(name, box)]
            if item == "mix001" or stem == "apple001T(1)":
                objects.append(("orange", (60, 5, 78, 25)))
            if stem != "apple002T(2)":
                objects.append(("coin", ECUSTFD_COIN_BOX))
            _voc(xml_dir / f"{stem}.xml", stem, objects)
        if item in items or item == "tomato001":
            workbook.setdefault(food, []).append((item, "tomato" if item == "tomato001" else food, volume, mass))
    if extras:
        workbook.setdefault("lemon", []).append(("lemon009", "lemon", 100.0, 94.2))
        workbook["mix"] = [("mix001", "apple", 280.0, 219.0), ("mix001", "orange", 280.0, 197.9)]
    for name, stems in listed.items():
        (lists / f"{name}.txt").write_text("\n".join(stems) + "\n")
    book = xlwt.Workbook()
    for sheet_name, rows in workbook.items():
        sheet = book.add_sheet(sheet_name)
        for c, head in enumerate(["id", "type", "volume(mm^3)", "weight(g)"]):
            sheet.write(0, c, head)
        for r, row in enumerate(rows, start=1):
            for c, value in enumerate(row):
                sheet.write(r, c, value)
    book.save(str(root / "density.xls"))
    return root
