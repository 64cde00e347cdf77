"""OmniObject3D: millimetre scans with Blender renders or processed video frames.

Layout (``root``)::

    raw_scans/<cat>/<id>/Scan/Scan.obj                              millimetres, not always watertight
    blender_renders/<cat>/<id>/render/images/<frame>.png            (frames: blender_renders; alpha = mask)
    blender_renders/<cat>/<id>/render/transforms.json
    videos_processed/<cat>/<id>/standard/images/<frame>.<ext>       (frames: videos)
    videos_processed/<cat>/<id>/standard/matting/<frame>.<ext>      same stem as the frame

The ground-truth volume is the scan's (mm^3 / 1000 = mL): closed by capping holes, or by a
voxel remesh when it cannot be capped; which one is recorded per item.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping

from ..errors import InputError
from .base import DatasetScan, MeasuredMesh, ScanSettings, Skips, checked_id
from .base import closed_source_mesh, finish_scan, frame_rows, item_row, require_dir

#: What this dataset has (adapters.ABILITY_NAMES): scanned meshes; no plates.
ABILITIES = frozenset({"mesh"})

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg"}
FRAME_SOURCES = ("blender_renders", "videos")


def scan(cfg: Mapping, settings: ScanSettings, log: Callable[[str], None] = print) -> DatasetScan:
    root = require_dir(Path(cfg["root"]).expanduser(), "OmniObject3D root (dataset.omniobject3d.root)")
    scans = require_dir(root / "raw_scans", "OmniObject3D scan folder")
    source = cfg.get("frames", "blender_renders")
    if source not in FRAME_SOURCES:
        raise InputError(f"dataset.omniobject3d.frames must be one of {FRAME_SOURCES}, got {source!r}")
    frame_root = require_dir(root / ("blender_renders" if source == "blender_renders" else "videos_processed"),
                             "OmniObject3D frame folder")
    wanted = set(cfg.get("categories") or [])
    skips = Skips(settings.skip_invalid, log)
    items, frames = [], []
    for category_dir in sorted(p for p in scans.iterdir() if p.is_dir()):
        if wanted and category_dir.name not in wanted:
            continue
        objects = sorted(p for p in category_dir.iterdir() if p.is_dir())
        if not any((o / "Scan" / "Scan.obj").is_file() for o in objects):
            skips.add(InputError(f"category folder {category_dir} holds no meshes (no */Scan/Scan.obj)", path=category_dir))
            continue
        for obj in objects:
            try:
                checked_id(obj.name, obj)
                mesh = obj / "Scan" / "Scan.obj"
                if not mesh.is_file():
                    raise InputError(f"scan {mesh} is missing", path=mesh, item=obj.name)
                frames += _frames(obj.name, frame_root / category_dir.name / obj.name, source, settings)
                items.append(
                    item_row(obj.name, category_dir.name, source_mesh=str(mesh), mesh_units=cfg.get("mesh_units", "mm"))
                )
            except InputError as exc:
                skips.add(exc if exc.item else exc.for_item(obj.name))
    return finish_scan("omniobject3d", items, frames, skips, settings, cfg.get("split_file", ""), int(cfg.get("test_items", 0)))


def _frames(item_id: str, folder: Path, source: str, settings: ScanSettings) -> list[dict]:
    if source == "blender_renders":
        images = folder / "render" / "images"
        cameras = folder / "render" / "transforms.json"
        if not images.is_dir():
            raise InputError(f"render folder {images} is missing", path=images, item=item_id)
        if not cameras.is_file():
            raise InputError(f"camera file {cameras} is missing", path=cameras, item=item_id)
        photos = [p for p in images.iterdir() if p.suffix.lower() == ".png"]
        return frame_rows(item_id, photos, settings, cameras=[f"{cameras}#{p.name}" for p in photos], where=images)
    images = folder / "standard" / "images"
    matting = folder / "standard" / "matting"
    if not images.is_dir():
        raise InputError(f"frame folder {images} is missing", path=images, item=item_id)
    photos = [p for p in images.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
    by_stem = {p.stem: p for p in matting.iterdir()} if matting.is_dir() else {}
    rows = frame_rows(item_id, photos, settings, masks=[by_stem.get(p.stem) for p in photos], where=images)
    for row in rows:
        if not row["source_mask"]:
            raise InputError(
                f"frame {row['source_photo']} has no matte with the same stem in {matting}",
                path=row["source_photo"], item=item_id, frame=row["frame_id"],
            )
    return rows


def measure(item: Mapping, cfg: Mapping, log: Callable[[str], None] = print) -> MeasuredMesh:
    """The scan in metres, closed (repair flagged), its volume in mL; implausible sizes refused."""
    measured = closed_source_mesh(item, cfg.get("plausible_extent_m", (0.005, 2.0)))
    log(f"{item['item_id']}: {measured.volume_ml:.1f} mL from the scan ({item['mesh_units']}), repair {measured.repair}")
    return measured
