"""Stage one adapter item into the canonical layout the workflow reads (as synthfood writes it).

``data/{dataset}/{item}/``: ``photos/{frame}.png`` (RGB), ``masks/{frame}.png`` (0/255),
``mesh.ply`` (metres, closed, resting on z = 0; datasets with a ground-truth mesh) and
``meta.json`` (volume and one record per frame, the fields of ``results/frames.csv``).
``meshes_csv`` items are photographed on the synthfood table scene instead
(:func:`realscale.synthfood.generate.photograph_mesh_item`), which also writes
``plate_masks/{frame}.png``; staging never imports the photographer, so editing it never
restages a dataset's own photos.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from ..checks import EXCLUDED_COLUMNS, gate_items
from ..dataset import FRAME_COLUMNS, ITEM_COLUMNS, build_frame_sheet
from ..errors import ConfigError, InputError
from ..foods import load_foods
from ..io import cell_text, image_size, load_image, number_or_nan, read_json, save_image, write_csv, write_json
from ..layout import ItemFiles, base_meta
from ..mesh import save_mesh
from ..references import load_references
from ..segment.boxes import box_text, parse_box
from ..segment.plates import plate_in_photo
from ..segment.segmenters import segment
from . import measure
from .base import MeasuredMesh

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


def _staged_box(text, factor: float, where: str, item_id: str, frame_id: str) -> tuple[int, int, int, int] | None:
    """A source-pixel box in the staged photo's pixels (the photo may have been downscaled)."""
    try:
        box = parse_box(cell_text(text))
    except (InputError, ConfigError) as exc:
        raise InputError(f"bad box {text!r} for photo {where}: {exc}", path=where, item=item_id, frame=frame_id) from None
    if box is None:
        return None
    return tuple(int(round(v * factor)) for v in box)


def _mask_from(
    frame: Mapping, photo_rgba: np.ndarray, item_id: str, frame_id: str, photo_path: str, food_box
) -> tuple[np.ndarray, str]:
    """The frame's mask: its file, the photo's alpha, GrabCut from the food box, or unprompted GrabCut."""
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
    try:
        mask = segment("grabcut", photo_path, box=food_box)
    except InputError as exc:
        how = f"GrabCut from the food box {box_text(food_box)}" if food_box else "GrabCut (no mask, alpha or box)"
        raise InputError(
            f"{how} found no food in photo {frame['source_photo']}: {exc.message}",
            path=frame["source_photo"], item=item_id, frame=frame_id,
        ) from None
    return mask, ("grabcut_box" if food_box else "grabcut")


def stage_photos(
    item_id: str, frames: Sequence[Mapping], files: ItemFiles, background: float = 0.5, log: Callable[[str], None] = print
) -> list[dict]:
    """Convert each source frame to an RGB PNG and its mask (file, or the photo's alpha) at ``files``'
    photo and mask paths; one record per frame.

    Transparent pixels of an RGBA render are composited on a grey of ``background``.
    """
    records = []
    plate_paths = files.plate_masks or [None] * len(files.photos)
    for frame, photo_path, mask_path, plate_path in zip(frames, files.photos, files.masks, plate_paths, strict=True):
        frame_id = frame["frame_id"]
        try:
            rgba = load_image(frame["source_photo"], mode="RGBA", max_side=MAX_PHOTO_SIDE)
        except InputError as exc:
            raise exc.for_item(item_id, frame_id) from None
        factor = rgba.shape[1] / image_size(frame["source_photo"])[0]
        food_box = _staged_box(frame.get("food_box"), factor, frame["source_photo"], item_id, frame_id)
        ref_box = _staged_box(frame.get("ref_box"), factor, frame["source_photo"], item_id, frame_id)
        alpha = rgba[..., 3:4].astype(float) / 255.0
        rgb = rgba[..., :3] * alpha + 255.0 * background * (1.0 - alpha)
        # The photo is written first: the box-prompted segmenter reads what the workflow will read.
        save_image(photo_path, np.clip(np.rint(rgb), 0, 255).astype(np.uint8))
        try:
            mask, mask_source = _mask_from(frame, rgba, item_id, frame_id, photo_path, food_box)
            if not mask.any():
                raise InputError(f"the mask of {frame['source_photo']} is empty", path=frame["source_photo"], item=item_id, frame=frame_id)
        except BaseException:
            Path(photo_path).unlink(missing_ok=True)  # a photo without its mask must not look staged
            raise
        save_image(mask_path, mask.astype(np.uint8) * 255)
        height, width = mask.shape
        try:
            plate_mask, plate_object = _stage_plate(frame, photo_path, plate_path, mask.shape, log)
        except InputError as exc:
            raise exc.for_item(item_id, frame_id) from None
        records.append(
            {
                "frame_id": frame_id,
                "photo": str(photo_path),
                "mask": str(mask_path),
                "plate_mask": plate_mask,
                "plate_object": plate_object,
                **NO_CAMERA,
                "width": width,
                "height": height,
                "view": cell_text(frame.get("view")),
                "food_box": box_text(food_box) if food_box else "",
                "ref_object": cell_text(frame.get("ref_object")) if ref_box else "",
                "ref_box": box_text(ref_box) if ref_box else "",
                "source_photo": frame["source_photo"],
                "mask_source": mask_source,
            }
        )
        plate_note = f", plate {plate_object}" if plate_object else ""
        log(f"{item_id} {frame_id}: {frame['source_photo']} ({width}x{height}, mask from {mask_source}{plate_note})")
    return records


