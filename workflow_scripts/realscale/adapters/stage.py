"""Stage one adapter item into the canonical layout the workflow reads (as synthfood writes it).

``data/{dataset}/{item}/``: ``photos/{frame}.png`` (RGB), ``masks/{frame}.png`` (0/255),
``mesh.ply`` (metres, closed, resting on z = 0; datasets with a ground-truth mesh) and
``meta.json`` (volume and one record per frame, the fields of ``results/frames.csv``).
``meshes_csv`` items are photographed on the synthfood table scene instead, which also
writes ``plate_masks/{frame}.png``.
"""

from __future__ import annotations

import math
from typing import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from ..errors import InputError
from ..io import load_image, read_json, save_image, write_csv, write_json
from ..mesh import save_mesh
from . import measure
from .base import MeasuredMesh, number_or_nan

# Longest side of a staged photo; bigger source frames are downscaled on load.
MAX_PHOTO_SIDE = 1024
NO_CAMERA = {k: float("nan") for k in ("plate_diameter_m", "camera_distance_m", "elevation_deg", "azimuth_deg", "fx", "fy", "cx", "cy")}


def _resting(mesh) -> None:
    """Centre at x = y = 0 with the lowest point on z = 0 (the photo scene and renders expect this)."""
    bounds = np.asarray(mesh.bounds)
    mesh.apply_translation([-(bounds[0, 0] + bounds[1, 0]) / 2, -(bounds[0, 1] + bounds[1, 1]) / 2, -bounds[0, 2]])


def stage_mesh_files(
    dataset: str, item: Mapping, cfg: Mapping, mesh_path: str, sidecar_path: str, log: Callable[[str], None] = print
) -> dict:
    """Measure the item's ground-truth mesh; write it (metres, closed, resting on z = 0) and a JSON sidecar."""
    measured = measure(dataset, item, cfg, log)
    _resting(measured.mesh)
    save_mesh(measured.mesh, mesh_path)
    sidecar = _mesh_meta(measured, mesh_path)
    write_json(sidecar_path, sidecar)
    return sidecar


def _mask_from(frame: Mapping, photo_rgba: np.ndarray, item_id: str, frame_id: str) -> tuple[np.ndarray, str]:
    source = str(frame.get("source_mask") or "")
    if source:
        mask = load_image(source, mode="RGB", max_side=MAX_PHOTO_SIDE).max(axis=2) > 0
        if mask.shape != photo_rgba.shape[:2]:
            raise InputError(
                f"mask {source} is {mask.shape[1]}x{mask.shape[0]} px but photo {frame['source_photo']} is "
                f"{photo_rgba.shape[1]}x{photo_rgba.shape[0]} px",
                path=source, item=item_id, frame=frame_id,
            )
        return mask, "file"
    alpha = photo_rgba[..., 3]
    if alpha.min() < 255:
        return alpha > 0, "alpha"
    raise InputError(
        f"photo {frame['source_photo']} has no mask file and no alpha channel; give masks (a mask column or "
        "folder) or use a dataset layout that has them",
        path=frame["source_photo"], item=item_id, frame=frame_id,
    )


def stage_photos(
    item_id: str,
    frames: Sequence[Mapping],
    photo_paths: Sequence[str],
    mask_paths: Sequence[str],
    background: float = 0.5,
    log: Callable[[str], None] = print,
) -> list[dict]:
    """Convert each source frame to an RGB PNG and its mask (file, or the photo's alpha); one record per frame.

    Transparent pixels of an RGBA render are composited on a grey of ``background``.
    """
    records = []
    for frame, photo_path, mask_path in zip(frames, photo_paths, mask_paths, strict=True):
        frame_id = frame["frame_id"]
        try:
            rgba = load_image(frame["source_photo"], mode="RGBA", max_side=MAX_PHOTO_SIDE)
        except InputError as exc:
            raise exc.for_item(item_id, frame_id) from None
        mask, mask_source = _mask_from(frame, rgba, item_id, frame_id)
        if not mask.any():
            raise InputError(f"the mask of {frame['source_photo']} is empty", path=frame["source_photo"], item=item_id, frame=frame_id)
        alpha = rgba[..., 3:4].astype(float) / 255.0
        rgb = rgba[..., :3] * alpha + 255.0 * background * (1.0 - alpha)
        save_image(photo_path, np.clip(np.rint(rgb), 0, 255).astype(np.uint8))
        save_image(mask_path, mask.astype(np.uint8) * 255)
        height, width = mask.shape
        records.append(
            {
                "frame_id": frame_id,
                "photo": str(photo_path),
                "mask": str(mask_path),
                "plate_mask": "",
                **NO_CAMERA,
                "width": width,
                "height": height,
                "source_photo": frame["source_photo"],
                "mask_source": mask_source,
            }
        )
        log(f"{item_id} {frame_id}: {frame['source_photo']} ({width}x{height}, mask from {mask_source})")
    return records


def stage_photo_item(
    dataset: str,
    item: Mapping,
    frames: Sequence[Mapping],
    photo_paths: Sequence[str],
    mask_paths: Sequence[str],
    meta_path: str,
    mesh_path: str | None = None,
    sidecar_path: str | None = None,
    log: Callable[[str], None] = print,
) -> dict:
    """A dataset with its own photos (metafood3d, omniobject3d, photos_csv): photos, masks and meta.json.

    ``mesh_path``/``sidecar_path``: the item's staged ground-truth mesh, when the dataset has one.
    """
    meta = _base_meta(dataset, item)
    if sidecar_path:
        meta.update(read_json(sidecar_path))
        meta["mesh"] = str(mesh_path)
    meta["frames"] = stage_photos(item["item_id"], frames, photo_paths, mask_paths, log=log)
    write_json(meta_path, meta)
    return meta