PLATE_COLOURS = ("white", "coloured")


def parse_plate_objects(text) -> dict[str, str]:
    """``"white:<name>,coloured:<name>"`` (a frame's ``plate_objects``) -> {"white": name, ...}."""
    known = {}
    for part in filter(None, (piece.strip() for piece in cell_text(text).split(","))):
        colour, _, name = part.partition(":")
        if colour.strip() not in PLATE_COLOURS or not name.strip():
            raise InputError(f"plate_objects entry {part!r} must be 'white:<name>' or 'coloured:<name>'")
        known[colour.strip()] = name.strip()
    return known


def _stage_plate(frame: Mapping, photo_path: str, out_path: str | None, shape, log) -> tuple[str, str]:
    """Find the frame's known plate in its staged photo and write its mask to ``out_path``: the
    fitted ellipse, or all black where no known plate is found or the frame names none.

    Returns (the plate mask's path, the plate's name), both empty without a known plate.
    """
    if out_path is None:
        return "", ""
    known = parse_plate_objects(frame.get("plate_objects"))
    found = plate_in_photo(photo_path) if known else None
    name = "" if found is None else known.get("white" if found[1] else "coloured", "")
    if not name:
        save_image(out_path, np.zeros(shape, np.uint8))
        if known:
            log(f"{frame['frame_id']}: no known plate found in {frame['source_photo']}; its plate cues stay empty")
        return "", ""
    save_image(out_path, found[0].astype(np.uint8) * 255)
    return str(out_path), name


def stage_photo_item(
    dataset: str,
    item: Mapping,
    frames: Sequence[Mapping],
    files: ItemFiles,
    sidecar_path: str | None = None,
    log: Callable[[str], None] = print,
) -> dict:
    """A dataset with its own photos (metafood3d, omniobject3d, photos_csv, ecustfd): photos, masks, meta.json.

    ``sidecar_path``: the sidecar of the item's staged ground-truth mesh (``files.mesh``), when it has one.
    """
    meta = base_meta(dataset, item)
    if sidecar_path:
        meta.update(read_json(sidecar_path))
        meta["mesh"] = str(files.mesh)
    meta["frames"] = stage_photos(item["item_id"], frames, files, log=log)
    write_json(files.meta, meta)
    return meta


def _mesh_meta(measured: MeasuredMesh, mesh_path: str) -> dict:
    return {
        "mesh": str(mesh_path),
        "volume_ml": measured.volume_ml,
        "mesh_repair": measured.repair,
        "extents_m": np.asarray(measured.mesh.extents).tolist(),
        **{k: v for k, v in measured.notes.items()},
    }


# --------------------------------------------------------------------------- the item sheets


def _training_medians(source_items: pd.DataFrame) -> dict[str, tuple[float, float]]:
    """``{category: (density, kcal/g)}``: medians over the training items the dataset measured."""
    train = source_items[source_items["split"].astype(str) == "train"]
    medians = {}
    for category, group in train.groupby(train["category"].astype(str)):
        density = pd.to_numeric(group.get("density_g_per_ml"), errors="coerce").dropna()
        kcal = pd.to_numeric(group.get("kcal_per_g"), errors="coerce").dropna()
        medians[category] = (float(density.median()) if len(density) else math.nan, float(kcal.median()) if len(kcal) else math.nan)
    return medians