def photograph_mesh_item(
    dataset: str,
    item: Mapping,
    frame_ids: Sequence[str],
    seed: int,
    photo_config: Mapping,
    mesh_path: str,
    sidecar_path: str,
    meta_path: str,
    photo_paths: Sequence[str],
    mask_paths: Sequence[str],
    plate_mask_paths: Sequence[str],
    threads: int = 1,
    log: Callable[[str], None] = print,
) -> dict:
    """meshes_csv: photograph the staged mesh on the synthfood table scene (plate, table, camera ranges from config)."""
    from ..mesh import load_mesh
    from ..seeding import rng_for
    from ..synthfood.generate import frame_metas, photo_settings
    from ..synthfood.photo import render_item_photos, sample_frame_specs

    mesh = load_mesh(mesh_path)
    settings = photo_settings(photo_config, threads)
    specs = sample_frame_specs(rng_for(seed, dataset, "frames", item["item_id"]), list(frame_ids), settings)
    records = render_item_photos(
        np.asarray(mesh.vertices), np.asarray(mesh.faces), str(item["category"]), specs,
        photo_paths, mask_paths, plate_mask_paths, settings, log=log, item_id=item["item_id"],
    )
    meta = {**_base_meta(dataset, item), **read_json(sidecar_path), "mesh": str(mesh_path)}
    meta["frames"] = frame_metas(records, specs, photo_paths, mask_paths, plate_mask_paths)
    write_json(meta_path, meta)
    return meta


def _base_meta(dataset: str, item: Mapping) -> dict:
    volume = number_or_nan(item["gt_volume_ml"])
    return {
        "item_id": item["item_id"],
        "category": item["category"],
        "dataset": dataset,
        "mesh": "",
        "volume_ml": volume if math.isfinite(volume) else None,
        "source_mesh": item.get("source_mesh", ""),
    }


def _mesh_meta(measured: MeasuredMesh, mesh_path: str) -> dict:
    return {
        "mesh": str(mesh_path),
        "volume_ml": measured.volume_ml,
        "mesh_repair": measured.repair,
        "extents_m": np.asarray(measured.mesh.extents).tolist(),
        **{k: v for k, v in measured.notes.items()},
    }


# --------------------------------------------------------------------------- the item sheets


def build_adapter_sheets(source_items: pd.DataFrame, metas: Sequence[dict], foods: Mapping) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``results/items.csv`` and ``results/frames.csv`` from the scan and each staged item's meta.json.

    Energy: the dataset's own density and kcal/g (MetaFood3D's workbook), else the foods
    table's entry for the category, else empty (no kcal for that item).
    """
    from ..dataset import FRAME_COLUMNS, ITEM_COLUMNS, build_frame_sheet

    by_id = {m["item_id"]: m for m in metas}
    rows = []
    for item in source_items.to_dict("records"):
        meta = by_id[item["item_id"]]
        density, kcal_per_g, code = item["density_g_per_ml"], item["kcal_per_g"], item["food_code"]
        spec = foods.get(item["category"])
        if not (isinstance(density, float) and math.isfinite(density)) and spec is not None:
            density, kcal_per_g, code = spec.density_g_per_ml, spec.kcal_per_g, code or spec.fndds_code
        volume = float(meta["volume_ml"])
        rows.append(
            {
                "item_id": item["item_id"],
                "category": item["category"],
                "split": item["split"],
                "gt_volume_ml": volume,
                "gt_mesh": meta["mesh"],
                "food_code": code,
                "density_g_per_ml": density,
                "kcal_per_g": kcal_per_g,
                "gt_kcal": volume * float(density) * float(kcal_per_g),
            }
        )
    items = pd.DataFrame(rows, columns=ITEM_COLUMNS)
    frames = build_frame_sheet(by_id)[FRAME_COLUMNS]
    return items, frames


def write_adapter_sheets(
    source_items: Sequence[Mapping],
    meta_paths: Sequence[str],
    check_paths: Sequence[str],
    skipped: Sequence[Mapping],
    foods_table: str,
    outputs: Mapping[str, str],
    log: Callable[[str], None] = print,
) -> None:
    """Write the sheets of an adapter dataset (atomically), less the items that failed their checks.

    ``source_items`` are the scan's item rows; ``skipped`` the items the scan skipped
    (``dataset.skip_invalid``), listed in ``outputs["excluded"]`` with the ones the checks excluded.
    """
    from ..checks import EXCLUDED_COLUMNS, gate_items
    from ..foods import load_foods

    source = pd.DataFrame([dict(r) for r in source_items]).fillna({"food_code": ""})
    for column in ("density_g_per_ml", "kcal_per_g", "gt_volume_ml"):
        source[column] = pd.to_numeric(source[column], errors="coerce").astype(float)
    metas = [read_json(p) for p in meta_paths]
    wanted = {m["item_id"] for m in metas}
    items, frames = build_adapter_sheets(source[source.item_id.isin(wanted)], metas, load_foods(foods_table))
    items, frames, excluded = gate_items(items, frames, [read_json(p) for p in check_paths], log=log)
    at_scan = pd.DataFrame(
        [{"item_id": s["item_id"], "category": "", "split": "", "frame_id": "", "path": s["path"], "reason": s["reason"]} for s in skipped],
        columns=EXCLUDED_COLUMNS,
    )
    if len(at_scan):
        log(f"{len(at_scan)} item(s) or folder(s) skipped while scanning the dataset (dataset.skip_invalid)")
    write_csv(outputs["excluded"], pd.concat([at_scan, excluded], ignore_index=True))
    write_csv(outputs["item_sheet"], items)
    write_csv(outputs["frame_sheet"], frames)
    log(f"wrote {len(items)} items ({items.groupby('split').size().to_dict()}) and {len(frames)} frames")