def build_adapter_sheets(
    source_items: pd.DataFrame, metas: Sequence[dict], foods: Mapping, references: Mapping | None = None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``results/items.csv`` and ``results/frames.csv`` from the scan and each staged item's meta.json.

    Mass and energy: an estimate's use the category's density and kcal/g (the foods table's
    entry, else the median over the category's training items where the dataset measured them,
    else empty: no kcal), never the item's own, which would leak its truth. The truth is the
    item's own: its weighed mass (else its volume times its own density, else the category's)
    times its own kcal/g (else the category's). A frame's reference object gets its known size
    from ``references`` (name -> ReferenceObject); a name the table lacks is an error naming it.
    """
    by_id = {m["item_id"]: m for m in metas}
    measured = _training_medians(source_items)
    rows = []
    for item in source_items.to_dict("records"):
        meta = by_id[item["item_id"]]
        own_density, own_kcal = number_or_nan(item.get("density_g_per_ml")), number_or_nan(item.get("kcal_per_g"))
        spec = foods.get(item["category"])
        if spec is not None:
            density, kcal_per_g, code = spec.density_g_per_ml, spec.kcal_per_g, item["food_code"] or spec.fndds_code
        else:
            density, kcal_per_g = measured.get(item["category"], (math.nan, math.nan))
            code = item["food_code"]
        volume = float(meta["volume_ml"])
        mass = number_or_nan(item.get("mass_g"))
        if not math.isfinite(mass):
            mass = volume * (own_density if math.isfinite(own_density) else density)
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
                "gt_mass_g": mass,
                "gt_kcal": mass * (own_kcal if math.isfinite(own_kcal) else kcal_per_g),
                "flag": cell_text(item.get("flag")),
                "dataset_split": cell_text(item.get("dataset_split")) or item["split"],
            }
        )
    items = pd.DataFrame(rows, columns=ITEM_COLUMNS)
    frames = build_frame_sheet(by_id)[FRAME_COLUMNS]
    frames["ref_size_m"] = [_reference_size(name, references or {}) for name in frames.ref_object]
    frames["plate_object"] = frames.plate_object.map(cell_text)
    known_plates = frames.plate_object != ""
    frames.loc[known_plates, "plate_diameter_m"] = [
        _reference_size(name, references or {}) for name in frames.plate_object[known_plates]
    ]
    return items, frames


def _reference_size(name, references: Mapping) -> float:
    name = cell_text(name)
    if not name:
        return float("nan")
    if name not in references:
        raise InputError(f"reference object {name!r} is not in the reference-object table (known: {sorted(references)})")
    return float(references[name].size_m)


def write_adapter_sheets(
    source_items: Sequence[Mapping],
    meta_paths: Sequence[str],
    check_records: Sequence[Mapping],
    skipped: Sequence[Mapping],
    foods_table: str,
    outputs: Mapping[str, str],
    log: Callable[[str], None] = print,
    references_table: str | None = None,
    skip_invalid: bool = False,
) -> None:
    """Write the sheets of an adapter dataset (atomically), less the items that failed their checks
    (refused unless ``skip_invalid``).

    ``source_items`` are the scan's item rows; ``skipped`` the items the scan skipped
    (``dataset.skip_invalid``), listed in ``outputs["excluded"]`` with the ones the checks excluded.
    """
    source = pd.DataFrame([dict(r) for r in source_items]).fillna({"food_code": "", "flag": ""})
    if "flag" in source:
        flagged = source[source.flag.astype(str).str.strip() != ""]
        for row in flagged.itertuples():
            log(f"item {row.item_id!r} flagged by the dataset adapter: {row.flag}")
    for column in ("density_g_per_ml", "kcal_per_g", "gt_volume_ml"):
        source[column] = pd.to_numeric(source[column], errors="coerce").astype(float)
    metas = [read_json(p) for p in meta_paths]
    wanted = {m["item_id"] for m in metas}
    references = load_references(references_table) if references_table else {}
    items, frames = build_adapter_sheets(source[source.item_id.isin(wanted)], metas, load_foods(foods_table), references)
    items, frames, excluded = gate_items(items, frames, check_records, skip_invalid, log=log)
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
